//! The Delp 1990 / Zajac 1989 normalised muscle curves (METHODS.md §5, PARAMETERS.md §4a) used by
//! the Hill model ([`super::hill`]).
//!
//! The curves ([`DelpCurves`]) are the SIMM/OpenSim `Delp1990Muscle` default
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
//! - passive force–length of the model a muscle's parameters come from ([`PassiveCurve`]): the
//!   Delp 1990 points for the muscle table (Delp-lineage l0 and ls), OpenSim's Millard 2012
//!   fibre force–length curve with the Rajagopal 2016 model's own setting (strain 0.7 at F0,
//!   PARAMETERS.md §4c; sampled from OpenSim 4.6 by `scripts/millard-curves.py`, PCHIP through
//!   the points, linear with the curve's slope 2/0.7 beyond 1.7 l0) for its heads, and the
//!   Thelen 2003 exponential with arm26's ε0M = 0.6, k_PE = 4 (PARAMETERS.md §4b) for the arm26
//!   heads. Each model's l0 and ls were set with its own curve: the Delp curve on Rajagopal's
//!   fibres gives about twice Millard's passive force (0.26 against 0.13 F0 at 1.3 l0), which
//!   exceeds the tendon force on most stance frames of the triceps surae and clamps their
//!   activation to 0 (issue 14).
//! - force–velocity: for shortening the exact Hill hyperbola the table samples,
//!   g = (1 + v̄)/(1 − 4 v̄), v̄ = v/v_max ∈ [−1, −0.05] (0 below −1); from −0.05 on, PCHIP
//!   through the table's points (1 at v̄ = 0, the eccentric points up to 1.7745 at v̄ = 1,
//!   constant beyond), starting with the hyperbola's slope. The curve is then C¹ everywhere,
//!   isometric point included, as OpenSim's spline through the same points is; joining a
//!   separate eccentric spline at v̄ = 0 would leave a kink there (slope 5 on one side, 13 on the
//!   other), and near-isometric samples would turn small velocity errors into large activation
//!   errors.

use std::sync::LazyLock;

use crate::muscle::millard;
use crate::signal::pchip::Pchip;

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
/// OpenSim 4.6 `FiberForceLengthCurve(0, 0.7)` with its default stiffnesses (0.2 at low force,
/// 2/0.7 at F0) and curviness 0.75, the Rajagopal 2016 model's setting for all its muscles
/// (`scripts/millard-curves.py` prints these).
const MILLARD_PASSIVE_X: [f64; 29] = [
    1.000, 1.025, 1.050, 1.075, 1.100, 1.125, 1.150, 1.175, 1.200, 1.225, 1.250, 1.275, 1.300, 1.325, 1.350, 1.375,
    1.400, 1.425, 1.450, 1.475, 1.500, 1.525, 1.550, 1.575, 1.600, 1.625, 1.650, 1.675, 1.700,
];
const MILLARD_PASSIVE_Y: [f64; 29] = [
    0.000000000,
    0.001595291,
    0.006505493,
    0.011614866,
    0.017044835,
    0.023100684,
    0.030194145,
    0.038851247,
    0.049692030,
    0.063365686,
    0.080443675,
    0.101310156,
    0.126111183,
    0.154795200,
    0.187218316,
    0.223257614,
    0.262889777,
    0.306217677,
    0.353439619,
    0.404760507,
    0.460261505,
    0.519779866,
    0.582870054,
    0.648876233,
    0.717069527,
    0.786772142,
    0.857425125,
    0.928603253,
    1.000000000,
];
/// Slope of the Millard passive curve at and beyond 1.7 l0 (F0 per l0): 1 / 0.7 × 2.
const MILLARD_PASSIVE_SLOPE: f64 = 2.0 / 0.7;
/// OpenSim 4.6 `TendonForceLengthCurve` with its defaults (strain 0.049 at F0, stiffness 28.06
/// F0 per unit strain there, toe end at 2/3 F0, curviness 0.5), as every Rajagopal 2016 muscle
/// leaves it: tendon strain, F/F0 (`scripts/millard-curves.py` prints these).
const MILLARD_TENDON_X: [f64; 17] = [
    0.0000, 0.0025, 0.0050, 0.0075, 0.0100, 0.0125, 0.0150, 0.0175, 0.0200, 0.0225, 0.0250, 0.0275, 0.0300, 0.0325,
    0.0350, 0.0375, 0.0400,
];
const MILLARD_TENDON_Y: [f64; 17] = [
    0.000000000,
    0.011590729,
    0.037604494,
    0.067084101,
    0.099678270,
    0.136211343,
    0.174765522,
    0.214987465,
    0.260935983,
    0.311954395,
    0.365761518,
    0.421491551,
    0.479398712,
    0.540859481,
    0.607471507,
    0.677295918,
    0.747448980,
];
/// Slope of the Millard tendon curve's linear region (from the toe end, below strain 0.0375, on).
const MILLARD_TENDON_SLOPE: f64 = 28.06122448979592;
/// arm26's Thelen 2003 passive parameters: strain at F0 (FmaxMuscleStrain) and shape (KshapePassive).
const THELEN_ARM26_STRAIN: f64 = 0.6;
const THELEN_ARM26_SHAPE: f64 = 4.0;

/// The passive fibre force–length curve a muscle's l0 and ls were set with (see the module notes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PassiveCurve {
    /// Delp 1990 / SIMM default points (PARAMETERS.md §4a): the muscle table's muscles.
    #[default]
    Delp1990,
    /// OpenSim's Millard 2012 curve, strain 0.7 at F0 (PARAMETERS.md §4c): Rajagopal 2016.
    Millard2012,
    /// Thelen 2003 exponential, ε0M 0.6, k_PE 4 (PARAMETERS.md §4b): arm26.
    Thelen2003Arm26,
}

/// The tendon force–strain curve a muscle's ls was set with: Delp 1990 (3.3 % strain at F0) for
/// the muscle table and arm26 (its Thelen tendons also reach F0 at 3.3 %), OpenSim's Millard 2012
/// default (4.9 %) for the Rajagopal 2016 heads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TendonCurve {
    #[default]
    Delp1990,
    Millard2012,
}

/// The active force–length and force–velocity curves of a muscle (`activation.curve_set`): the
/// Delp 1990 points above, or OpenSim's Millard 2012 curves as the Rajagopal 2016 model sets them
/// for every muscle ([`super::millard`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActiveCurve {
    #[default]
    Delp1990,
    Millard2012,
}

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
    millard_passive: Pchip,
    millard_tendon: Pchip,
    eccentric: Pchip,
    millard_active: Pchip,
    millard_velocity: Pchip,
}

static DELP: LazyLock<DelpCurves> = LazyLock::new(|| {
    let ecc_x: Vec<f64> = (0..ECCENTRIC_Y.len()).map(|i| FV_JOIN + i as f64 * 0.05).collect();
    let mut ecc_y = ECCENTRIC_Y;
    ecc_y[0] = hill_hyperbola(FV_JOIN);
    DelpCurves {
        tendon_toe: Pchip::new(&TENDON_X, &TENDON_Y, None, Some(TENDON_LINEAR_SLOPE)),
        active: Pchip::new(&ACTIVE_X, &ACTIVE_Y, None, None),
        passive: Pchip::new(&PASSIVE_X, &PASSIVE_Y, None, None),
        millard_passive: Pchip::new(&MILLARD_PASSIVE_X, &MILLARD_PASSIVE_Y, Some(0.0), Some(MILLARD_PASSIVE_SLOPE)),
        millard_tendon: Pchip::new(&MILLARD_TENDON_X, &MILLARD_TENDON_Y, Some(0.0), Some(MILLARD_TENDON_SLOPE)),
        // Joined to the hyperbola with its slope 5/(1 − 4v̄)² at the join: C¹ there and through
        // the isometric point.
        eccentric: Pchip::new(&ecc_x, &ecc_y, Some(5.0 / (1.0 - 4.0 * FV_JOIN).powi(2)), None),
        // Both Millard curves are flat at their ends (slope 0 at 0.25 and 1.9 l0, at v̄ = ±1).
        millard_active: {
            let x: Vec<f64> =
                (0..millard::ACTIVE_Y.len()).map(|i| millard::ACTIVE_START + i as f64 * millard::ACTIVE_STEP).collect();
            Pchip::new(&x, &millard::ACTIVE_Y, Some(0.0), Some(0.0))
        },
        millard_velocity: {
            let x: Vec<f64> =
                (0..millard::VELOCITY_Y.len()).map(|i| -1.0 + i as f64 * millard::VELOCITY_STEP).collect();
            Pchip::new(&x, &millard::VELOCITY_Y, Some(0.0), Some(0.0))
        },
    }
});

impl DelpCurves {
    /// The shared instance.
    pub fn get() -> &'static DelpCurves {
        &DELP
    }

    /// f̃_T(ε): tendon force / F0 at strain ε (0 when slack).
    #[cfg(test)]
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

    /// f̃_T(ε) of `curve` (0 when slack).
    #[cfg(test)]
    pub fn tendon_force_of(&self, curve: TendonCurve, strain: f64) -> f64 {
        match curve {
            TendonCurve::Delp1990 => self.tendon_force(strain),
            TendonCurve::Millard2012 => {
                let (x_end, y_end) = self.millard_tendon.last();
                if strain.is_nan() {
                    f64::NAN
                } else if strain <= 0.0 {
                    0.0
                } else if strain >= x_end {
                    y_end + MILLARD_TENDON_SLOPE * (strain - x_end)
                } else {
                    self.millard_tendon.eval(strain)
                }
            }
        }
    }

    /// ε = f̃_T⁻¹(f) of `curve` (0 for f ≤ 0).
    pub fn tendon_strain_of(&self, curve: TendonCurve, force: f64) -> f64 {
        match curve {
            TendonCurve::Delp1990 => self.tendon_strain(force),
            TendonCurve::Millard2012 => {
                let (x_end, y_end) = self.millard_tendon.last();
                if force.is_nan() {
                    f64::NAN
                } else if force <= 0.0 {
                    0.0
                } else if force >= y_end {
                    x_end + (force - y_end) / MILLARD_TENDON_SLOPE
                } else {
                    self.millard_tendon.inverse_increasing(force)
                }
            }
        }
    }

    /// f̃_l(l̃): active force–length factor.
    #[cfg(test)]
    pub fn active_force_length(&self, l: f64) -> f64 {
        self.active.eval(l)
    }

    /// f̃_l(l̃) of `curve` (Millard 2012: 0 outside 0.25–1.9 l0).
    pub fn active_of(&self, curve: ActiveCurve, l: f64) -> f64 {
        match curve {
            ActiveCurve::Delp1990 => self.active.eval(l),
            ActiveCurve::Millard2012 => self.millard_active.eval(l),
        }
    }

    /// g(v̄) of `curve`, v̄ = v/v_max (Millard 2012: 0 from v̄ = −1 down, 1.4 from 1 up).
    pub fn force_velocity_of(&self, curve: ActiveCurve, v: f64) -> f64 {
        match curve {
            ActiveCurve::Delp1990 => self.force_velocity(v),
            ActiveCurve::Millard2012 => self.millard_velocity.eval(v),
        }
    }

    /// v̄ = g⁻¹(factor) of `curve`, limited to [−1, 1].
    #[cfg(test)]
    pub fn force_velocity_inverse_of(&self, curve: ActiveCurve, factor: f64) -> f64 {
        match curve {
            ActiveCurve::Delp1990 => self.force_velocity_inverse(factor),
            ActiveCurve::Millard2012 => {
                let (lo, hi) = (self.millard_velocity.knots().1[0], self.millard_velocity.last().1);
                if factor.is_nan() {
                    f64::NAN
                } else if factor <= lo {
                    -1.0
                } else if factor >= hi {
                    1.0
                } else {
                    self.millard_velocity.inverse_increasing(factor)
                }
            }
        }
    }

    /// f̃_pe(l̃): passive force / F0.
    #[cfg(test)]
    pub fn passive_force_length(&self, l: f64) -> f64 {
        self.passive.eval(l)
    }

    /// f̃_pe(l̃) of `curve`: passive force / F0 (0 up to l̃ = 1 for every curve).
    pub fn passive(&self, curve: PassiveCurve, l: f64) -> f64 {
        match curve {
            PassiveCurve::Delp1990 => self.passive.eval(l),
            PassiveCurve::Millard2012 => {
                let (x_end, y_end) = self.millard_passive.last();
                if l.is_nan() {
                    f64::NAN
                } else if l <= 1.0 {
                    0.0
                } else if l >= x_end {
                    y_end + MILLARD_PASSIVE_SLOPE * (l - x_end)
                } else {
                    self.millard_passive.eval(l)
                }
            }
            PassiveCurve::Thelen2003Arm26 => {
                if l.is_nan() {
                    f64::NAN
                } else if l <= 1.0 {
                    0.0
                } else {
                    (THELEN_ARM26_SHAPE * (l - 1.0) / THELEN_ARM26_STRAIN).exp_m1() / THELEN_ARM26_SHAPE.exp_m1()
                }
            }
        }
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
    #[cfg(test)]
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
#[cfg(test)]
pub(crate) fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;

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
        // The Millard curve passes through OpenSim's samples, continues with its slope, and
        // gives about half the Delp curve's force at 1.3 l0; arm26's Thelen curve is 1 at 1.6.
        for (x, y) in MILLARD_PASSIVE_X.iter().zip(MILLARD_PASSIVE_Y) {
            assert!((c.passive(PassiveCurve::Millard2012, *x) - y).abs() < 1e-12, "millard at {x}");
        }
        assert!((c.passive(PassiveCurve::Millard2012, 1.8) - 1.0 - 0.1 * MILLARD_PASSIVE_SLOPE).abs() < 1e-12);
        assert_eq!(c.passive(PassiveCurve::Millard2012, 0.8), 0.0);
        assert!((c.passive(PassiveCurve::Millard2012, 1.3) - 0.126111183).abs() < 1e-9);
        assert!((c.passive(PassiveCurve::Delp1990, 1.3) - 0.26).abs() < 1e-12);
        assert!((c.passive(PassiveCurve::Thelen2003Arm26, 1.6) - 1.0).abs() < 1e-12);
        assert_eq!(c.passive(PassiveCurve::Thelen2003Arm26, 0.9), 0.0);
        // The Millard tendon passes through OpenSim's samples, reaches F0 at 4.9 % strain and
        // inverts.
        for (x, y) in MILLARD_TENDON_X.iter().zip(MILLARD_TENDON_Y) {
            assert!((c.tendon_force_of(TendonCurve::Millard2012, *x) - y).abs() < 1e-12, "tendon at {x}");
        }
        assert!((c.tendon_force_of(TendonCurve::Millard2012, 0.049) - 1.0).abs() < 1e-3);
        for f in [0.05, 0.3, 0.7, 1.2] {
            let e = c.tendon_strain_of(TendonCurve::Millard2012, f);
            assert!((c.tendon_force_of(TendonCurve::Millard2012, e) - f).abs() < 1e-9, "{f}");
        }
        // The linear tendon region reaches the table's (9.2, 345).
        assert!((c.tendon_force(9.2) - 345.0).abs() < 1e-9);
    }

    /// The Millard 2012 curves against OpenSim 4.6's own values between the samples
    /// (`ActiveForceLengthCurve(0.25, 0.77, 1.9, 0.75, 0)`, `ForceVelocityCurve(0, 0.25, 5, 0,
    /// 0.15, 1.4, 0.6, 0.9)`, printed by OpenSim), and their ends and inverse.
    #[test]
    fn millard_active_curves_match_opensim_between_the_samples() {
        let c = DelpCurves::get();
        let m = ActiveCurve::Millard2012;
        for (x, y) in [(0.305, 0.019877018), (0.775, 0.868150004), (1.005, 0.99999826), (1.415, 0.574995923)] {
            let got = c.active_of(m, x);
            assert!((got - y).abs() < 2e-4, "f_l({x}) = {got}, OpenSim {y}");
        }
        for (v, y) in [
            (-0.305, 0.324870074),
            (-0.005, 0.975019146),
            (0.005, 1.024901477),
            (0.015, 1.072011835),
            (0.505, 1.331946232),
        ] {
            let got = c.force_velocity_of(m, v);
            assert!((got - y).abs() < 2e-3, "f_v({v}) = {got}, OpenSim {y}");
        }
        assert_eq!(c.active_of(m, 1.0), 1.0);
        assert_eq!((c.active_of(m, 0.2), c.active_of(m, 2.0)), (0.0, 0.0));
        assert_eq!(
            (c.force_velocity_of(m, -1.5), c.force_velocity_of(m, 0.0), c.force_velocity_of(m, 2.0)),
            (0.0, 1.0, 1.4)
        );
        // (Not near v̄ = ±1, where the curve is flat and the inverse ill-conditioned.)
        for i in 5..195 {
            let v = -1.0 + i as f64 * 0.01 + 0.003;
            let back = c.force_velocity_inverse_of(m, c.force_velocity_of(m, v));
            assert!((back - v).abs() < 1e-9, "{v} -> {back}");
        }
        // The Delp curves are unchanged through the new entry points.
        assert_eq!(c.active_of(ActiveCurve::Delp1990, 1.2), c.active_force_length(1.2));
        assert_eq!(c.force_velocity_of(ActiveCurve::Delp1990, -0.3), c.force_velocity(-0.3));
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
            let (x0, x1) = (curve.knots().0[0], curve.last().0);
            let knots = curve.knots().1.iter().copied();
            let between = (1..1000).map(|i| curve.eval(x0 + (x1 - x0) * i as f64 / 1000.0));
            for v in knots.chain(between) {
                let newton = curve.inverse_increasing(v);
                let bisected = bisect(|t| curve.eval(t) - v, x0, x1);
                assert!((newton - bisected).abs() < 1e-12, "{v}: {newton} against {bisected}");
                assert!((curve.eval(newton) - v).abs() < 1e-12);
            }
        }
    }

    /// The curves' PCHIPs evaluate and invert bit for bit as the binary-search implementation
    /// did (issue 19: the segment found by arithmetic on the evenly spaced Millard and
    /// eccentric knots, and once per inverse).
    #[test]
    fn curves_evaluate_and_invert_with_the_same_bits_as_before() {
        let c = DelpCurves::get();
        for (curve, increasing) in [
            (&c.tendon_toe, true),
            (&c.active, false),
            (&c.passive, false),
            (&c.millard_passive, true),
            (&c.millard_tendon, true),
            (&c.eccentric, true),
        ] {
            crate::signal::pchip::reference::assert_same_bits(curve, increasing);
        }
    }
}
