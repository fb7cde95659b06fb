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
//! - force–velocity: for shortening the exact Hill hyperbola the table samples,
//!   g = (1 + v̄)/(1 − 4 v̄), v̄ = v/v_max ∈ [−1, −0.05] (0 below −1); from −0.05 on, PCHIP
//!   through the table's points (1 at v̄ = 0, the eccentric points up to 1.7745 at v̄ = 1,
//!   constant beyond), starting with the hyperbola's slope. The curve is then C¹ everywhere,
//!   isometric point included, as OpenSim's spline through the same points is; joining a
//!   separate eccentric spline at v̄ = 0 would leave a kink there (slope 5 on one side, 13 on the
//!   other), and near-isometric samples would turn small velocity errors into large activation
//!   errors.

use std::sync::LazyLock;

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
}
