//! Hill-type musculotendon model (METHODS.md §5, thesis 3.7–3.13): the normalised Delp 1990 /
//! Zajac 1989 curves, the per-sample inverse from tendon force to activation, and a forward
//! simulation (activation and musculotendon length in, tendon force out) to check the inverse
//! against.
//!
//! **Curves** ([`DelpCurves`], PARAMETERS.md §4a). The SIMM/OpenSim `Delp1990Muscle` default
//! spline points, interpolated with a monotone piecewise-cubic Hermite (Fritsch–Carlson, the
//! PCHIP of MATLAB/SciPy) rather than OpenSim's natural cubic spline: PCHIP passes through every
//! point, never overshoots between them (a natural spline through the 0.0123 → 9.2 tendon span or
//! the flat passive tail oscillates), and keeps monotone data monotone, which the inverses
//! (tendon strain from force, fibre velocity from the force–velocity factor) need.
//! - tendon force–strain: PCHIP through the toe-region points (strain 0 … 0.0123), then the
//!   straight line of slope 37.53 F0 per unit strain the table continues with (to (9.2, 345)),
//!   so f̃_T(0.0329) = 1: 3.3 % strain at F0, as PARAMETERS.md §4 requires. Zero for ε ≤ 0.
//! - active force–length: the 21-point OpenSim default (small non-zero tails outside 0.4–1.6,
//!   so that the inverse stays finite on a very short or long fibre; such samples then clamp).
//!   Its maximum is 0.9933 at l̃ = 1.045 (the table's; f̃_l(1) = 0.991).
//! - passive force–length: 0 up to l̃ = 1, 2.0 from l̃ = 1.6 on (OpenSim default, not the +0.15
//!   shifted SIMM `.msl` variant).
//! - force–velocity: for shortening the exact Hill hyperbola the table samples,
//!   g = (1 + v̄)/(1 − 4 v̄), v̄ = v/v_max ∈ [−1, −0.05] (0 below −1); from −0.05 on, PCHIP
//!   through the table's points (1 at v̄ = 0, the eccentric points up to 1.7745 at v̄ = 1,
//!   constant beyond), starting with the hyperbola's slope. The curve is then C¹ everywhere,
//!   isometric point included, as OpenSim's spline through the same points is; joining a
//!   separate eccentric spline at v̄ = 0 would leave a kink there (slope 5 on one side, 13 on the
//!   other), and near-isometric samples would turn small velocity errors into large activation
//!   errors.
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

use std::sync::LazyLock;

use crate::signal::FilterError;
use crate::units::Hz;

/// A monotone piecewise-cubic Hermite interpolant (Fritsch & Carlson 1980), constant beyond the
/// end points.
#[derive(Debug, Clone, PartialEq)]
pub struct Pchip {
    x: Vec<f64>,
    y: Vec<f64>,
    slope: Vec<f64>,
}

impl Pchip {
    /// Through the points `(x[i], y[i])`, `x` strictly increasing and at least 2 points (the
    /// callers are the constant tables below). `end_slope` replaces the slope at the last point
    /// (to join a straight continuation smoothly), `start_slope` the one at the first point.
    fn new(x: &[f64], y: &[f64], start_slope: Option<f64>, end_slope: Option<f64>) -> Self {
        let n = x.len().min(y.len());
        let (x, y) = (x[..n].to_vec(), y[..n].to_vec());
        let secant: Vec<f64> = (0..n.saturating_sub(1)).map(|i| (y[i + 1] - y[i]) / (x[i + 1] - x[i])).collect();
        let mut slope = vec![0.0; n];
        for i in 1..n.saturating_sub(1) {
            let (d0, d1) = (secant[i - 1], secant[i]);
            if d0 * d1 > 0.0 {
                // Weighted harmonic mean (Fritsch–Butland), monotone by construction.
                let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                let (w0, w1) = (2.0 * h1 + h0, h1 + 2.0 * h0);
                slope[i] = (w0 + w1) / (w0 / d0 + w1 / d1);
            }
        }
        if n >= 2 {
            slope[0] = start_slope.unwrap_or_else(|| {
                end_point_slope(x[1] - x[0], x.get(2).map_or(1.0, |x2| x2 - x[1]), secant[0], secant.get(1))
            });
            slope[n - 1] = end_slope.unwrap_or_else(|| {
                end_point_slope(
                    x[n - 1] - x[n - 2],
                    if n >= 3 { x[n - 2] - x[n - 3] } else { 1.0 },
                    secant[n - 2],
                    if n >= 3 { secant.get(n - 3) } else { None },
                )
            });
        }
        Self { x, y, slope }
    }

    /// The interpolant at `t` (the end values beyond the ends; NaN for NaN).
    pub fn eval(&self, t: f64) -> f64 {
        let n = self.x.len();
        if t.is_nan() || n == 0 {
            return f64::NAN;
        }
        if t <= self.x[0] {
            return self.y[0];
        }
        if t >= self.x[n - 1] {
            return self.y[n - 1];
        }
        let i = self.x.partition_point(|&xi| xi <= t).saturating_sub(1).min(n - 2);
        let h = self.x[i + 1] - self.x[i];
        let s = (t - self.x[i]) / h;
        let (h00, h10, h01, h11) = (
            2.0 * s.powi(3) - 3.0 * s * s + 1.0,
            s.powi(3) - 2.0 * s * s + s,
            -2.0 * s.powi(3) + 3.0 * s * s,
            s.powi(3) - s * s,
        );
        h00 * self.y[i] + h10 * h * self.slope[i] + h01 * self.y[i + 1] + h11 * h * self.slope[i + 1]
    }

    /// The interpolant's slope at `t`, inside the knots.
    fn slope_at(&self, t: f64) -> f64 {
        let n = self.x.len();
        let i = self.x.partition_point(|&xi| xi <= t).saturating_sub(1).min(n - 2);
        let h = self.x[i + 1] - self.x[i];
        let s = (t - self.x[i]) / h;
        (6.0 * s * s - 6.0 * s) * (self.y[i] - self.y[i + 1]) / h
            + (3.0 * s * s - 4.0 * s + 1.0) * self.slope[i]
            + (3.0 * s * s - 2.0 * s) * self.slope[i + 1]
    }

    /// The `t` in `[x₀, x_last]` where the interpolant equals `v`, for increasing knot values
    /// (the interpolant is then increasing too): the interval by its knot values, then Newton's
    /// method kept inside a shrinking bracket, to 1e-14 of the bracket like [`bisect`] but in a
    /// few evaluations instead of about fifty (the Hill inverse calls this once per sample).
    fn inverse_increasing(&self, v: f64) -> f64 {
        let n = self.x.len();
        if v.is_nan() || n < 2 {
            return f64::NAN;
        }
        if v <= self.y[0] {
            return self.x[0];
        }
        if v >= self.y[n - 1] {
            return self.x[n - 1];
        }
        let i = self.y.partition_point(|&yi| yi <= v).saturating_sub(1).min(n - 2);
        let (mut lo, mut hi) = (self.x[i], self.x[i + 1]);
        let mut t = lo + (v - self.y[i]) / (self.y[i + 1] - self.y[i]) * (hi - lo);
        for _ in 0..100 {
            let f = self.eval(t) - v;
            if f == 0.0 {
                return t;
            }
            if f < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let d = self.slope_at(t);
            let newton = t - f / d;
            let next = if d > 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
            if (next - t).abs() <= 1e-15 * (1.0 + t.abs()) || hi - lo <= 1e-14 * (1.0 + hi.abs()) {
                return next;
            }
            t = next;
        }
        t
    }

    fn last(&self) -> (f64, f64) {
        (self.x.last().copied().unwrap_or(0.0), self.y.last().copied().unwrap_or(0.0))
    }
}

/// Three-point end slope, limited so the end interval stays monotone (Moler's `pchip`).
fn end_point_slope(h0: f64, h1: f64, d0: f64, d1: Option<&f64>) -> f64 {
    let Some(&d1) = d1 else { return d0 };
    let d = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if d.signum() != d0.signum() {
        0.0
    } else if d0.signum() != d1.signum() && d.abs() > 3.0 * d0.abs() {
        3.0 * d0
    } else {
        d
    }
}

/// Tendon toe region, PARAMETERS.md §4a (strain, F/F0).
const TENDON_X: [f64; 10] = [0.0, 0.00131, 0.00281, 0.00431, 0.00581, 0.00731, 0.00881, 0.0103, 0.0118, 0.0123];
const TENDON_Y: [f64; 10] = [0.0, 0.0108, 0.0257, 0.0435, 0.0652, 0.0915, 0.123, 0.161, 0.208, 0.227];
/// Slope of the linear region, (345 − 0.227)/(9.2 − 0.0123) F0 per unit strain.
pub const TENDON_LINEAR_SLOPE: f64 = (345.0 - 0.227) / (9.2 - 0.0123);

const ACTIVE_X: [f64; 21] = [
    -5.307692, -4.307692, -1.923077, -0.884615, -0.269231, 0.230769, 0.461538, 0.52725, 0.62875, 0.71875, 0.86125,
    1.045, 1.2175, 1.43875, 1.5, 1.615385, 2.0, 2.961538, 3.692308, 5.461538, 9.901902,
];
const ACTIVE_Y: [f64; 21] = [
    0.012188, 0.021899, 0.036466, 0.052493, 0.075312, 0.114158, 0.157859, 0.226667, 0.636667, 0.856667, 0.95, 0.993333,
    0.77, 0.246667, 0.193821, 0.133252, 0.072683, 0.044417, 0.036341, 0.021899, 0.007332,
];
const PASSIVE_X: [f64; 13] = [-5.0, 0.998, 0.999, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.601, 1.602, 5.0];
const PASSIVE_Y: [f64; 13] = [0.0, 0.0, 0.0, 0.0, 0.035, 0.12, 0.26, 0.55, 1.17, 2.0, 2.0, 2.0, 2.0];
/// Where the analytic concentric hyperbola hands over to the spline (v̄).
const FV_JOIN: f64 = -0.05;
/// Spline branch v̄ = −0.05, 0, 0.05, …, 1.0: the table's last concentric point, then the
/// eccentric points.
const ECCENTRIC_Y: [f64; 22] = [
    0.791667, 1.0, 1.482014, 1.601571, 1.655791, 1.686739, 1.706751, 1.720753, 1.731099, 1.739055, 1.745365, 1.75049,
    1.754736, 1.758312, 1.761364, 1.763999, 1.766298, 1.768321, 1.770115, 1.771717, 1.773155, 1.774455,
];

/// The Delp 1990 / Zajac 1989 normalised curves (see the module notes for the exact forms).
#[derive(Debug, Clone, PartialEq)]
pub struct DelpCurves {
    tendon_toe: Pchip,
    active: Pchip,
    passive: Pchip,
    eccentric: Pchip,
}

static DELP: LazyLock<DelpCurves> = LazyLock::new(|| {
    let ecc_x: Vec<f64> = (0..ECCENTRIC_Y.len()).map(|i| FV_JOIN + i as f64 * 0.05).collect();
    let mut ecc_y = ECCENTRIC_Y;
    ecc_y[0] = hill_hyperbola(FV_JOIN);
    DelpCurves {
        tendon_toe: Pchip::new(&TENDON_X, &TENDON_Y, None, Some(TENDON_LINEAR_SLOPE)),
        active: Pchip::new(&ACTIVE_X, &ACTIVE_Y, None, None),
        passive: Pchip::new(&PASSIVE_X, &PASSIVE_Y, None, None),
        // Joined to the hyperbola with its slope 5/(1 − 4v̄)² at the join: C¹ there and through
        // the isometric point.
        eccentric: Pchip::new(&ecc_x, &ecc_y, Some(5.0 / (1.0 - 4.0 * FV_JOIN).powi(2)), None),
    }
});

impl DelpCurves {
    /// The shared instance.
    pub fn get() -> &'static DelpCurves {
        &DELP
    }

    /// f̃_T(ε): tendon force / F0 at strain ε (0 when slack).
    pub fn tendon_force(&self, strain: f64) -> f64 {
        let (x_end, y_end) = self.tendon_toe.last();
        if strain.is_nan() {
            f64::NAN
        } else if strain <= 0.0 {
            0.0
        } else if strain >= x_end {
            y_end + TENDON_LINEAR_SLOPE * (strain - x_end)
        } else {
            self.tendon_toe.eval(strain)
        }
    }

    /// ε = f̃_T⁻¹(f): the tendon strain carrying `force` × F0 (0 for f ≤ 0: a slack tendon's
    /// length is taken as its slack length).
    pub fn tendon_strain(&self, force: f64) -> f64 {
        let (x_end, y_end) = self.tendon_toe.last();
        if force.is_nan() {
            f64::NAN
        } else if force <= 0.0 {
            0.0
        } else if force >= y_end {
            x_end + (force - y_end) / TENDON_LINEAR_SLOPE
        } else {
            self.tendon_toe.inverse_increasing(force)
        }
    }

    /// f̃_l(l̃): active force–length factor.
    pub fn active_force_length(&self, l: f64) -> f64 {
        self.active.eval(l)
    }

    /// f̃_pe(l̃): passive force / F0.
    pub fn passive_force_length(&self, l: f64) -> f64 {
        self.passive.eval(l)
    }

    /// g(v̄), v̄ = v/v_max (negative shortening): force–velocity factor, 1 when isometric.
    pub fn force_velocity(&self, v: f64) -> f64 {
        if v.is_nan() {
            f64::NAN
        } else if v <= -1.0 {
            0.0
        } else if v <= FV_JOIN {
            hill_hyperbola(v)
        } else {
            self.eccentric.eval(v)
        }
    }

    /// v̄ = g⁻¹(factor), limited to [−1, 1] (the curve's range is [0, 1.7745]).
    pub fn force_velocity_inverse(&self, factor: f64) -> f64 {
        if factor.is_nan() {
            f64::NAN
        } else if factor <= 0.0 {
            -1.0
        } else if factor <= hill_hyperbola(FV_JOIN) {
            // (1 + v)/(1 − 4v) = g  ⇒  v = (g − 1)/(1 + 4g).
            (factor - 1.0) / (1.0 + 4.0 * factor)
        } else if factor >= self.eccentric.last().1 {
            1.0
        } else {
            self.eccentric.inverse_increasing(factor)
        }
    }
}

/// Hill's hyperbola with a/F0 = 0.25, `(1 + v̄)/(1 − 4v̄)`, the table's concentric branch.
fn hill_hyperbola(v: f64) -> f64 {
    (1.0 + v) / (1.0 - 4.0 * v)
}

/// Root of an increasing `f` in `[lo, hi]` by bisection (to 1e-14 of the bracket).
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * (1.0 + hi.abs()) {
            break;
        }
    }
    0.5 * (lo + hi)
}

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
    let strain = DelpCurves::get().tendon_strain(tendon_force / p.max_force);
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
    let f_pe = p.max_force * c.passive_force_length(l);
    let f_ce = tendon_force / state.cos_pennation - f_pe;
    let capacity = p.max_force * c.active_force_length(l) * c.force_velocity(fibre_velocity / p.max_velocity());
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

/// Options of the inverse over a time series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseOptions {
    /// Zero-lag Butterworth cut-off for the fibre velocity (Hz); `None`: no filter.
    pub velocity_cutoff: Option<Hz>,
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
    let states: Vec<Option<FibreState>> =
        (0..n).map(|i| fibre_state(p, tendon_force[i], musculotendon_length[i])).collect();
    let fibre_length: Vec<f64> = states.iter().map(|s| s.map_or(f64::NAN, |s| s.length)).collect();
    let fibre_velocity = crate::muscle::musculotendon::fibre_velocity(&fibre_length, rate, options.velocity_cutoff)?;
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
            Some(s) => activation_sample(p, tendon_force[i], s, out.fibre_velocity[i]),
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
pub enum SimulationError {
    #[error("forward simulation: {0}")]
    Invalid(String),
}

/// Result of [`simulate`], on the input samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulated {
    /// Tendon force (N).
    pub tendon_force: Vec<f64>,
    /// Fibre length (m).
    pub fibre_length: Vec<f64>,
}

/// Fibre velocity (m/s) of the state `fibre_length` at activation `a` and musculotendon length
/// `l_mt`: the force–velocity curve inverted for the contractile force the tendon demands.
fn fibre_velocity(p: &HillParams, c: &DelpCurves, a: f64, l_mt: f64, fibre_length: f64) -> Option<f64> {
    let cos = p.cos_pennation(fibre_length)?;
    let l_t = l_mt - fibre_length * cos;
    let f_t = p.max_force * c.tendon_force(l_t / p.tendon_slack_length - 1.0);
    let l = fibre_length / p.optimal_fibre_length;
    let f_ce = f_t / cos - p.max_force * c.passive_force_length(l);
    let available = a * p.max_force * c.active_force_length(l);
    if available <= 0.0 {
        return None;
    }
    Some(c.force_velocity_inverse(f_ce / available) * p.max_velocity())
}

/// Forward simulation: activation `a` (0 < a ≤ 1) and musculotendon length (m), both sampled at
/// `rate`, to tendon force. Starts in isometric equilibrium (fibre velocity 0) at the first
/// sample, then integrates dl_M/dt with RK4 on `substeps` steps per sample interval, the inputs
/// interpolated linearly between samples.
pub fn simulate(
    p: &HillParams,
    activation: &[f64],
    musculotendon_length: &[f64],
    rate: Hz,
    substeps: usize,
) -> Result<Simulated, SimulationError> {
    let bad = |s: String| SimulationError::Invalid(s);
    let n = activation.len().min(musculotendon_length.len());
    if n == 0 || !(rate.0.is_finite() && rate.0 > 0.0) || substeps == 0 || !p.is_valid() {
        return Err(bad("needs samples, a positive rate, sub-steps and valid parameters".into()));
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
        let f_t = p.max_force * c.tendon_force((l0_mt - l * cos) / p.tendon_slack_length - 1.0);
        let ln = l / p.optimal_fibre_length;
        p.max_force * (a0 * c.active_force_length(ln) + c.passive_force_length(ln)) * cos - f_t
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
        out.tendon_force.push(p.max_force * c.tendon_force(l_t / p.tendon_slack_length - 1.0));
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
        }
    }

    fn sol() -> HillParams {
        HillParams {
            max_force: 2839.0,
            optimal_fibre_length: 0.030,
            tendon_slack_length: 0.268,
            pennation: 25f64.to_radians(),
            max_velocity_factor: 10.0,
        }
    }

    #[test]
    fn curves_pass_through_the_table_points() {
        let c = DelpCurves::get();
        for (x, y) in TENDON_X.iter().zip(TENDON_Y) {
            assert!((c.tendon_force(*x) - y).abs() < 1e-12, "tendon at {x}");
        }
        for (x, y) in ACTIVE_X.iter().zip(ACTIVE_Y) {
            assert!((c.active_force_length(*x) - y).abs() < 1e-12, "active at {x}");
        }
        for (x, y) in PASSIVE_X.iter().zip(PASSIVE_Y) {
            assert!((c.passive_force_length(*x) - y).abs() < 1e-12, "passive at {x}");
        }
        for (i, y) in ECCENTRIC_Y.iter().enumerate().skip(1) {
            assert!((c.force_velocity(FV_JOIN + i as f64 * 0.05) - y).abs() < 1e-12);
        }
        // The table's concentric points are the hyperbola's (to the table's 6 digits).
        for (x, y) in [(-0.95, 0.010417), (-0.5, 0.166667), (-0.05, 0.791667)] {
            assert!((c.force_velocity(x) - y).abs() < 1e-6, "{x}");
        }
        // The linear tendon region reaches the table's (9.2, 345).
        assert!((c.tendon_force(9.2) - 345.0).abs() < 1e-9);
    }

    #[test]
    fn curves_at_known_points() {
        let c = DelpCurves::get();
        // F0 at 3.3 % tendon strain (PARAMETERS.md §4a: 0.0329).
        let e1 = c.tendon_strain(1.0);
        assert!((e1 - 0.032897).abs() < 1e-5, "{e1}");
        assert_eq!(c.tendon_force(-0.01), 0.0);
        // Hill hyperbola: g(−0.5) = 0.5/3, g(0) = 1, g(−1) = 0.
        assert!((c.force_velocity(-0.5) - 0.5 / 3.0).abs() < 1e-15);
        assert!((c.force_velocity(0.0) - 1.0).abs() < 1e-12);
        // C¹ at the join with the hyperbola and smooth through the isometric point.
        let slope = |x: f64| (c.force_velocity(x + 1e-7) - c.force_velocity(x - 1e-7)) / 2e-7;
        assert!((slope(FV_JOIN) - 5.0 / 1.44).abs() < 1e-3, "{}", slope(FV_JOIN));
        assert!((slope(1e-6) - slope(-1e-6)).abs() < 1e-2);
        assert_eq!(c.force_velocity(-1.0), 0.0);
        assert_eq!(c.force_velocity(2.0), 1.774455);
        // Passive: none at optimal length, 2 F0 from 1.6 on.
        assert_eq!(c.passive_force_length(1.0), 0.0);
        assert_eq!(c.passive_force_length(0.8), 0.0);
        assert_eq!(c.passive_force_length(1.8), 2.0);
        // Active near optimal length: between the 0.95 and 0.9933 points, never above the max.
        let f1 = c.active_force_length(1.0);
        assert!(f1 > 0.98 && f1 < 0.993334, "{f1}");
        let max = (0..2000).map(|i| c.active_force_length(0.3 + i as f64 * 0.001)).fold(0.0, f64::max);
        assert!(max <= 0.993333 + 1e-12, "{max}");
    }

    #[test]
    fn curves_are_monotone_where_the_data_are() {
        let c = DelpCurves::get();
        let mut prev = -1.0;
        for i in 0..5000 {
            let e = i as f64 * 1e-5;
            let f = c.tendon_force(e);
            assert!(f >= prev, "tendon not monotone at {e}");
            prev = f;
        }
        let mut prev = -1.0;
        for i in 0..=2000 {
            let v = -1.0 + i as f64 * 0.001;
            let g = c.force_velocity(v);
            assert!(g >= prev, "force-velocity not monotone at {v}");
            prev = g;
        }
        let mut prev = -1.0;
        for i in 0..=1000 {
            let l = 0.9 + i as f64 * 0.001;
            let f = c.passive_force_length(l);
            assert!(f >= prev && f <= 2.0, "passive at {l}");
            prev = f;
        }
    }

    #[test]
    fn inverses_undo_the_curves() {
        let c = DelpCurves::get();
        for i in 0..=300 {
            let e = i as f64 * 0.0002;
            let back = c.tendon_strain(c.tendon_force(e));
            assert!((back - e).abs() < 1e-10, "tendon {e} -> {back}");
        }
        for i in 1..=1999 {
            let v = -1.0 + i as f64 * 0.001;
            let back = c.force_velocity_inverse(c.force_velocity(v));
            assert!((back - v).abs() < 1e-9, "fv {v} -> {back}");
        }
        assert_eq!(c.force_velocity_inverse(0.0), -1.0);
        assert_eq!(c.force_velocity_inverse(5.0), 1.0);
        // The bracketed Newton inverse finds the root bisection finds, including at the knots.
        for curve in [&c.tendon_toe, &c.eccentric] {
            let (x0, x1) = (curve.x[0], curve.last().0);
            let knots = curve.y.iter().copied();
            let between = (1..1000).map(|i| curve.eval(x0 + (x1 - x0) * i as f64 / 1000.0));
            for v in knots.chain(between) {
                let newton = curve.inverse_increasing(v);
                let bisected = bisect(|t| curve.eval(t) - v, x0, x1);
                assert!((newton - bisected).abs() < 1e-12, "{v}: {newton} against {bisected}");
                assert!((curve.eval(newton) - v).abs() < 1e-12);
            }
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
        let f_t = (f_ce + p.max_force * c.passive_force_length(l)) * cos;
        let l_t = p.tendon_slack_length * (1.0 + c.tendon_strain(f_t / p.max_force));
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
        let r = activation_from_force(&p, &force, &l_mt, rate, InverseOptions { velocity_cutoff: None }).unwrap();
        assert_eq!(r.above, 10);
        assert_eq!(r.invalid, 1);
        assert_eq!(r.below, n - 10 - 1, "{:?}", &r.activation);
        assert!(r.activation.iter().filter(|a| a.is_finite()).all(|a| (0.0..=1.0).contains(a)));
        assert!(r.activation[40].is_nan());
        // A tendon longer than the musculotendon unit is invalid geometry.
        let short = vec![0.5 * p.tendon_slack_length; n];
        let r =
            activation_from_force(&p, &vec![100.0; n], &short, rate, InverseOptions { velocity_cutoff: None }).unwrap();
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
            InverseOptions { velocity_cutoff: Some(Hz(20.0)) },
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
        for (name, p) in [("VAS", vas()), ("SOL", sol())] {
            let (max, rms) = recovery_error(p);
            eprintln!("{name}: max |Δa| = {max:.5}, RMS {rms:.5}");
            assert!(max < 0.02, "{name}: max error {max}");
        }
    }

    #[test]
    fn simulation_refuses_bad_input() {
        let p = vas();
        assert!(simulate(&p, &[0.0, 0.5], &[0.2, 0.2], Hz(100.0), 10).is_err());
        assert!(simulate(&p, &[0.5, 0.5], &[0.2, f64::NAN], Hz(100.0), 10).is_err());
        assert!(simulate(&p, &[], &[], Hz(100.0), 10).is_err());
    }
}
