//! The second-order recursive low-pass shared by the Butterworth and critically damped filters
//! (METHODS.md §1, thesis 2.10–2.15): coefficients with the multi-pass cut-off correction, one
//! causal pass, and the zero-lag forward + backward application with reflected end padding.

use std::ops::{Add, Mul, Sub};

use super::{FilterError, check_rate};
use crate::session::Vec3;
use crate::units::Hz;

/// Which second-order low-pass the coefficients describe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LowPassKind {
    /// Butterworth (maximally flat): `C = (2^(1/n) − 1)^(−1/4)`, `K1 = √2 ω`.
    Butterworth,
    /// Critically damped (no overshoot; Robertson & Dowling 2003): `C = (2^(1/(2n)) − 1)^(−1/2)`,
    /// `K1 = 2ω`.
    CriticallyDamped,
}

impl LowPassKind {
    /// Cut-off correction factor `C` for `passes` passes, chosen so that the cascade of all passes
    /// (not each pass) is at −3 dB at the requested cut-off.
    pub fn correction(self, passes: u32) -> f64 {
        let n = f64::from(passes);
        match self {
            LowPassKind::Butterworth => (2f64.powf(1.0 / n) - 1.0).powf(-0.25),
            LowPassKind::CriticallyDamped => (2f64.powf(1.0 / (2.0 * n)) - 1.0).powf(-0.5),
        }
    }
}

/// Coefficients of `y[j] = a0 x[j] + a1 x[j−1] + a2 x[j−2] + b1 y[j−1] + b2 y[j−2]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrderCoefficients {
    pub a0: f64,
    pub a1: f64,
    pub a2: f64,
    pub b1: f64,
    pub b2: f64,
}

impl SecondOrderCoefficients {
    /// Coefficients for a low-pass of the given kind applied in `passes` passes (2 for the
    /// zero-lag forward + backward filter), METHODS.md §1:
    /// `f* = f_c·C`, `ω = tan(π f*/f_s)`, `K2 = ω²`, `a0 = a2 = K2/(1+K1+K2)`, `a1 = 2a0`,
    /// `b1 = 2a0(1/K2 − 1)`, `b2 = 1 − (a0+a1+a2+b1)`.
    ///
    /// The correction is applied to the cut-off before the tangent pre-warping, as METHODS.md
    /// (and Winter) write it. This is exact only when `f_c ≪ f_s`: the dual-pass Butterworth's
    /// gain at `f_c` is 0.7071 at `f_c/f_s → 0`, about 0.712 at `f_c/f_s = 0.06` and 0.722 at
    /// `f_c/f_s = 0.1` (6 Hz at 60 Hz). Marker data (6 Hz at 100–200 Hz) is well inside the
    /// accurate range.
    ///
    /// Errors: rate or cut-off not positive and finite, cut-off at or above `f_s/2`, or the
    /// corrected cut-off `f*` at or above `f_s/2` (the tangent would wrap around).
    pub fn low_pass(kind: LowPassKind, cutoff: Hz, rate: Hz, passes: u32) -> Result<Self, FilterError> {
        let fs = check_rate(rate)?;
        let fc = cutoff.0;
        if !(fc.is_finite() && fc > 0.0) {
            return Err(FilterError::CutoffNotPositive { cutoff: fc });
        }
        if passes == 0 {
            return Err(FilterError::InvalidPasses { passes });
        }
        let nyquist = fs / 2.0;
        if fc >= nyquist {
            return Err(FilterError::CutoffAboveNyquist { cutoff: fc, nyquist });
        }
        let corrected = fc * kind.correction(passes);
        if corrected >= nyquist {
            return Err(FilterError::CorrectedCutoffAboveNyquist { cutoff: fc, corrected, nyquist, passes });
        }
        let omega = (std::f64::consts::PI * corrected / fs).tan();
        let k1 = match kind {
            LowPassKind::Butterworth => std::f64::consts::SQRT_2 * omega,
            LowPassKind::CriticallyDamped => 2.0 * omega,
        };
        let k2 = omega * omega;
        let a0 = k2 / (1.0 + k1 + k2);
        let a1 = 2.0 * a0;
        let a2 = a0;
        let b1 = 2.0 * a0 * (1.0 / k2 - 1.0);
        let b2 = 1.0 - (a0 + a1 + a2 + b1);
        Ok(Self { a0, a1, a2, b1, b2 })
    }

    /// Group delay at DC in samples: the lag of the output behind a ramp input,
    /// `(a1 + 2a2)/(a0+a1+a2) + (b1 + 2b2)/(1 − b1 − b2)`.
    pub fn dc_group_delay(&self) -> f64 {
        (self.a1 + 2.0 * self.a2) / (self.a0 + self.a1 + self.a2)
            + (self.b1 + 2.0 * self.b2) / (1.0 - self.b1 - self.b2)
    }

    /// Gain at DC, `(a0+a1+a2)/(1−b1−b2)`; 1 by construction (test checks).
    #[cfg(test)]
    pub fn dc_gain(&self) -> f64 {
        (self.a0 + self.a1 + self.a2) / (1.0 - self.b1 - self.b2)
    }
}

/// Minimum number of samples the filters accept.
pub const MIN_SAMPLES: usize = 3;

/// A sample the recursion runs on: a number, or a 3-D point filtered per coordinate. Every
/// operation is per coordinate, so filtering a [`Vec3`] series gives bit for bit what filtering
/// each coordinate alone gives; the three recursions run interleaved, which is faster (a
/// recursive filter is bound by the latency of its feedback, and three independent chains fill
/// the gaps).
pub trait Sample: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<f64, Output = Self> {
    /// The zero sample.
    fn zero() -> Self;
    /// Every coordinate finite; else the first non-finite value.
    fn non_finite(&self) -> Option<f64>;
}

impl Sample for f64 {
    fn zero() -> Self {
        0.0
    }
    fn non_finite(&self) -> Option<f64> {
        (!self.is_finite()).then_some(*self)
    }
}

impl Sample for Vec3 {
    fn zero() -> Self {
        Vec3::zeros()
    }
    fn non_finite(&self) -> Option<f64> {
        self.iter().copied().find(|c| !c.is_finite())
    }
}

/// One causal pass over `x`. The recursion starts from the steady state of the straight line
/// through `x[0]` and `x[1]` (past inputs on that line, past outputs on it delayed by the
/// filter's DC group delay), so a constant or a ramp passes without a start-up transient.
#[cfg(test)]
pub fn single_pass<T: Sample>(x: &[T], c: &SecondOrderCoefficients) -> Vec<T> {
    let mut out = Vec::new();
    single_pass_into(x, c, &mut out);
    out
}

/// [`single_pass`] into `out` (cleared first; its allocation is reused).
pub fn single_pass_into<T: Sample>(x: &[T], c: &SecondOrderCoefficients, out: &mut Vec<T>) {
    out.clear();
    out.reserve(x.len());
    let Some(&first) = x.first() else {
        return;
    };
    let slope = x.get(1).map_or(T::zero(), |&second| second - first);
    let delay = c.dc_group_delay();
    let (mut x1, mut x2) = (first - slope, first - slope * 2.0);
    let (mut y1, mut y2) = (first - slope * (1.0 + delay), first - slope * (2.0 + delay));
    for &xj in x {
        let yj = xj * c.a0 + x1 * c.a1 + x2 * c.a2 + y1 * c.b1 + y2 * c.b2;
        out.push(yj);
        x2 = x1;
        x1 = xj;
        y2 = y1;
        y1 = yj;
    }
}

/// Two causal passes over the same `x`, with coefficients `ca` into `out_a` and `cb` into
/// `out_b`: the numbers of two [`single_pass_into`] calls, the two recursions interleaved in one
/// loop (each is bound by the latency of its feedback; two fill each other's gaps).
fn single_pass_pair_into<T: Sample>(
    x: &[T],
    ca: &SecondOrderCoefficients,
    cb: &SecondOrderCoefficients,
    out_a: &mut Vec<T>,
    out_b: &mut Vec<T>,
) {
    out_a.clear();
    out_b.clear();
    out_a.reserve(x.len());
    out_b.reserve(x.len());
    let Some(&first) = x.first() else {
        return;
    };
    let slope = x.get(1).map_or(T::zero(), |&second| second - first);
    let (da, db) = (ca.dc_group_delay(), cb.dc_group_delay());
    let (mut x1, mut x2) = (first - slope, first - slope * 2.0);
    let (mut ya1, mut ya2) = (first - slope * (1.0 + da), first - slope * (2.0 + da));
    let (mut yb1, mut yb2) = (first - slope * (1.0 + db), first - slope * (2.0 + db));
    for &xj in x {
        let ya = xj * ca.a0 + x1 * ca.a1 + x2 * ca.a2 + ya1 * ca.b1 + ya2 * ca.b2;
        let yb = xj * cb.a0 + x1 * cb.a1 + x2 * cb.a2 + yb1 * cb.b1 + yb2 * cb.b2;
        out_a.push(ya);
        out_b.push(yb);
        x2 = x1;
        x1 = xj;
        (ya2, ya1) = (ya1, ya);
        (yb2, yb1) = (yb1, yb);
    }
}

/// [`backward_pass_in_place`] of `ya` with `ca` and of `yb` (as long) with `cb`, interleaved.
fn backward_pass_pair_in_place<T: Sample>(
    ya: &mut [T],
    yb: &mut [T],
    ca: &SecondOrderCoefficients,
    cb: &SecondOrderCoefficients,
    keep_from: usize,
) {
    let n = ya.len().min(yb.len());
    if n == 0 {
        return;
    }
    let start = |y: &[T], c: &SecondOrderCoefficients| {
        let first = y[n - 1];
        let slope = if n >= 2 { y[n - 2] - first } else { T::zero() };
        let delay = c.dc_group_delay();
        (first - slope, first - slope * 2.0, first - slope * (1.0 + delay), first - slope * (2.0 + delay))
    };
    let (mut xa1, mut xa2, mut ya1, mut ya2) = start(ya, ca);
    let (mut xb1, mut xb2, mut yb1, mut yb2) = start(yb, cb);
    let from = keep_from.min(n);
    for (sa, sb) in ya[from..n].iter_mut().zip(yb[from..n].iter_mut()).rev() {
        let (xa, xb) = (*sa, *sb);
        let a = xa * ca.a0 + xa1 * ca.a1 + xa2 * ca.a2 + ya1 * ca.b1 + ya2 * ca.b2;
        let b = xb * cb.a0 + xb1 * cb.a1 + xb2 * cb.a2 + yb1 * cb.b1 + yb2 * cb.b2;
        *sa = a;
        *sb = b;
        (xa2, xa1, ya2, ya1) = (xa1, xa, ya1, a);
        (xb2, xb1, yb2, yb1) = (xb1, xb, yb1, b);
    }
}

/// The causal pass of [`single_pass`] run backward over `y`, in place: what reversing `y`,
/// filtering it and reversing the result gives (bit for bit), computed for the samples from
/// `keep_from` to the end only (a backward pass never needs the samples before the ones kept).
fn backward_pass_in_place<T: Sample>(y: &mut [T], c: &SecondOrderCoefficients, keep_from: usize) {
    let n = y.len();
    if n == 0 {
        return;
    }
    let first = y[n - 1];
    let slope = if n >= 2 { y[n - 2] - first } else { T::zero() };
    let delay = c.dc_group_delay();
    let (mut x1, mut x2) = (first - slope, first - slope * 2.0);
    let (mut y1, mut y2) = (first - slope * (1.0 + delay), first - slope * (2.0 + delay));
    for slot in y[keep_from.min(n)..].iter_mut().rev() {
        let xj = *slot;
        let yj = xj * c.a0 + x1 * c.a1 + x2 * c.a2 + y1 * c.b1 + y2 * c.b2;
        *slot = yj;
        x2 = x1;
        x1 = xj;
        y2 = y1;
        y1 = yj;
    }
}

/// Number of padding samples on each side: 1 s of data, or the whole signal (less its end
/// point) if it is shorter.
pub fn padding_len(len: usize, rate: f64) -> usize {
    let one_second = rate.ceil() as usize;
    one_second.min(len.saturating_sub(1))
}

/// `x` extended at both ends by `pad` samples reflected through the end point (odd
/// reflection, `2 x[0] − x[i]`): the padded signal continues the trend of the data through
/// its ends, so a ramp stays a ramp and the filter's start-up transient dies out in the padding.
#[cfg(test)]
pub fn pad_odd<T: Sample>(x: &[T], pad: usize) -> Vec<T> {
    let mut out = Vec::new();
    pad_odd_into(x, pad, &mut out);
    out
}

/// [`pad_odd`] into `out` (cleared first; its allocation is reused).
pub fn pad_odd_into<T: Sample>(x: &[T], pad: usize, out: &mut Vec<T>) {
    out.clear();
    let n = x.len();
    let pad = pad.min(n.saturating_sub(1));
    let (Some(&first), Some(&last)) = (x.first(), x.last()) else {
        return;
    };
    out.reserve(n + 2 * pad);
    out.extend((1..=pad).rev().map(|i| first * 2.0 - x[i]));
    out.extend_from_slice(x);
    out.extend((1..=pad).map(|i| last * 2.0 - x[n - 1 - i]));
}

/// Zero-lag filtering: pad with [`pad_odd`] (see [`padding_len`]), one pass forward, one pass
/// backward, strip the padding. `c` must have been computed for 2 passes.
///
/// Errors: fewer than [`MIN_SAMPLES`] samples, or any non-finite sample (split at gaps first,
/// e.g. with [`super::filter_valid_runs`]).
pub fn zero_lag<T: Sample>(x: &[T], c: &SecondOrderCoefficients, rate: f64) -> Result<Vec<T>, FilterError> {
    let mut work = ZeroLagWork::default();
    let mut out = vec![T::zero(); x.len()];
    zero_lag_into(x, c, rate, &mut work, &mut out)?;
    Ok(out)
}

/// The buffers of a zero-lag filter run (the padded signal and the passes), kept between runs
/// so that filtering many series of about the same length allocates once.
#[derive(Debug, Clone)]
pub struct ZeroLagWork<T> {
    padded: Vec<T>,
    passes: Vec<T>,
    passes_b: Vec<T>,
    pad: usize,
}

impl<T> Default for ZeroLagWork<T> {
    fn default() -> Self {
        ZeroLagWork { padded: Vec::new(), passes: Vec::new(), passes_b: Vec::new(), pad: 0 }
    }
}

impl<T: Sample> ZeroLagWork<T> {
    /// Pads `x` ([`pad_odd`], [`padding_len`]) for [`Self::filter_padded`]; the checks of
    /// [`zero_lag`] (length, finite samples) are made here.
    pub fn pad(&mut self, x: &[T], rate: f64) -> Result<(), FilterError> {
        if x.len() < MIN_SAMPLES {
            return Err(FilterError::TooShort { len: x.len(), min: MIN_SAMPLES });
        }
        if let Some((index, value)) = x.iter().enumerate().find_map(|(i, v)| v.non_finite().map(|v| (i, v))) {
            return Err(FilterError::NonFinite { index, value });
        }
        self.pad = padding_len(x.len(), rate);
        pad_odd_into(x, self.pad, &mut self.padded);
        Ok(())
    }

    /// The zero-lag filter (forward pass, backward pass) of the series last given to
    /// [`Self::pad`], with coefficients `c`: the same numbers as [`zero_lag`], as a slice of the
    /// series' length borrowed from the work buffers. The padding is reused, so one series can
    /// be filtered at many cut-offs for one padding.
    pub fn filter_padded(&mut self, c: &SecondOrderCoefficients) -> &[T] {
        single_pass_into(&self.padded, c, &mut self.passes);
        backward_pass_in_place(&mut self.passes, c, self.pad);
        let len = self.padded.len() - 2 * self.pad;
        &self.passes[self.pad..self.pad + len]
    }

    /// [`Self::filter_padded`] at two coefficient sets at once (the two filters interleaved):
    /// the same numbers as two calls, faster.
    pub fn filter_padded_pair(&mut self, ca: &SecondOrderCoefficients, cb: &SecondOrderCoefficients) -> (&[T], &[T]) {
        single_pass_pair_into(&self.padded, ca, cb, &mut self.passes, &mut self.passes_b);
        backward_pass_pair_in_place(&mut self.passes, &mut self.passes_b, ca, cb, self.pad);
        let kept = self.pad..self.padded.len() - self.pad;
        (&self.passes[kept.clone()], &self.passes_b[kept])
    }
}

/// [`zero_lag`] into `out` (as long as `x`), with the buffers of `work`: same numbers, no
/// allocation once the buffers have grown to the series' length.
pub fn zero_lag_into<T: Sample>(
    x: &[T],
    c: &SecondOrderCoefficients,
    rate: f64,
    work: &mut ZeroLagWork<T>,
    out: &mut [T],
) -> Result<(), FilterError> {
    if out.len() != x.len() {
        return Err(FilterError::LengthMismatch { what: "zero-lag output", expected: x.len(), got: out.len() });
    }
    work.pad(x, rate)?;
    out.copy_from_slice(work.filter_padded(c));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corrections() {
        assert_eq!(LowPassKind::Butterworth.correction(1), 1.0);
        assert!((LowPassKind::Butterworth.correction(2) - 1.24650).abs() < 1e-5);
        assert!((LowPassKind::CriticallyDamped.correction(1) - 1.55377).abs() < 1e-5);
        assert!((LowPassKind::CriticallyDamped.correction(2) - 2.29896).abs() < 1e-5);
    }

    #[test]
    fn dc_gain_is_one() {
        for kind in [LowPassKind::Butterworth, LowPassKind::CriticallyDamped] {
            let c = SecondOrderCoefficients::low_pass(kind, Hz(6.0), Hz(100.0), 2).unwrap();
            assert!((c.dc_gain() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn ramp_passes_a_single_pass_delayed() {
        let c = SecondOrderCoefficients::low_pass(LowPassKind::Butterworth, Hz(5.0), Hz(100.0), 1).unwrap();
        let x: Vec<f64> = (0..50).map(|i| 1.0 + 0.3 * i as f64).collect();
        let y = single_pass(&x, &c);
        let d = c.dc_group_delay();
        assert!(d > 1.0);
        for (i, v) in y.iter().enumerate() {
            assert!((v - (1.0 + 0.3 * (i as f64 - d))).abs() < 1e-9, "{i}");
        }
    }

    #[test]
    fn padding_reflects_through_end_points() {
        let x = [1.0, 2.0, 4.0];
        assert_eq!(pad_odd(&x, 5), vec![-2.0, 0.0, 1.0, 2.0, 4.0, 6.0, 7.0]);
        assert_eq!(padding_len(500, 100.0), 100);
        assert_eq!(padding_len(50, 100.0), 49);
    }

    #[test]
    fn rejects_bad_parameters() {
        let bw = LowPassKind::Butterworth;
        assert!(matches!(
            SecondOrderCoefficients::low_pass(bw, Hz(50.0), Hz(100.0), 2),
            Err(FilterError::CutoffAboveNyquist { .. })
        ));
        assert!(matches!(
            SecondOrderCoefficients::low_pass(bw, Hz(45.0), Hz(100.0), 2),
            Err(FilterError::CorrectedCutoffAboveNyquist { .. })
        ));
        assert!(matches!(
            SecondOrderCoefficients::low_pass(bw, Hz(0.0), Hz(100.0), 2),
            Err(FilterError::CutoffNotPositive { .. })
        ));
        assert!(matches!(
            SecondOrderCoefficients::low_pass(bw, Hz(6.0), Hz(f64::NAN), 2),
            Err(FilterError::InvalidRate { .. })
        ));
        assert!(matches!(
            SecondOrderCoefficients::low_pass(bw, Hz(6.0), Hz(100.0), 0),
            Err(FilterError::InvalidPasses { .. })
        ));
        let c = SecondOrderCoefficients::low_pass(bw, Hz(6.0), Hz(100.0), 2).unwrap();
        assert!(matches!(zero_lag(&[1.0, 2.0], &c, 100.0), Err(FilterError::TooShort { .. })));
        assert!(matches!(zero_lag(&[1.0, f64::NAN, 2.0], &c, 100.0), Err(FilterError::NonFinite { index: 1, .. })));
    }
}
