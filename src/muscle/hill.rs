//! Hill-type musculotendon model (METHODS.md §5, thesis 3.7–3.13): the normalised Delp 1990 /
//! Zajac 1989 curves, the per-sample inverse from tendon force to activation, and a forward
//! simulation (activation and musculotendon length in, tendon force out) to check the inverse
//! against.
//!
//! **Curves**: [`DelpCurves`] ([`super::curves`]), PCHIP through the SIMM/OpenSim
//! `Delp1990Muscle` default points.
//!
//! **Pennation**: constant fibre thickness (the parallelogram model of Zajac 1989 and OpenSim's
//! Delp1990Muscle): `l_M sin α = l0 sin α0`, so α grows as the fibre shortens. With
//! `w = l_MT − l_T = l_M cos α` (3.7) this gives `l_M = √(w² + (l0 sin α0)²)` in closed form.
//!
//! **Inverse** ([`activation_from_force`], METHODS.md §5 steps 1, 3–5): tendon strain from the
//! inverse tendon curve (ε = 0 for a slack tendon, f_T ≤ 0), `l_T = ls (1 + ε)` (3.9, 3.12),
//! fibre length as above, fibre velocity by differencing `l_M` (3.13, central differences) and a
//! zero-lag low-pass, `f_pe = F f̃_pe(l̃)` (3.11), `f_ce = f_T / cos α − f_pe` (3.8),
//! `a = f_ce / (F f̃_l(l̃) g(v/v_max))` (3.10), clamped to [0, 1] with the clamps counted.
//!
//! **Forward** ([`simulate`]): the fibre length is the state; at each instant the tendon force
//! follows from the tendon strain, the contractile force from (3.8), and the fibre velocity from
//! inverting the force–velocity curve; integrated with classical RK4 on a fine step (sub-steps
//! between the output samples). The inverse differentiates sampled lengths instead, so the test
//! that one recovers the other exercises both discretisations.

#[cfg(test)]
use crate::muscle::curves::bisect;
use crate::muscle::curves::{ActiveCurve, DelpCurves, PassiveCurve, TendonCurve};
use crate::signal::FilterError;
use crate::units::Hz;

/// Hill parameters of one musculotendon unit (PARAMETERS.md §2a, §3a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HillParams {
    /// Maximum isometric force F0 (N).
    pub max_force: f64,
    /// Optimal fibre length l0 (m).
    pub optimal_fibre_length: f64,
    /// Tendon slack length ls (m).
    pub tendon_slack_length: f64,
    /// Pennation at the optimal fibre length α0 (rad).
    pub pennation: f64,
    /// Maximum shortening velocity in optimal fibre lengths per second (10, METHODS.md §5).
    pub max_velocity_factor: f64,
    /// The passive force–length curve the model behind l0 and ls uses (Delp 1990 for the muscle
    /// table, Millard 2012 for Rajagopal 2016's heads, [`PassiveCurve`]).
    pub passive: PassiveCurve,
    /// The tendon force–strain curve of that model ([`TendonCurve`]).
    pub tendon: TendonCurve,
    /// The active force–length and force–velocity curves ([`ActiveCurve`], `activation.curve_set`).
    pub active: ActiveCurve,
    /// Whether the tendon is taken as rigid (`l_T = ls` whatever the force,
    /// `activation.tendon`): OpenSim's choice for a short tendon (ls/l0 < 1), where its
    /// stretch is a small part of the path's length change.
    pub rigid_tendon: bool,
}

impl HillParams {
    /// v_max = factor × l0 (m/s).
    pub fn max_velocity(&self) -> f64 {
        self.max_velocity_factor * self.optimal_fibre_length
    }

    /// The constant fibre thickness `l0 sin α0` (m).
    pub fn thickness(&self) -> f64 {
        self.optimal_fibre_length * self.pennation.sin()
    }

    /// Whether every parameter is finite and physical.
    #[cfg(test)]
    pub fn is_valid(&self) -> bool {
        [self.max_force, self.optimal_fibre_length, self.tendon_slack_length, self.max_velocity_factor]
            .iter()
            .all(|v| v.is_finite() && *v > 0.0)
            && self.pennation.is_finite()
            && (0.0..std::f64::consts::FRAC_PI_2).contains(&self.pennation)
    }

    /// Musculotendon length with the fibre at l0 and the tendon at its slack length:
    /// `l0 cos α0 + ls` (the reference length used by [`crate::muscle::musculotendon`]).
    pub fn neutral_length(&self) -> f64 {
        self.optimal_fibre_length * self.pennation.cos() + self.tendon_slack_length
    }

    /// Fibre length (m) and cos α for the fibre's projection `w = l_M cos α` on the line of
    /// action; `None` when `w ≤ 0` (the tendon alone is longer than the musculotendon path).
    pub fn fibre_from_projection(&self, w: f64) -> Option<(f64, f64)> {
        if !(w.is_finite() && w > 0.0) {
            return None;
        }
        let l = w.hypot(self.thickness());
        Some((l, w / l))
    }

    /// cos α for fibre length `l_M` (constant thickness); `None` when `l_M` is not longer than the
    /// thickness.
    #[cfg(test)]
    pub fn cos_pennation(&self, fibre_length: f64) -> Option<f64> {
        let s = self.thickness() / fibre_length;
        (fibre_length.is_finite() && fibre_length > 0.0 && s < 1.0).then(|| (1.0 - s * s).sqrt())
    }
}

/// Geometry of the fibre at each sample, from tendon force and musculotendon length
/// (METHODS.md §5 steps 1 and 3, without the velocity).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FibreState {
    /// Fibre length (m).
    pub length: f64,
    /// cos α.
    pub cos_pennation: f64,
}

/// Steps 1 and 3 of METHODS.md §5 for one sample: `None` when the inputs are not finite or the
/// tendon would be longer than the musculotendon unit.
pub fn fibre_state(p: &HillParams, tendon_force: f64, musculotendon_length: f64) -> Option<FibreState> {
    if !(tendon_force.is_finite() && musculotendon_length.is_finite()) {
        return None;
    }
    let strain =
        if p.rigid_tendon { 0.0 } else { DelpCurves::get().tendon_strain_of(p.tendon, tendon_force / p.max_force) };
    let l_t = p.tendon_slack_length * (1.0 + strain);
    let (length, cos_pennation) = p.fibre_from_projection(musculotendon_length - l_t)?;
    Some(FibreState { length, cos_pennation })
}

/// What [`activation_sample`] returned for one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Activation {
    /// Within [0, 1].
    Ok(f64),
    /// Computed below 0 (e.g. the passive force alone exceeds the tendon force): set to 0.
    ClampedLow(f64),
    /// Computed above 1 (or the fibre cannot produce the force at this length and velocity):
    /// set to 1.
    ClampedHigh(f64),
    /// Inputs invalid (NaN force, length or velocity, impossible geometry).
    Invalid,
}

impl Activation {
    /// The clamped value (NaN when invalid).
    pub fn value(self) -> f64 {
        match self {
            Activation::Ok(a) => a,
            Activation::ClampedLow(_) => 0.0,
            Activation::ClampedHigh(_) => 1.0,
            Activation::Invalid => f64::NAN,
        }
    }
}

/// Steps 4–5 of METHODS.md §5 for one sample (3.8, 3.10, 3.11): the activation that makes the
/// fibre at `state` moving at `fibre_velocity` (m/s, negative shortening) carry `tendon_force`.
pub fn activation_sample(p: &HillParams, tendon_force: f64, state: FibreState, fibre_velocity: f64) -> Activation {
    if !(tendon_force.is_finite() && fibre_velocity.is_finite() && state.length.is_finite()) {
        return Activation::Invalid;
    }
    let c = DelpCurves::get();
    let l = state.length / p.optimal_fibre_length;
    let f_pe = p.max_force * c.passive(p.passive, l);
    let f_ce = tendon_force / state.cos_pennation - f_pe;
    contractile_activation(p, f_ce, state, fibre_velocity)
}

/// Step 5 of METHODS.md §5 (3.10) for one sample: the activation that makes the fibre at `state`
/// moving at `fibre_velocity` (m/s) produce the contractile force `f_ce` (N, along the fibre).
pub fn contractile_activation(p: &HillParams, f_ce: f64, state: FibreState, fibre_velocity: f64) -> Activation {
    if !(f_ce.is_finite() && fibre_velocity.is_finite() && state.length.is_finite()) {
        return Activation::Invalid;
    }
    let c = DelpCurves::get();
    let l = state.length / p.optimal_fibre_length;
    let capacity =
        p.max_force * c.active_of(p.active, l) * c.force_velocity_of(p.active, fibre_velocity / p.max_velocity());
    if capacity <= 1e-12 * p.max_force {
        return if f_ce > 0.0 { Activation::ClampedHigh(f64::INFINITY) } else { Activation::ClampedLow(f_ce) };
    }
    let a = f_ce / capacity;
    if a < 0.0 {
        Activation::ClampedLow(a)
    } else if a > 1.0 {
        Activation::ClampedHigh(a)
    } else {
        Activation::Ok(a)
    }
}

/// What the force handed to the inverse is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ForceMeaning {
    /// The tendon force: contractile plus passive fibre force, projected on the line of action
    /// (what a forward simulation gives, 3.8).
    #[default]
    Tendon,
    /// The contractile fibre force projected on the line of action, `f_ce cos α`: what the
    /// sharing stages give, since their moment balances hold no passive moments (METHODS.md §4,
    /// the hexagon and static optimisation share the joint moment among the muscles' active
    /// forces). The passive force is then added on top (`f_T = F + f_pe cos α`, the fibre state
    /// solved for it) rather than taken out of the shared force, which would count it twice:
    /// once as moment the muscles need not make, once as force their fibres need not make.
    Contractile,
}

/// How the inverse derives the fibre velocity that enters the force–velocity factor
/// (METHODS.md §5 step 3, thesis 3.13); `activation.fibre_velocity`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FibreVelocity {
    /// The central difference of the fibre length the compliant tendon leaves at each sample's
    /// force (3.13 as written): the tendon's stretch rate `ls dε/dF dF/dt` enters the velocity, so
    /// the frame-to-frame changes of a statically shared force (and its gaps, which cut the
    /// series into short runs) reach the force–velocity factor.
    #[default]
    Compliant,
    /// The musculotendon path's lengthening speed projected on the fibre, `v_M = cos α dl_MT/dt`
    /// (constant thickness: `d(l_M cos α)/dt = dl_MT/dt` with `l_M sin α` fixed), the
    /// inextensible-tendon velocity OpenSim's static optimisation uses; the fibre length still
    /// comes from the compliant tendon. It depends on the posture only, so it is defined over the
    /// whole trial, not per run of valid forces.
    Musculotendon,
}

/// Which tendons the inverse takes as rigid (`activation.tendon`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TendonCompliance {
    /// Every tendon stretches by its force–strain curve (the behaviour before issue 14's
    /// per-muscle choice).
    Compliant,
    /// A tendon shorter than its fibre's optimal length (ls/l0 < [`RIGID_TENDON_RATIO`]) is rigid,
    /// the others compliant: OpenSim's guidance for when compliance matters, and exactly the
    /// Rajagopal 2016 model's own `ignore_tendon_compliance` on every one of its muscles
    /// (glmax1–3, iliacus, psoas, bfsh among the heads we use). The default: the model's own
    /// choice, and on the three labs' walks it holds or raises every pooled activation r
    /// (`internal::activation_factors`).
    #[default]
    RigidShort,
    /// Every tendon rigid, whatever its length: the inextensible-tendon fibre length `l_MT − ls`
    /// and velocity `cos α dl_MT/dt` with which OpenSim's static optimisation computes every
    /// muscle's capacity (`calcInextensibleTendonActiveFiberForce`, compliant tendons included).
    Rigid,
}

/// ls/l0 below which [`TendonCompliance::RigidShort`] takes a tendon as rigid.
pub const RIGID_TENDON_RATIO: f64 = 1.0;

impl TendonCompliance {
    /// Whether a tendon of slack length `ls` on a fibre of optimal length `l0` is rigid.
    pub fn rigid(self, tendon_slack_length: f64, optimal_fibre_length: f64) -> bool {
        match self {
            TendonCompliance::Compliant => false,
            TendonCompliance::RigidShort => tendon_slack_length < RIGID_TENDON_RATIO * optimal_fibre_length,
            TendonCompliance::Rigid => true,
        }
    }

    /// The configuration's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            TendonCompliance::Compliant => "compliant",
            TendonCompliance::RigidShort => "rigid_short",
            TendonCompliance::Rigid => "rigid",
        }
    }
}

/// Options of the inverse over a time series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseOptions {
    /// Zero-lag Butterworth cut-off for the fibre velocity (Hz); `None`: no filter.
    pub velocity_cutoff: Option<Hz>,
    /// What the force series is ([`ForceMeaning`]).
    pub force: ForceMeaning,
    /// Where the fibre velocity comes from ([`FibreVelocity`]).
    pub velocity: FibreVelocity,
}

/// The fibre state when the fibre's contractile force along the line is
/// `contractile` (N): fixed point of `f_T = F + F_max f̃_pe(l_M/l0) cos α` with the fibre state
/// of `f_T` ([`fibre_state`]); converges since the tendon is far stiffer than the passive fibre.
fn contractile_state(p: &HillParams, contractile: f64, musculotendon_length: f64) -> Option<FibreState> {
    let c = DelpCurves::get();
    let mut state = fibre_state(p, contractile, musculotendon_length)?;
    // The tendon force `state` was solved for: when the next one is the same number (no passive
    // force, or converged to the last bit), the next state is `state` itself and the iteration
    // ends there, without solving for it again.
    let mut solved_for = contractile;
    for _ in 0..50 {
        let next = contractile
            + p.max_force * c.passive(p.passive, state.length / p.optimal_fibre_length) * state.cos_pennation;
        if next.to_bits() == solved_for.to_bits() {
            break;
        }
        solved_for = next;
        let s = fibre_state(p, next, musculotendon_length)?;
        let moved = (s.length - state.length).abs();
        state = s;
        if moved <= 1e-12 * p.optimal_fibre_length {
            break;
        }
    }
    Some(state)
}

/// Activations of one muscle over a uniformly sampled trial, with the clamps counted.
#[derive(Debug, Clone, PartialEq)]
pub struct ActivationSeries {
    /// Activation in [0, 1]; NaN where invalid.
    pub activation: Vec<f64>,
    /// Fibre length (m); NaN where invalid.
    pub fibre_length: Vec<f64>,
    /// Filtered fibre velocity (m/s, negative shortening); NaN where invalid.
    pub fibre_velocity: Vec<f64>,
    /// Samples computed below 0 and set to 0.
    pub below: usize,
    /// Samples computed above 1 and set to 1.
    pub above: usize,
    /// Samples with invalid inputs or geometry.
    pub invalid: usize,
}

/// The inverse over a series (METHODS.md §5 steps 1, 3–5): `tendon_force` (N) and
/// `musculotendon_length` (m) sampled at `rate`, NaN where unknown. The velocity is the central
/// difference of the fibre length within each run of valid samples, low-passed per run.
pub fn activation_from_force(
    p: &HillParams,
    tendon_force: &[f64],
    musculotendon_length: &[f64],
    rate: Hz,
    options: InverseOptions,
) -> Result<ActivationSeries, FilterError> {
    let n = tendon_force.len().min(musculotendon_length.len());
    let states: Vec<Option<FibreState>> = (0..n)
        .map(|i| match options.force {
            ForceMeaning::Tendon => fibre_state(p, tendon_force[i], musculotendon_length[i]),
            ForceMeaning::Contractile => contractile_state(p, tendon_force[i], musculotendon_length[i]),
        })
        .collect();
    let fibre_length: Vec<f64> = states.iter().map(|s| s.map_or(f64::NAN, |s| s.length)).collect();
    let fibre_velocity = match options.velocity {
        FibreVelocity::Compliant => {
            crate::muscle::musculotendon::fibre_velocity(&fibre_length, rate, options.velocity_cutoff)?
        }
        FibreVelocity::Musculotendon => {
            let path = crate::muscle::musculotendon::fibre_velocity(
                &musculotendon_length[..n],
                rate,
                options.velocity_cutoff,
            )?;
            path.iter().zip(&states).map(|(v, s)| s.map_or(f64::NAN, |s| v * s.cos_pennation)).collect()
        }
    };
    let mut out = ActivationSeries {
        activation: vec![f64::NAN; n],
        fibre_length,
        fibre_velocity,
        below: 0,
        above: 0,
        invalid: 0,
    };
    for i in 0..n {
        let a = match states[i] {
            Some(s) => match options.force {
                ForceMeaning::Tendon => activation_sample(p, tendon_force[i], s, out.fibre_velocity[i]),
                ForceMeaning::Contractile => {
                    contractile_activation(p, tendon_force[i] / s.cos_pennation, s, out.fibre_velocity[i])
                }
            },
            None => Activation::Invalid,
        };
        match a {
            Activation::ClampedLow(_) => out.below += 1,
            Activation::ClampedHigh(_) => out.above += 1,
            Activation::Invalid => out.invalid += 1,
            Activation::Ok(_) => {}
        }
        out.activation[i] = a.value();
        if a == Activation::Invalid {
            out.fibre_length[i] = f64::NAN;
            out.fibre_velocity[i] = f64::NAN;
        }
    }
    Ok(out)
}

/// Why a forward simulation could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[cfg(test)]
pub enum SimulationError {
    #[error("forward simulation: {0}")]
    Invalid(String),
}

/// Result of [`simulate`], on the input samples.
#[derive(Debug, Clone, PartialEq)]
#[cfg(test)]
pub struct Simulated {
    /// Tendon force (N).
    pub tendon_force: Vec<f64>,
    /// Fibre length (m).
    pub fibre_length: Vec<f64>,
}

/// Fibre velocity (m/s) of the state `fibre_length` at activation `a` and musculotendon length
/// `l_mt`: the force–velocity curve inverted for the contractile force the tendon demands.
#[cfg(test)]
fn fibre_velocity(p: &HillParams, c: &DelpCurves, a: f64, l_mt: f64, fibre_length: f64) -> Option<f64> {
    let cos = p.cos_pennation(fibre_length)?;
    let l_t = l_mt - fibre_length * cos;
    let f_t = p.max_force * c.tendon_force_of(p.tendon, l_t / p.tendon_slack_length - 1.0);
    let l = fibre_length / p.optimal_fibre_length;
    let f_ce = f_t / cos - p.max_force * c.passive(p.passive, l);
    let available = a * p.max_force * c.active_of(p.active, l);
    if available <= 0.0 {
        return None;
    }
    Some(c.force_velocity_inverse_of(p.active, f_ce / available) * p.max_velocity())
}

/// Forward simulation: activation `a` (0 < a ≤ 1) and musculotendon length (m), both sampled at
/// `rate`, to tendon force. Starts in isometric equilibrium (fibre velocity 0) at the first
/// sample, then integrates dl_M/dt with RK4 on `substeps` steps per sample interval, the inputs
/// interpolated linearly between samples.
#[cfg(test)]
pub fn simulate(
    p: &HillParams,
    activation: &[f64],
    musculotendon_length: &[f64],
    rate: Hz,
    substeps: usize,
) -> Result<Simulated, SimulationError> {
    let bad = |s: String| SimulationError::Invalid(s);
    let n = activation.len().min(musculotendon_length.len());
    if n == 0 || !(rate.0.is_finite() && rate.0 > 0.0) || substeps == 0 || !p.is_valid() || p.rigid_tendon {
        return Err(bad("needs samples, a positive rate, sub-steps, valid parameters and a compliant tendon".into()));
    }
    if let Some(i) =
        (0..n).find(|&i| !(activation[i] > 0.0 && activation[i] <= 1.0 && musculotendon_length[i].is_finite()))
    {
        return Err(bad(format!("sample {i}: activation must be in (0, 1] and the length finite")));
    }
    let c = DelpCurves::get();
    // Isometric equilibrium: the fibre length where the velocity is zero, by bisection between a
    // fibre as short as its thickness allows and one that takes the whole musculotendon length.
    let (a0, l0_mt) = (activation[0], musculotendon_length[0]);
    let residual = |l: f64| -> f64 {
        let Some(cos) = p.cos_pennation(l) else { return f64::NAN };
        let f_t = p.max_force * c.tendon_force_of(p.tendon, (l0_mt - l * cos) / p.tendon_slack_length - 1.0);
        let ln = l / p.optimal_fibre_length;
        p.max_force * (a0 * c.active_of(p.active, ln) + c.passive(p.passive, ln)) * cos - f_t
    };
    let (lo, hi) = (p.thickness() * 1.0001 + 1e-9, l0_mt.hypot(p.thickness()));
    if !(residual(lo) < 0.0 && residual(hi) > 0.0) {
        return Err(bad("no isometric equilibrium at the first sample".into()));
    }
    let mut l_m = bisect(residual, lo, hi);
    let dt = 1.0 / (rate.0 * substeps as f64);
    let inputs = |k: usize, s: f64| -> (f64, f64) {
        let k1 = (k + 1).min(n - 1);
        (
            activation[k] + s * (activation[k1] - activation[k]),
            musculotendon_length[k] + s * (musculotendon_length[k1] - musculotendon_length[k]),
        )
    };
    let mut out = Simulated { tendon_force: Vec::with_capacity(n), fibre_length: Vec::with_capacity(n) };
    for (k, &l_mt) in musculotendon_length.iter().enumerate().take(n) {
        let cos = p.cos_pennation(l_m).ok_or_else(|| bad(format!("sample {k}: fibre collapsed")))?;
        let l_t = l_mt - l_m * cos;
        out.tendon_force.push(p.max_force * c.tendon_force_of(p.tendon, l_t / p.tendon_slack_length - 1.0));
        out.fibre_length.push(l_m);
        if k + 1 == n {
            break;
        }
        for j in 0..substeps {
            let s0 = j as f64 / substeps as f64;
            let sh = (j as f64 + 0.5) / substeps as f64;
            let s1 = (j as f64 + 1.0) / substeps as f64;
            let v = |s: f64, l: f64| {
                let (a, lmt) = inputs(k, s);
                fibre_velocity(p, c, a, lmt, l)
            };
            let fail = || bad(format!("sample {k}: no fibre velocity (activation or geometry)"));
            let k1 = v(s0, l_m).ok_or_else(fail)?;
            let k2 = v(sh, l_m + 0.5 * dt * k1).ok_or_else(fail)?;
            let k3 = v(sh, l_m + 0.5 * dt * k2).ok_or_else(fail)?;
            let k4 = v(s1, l_m + dt * k3).ok_or_else(fail)?;
            l_m += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vas() -> HillParams {
        // vas_int_r, Delp 1990 (PARAMETERS.md §2a).
        HillParams {
            max_force: 1365.0,
            optimal_fibre_length: 0.087,
            tendon_slack_length: 0.136,
            pennation: 3f64.to_radians(),
            max_velocity_factor: 10.0,
            passive: PassiveCurve::Delp1990,
            tendon: TendonCurve::Delp1990,
            active: ActiveCurve::Delp1990,
            rigid_tendon: false,
        }
    }

    fn sol() -> HillParams {
        HillParams {
            max_force: 2839.0,
            optimal_fibre_length: 0.030,
            tendon_slack_length: 0.268,
            pennation: 25f64.to_radians(),
            max_velocity_factor: 10.0,
            passive: PassiveCurve::Delp1990,
            tendon: TendonCurve::Delp1990,
            active: ActiveCurve::Delp1990,
            rigid_tendon: false,
        }
    }

    #[test]
    fn single_sample_inverse_is_exact_for_a_constructed_state() {
        // Build the tendon force that activation 0.4 produces at a chosen fibre length and
        // velocity, then invert it.
        let p = sol();
        let c = DelpCurves::get();
        let (l_m, v, a) = (0.033, -0.05, 0.4);
        let cos = p.cos_pennation(l_m).unwrap();
        let l = l_m / p.optimal_fibre_length;
        let f_ce = a * p.max_force * c.active_force_length(l) * c.force_velocity(v / p.max_velocity());
        let f_t = (f_ce + p.max_force * c.passive(p.passive, l)) * cos;
        let l_t = p.tendon_slack_length * (1.0 + c.tendon_strain_of(p.tendon, f_t / p.max_force));
        let l_mt = l_t + l_m * cos;
        let s = fibre_state(&p, f_t, l_mt).unwrap();
        assert!((s.length - l_m).abs() < 1e-12 && (s.cos_pennation - cos).abs() < 1e-12);
        let back = activation_sample(&p, f_t, s, v);
        assert!(matches!(back, Activation::Ok(x) if (x - a).abs() < 1e-10), "{back:?}");
    }

    #[test]
    fn clamps_are_counted() {
        let p = vas();
        let rate = Hz(100.0);
        let n = 50;
        let l_mt = vec![p.neutral_length() + 0.01; n];
        // Zero force on a fibre stretched past l0 (passive force > 0): below 0. Far more than F0
        // at rest: above 1. A NaN force: invalid, not clamped.
        let mut force = vec![0.0; n];
        for f in force.iter_mut().skip(20).take(10) {
            *f = 3.0 * p.max_force;
        }
        force[40] = f64::NAN;
        let r = activation_from_force(
            &p,
            &force,
            &l_mt,
            rate,
            InverseOptions { velocity_cutoff: None, force: ForceMeaning::Tendon, velocity: FibreVelocity::Compliant },
        )
        .unwrap();
        assert_eq!(r.above, 10);
        assert_eq!(r.invalid, 1);
        assert_eq!(r.below, n - 10 - 1, "{:?}", &r.activation);
        assert!(r.activation.iter().filter(|a| a.is_finite()).all(|a| (0.0..=1.0).contains(a)));
        assert!(r.activation[40].is_nan());
        // A tendon longer than the musculotendon unit is invalid geometry.
        let short = vec![0.5 * p.tendon_slack_length; n];
        let r = activation_from_force(
            &p,
            &vec![100.0; n],
            &short,
            rate,
            InverseOptions { velocity_cutoff: None, force: ForceMeaning::Tendon, velocity: FibreVelocity::Compliant },
        )
        .unwrap();
        assert_eq!(r.invalid, n);
    }

    /// Forward simulation at 10 kHz (RK4 on the fibre-length ODE), inverse on 100 Hz samples
    /// (differenced fibre length, 20 Hz velocity filter): the known activation comes back.
    fn recovery_error(p: HillParams) -> (f64, f64) {
        let rate = 100.0;
        let n = 200;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / rate).collect();
        let two_pi = std::f64::consts::TAU;
        let a: Vec<f64> =
            t.iter().map(|t| 0.35 + 0.25 * (two_pi * 1.0 * t).sin() + 0.1 * (two_pi * 2.3 * t + 0.4).sin()).collect();
        let l_mt: Vec<f64> = t
            .iter()
            .map(|t| p.neutral_length() + 0.015 * (two_pi * 0.8 * t).sin() - 0.005 * (two_pi * 1.7 * t).cos())
            .collect();
        let sim = simulate(&p, &a, &l_mt, Hz(rate), 100).unwrap();
        let inv = activation_from_force(
            &p,
            &sim.tendon_force,
            &l_mt,
            Hz(rate),
            InverseOptions {
                velocity_cutoff: Some(Hz(20.0)),
                force: ForceMeaning::Tendon,
                velocity: FibreVelocity::Compliant,
            },
        )
        .unwrap();
        assert_eq!(inv.invalid + inv.below + inv.above, 0, "no clamps expected");
        // Skip 5 samples at each end (filter and one-sided differences).
        let err: Vec<f64> = (5..n - 5).map(|i| (inv.activation[i] - a[i]).abs()).collect();
        let max = err.iter().copied().fold(0.0, f64::max);
        let rms = (err.iter().map(|e| e * e).sum::<f64>() / err.len() as f64).sqrt();
        (max, rms)
    }

    #[test]
    fn forward_simulation_is_recovered_by_the_inverse_within_2_percent() {
        // The Rajagopal 2016 curves too (Millard passive and tendon, PassiveCurve / TendonCurve).
        let millard =
            |p: HillParams| HillParams { passive: PassiveCurve::Millard2012, tendon: TendonCurve::Millard2012, ..p };
        let own = |p: HillParams| HillParams { active: ActiveCurve::Millard2012, ..millard(p) };
        for (name, p) in [
            ("VAS", vas()),
            ("SOL", sol()),
            ("VAS Millard", millard(vas())),
            ("SOL Millard", millard(sol())),
            ("VAS Millard active curves", own(vas())),
            ("SOL Millard active curves", own(sol())),
        ] {
            let (max, rms) = recovery_error(p);
            eprintln!("{name}: max |Δa| = {max:.5}, RMS {rms:.5}");
            assert!(max < 0.02, "{name}: max error {max}");
        }
    }

    /// The contractile reading: a simulated fibre's tendon force minus its passive part along the
    /// line (`f_T − F_max f̃_pe cos α`) gives the same activations as the tendon force itself, and
    /// zero contractile force on a stretched fibre is activation 0, not a clamp.
    #[test]
    fn contractile_force_gives_the_activation_of_the_tendon_force_less_its_passive_part() {
        let p = HillParams { passive: PassiveCurve::Millard2012, tendon: TendonCurve::Millard2012, ..sol() };
        let rate = Hz(100.0);
        let n = 120;
        let two_pi = std::f64::consts::TAU;
        // Stretched past l0 throughout, so the passive force is never zero.
        let l_mt: Vec<f64> =
            (0..n).map(|i| p.neutral_length() + 0.012 + 0.006 * (two_pi * 0.9 * i as f64 / 100.0).sin()).collect();
        let a: Vec<f64> = (0..n).map(|i| 0.3 + 0.2 * (two_pi * 1.1 * i as f64 / 100.0).sin()).collect();
        let sim = simulate(&p, &a, &l_mt, rate, 100).unwrap();
        let c = DelpCurves::get();
        let contractile: Vec<f64> = (0..n)
            .map(|i| {
                let s = fibre_state(&p, sim.tendon_force[i], l_mt[i]).unwrap();
                let f_pe = p.max_force * c.passive(p.passive, s.length / p.optimal_fibre_length);
                assert!(f_pe > 0.0);
                sim.tendon_force[i] - f_pe * s.cos_pennation
            })
            .collect();
        let opts =
            |force| InverseOptions { velocity_cutoff: Some(Hz(20.0)), force, velocity: FibreVelocity::Compliant };
        let by_tendon = activation_from_force(&p, &sim.tendon_force, &l_mt, rate, opts(ForceMeaning::Tendon)).unwrap();
        let by_ce = activation_from_force(&p, &contractile, &l_mt, rate, opts(ForceMeaning::Contractile)).unwrap();
        for i in 0..n {
            assert!((by_tendon.activation[i] - by_ce.activation[i]).abs() < 1e-7, "{i}");
            assert!((by_tendon.fibre_length[i] - by_ce.fibre_length[i]).abs() < 1e-9, "{i}");
        }
        let zero = activation_from_force(&p, &vec![0.0; n], &l_mt, rate, opts(ForceMeaning::Contractile)).unwrap();
        assert!(zero.activation.iter().all(|a| *a == 0.0) && zero.below == 0, "{:?}", &zero.activation[..3]);
        // Read as a tendon force, zero force on the stretched fibre computes below 0.
        let as_tendon = activation_from_force(&p, &vec![0.0; n], &l_mt, rate, opts(ForceMeaning::Tendon)).unwrap();
        assert_eq!(as_tendon.below, n);
    }

    /// A rigid tendon: the fibre takes the path less the slack length whatever the force, and the
    /// activation of a constructed state comes back exactly (Millard active curves too); the
    /// ratio rule makes only short tendons rigid.
    #[test]
    fn rigid_tendon_inverse_is_exact_for_a_constructed_state() {
        let c = DelpCurves::get();
        for active in [ActiveCurve::Delp1990, ActiveCurve::Millard2012] {
            let p = HillParams { rigid_tendon: true, active, ..vas() };
            let (l_m, v, a) = (0.095, 0.08, 0.55);
            let cos = p.cos_pennation(l_m).unwrap();
            let l = l_m / p.optimal_fibre_length;
            let f_ce = a * p.max_force * c.active_of(active, l) * c.force_velocity_of(active, v / p.max_velocity());
            let f_t = (f_ce + p.max_force * c.passive(p.passive, l)) * cos;
            let s = fibre_state(&p, f_t, p.tendon_slack_length + l_m * cos).unwrap();
            assert!((s.length - l_m).abs() < 1e-12, "{active:?}");
            assert!(matches!(activation_sample(&p, f_t, s, v), Activation::Ok(x) if (x - a).abs() < 1e-10));
        }
        assert!(TendonCompliance::RigidShort.rigid(0.05, 0.147) && !TendonCompliance::RigidShort.rigid(0.277, 0.044));
        assert!(!TendonCompliance::Compliant.rigid(0.05, 0.147));
        assert!(TendonCompliance::Rigid.rigid(0.277, 0.044) && TendonCompliance::Rigid.as_str() == "rigid");
        assert!(simulate(&HillParams { rigid_tendon: true, ..vas() }, &[0.5; 3], &[0.2; 3], Hz(100.0), 10).is_err());
    }

    #[test]
    fn simulation_refuses_bad_input() {
        let p = vas();
        assert!(simulate(&p, &[0.0, 0.5], &[0.2, 0.2], Hz(100.0), 10).is_err());
        assert!(simulate(&p, &[0.5, 0.5], &[0.2, f64::NAN], Hz(100.0), 10).is_err());
        assert!(simulate(&p, &[], &[], Hz(100.0), 10).is_err());
    }
}
