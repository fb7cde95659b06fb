//! Second-order Butterworth low-pass (METHODS.md §1, thesis 2.10–2.15), default for marker
//! trajectories at 6 Hz. The zero-lag version runs the filter forward and backward with the
//! two-pass cut-off correction, so the cascade is at −3 dB at the requested cut-off and has no
//! phase shift.

use super::recursive::{self, LowPassKind, MIN_SAMPLES, SecondOrderCoefficients, ZeroLagWork};
#[cfg(test)]
use super::reject_non_finite;
use super::{FilterError, RunsFiltered, check_rate, filter_valid_runs, masked_nan_into, per_axis};
#[cfg(test)]
use super::{finite_mask, masked_nan};
use crate::session::Vec3;
use crate::units::Hz;

/// Butterworth coefficients for `passes` passes (see [`SecondOrderCoefficients::low_pass`]).
pub fn butterworth_coefficients(cutoff: Hz, rate: Hz, passes: u32) -> Result<SecondOrderCoefficients, FilterError> {
    SecondOrderCoefficients::low_pass(LowPassKind::Butterworth, cutoff, rate, passes)
}

/// Zero-lag (forward + backward) Butterworth low-pass of a signal without gaps, padded at both
/// ends with 1 s of point-reflected data (or the whole signal when shorter).
///
/// Errors: invalid rate or cut-off, fewer than 3 samples, any non-finite sample. For a signal
/// with NaN gaps use [`butterworth_zero_lag_gaps`].
pub fn butterworth_zero_lag(x: &[f64], cutoff: Hz, rate: Hz) -> Result<Vec<f64>, FilterError> {
    let c = butterworth_coefficients(cutoff, rate, 2)?;
    recursive::zero_lag(x, &c, check_rate(rate)?)
}

/// [`butterworth_zero_lag`] applied to each run of valid samples between NaN gaps; gaps stay
/// NaN and runs of fewer than 3 samples become NaN (counted in the result).
pub fn butterworth_zero_lag_gaps(x: &[f64], cutoff: Hz, rate: Hz) -> Result<RunsFiltered, FilterError> {
    let c = butterworth_coefficients(cutoff, rate, 2)?;
    let fs = check_rate(rate)?;
    filter_valid_runs(x, MIN_SAMPLES, |run| recursive::zero_lag(run, &c, fs))
}

/// Zero-lag Butterworth of a 3-D series (e.g. one marker's trajectory) with a validity mask:
/// invalid samples are gaps, each coordinate is filtered run by run, and the returned mask is
/// false in the gaps and in runs too short to filter (fewer than 3 samples).
pub fn butterworth_zero_lag_vec3(
    values: &[Vec3],
    valid: &[bool],
    cutoff: Hz,
    rate: Hz,
) -> Result<(Vec<Vec3>, Vec<bool>), FilterError> {
    let mut work = Vec3LowPass::default();
    let (out, mask) = work.filter(values, valid, cutoff, rate)?;
    Ok((out.to_vec(), mask.to_vec()))
}

/// The buffers of [`butterworth_zero_lag_vec3`], kept between calls: filtering the markers of a
/// session one after the other allocates once instead of five times per marker.
#[derive(Debug, Clone, Default)]
pub struct Vec3LowPass {
    input: Vec<Vec3>,
    zero_lag: ZeroLagWork<Vec3>,
    out: Vec<Vec3>,
    mask: Vec<bool>,
}

impl Vec3LowPass {
    /// [`butterworth_zero_lag_vec3`] of `values` (valid where `valid`), the same numbers, as
    /// slices borrowed from the buffers (valid until the next call).
    pub fn filter(
        &mut self,
        values: &[Vec3],
        valid: &[bool],
        cutoff: Hz,
        rate: Hz,
    ) -> Result<(&[Vec3], &[bool]), FilterError> {
        masked_nan_into(values, valid, &mut self.input)?;
        let input = &self.input;
        if input.iter().any(|v| v.iter().any(|c| c.is_infinite())) {
            // The per-coordinate path names the infinite sample in its error.
            self.out = per_axis(input, |channel| butterworth_zero_lag_gaps(channel, cutoff, rate).map(|r| r.values))?;
        } else {
            // Every sample is now finite in all three coordinates or NaN in all three, so the
            // three coordinates share their runs: filter each run as a 3-D series (same numbers
            // as per coordinate, faster).
            let c = butterworth_coefficients(cutoff, rate, 2)?;
            let fs = check_rate(rate)?;
            self.out.clear();
            self.out.resize(input.len(), crate::session::nan3());
            let mut start = 0;
            while start < input.len() {
                if input[start].x.is_nan() {
                    start += 1;
                    continue;
                }
                let end = input[start..].iter().position(|v| v.x.is_nan()).map_or(input.len(), |k| start + k);
                if end - start >= MIN_SAMPLES {
                    recursive::zero_lag_into(
                        &input[start..end],
                        &c,
                        fs,
                        &mut self.zero_lag,
                        &mut self.out[start..end],
                    )?;
                }
                start = end;
            }
        }
        self.mask.clear();
        self.mask.extend(self.out.iter().map(|v| v.iter().all(|c| c.is_finite())));
        Ok((&self.out, &self.mask))
    }
}

/// One causal Butterworth pass (no correction needed: `C = 1` for one pass), starting from the
/// steady state of the line through the first two samples. It lags the input; use it only where
/// causality matters. No stage needs one (kept for the tests that compare passes).
#[cfg(test)]
pub fn butterworth_single_pass(x: &[f64], cutoff: Hz, rate: Hz) -> Result<Vec<f64>, FilterError> {
    let c = butterworth_coefficients(cutoff, rate, 1)?;
    reject_non_finite(x)?;
    Ok(recursive::single_pass(x, &c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vec3_series_is_bit_identical_to_each_coordinate_alone() {
        // A noisy trajectory with gaps of every kind: at the start, in the middle, a run too
        // short to filter, at the end.
        let mut seed = 0x9E37_79B9_7F4A_7C15_u64;
        let mut noise = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let values: Vec<Vec3> = (0..400)
            .map(|i| Vec3::new((i as f64 * 0.05).sin() + noise(), 0.01 * i as f64 + noise(), noise()))
            .collect();
        let valid: Vec<bool> =
            (0..400).map(|i| !(i < 3 || (100..110).contains(&i) || (112..130).contains(&i) || i > 390)).collect();
        let (fast, mask) = butterworth_zero_lag_vec3(&values, &valid, Hz(6.0), Hz(100.0)).unwrap();
        let input = masked_nan(&values, &valid).unwrap();
        let slow = per_axis(&input, |ch| butterworth_zero_lag_gaps(ch, Hz(6.0), Hz(100.0)).map(|r| r.values)).unwrap();
        for (i, (a, b)) in fast.iter().zip(&slow).enumerate() {
            for k in 0..3 {
                assert!(a[k].to_bits() == b[k].to_bits() || (a[k].is_nan() && b[k].is_nan()), "sample {i} axis {k}");
            }
        }
        assert_eq!(mask, finite_mask(&slow));
        assert!(!mask[110] && !mask[111] && mask[200] && !mask[395]);
    }

    #[test]
    fn vec3_series_with_mask() {
        let fs = 100.0;
        let values: Vec<Vec3> = (0..200).map(|i| Vec3::new(1.0, 2.0 * i as f64 / fs, -3.0)).collect();
        let mut valid = vec![true; 200];
        valid[50] = false;
        valid[52] = false; // sample 51: run of one, dropped
        let (out, mask) = butterworth_zero_lag_vec3(&values, &valid, Hz(6.0), Hz(fs)).unwrap();
        assert_eq!(mask.iter().filter(|&&m| !m).count(), 3);
        assert!(!mask[51] && out[51].x.is_nan());
        for (i, (o, v)) in out.iter().zip(&values).enumerate() {
            if mask[i] {
                assert!((o - v).norm() < 1e-9, "{i}");
            }
        }
        assert!(butterworth_zero_lag_vec3(&values, &valid[1..], Hz(6.0), Hz(fs)).is_err());
    }
}
