//! Signal conditioning for sampled series (METHODS.md §1): zero-lag low-pass filters, finite
//! difference derivatives, gap filling and resampling.
//!
//! Every function works on plain `&[f64]` slices sampled uniformly at a rate given as
//! [`Hz`], and returns a new `Vec<f64>`. Invalid samples are NaN (as in
//! [`crate::session`]); the gap-aware helpers ([`filter_valid_runs`], the derivatives, gap
//! filling, resampling) treat NaN as "no data here" and keep it NaN in the output. An infinite
//! value is never a legitimate sample and is reported as [`FilterError::NonFinite`].
//!
//! [`per_axis`] lifts any of these per-channel functions to `&[Vec3]` series.

pub mod butterworth;
pub mod critically_damped;
pub mod derivative;
pub mod gap_fill;
pub mod pchip;
pub mod recursive;
pub mod resample;
pub mod residual;
pub mod spectrum;

use std::ops::Range;

use thiserror::Error;

use crate::session::Vec3;
use crate::units::Hz;

pub use butterworth::{butterworth_zero_lag, butterworth_zero_lag_gaps};
pub use critically_damped::critically_damped_zero_lag;
pub use derivative::derivative;
pub use resample::{downsample, resample_linear};
// The short paths the tests use (the product names the submodules).
#[cfg(test)]
pub(crate) use butterworth::{butterworth_coefficients, butterworth_single_pass};
#[cfg(test)]
pub(crate) use critically_damped::{critically_damped_single_pass, critically_damped_zero_lag_gaps};
#[cfg(test)]
pub(crate) use gap_fill::{GapFillOptions, UnfilledReason, fill_gaps, fill_gaps_vec3};

/// The median of the finite values of `v` (the upper one of an even count); `None` without one.
pub fn finite_median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Why a signal could not be conditioned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FilterError {
    #[error("sampling rate {rate} Hz is not a positive finite number")]
    InvalidRate { rate: f64 },
    #[error("cut-off frequency {cutoff} Hz is not a positive finite number")]
    CutoffNotPositive { cutoff: f64 },
    #[error("cut-off frequency {cutoff} Hz is at or above the Nyquist frequency {nyquist} Hz")]
    CutoffAboveNyquist { cutoff: f64, nyquist: f64 },
    #[error(
        "cut-off {cutoff} Hz corrected for {passes} passes is {corrected} Hz, at or above the \
         Nyquist frequency {nyquist} Hz: use a lower cut-off or a higher sampling rate"
    )]
    CorrectedCutoffAboveNyquist { cutoff: f64, corrected: f64, nyquist: f64, passes: u32 },
    #[error("number of filter passes must be at least 1, got {passes}")]
    InvalidPasses { passes: u32 },
    #[error("sample {index} is not finite ({value}); filter each valid run separately")]
    NonFinite { index: usize, value: f64 },
    #[error("signal has {len} samples, at least {min} are needed")]
    TooShort { len: usize, min: usize },
    #[error("{what}: {got} entries where {expected} were expected")]
    LengthMismatch { what: &'static str, expected: usize, got: usize },
    #[error("parameter {name} = {value} is out of range ({expected})")]
    InvalidParameter { name: &'static str, value: f64, expected: &'static str },
}

/// Checks that a sampling rate is positive and finite and returns it in hertz.
pub(crate) fn check_rate(rate: Hz) -> Result<f64, FilterError> {
    if rate.0.is_finite() && rate.0 > 0.0 { Ok(rate.0) } else { Err(FilterError::InvalidRate { rate: rate.0 }) }
}

/// Returns an error for the first infinite sample (NaN is allowed: it marks a gap).
pub(crate) fn reject_infinite(x: &[f64]) -> Result<(), FilterError> {
    match x.iter().position(|v| v.is_infinite()) {
        Some(index) => Err(FilterError::NonFinite { index, value: x[index] }),
        None => Ok(()),
    }
}

/// Returns an error for the first non-finite sample (NaN included).
pub(crate) fn reject_non_finite(x: &[f64]) -> Result<(), FilterError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(FilterError::NonFinite { index, value: x[index] }),
        None => Ok(()),
    }
}

/// The index ranges of the maximal runs of finite samples, in order.
pub fn valid_runs(x: &[f64]) -> Vec<Range<usize>> {
    let mut runs = Vec::new();
    let mut start: Option<usize> = None;
    for (i, v) in x.iter().enumerate() {
        match (v.is_finite(), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                runs.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        runs.push(s..x.len());
    }
    runs
}

/// Output of [`filter_valid_runs`]: the filtered signal and what happened to short runs.
#[derive(Debug, Clone, PartialEq)]
pub struct RunsFiltered {
    /// Same length as the input; NaN in the gaps and in runs too short to filter.
    pub values: Vec<f64>,
    /// Runs that were filtered.
    pub runs_filtered: usize,
    /// Runs shorter than the minimum length, set to NaN (they cannot be filtered reliably).
    pub runs_too_short: usize,
    /// Valid input samples that became NaN because their run was too short.
    pub samples_dropped: usize,
}

/// Applies a per-run filter to a signal with NaN gaps: each maximal run of finite samples is
/// filtered on its own (a recursive filter must not run across a gap), gaps stay NaN, and runs
/// shorter than `min_len` become NaN and are counted in the result.
///
/// `filter` gets a run of finite samples and must return as many samples.
pub fn filter_valid_runs<F>(x: &[f64], min_len: usize, mut filter: F) -> Result<RunsFiltered, FilterError>
where
    F: FnMut(&[f64]) -> Result<Vec<f64>, FilterError>,
{
    reject_infinite(x)?;
    let mut out =
        RunsFiltered { values: vec![f64::NAN; x.len()], runs_filtered: 0, runs_too_short: 0, samples_dropped: 0 };
    for run in valid_runs(x) {
        let len = run.len();
        if len < min_len {
            out.runs_too_short += 1;
            out.samples_dropped += len;
            continue;
        }
        let filtered = filter(&x[run.clone()])?;
        if filtered.len() != len {
            return Err(FilterError::LengthMismatch {
                what: "per-run filter output",
                expected: len,
                got: filtered.len(),
            });
        }
        out.values[run].copy_from_slice(&filtered);
        out.runs_filtered += 1;
    }
    Ok(out)
}

/// Applies a per-channel function to each coordinate of a 3-D series and reassembles it.
pub fn per_axis<F>(values: &[Vec3], mut f: F) -> Result<Vec<Vec3>, FilterError>
where
    F: FnMut(&[f64]) -> Result<Vec<f64>, FilterError>,
{
    let mut out = vec![Vec3::zeros(); values.len()];
    for axis in 0..3 {
        let channel: Vec<f64> = values.iter().map(|v| v[axis]).collect();
        let result = f(&channel)?;
        if result.len() != values.len() {
            return Err(FilterError::LengthMismatch {
                what: "per-axis output",
                expected: values.len(),
                got: result.len(),
            });
        }
        for (o, r) in out.iter_mut().zip(result) {
            o[axis] = r;
        }
    }
    Ok(out)
}

/// A 3-D series with its validity mask as three NaN-gapped channels' worth of values: invalid
/// samples (mask false, or any coordinate NaN) become NaN in every coordinate.
pub fn masked_nan(values: &[Vec3], valid: &[bool]) -> Result<Vec<Vec3>, FilterError> {
    let mut out = Vec::new();
    masked_nan_into(values, valid, &mut out)?;
    Ok(out)
}

/// [`masked_nan`] into `out` (cleared first; its allocation is reused).
pub fn masked_nan_into(values: &[Vec3], valid: &[bool], out: &mut Vec<Vec3>) -> Result<(), FilterError> {
    if valid.len() != values.len() {
        return Err(FilterError::LengthMismatch { what: "validity mask", expected: values.len(), got: valid.len() });
    }
    out.clear();
    out.extend(
        values
            .iter()
            .zip(valid)
            .map(|(v, &ok)| if ok && v.iter().all(|c| !c.is_nan()) { *v } else { crate::session::nan3() }),
    );
    Ok(())
}

/// Validity mask of a 3-D series: every coordinate finite.
#[cfg(test)]
pub fn finite_mask(values: &[Vec3]) -> Vec<bool> {
    values.iter().map(|v| v.iter().all(|c| c.is_finite())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_split_at_nan() {
        let x = [f64::NAN, 1.0, 2.0, f64::NAN, f64::NAN, 3.0];
        assert_eq!(valid_runs(&x), vec![1..3, 5..6]);
        assert!(valid_runs(&[]).is_empty());
    }

    #[test]
    fn short_runs_dropped_and_counted() {
        let x = [1.0, 2.0, 3.0, f64::NAN, 4.0];
        let r = filter_valid_runs(&x, 2, |run| Ok(run.iter().map(|v| v * 10.0).collect())).unwrap();
        assert_eq!(&r.values[..3], &[10.0, 20.0, 30.0]);
        assert!(r.values[3].is_nan() && r.values[4].is_nan());
        assert_eq!((r.runs_filtered, r.runs_too_short, r.samples_dropped), (1, 1, 1));
    }

    #[test]
    fn infinite_rejected() {
        let x = [1.0, f64::INFINITY];
        assert!(matches!(filter_valid_runs(&x, 1, |r| Ok(r.to_vec())), Err(FilterError::NonFinite { index: 1, .. })));
    }
}
