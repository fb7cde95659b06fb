//! Neural excitation from activation by inverse first-order activation dynamics (METHODS.md §9,
//! "Activation dynamics and electromechanical delay"; Thelen 2003).
//!
//! Forward model: `da/dt = (u − a) / τ(u, a)` with
//! `τ = τ_act (0.5 + 1.5 a)` when `u > a` and `τ = τ_deact / (0.5 + 1.5 a)` otherwise.
//!
//! Inverse: `u = a + τ da/dt`. Because τ > 0 on both branches, `u > a` exactly when
//! `da/dt > 0`, so the consistent branch is read off the sign of the derivative:
//! `u = a + τ_act (0.5 + 1.5 a) ȧ` for `ȧ > 0`, `u = a + τ_deact ȧ / (0.5 + 1.5 a)` otherwise.
//! `ȧ` is the finite-difference derivative ([`crate::signal::derivative`]) of the activation
//! low-passed (zero-lag Butterworth) at [`ExcitationParams::cutoff_hz`], run by run between
//! invalid samples; an invalid activation gives an invalid excitation (NaN), never a guess.
//!
//! Both `a` and `u` are dimensionless, 0 (silent) to 1 (maximal). A computed `u` outside [0, 1]
//! (activation changing faster than the time constants allow, or a clamped activation) is
//! clamped and counted, as the Hill inverse counts its clamps.

use crate::signal::{FilterError, butterworth_zero_lag_gaps, derivative};
use crate::units::Hz;

/// Activation time constant (s), default 15 ms: Thelen 2003 (OpenSim's `Thelen2003Muscle` default);
/// METHODS.md §9 gives 10–15 ms (OpenSim's `Millard2012EquilibriumMuscle` defaults to 10 ms).
pub const DEFAULT_ACTIVATION_TIME_CONSTANT_S: f64 = 0.015;
/// Deactivation time constant (s), default 50 ms: Thelen 2003 (OpenSim's `Thelen2003Muscle`
/// default); METHODS.md §9 gives 40–60 ms (`Millard2012EquilibriumMuscle`: 40 ms).
pub const DEFAULT_DEACTIVATION_TIME_CONSTANT_S: f64 = 0.050;

/// The constants of the dynamics and of the derivative's filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExcitationParams {
    /// τ_act (s), > 0.
    pub activation_time_constant_s: f64,
    /// τ_deact (s), > 0.
    pub deactivation_time_constant_s: f64,
    /// Low-pass cut-off (Hz) applied to the activation before differencing; `None`: not filtered.
    pub cutoff_hz: Option<f64>,
}

impl Default for ExcitationParams {
    fn default() -> Self {
        Self {
            activation_time_constant_s: DEFAULT_ACTIVATION_TIME_CONSTANT_S,
            deactivation_time_constant_s: DEFAULT_DEACTIVATION_TIME_CONSTANT_S,
            cutoff_hz: Some(6.0),
        }
    }
}

impl ExcitationParams {
    /// τ for the branch `rising` (u > a) at activation `a`.
    fn tau(&self, a: f64, rising: bool) -> f64 {
        let s = 0.5 + 1.5 * a;
        if rising { self.activation_time_constant_s * s } else { self.deactivation_time_constant_s / s }
    }
}

/// Why an excitation could not be computed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ExcitationError {
    #[error("time constants must be finite and > 0 s (activation {act} s, deactivation {deact} s)")]
    TimeConstants { act: f64, deact: f64 },
    #[error("{0}")]
    Filter(#[from] FilterError),
}

/// The excitation series and its clamp counts.
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    /// Excitation u (0–1) per sample; NaN where the activation (or its derivative) is invalid.
    pub excitation: Vec<f64>,
    /// Samples where the computed u was below 0, above 1 (then clamped).
    pub below: usize,
    pub above: usize,
}

fn check(p: &ExcitationParams) -> Result<(), ExcitationError> {
    let ok = |t: f64| t.is_finite() && t > 0.0;
    if ok(p.activation_time_constant_s) && ok(p.deactivation_time_constant_s) {
        Ok(())
    } else {
        Err(ExcitationError::TimeConstants { act: p.activation_time_constant_s, deact: p.deactivation_time_constant_s })
    }
}

/// `da/dt` of the forward model (1/s).
#[cfg(test)]
pub fn activation_rate(p: &ExcitationParams, u: f64, a: f64) -> f64 {
    (u - a) / p.tau(a, u > a)
}

/// Forward simulation of the activation from excitation `u` sampled at `rate`, from `a0`, by
/// classical Runge–Kutta with `substeps` steps per sample (u held linear between samples). For
/// tests and for checking the inverse; `u` must be finite.
#[cfg(test)]
pub fn simulate_activation(
    p: &ExcitationParams,
    u: &[f64],
    a0: f64,
    rate: Hz,
    substeps: usize,
) -> Result<Vec<f64>, ExcitationError> {
    check(p)?;
    let fs = crate::signal::check_rate(rate)?;
    let m = substeps.max(1);
    let h = 1.0 / (fs * m as f64);
    let mut a = a0;
    let mut out = Vec::with_capacity(u.len());
    for (i, &ui) in u.iter().enumerate() {
        out.push(a);
        let Some(&un) = u.get(i + 1) else { break };
        for k in 0..m {
            let at = |s: f64| ui + (un - ui) * s;
            let s0 = k as f64 / m as f64;
            let s1 = (k as f64 + 0.5) / m as f64;
            let s2 = (k as f64 + 1.0) / m as f64;
            let k1 = activation_rate(p, at(s0), a);
            let k2 = activation_rate(p, at(s1), a + 0.5 * h * k1);
            let k3 = activation_rate(p, at(s1), a + 0.5 * h * k2);
            let k4 = activation_rate(p, at(s2), a + h * k3);
            a += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
    }
    Ok(out)
}

/// Excitation from the activation series `a` (0–1, NaN where invalid) sampled at `rate`.
///
/// Errors: a non-positive or non-finite time constant, an invalid rate or cut-off, an infinite
/// sample. A cut-off at or above half the rate is not applied.
pub fn excitation_from_activation(a: &[f64], rate: Hz, p: &ExcitationParams) -> Result<Excitation, ExcitationError> {
    check(p)?;
    let fs = crate::signal::check_rate(rate)?;
    let smooth = match p.cutoff_hz {
        Some(c) if c < 0.5 * fs => butterworth_zero_lag_gaps(a, Hz(c), rate)?.values,
        _ => a.to_vec(),
    };
    let rate_of_change = derivative(&smooth, rate)?;
    let (mut below, mut above) = (0, 0);
    let excitation = smooth
        .iter()
        .zip(&rate_of_change)
        .map(|(&ai, &da)| {
            if !(ai.is_finite() && da.is_finite()) {
                return f64::NAN;
            }
            let u = ai + p.tau(ai, da > 0.0) * da;
            if u < 0.0 {
                below += 1;
                0.0
            } else if u > 1.0 {
                above += 1;
                1.0
            } else {
                u
            }
        })
        .collect();
    Ok(Excitation { excitation, below, above })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn known_excitation(n: usize, rate: f64) -> Vec<f64> {
        // Bursts like a gait cycle's: a slow baseline plus a sharper burst, within [0.05, 0.85].
        let tau = std::f64::consts::TAU;
        (0..n)
            .map(|i| {
                let t = i as f64 / rate;
                0.3 + 0.2 * (tau * 1.0 * t).sin() + 0.25 * (tau * 2.3 * t).sin().max(0.0).powi(2)
            })
            .collect()
    }

    /// Forward-simulate from a known excitation, invert, recover it.
    #[test]
    fn inverse_recovers_the_simulated_excitation() {
        let rate = 1000.0;
        let n = 3000;
        let u = known_excitation(n, rate);
        let p = ExcitationParams { cutoff_hz: None, ..ExcitationParams::default() };
        let a = simulate_activation(&p, &u, u[0], Hz(rate), 20).unwrap();
        // The dynamics lag and smooth: a differs from u visibly.
        let lag_err = u.iter().zip(&a).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(lag_err > 0.02, "activation should lag the excitation ({lag_err})");
        let e = excitation_from_activation(&a, Hz(rate), &p).unwrap();
        assert_eq!((e.below, e.above), (0, 0));
        let worst = (1..n - 1).map(|i| (e.excitation[i] - u[i]).abs()).fold(0.0, f64::max);
        assert!(worst < 2e-3, "max |Δu| {worst}");
        // Deterministic.
        assert_eq!(excitation_from_activation(&a, Hz(rate), &p).unwrap(), e);
    }

    /// At a kinematic rate (100 Hz) with the default 6 Hz filter the excitation is recovered to
    /// within 0.05 (measured 0.037: the filter takes the burst's harmonics above 6 Hz).
    #[test]
    fn inverse_at_100_hz_with_the_default_filter() {
        let rate = 100.0;
        let n = 400;
        let u = known_excitation(n, rate);
        let p = ExcitationParams::default();
        let a = simulate_activation(&p, &u, u[0], Hz(rate), 100).unwrap();
        let e = excitation_from_activation(&a, Hz(rate), &p).unwrap();
        let worst = (10..n - 10).map(|i| (e.excitation[i] - u[i]).abs()).fold(0.0, f64::max);
        assert!(worst < 0.05, "max |Δu| {worst}");
    }

    #[test]
    fn invalid_activation_gives_invalid_excitation_and_bad_constants_fail() {
        let rate = Hz(100.0);
        let mut a: Vec<f64> = (0..50).map(|i| 0.2 + 0.001 * i as f64).collect();
        a[20] = f64::NAN;
        a[40] = f64::NAN;
        a[41] = f64::NAN;
        let p = ExcitationParams { cutoff_hz: None, ..ExcitationParams::default() };
        let e = excitation_from_activation(&a, rate, &p).unwrap();
        for i in [20, 40, 41] {
            assert!(e.excitation[i].is_nan(), "{i}");
        }
        // A steady ramp: u = a + τ_act (0.5 + 1.5 a) ȧ on the rising branch.
        let want = a[10] + 0.015 * (0.5 + 1.5 * a[10]) * 0.1;
        assert!((e.excitation[10] - want).abs() < 1e-12);
        // A falling step beyond what deactivation allows is clamped at 0 and counted.
        let drop: Vec<f64> = (0..20).map(|i| if i < 10 { 0.9 } else { 0.0 }).collect();
        let e = excitation_from_activation(&drop, rate, &p).unwrap();
        assert!(e.below > 0 && e.excitation.iter().all(|u| (0.0..=1.0).contains(u)));
        let bad = ExcitationParams { activation_time_constant_s: 0.0, ..p };
        assert!(matches!(excitation_from_activation(&a, rate, &bad), Err(ExcitationError::TimeConstants { .. })));
        let bad = ExcitationParams { deactivation_time_constant_s: f64::NAN, ..p };
        assert!(excitation_from_activation(&a, rate, &bad).is_err());
    }
}
