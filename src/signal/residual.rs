//! Winter's residual analysis (Winter, *Biomechanics and Motor Control of Human Movement*, ch. 3,
//! "residual analysis"): the cut-off of a zero-lag Butterworth low-pass chosen from the signal
//! itself instead of fixed for every trial.
//!
//! The residual of a cut-off `fc` is the RMS difference between the signal and the signal
//! low-passed at `fc`, `R(fc) = √(Σ|x − x̂_fc|² / N)` over the samples that are valid in both.
//! Above the signal's band the residual falls on a straight line whose intercept at `fc = 0`
//! estimates the noise RMS; the cut-off is where the residual curve meets that horizontal line
//! (interpolated linearly between the two grid points that bracket it). A noisy signal (the
//! Rajagopal walk's trajectories: a straight tail) gets its cut-off from its noise. A signal
//! already smoothed before it reached us (Nexus stores trajectories filtered by its own
//! pipeline) has no white-noise tail: the fitted line is the chord of a falling, convex tail and
//! the cut-off lands just below the fitted half of the grid (8.5–9.7 Hz on the Plug-in Gait
//! walks of shared/data); only a tail at exactly zero gives the grid's top.
//!
//! Deterministic and cheap: one filter run per grid point ([`ResidualGrid`], 1 Hz steps up to
//! 20 Hz or a quarter of the rate), a least-squares line through the upper half of the grid, no
//! iteration. 3-D series (a marker's trajectory) use the 3-D residual `|x − x̂|`, so a marker gets
//! one cut-off for its three coordinates.

use std::ops::Range;

use super::butterworth::{butterworth_coefficients, butterworth_zero_lag_vec3};
use super::recursive::{MIN_SAMPLES, SecondOrderCoefficients, ZeroLagWork};
use super::{FilterError, masked_nan_into};
use crate::session::Vec3;
use crate::units::Hz;

/// The cut-offs the residual is evaluated at: `step, 2·step, …` up to `max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualGrid {
    pub step: Hz,
    pub max: Hz,
}

/// Highest cut-off of the grid (Hz): well above the band of walking and lifting kinematics
/// (Winter's trajectories have their power below 6–10 Hz), so the upper half of the grid
/// (10–20 Hz) holds mostly noise.
pub const RESIDUAL_MAX_HZ: f64 = 20.0;

impl ResidualGrid {
    /// 1 Hz steps up to [`RESIDUAL_MAX_HZ`] or a quarter of `rate`, whichever is lower (a quarter
    /// of the rate keeps the two-pass-corrected cut-off below Nyquist).
    pub fn for_rate(rate: Hz) -> Self {
        ResidualGrid { step: Hz(1.0), max: Hz(RESIDUAL_MAX_HZ.min(0.25 * rate.0)) }
    }

    /// The grid's cut-offs, ascending.
    pub fn cutoffs(&self) -> Vec<f64> {
        if !(self.step.0 > 0.0 && self.max.0 >= self.step.0) {
            return Vec::new();
        }
        let n = (self.max.0 / self.step.0 + 1e-9).floor() as usize;
        (1..=n).map(|k| k as f64 * self.step.0).collect()
    }
}

/// What residual analysis found for one series.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualCutoff {
    /// The chosen cut-off.
    pub cutoff: Hz,
    /// The noise line's intercept (the estimated noise RMS, in the series' unit).
    pub noise_rms: f64,
    /// True when the residual stayed above the noise line over the whole grid (the cut-off is
    /// then the grid's top).
    pub at_grid_top: bool,
}

/// Fewest grid points residual analysis needs (at least two in the fitted upper half).
const MIN_GRID_POINTS: usize = 4;

/// The cut-off of `values` (valid where `valid`) by residual analysis, or `None` when the grid
/// has too few points for the rate or no sample is valid after filtering. The series is taken as
/// is: gaps stay gaps (each valid run is filtered separately).
#[cfg(test)]
pub fn residual_cutoff_vec3(
    values: &[Vec3],
    valid: &[bool],
    rate: Hz,
    grid: &ResidualGrid,
) -> Result<Option<ResidualCutoff>, FilterError> {
    ResidualAnalysis::new(grid, rate).cutoff(values, valid, None)
}

/// Residual analysis of many series at one rate and grid: the grid's filter coefficients are
/// computed once, and the buffers are kept from one series to the next. Each series is padded
/// once per valid run and filtered at every cut-off of the grid from that padding (two cut-offs
/// per pass over the data, their recursions interleaved); the numbers
/// are those of filtering it with [`super::butterworth::butterworth_zero_lag_vec3`] at each
/// cut-off, bit for bit.
#[derive(Debug, Clone)]
pub struct ResidualAnalysis {
    cutoffs: Vec<f64>,
    /// Per cut-off, its zero-lag Butterworth coefficients (or why there are none).
    coefficients: Vec<Result<SecondOrderCoefficients, FilterError>>,
    rate: Hz,
    input: Vec<Vec3>,
    runs: Vec<Range<usize>>,
    work: ZeroLagWork<Vec3>,
    sums: Vec<f64>,
    counts: Vec<usize>,
    kept: Vec<Vec3>,
    kept_mask: Vec<bool>,
}

impl ResidualAnalysis {
    pub fn new(grid: &ResidualGrid, rate: Hz) -> Self {
        let cutoffs = grid.cutoffs();
        let coefficients = cutoffs.iter().map(|&fc| butterworth_coefficients(Hz(fc), rate, 2)).collect();
        ResidualAnalysis {
            cutoffs,
            coefficients,
            rate,
            input: Vec::new(),
            runs: Vec::new(),
            work: ZeroLagWork::default(),
            sums: Vec::new(),
            counts: Vec::new(),
            kept: Vec::new(),
            kept_mask: Vec::new(),
        }
    }

    /// The grid's index of the cut-off `hz` (exactly equal), for [`Self::cutoff`]'s `keep`.
    pub fn grid_index(&self, hz: Hz) -> Option<usize> {
        self.cutoffs.iter().position(|&fc| fc == hz.0)
    }

    /// [`residual_cutoff_vec3`] of one series. With `keep` (a grid index, [`Self::grid_index`])
    /// the series low-passed at that cut-off is kept, with its validity mask ([`Self::kept`]):
    /// what `butterworth_zero_lag_vec3` at that cut-off gives, without filtering again.
    pub fn cutoff(
        &mut self,
        values: &[Vec3],
        valid: &[bool],
        keep: Option<usize>,
    ) -> Result<Option<ResidualCutoff>, FilterError> {
        self.kept.clear();
        self.kept_mask.clear();
        if self.cutoffs.len() < MIN_GRID_POINTS {
            return Ok(None);
        }
        masked_nan_into(values, valid, &mut self.input)?;
        if self.input.iter().any(|v| v.iter().any(|c| c.is_infinite())) {
            // Not a trajectory any filter accepts: the one-cut-off-at-a-time path gives the
            // error (or result) it always gave.
            return self.cutoff_by_single_filters(values, valid);
        }
        // Every sample is finite in all three coordinates or NaN in all three: the runs of the
        // first coordinate are the runs of all, filtered when at least MIN_SAMPLES long.
        self.runs.clear();
        let mut start = 0;
        while start < self.input.len() {
            if self.input[start].x.is_nan() {
                start += 1;
                continue;
            }
            let end = self.input[start..].iter().position(|v| v.x.is_nan()).map_or(self.input.len(), |k| start + k);
            if end - start >= MIN_SAMPLES {
                self.runs.push(start..end);
            }
            start = end;
        }
        let m = self.cutoffs.len();
        self.sums.clear();
        self.sums.resize(m, 0.0);
        self.counts.clear();
        self.counts.resize(m, 0);
        let keep = keep.filter(|&i| i < m && self.coefficients[i].is_ok());
        if keep.is_some() {
            self.kept.resize(values.len(), crate::session::nan3());
        }
        let fs = self.rate.0;
        // Runs in order, and in each run the samples in order: every cut-off's sum adds the same
        // terms in the same order as one whole-series filter per cut-off would.
        // The cut-offs with coefficients, filtered two at a time (the two recursions interleaved).
        let usable: Vec<usize> = (0..m).filter(|&i| self.coefficients[i].is_ok()).collect();
        for run in &self.runs {
            self.work.pad(&self.input[run.clone()], fs)?;
            let x = &values[run.clone()];
            for pair in usable.chunks(2) {
                let coefficients = |i: usize| self.coefficients[i].as_ref().ok();
                let (smooth_a, smooth_b) = match *pair {
                    [a, b] => match (coefficients(a), coefficients(b)) {
                        (Some(ca), Some(cb)) => {
                            let (sa, sb) = self.work.filter_padded_pair(ca, cb);
                            ((a, sa), Some((b, sb)))
                        }
                        _ => continue,
                    },
                    [a] => match coefficients(a) {
                        Some(ca) => ((a, self.work.filter_padded(ca)), None),
                        None => continue,
                    },
                    _ => continue,
                };
                for (i, smooth) in std::iter::once(smooth_a).chain(smooth_b) {
                    let (sum, n) = residual_sum(x, smooth, self.sums[i], self.counts[i]);
                    (self.sums[i], self.counts[i]) = (sum, n);
                    if keep == Some(i) {
                        self.kept[run.clone()].copy_from_slice(smooth);
                    }
                }
            }
        }
        if keep.is_some() {
            self.kept_mask.extend(self.kept.iter().map(|v| v.iter().all(|c| c.is_finite())));
        }
        let mut residuals = Vec::with_capacity(m);
        for i in 0..m {
            if let Err(e) = &self.coefficients[i] {
                return Err(e.clone());
            }
            if self.counts[i] == 0 {
                return Ok(None);
            }
            residuals.push((self.sums[i] / self.counts[i] as f64).sqrt());
        }
        Ok(Some(cutoff_from_residuals(&self.cutoffs, &residuals)))
    }

    /// The series kept by the last [`Self::cutoff`] (low-passed at the `keep` cut-off) and its
    /// validity mask; empty when nothing was kept.
    pub fn kept(&self) -> (&[Vec3], &[bool]) {
        (&self.kept, &self.kept_mask)
    }

    /// One whole-series filter per cut-off (the plain definition), for series the shared path
    /// does not take.
    fn cutoff_by_single_filters(&self, values: &[Vec3], valid: &[bool]) -> Result<Option<ResidualCutoff>, FilterError> {
        let mut residuals = Vec::with_capacity(self.cutoffs.len());
        for &fc in &self.cutoffs {
            let (smooth, ok) = butterworth_zero_lag_vec3(values, valid, Hz(fc), self.rate)?;
            let (mut sum, mut n) = (0.0, 0usize);
            for k in 0..values.len() {
                if ok[k] && valid[k] {
                    sum += (values[k] - smooth[k]).norm_squared();
                    n += 1;
                }
            }
            if n == 0 {
                return Ok(None);
            }
            residuals.push((sum / n as f64).sqrt());
        }
        Ok(Some(cutoff_from_residuals(&self.cutoffs, &residuals)))
    }
}

/// `sum` and `n` with the squared 3-D differences of `x` and its low-pass `smooth` added, over
/// the samples where `smooth` is finite, in order.
fn residual_sum(x: &[Vec3], smooth: &[Vec3], mut sum: f64, mut n: usize) -> (f64, usize) {
    for (x, s) in x.iter().zip(smooth) {
        if s.iter().all(|c| c.is_finite()) {
            sum += (x - s).norm_squared();
            n += 1;
        }
    }
    (sum, n)
}

/// The cut-off where the residual curve `(cutoffs, residuals)` meets the intercept of the line
/// fitted (least squares) through its upper half (module doc). An intercept at or below zero (a
/// series with no noise left) gives the grid's top.
pub fn cutoff_from_residuals(cutoffs: &[f64], residuals: &[f64]) -> ResidualCutoff {
    let n = cutoffs.len().min(residuals.len());
    let top = cutoffs[n - 1];
    let upper = n / 2..n;
    let m = upper.len() as f64;
    let mean_f = cutoffs[upper.clone()].iter().sum::<f64>() / m;
    let mean_r = residuals[upper.clone()].iter().sum::<f64>() / m;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for k in upper {
        sxy += (cutoffs[k] - mean_f) * (residuals[k] - mean_r);
        sxx += (cutoffs[k] - mean_f) * (cutoffs[k] - mean_f);
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let noise = mean_r - slope * mean_f;
    let at_top = ResidualCutoff { cutoff: Hz(top), noise_rms: noise.max(0.0), at_grid_top: true };
    if noise.is_nan() || noise <= 0.0 {
        return at_top;
    }
    if residuals[0] <= noise {
        return ResidualCutoff { cutoff: Hz(cutoffs[0]), noise_rms: noise, at_grid_top: false };
    }
    for k in 1..n {
        if residuals[k] <= noise {
            let (r0, r1) = (residuals[k - 1], residuals[k]);
            let t = if r0 > r1 { (r0 - noise) / (r0 - r1) } else { 1.0 };
            let fc = cutoffs[k - 1] + t * (cutoffs[k] - cutoffs[k - 1]);
            return ResidualCutoff { cutoff: Hz(fc), noise_rms: noise, at_grid_top: false };
        }
    }
    ResidualCutoff { noise_rms: noise, ..at_top }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A residual curve with a known answer: a falling signal part that reaches the noise line
    /// `R = 0.5 + 0.01·fc` between 5 and 6 Hz.
    #[test]
    fn cutoff_is_where_the_residual_meets_the_noise_intercept() {
        let cutoffs: Vec<f64> = (1..=20).map(f64::from).collect();
        let residuals: Vec<f64> =
            cutoffs.iter().map(|&f| if f <= 5.0 { 0.5 + 0.4 * (6.0 - f) } else { 0.5 - 0.01 * (f - 6.0) }).collect();
        // Upper half (11..20 Hz) on the line 0.56 − 0.01·f: intercept 0.56.
        let c = cutoff_from_residuals(&cutoffs, &residuals);
        assert!((c.noise_rms - 0.56).abs() < 1e-12, "{c:?}");
        // Between 5 Hz (0.9) and 6 Hz (0.5): 0.9 − t·0.4 = 0.56 at t = 0.85.
        assert!((c.cutoff.0 - 5.85).abs() < 1e-12, "{c:?}");
        assert!(!c.at_grid_top);
    }

    #[test]
    fn a_noiseless_series_gets_the_grid_top() {
        let cutoffs: Vec<f64> = (1..=20).map(f64::from).collect();
        let residuals: Vec<f64> = cutoffs.iter().map(|&f| (10.0 - f).max(0.0)).collect();
        let c = cutoff_from_residuals(&cutoffs, &residuals);
        assert_eq!(c.cutoff, Hz(20.0));
        assert!(c.at_grid_top && c.noise_rms == 0.0, "{c:?}");
    }

    /// A 1 Hz sine with white noise: the chosen cut-off lies between the signal and the grid
    /// top, and the noise estimate is the order of the noise added; the same noise on a sine
    /// of higher frequency gives a higher cut-off.
    #[test]
    fn noisy_sine_gets_a_cut_off_above_its_band() {
        let rate = Hz(100.0);
        let mut seed = 0x2545_F491_4F6C_DD1D_u64;
        let mut noise = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let grid = ResidualGrid::for_rate(rate);
        let mut found = Vec::new();
        for freq in [1.0, 4.0] {
            let values: Vec<Vec3> = (0..600)
                .map(|k| {
                    let t = k as f64 / rate.0;
                    let s = (2.0 * std::f64::consts::PI * freq * t).sin();
                    Vec3::new(s + 0.01 * noise(), 0.3 * s + 0.01 * noise(), 0.01 * noise())
                })
                .collect();
            let valid = vec![true; values.len()];
            let c = residual_cutoff_vec3(&values, &valid, rate, &grid).unwrap().unwrap();
            // Uniform noise of width 0.01 per coordinate: RMS 0.01/√12 each, √3 times that in 3-D.
            // The 4 Hz sine still leaks into the fitted 11–20 Hz (a second-order filter rolls
            // off slowly), which raises its intercept (measured 1.55 times the noise).
            let expected = 0.01 / 12f64.sqrt() * 3f64.sqrt();
            println!("{freq} Hz: {c:?}, noise added {expected:.5}");
            // The 1 Hz sine leaves the fitted half to the noise: its intercept is the noise
            // (measured 0.995 times it).
            let (lo, hi) = if freq < 2.0 { (0.9, 1.1) } else { (0.3, 2.0) };
            assert!(c.noise_rms > lo * expected && c.noise_rms < hi * expected, "{freq} Hz: {c:?} vs {expected}");
            assert!(c.cutoff.0 > freq && c.cutoff.0 < 20.0, "{freq} Hz: {c:?}");
            found.push(c.cutoff.0);
        }
        assert!(found[1] > found[0], "{found:?}");
    }

    #[test]
    fn grid_follows_the_rate() {
        assert_eq!(ResidualGrid::for_rate(Hz(100.0)).cutoffs().len(), 20);
        assert_eq!(ResidualGrid::for_rate(Hz(40.0)).cutoffs(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]);
        let values = vec![Vec3::zeros(); 50];
        let none = residual_cutoff_vec3(&values, &[true; 50], Hz(12.0), &ResidualGrid::for_rate(Hz(12.0))).unwrap();
        assert!(none.is_none());
    }
}
