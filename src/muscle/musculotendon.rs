//! Musculotendon length from posture and fibre velocity from fibre length (METHODS.md §5 steps
//! 2 and 3, thesis 3.7 and 3.13).
//!
//! **Length.** `l_MT(θ) = l_MT,ref − Σ_j ∫_{θ_j,ref}^{θ_j} r_j(θ) dθ` over the joints the muscle
//! crosses, with `r_j` the moment arm in the PARAMETERS.md §2c/§3b convention (positive: tension
//! increases the coordinate; OpenSim's `r = −∂l_MT/∂θ`), so the integral is exact for the
//! moment-arm curve given: a single value is a constant moment arm, several (angle, arm) points a
//! piecewise-linear curve, integrated in closed form. The reference posture is the models'
//! neutral one (all coordinates 0: standing, knee straight, foot at 90° to the shank, arm
//! hanging) and the reference length `l0 cos α0 + ls` (fibre at optimal length, tendon at slack
//! length: [`crate::muscle::hill::HillParams::neutral_length`]) — an assumption the Delp-lineage
//! models roughly satisfy at neutral; a muscle table with measured reference lengths can pass
//! its own.
//!
//! **Coordinates.** The joint-angle product (`Derived::joint_angles`, x = Cardan flexion of the
//! distal segment about the proximal segment's right-pointing axis, right-hand rule on both sides)
//! reads: hip + = flexion, knee + = extension (flexion negative), ankle + = dorsiflexion,
//! shoulder + = flexion (elevation forward), elbow + = flexion — the same directions as the
//! gait2392/arm26 coordinates of PARAMETERS.md §2c/§3b, so the moment arms apply with their
//! signs. Only the zero differs where a segment's long axis is not along the limb at neutral: the
//! foot's long axis runs from the toe marker to the ankle centre, about a quarter turn from the
//! shank's, so the ankle's neutral is measured per trial from the foot-flat frames
//! ([`ankle_neutral_from_foot_flat`]; [`DEFAULT_ANKLE_NEUTRAL_RAD`] when there are none) and
//! removed by [`coordinate_from_flexion`].

use crate::muscle::params::Joint;
use crate::session::Session;
use crate::signal::{FilterError, butterworth_zero_lag_gaps, derivative};
use crate::units::Hz;

/// The ankle's neutral in our joint angles when nothing better is known: the foot's long axis
/// (toe marker → ankle centre) at 90° to the shank's (rad). The toe marker sits below the ankle
/// centre, so at the anatomical neutral the angle reads less than this by the foot axis's
/// elevation above the sole; [`ankle_neutral_from_foot_flat`] measures that.
pub const DEFAULT_ANKLE_NEUTRAL_RAD: f64 = std::f64::consts::FRAC_PI_2;

/// Ankle-centre speed (m/s) below which a foot counts as flat on the ground.
pub const FOOT_FLAT_MAX_SPEED: f64 = 0.1;

/// Our flexion angle (rad) at the models' neutral posture for `joint`: 0 except the ankle
/// (`ankle_neutral`, see [`DEFAULT_ANKLE_NEUTRAL_RAD`]).
pub fn neutral_flexion(joint: Joint, ankle_neutral: f64) -> f64 {
    match joint {
        Joint::Ankle => ankle_neutral,
        _ => 0.0,
    }
}

/// The table coordinate (rad, PARAMETERS.md §2c/§3b convention) from our flexion angle (rad).
pub fn coordinate_from_flexion(joint: Joint, flexion: f64, ankle_neutral: f64) -> f64 {
    flexion - neutral_flexion(joint, ankle_neutral)
}

/// The ankle's anatomical neutral in our joint angles, from the frames where the foot is flat on
/// the floor: with the sole horizontal, the neutral shank is vertical and the foot's long axis is
/// raised above the sole by β, so neutral reads `π/2 − β`. β is the median elevation of the foot
/// axis over the frames whose ankle centre moves slower than [`FOOT_FLAT_MAX_SPEED`]; `None`
/// with fewer than 5 such frames. `up` is the lab's unit vertical.
pub fn ankle_neutral_from_foot_flat(
    foot: &crate::body::marker_model::SegmentFrames,
    up: &crate::session::Vec3,
) -> Option<f64> {
    let rate = foot.time.rate.0;
    let n = foot.valid.len().min(foot.origin.len()).min(foot.rotation.len());
    let mut beta = Vec::new();
    for f in 1..n.saturating_sub(1) {
        if !(foot.valid[f - 1] && foot.valid[f] && foot.valid[f + 1]) {
            continue;
        }
        let speed = (foot.origin[f + 1] - foot.origin[f - 1]).norm() * rate / 2.0;
        let y = foot.rotation[f].column(1).into_owned();
        let elevation = y.dot(up).clamp(-1.0, 1.0).asin();
        if speed < FOOT_FLAT_MAX_SPEED && elevation.is_finite() {
            beta.push(elevation);
        }
    }
    if beta.len() < 5 {
        return None;
    }
    beta.sort_by(f64::total_cmp);
    Some(std::f64::consts::FRAC_PI_2 - beta[beta.len() / 2])
}

/// A moment arm as a function of its joint coordinate: piecewise linear through `points`
/// (coordinate in rad, arm in m), constant beyond the ends; one point is a constant arm.
#[derive(Debug, Clone, PartialEq)]
pub struct MomentArmCurve {
    pub joint: Joint,
    /// (coordinate rad, moment arm m), coordinates increasing.
    pub points: Vec<(f64, f64)>,
}

impl MomentArmCurve {
    /// A constant moment arm (m).
    pub fn constant(joint: Joint, arm: f64) -> Self {
        Self { joint, points: vec![(0.0, arm)] }
    }

    /// The arm at coordinate `q` (rad).
    pub fn at(&self, q: f64) -> f64 {
        let p = &self.points;
        match p.as_slice() {
            [] => f64::NAN,
            [(_, r)] => *r,
            _ => {
                let (first, last) = (p[0], p[p.len() - 1]);
                if q <= first.0 {
                    return first.1;
                }
                if q >= last.0 {
                    return last.1;
                }
                let i = p.partition_point(|(x, _)| *x <= q).saturating_sub(1).min(p.len() - 2);
                let ((x0, r0), (x1, r1)) = (p[i], p[i + 1]);
                r0 + (r1 - r0) * (q - x0) / (x1 - x0)
            }
        }
    }

    /// `∫_{from}^{to} r(q) dq` (m·rad) in closed form (piecewise linear, constant outside).
    pub fn integral(&self, from: f64, to: f64) -> f64 {
        if !(from.is_finite() && to.is_finite()) {
            return f64::NAN;
        }
        if to < from {
            return -self.integral(to, from);
        }
        // Breakpoints inside (from, to), then trapezoids: exact for a piecewise-linear r.
        let mut xs: Vec<f64> = vec![from];
        xs.extend(self.points.iter().map(|(x, _)| *x).filter(|x| *x > from && *x < to));
        xs.push(to);
        xs.windows(2).map(|w| 0.5 * (self.at(w[0]) + self.at(w[1])) * (w[1] - w[0])).sum()
    }
}

/// What [`musculotendon_length`] needs of a muscle.
#[derive(Debug, Clone, PartialEq)]
pub struct MusculotendonPath {
    /// l_MT at the reference posture (m).
    pub reference_length: f64,
    /// The coordinate of each crossed joint at the reference posture (rad, table convention).
    pub reference: Vec<f64>,
    /// One per crossed joint.
    pub moment_arms: Vec<MomentArmCurve>,
}

impl MusculotendonPath {
    /// From the neutral posture (every coordinate 0).
    pub fn from_neutral(reference_length: f64, moment_arms: Vec<MomentArmCurve>) -> Self {
        Self { reference_length, reference: vec![0.0; moment_arms.len()], moment_arms }
    }

    /// l_MT (m) at the table coordinates `q` (rad), one per crossed joint in `moment_arms` order.
    pub fn length(&self, q: &[f64]) -> f64 {
        if q.len() != self.moment_arms.len() {
            return f64::NAN;
        }
        self.reference_length
            - self.moment_arms.iter().zip(&self.reference).zip(q).map(|((m, q0), q)| m.integral(*q0, *q)).sum::<f64>()
    }
}

/// l_MT (m) per frame: `coordinates[j][f]` is joint `j`'s table coordinate (rad) at frame `f`,
/// NaN where unknown (the length is then NaN).
pub fn musculotendon_length(path: &MusculotendonPath, coordinates: &[Vec<f64>]) -> Vec<f64> {
    let n = coordinates.iter().map(Vec::len).min().unwrap_or(0);
    (0..n)
        .map(|f| {
            let q: Vec<f64> = coordinates.iter().map(|c| c[f]).collect();
            path.length(&q)
        })
        .collect()
}

/// Fibre velocity (m/s, negative shortening) from fibre lengths sampled at `rate` (3.13): the
/// central difference within each run of valid samples, then a zero-lag 2nd-order Butterworth
/// low-pass per run when `cutoff` is given (runs too short to filter become NaN).
pub fn fibre_velocity(fibre_length: &[f64], rate: Hz, cutoff: Option<Hz>) -> Result<Vec<f64>, FilterError> {
    let raw = derivative(fibre_length, rate)?;
    match cutoff {
        Some(c) => Ok(butterworth_zero_lag_gaps(&raw, c, rate)?.values),
        None => Ok(raw),
    }
}

/// The ankle's neutral flexion angle per side, [left, right] (rad), from the foot-flat frames of
/// the foot segments, else [`DEFAULT_ANKLE_NEUTRAL_RAD`]; with a note saying which.
pub fn ankle_neutrals(
    segments: Option<&[crate::body::marker_model::SegmentFrames]>,
    session: &Session,
) -> ([f64; 2], String) {
    let v = session.meta.lab.vertical;
    let mut up = crate::session::Vec3::zeros();
    up[v.index()] = v.sign();
    let mut out = [DEFAULT_ANKLE_NEUTRAL_RAD; 2];
    let mut parts = Vec::new();
    for (k, name) in [(0, "foot_l"), (1, "foot_r")] {
        let found =
            segments.and_then(|s| s.iter().find(|f| f.name == name)).and_then(|f| ankle_neutral_from_foot_flat(f, &up));
        match found {
            Some(a) => {
                out[k] = a;
                parts.push(format!("{name} {:.1}° (foot flat)", a.to_degrees()));
            }
            None => parts
                .push(format!("{name} {:.0}° (no foot-flat frames: default)", DEFAULT_ANKLE_NEUTRAL_RAD.to_degrees())),
        }
    }
    (out, format!("ankle neutral (flexion angle at 0° dorsiflexion): {}", parts.join(", ")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knee_flexion_lengthens_the_vasti_and_shortens_the_hamstrings() {
        // vas_int_r 48.7 mm at the knee, semimem −31.5 mm (PARAMETERS.md §2c, knee 0°).
        let vas = MusculotendonPath::from_neutral(0.222, vec![MomentArmCurve::constant(Joint::Knee, 0.0487)]);
        let sm = MusculotendonPath::from_neutral(
            0.436,
            vec![MomentArmCurve::constant(Joint::Hip, -0.0492), MomentArmCurve::constant(Joint::Knee, -0.0315)],
        );
        let flexed = coordinate_from_flexion(Joint::Knee, -60f64.to_radians(), DEFAULT_ANKLE_NEUTRAL_RAD);
        assert!(vas.length(&[flexed]) > vas.length(&[0.0]));
        assert!((vas.length(&[flexed]) - (0.222 + 0.0487 * 60f64.to_radians())).abs() < 1e-12);
        assert!(sm.length(&[0.0, flexed]) < sm.length(&[0.0, 0.0]));
        // Hip flexion stretches the hamstrings.
        assert!(sm.length(&[0.5, 0.0]) > sm.length(&[0.0, 0.0]));
        // Dorsiflexion stretches the soleus (r < 0): 0.2 rad above the ankle's neutral.
        let sol = MusculotendonPath::from_neutral(0.295, vec![MomentArmCurve::constant(Joint::Ankle, -0.0453)]);
        let q = coordinate_from_flexion(Joint::Ankle, 1.3 + 0.2, 1.3);
        assert!((sol.length(&[q]) - (0.295 + 0.0453 * 0.2)).abs() < 1e-12);
    }

    #[test]
    fn piecewise_linear_moment_arm_integrates_exactly() {
        // r(q) = 0.04 + 0.01 q on [0, 1], constant outside.
        let m = MomentArmCurve { joint: Joint::Knee, points: vec![(0.0, 0.04), (1.0, 0.05)] };
        assert!((m.integral(0.0, 1.0) - 0.045).abs() < 1e-15);
        assert!((m.integral(0.5, 0.0) + (0.04 * 0.5 + 0.005 * 0.25)).abs() < 1e-15);
        assert!((m.integral(-1.0, 2.0) - (0.04 + 0.045 + 0.05)).abs() < 1e-15);
        assert!(m.integral(f64::NAN, 1.0).is_nan());
        let path = MusculotendonPath::from_neutral(0.3, vec![m]);
        let l = musculotendon_length(&path, &[vec![0.0, 1.0, f64::NAN]]);
        assert!((l[1] - (0.3 - 0.045)).abs() < 1e-15 && l[2].is_nan());
    }

    #[test]
    fn fibre_velocity_of_a_ramp() {
        let rate = Hz(100.0);
        let l: Vec<f64> = (0..100).map(|i| 0.08 + 0.02 * i as f64 / 100.0).collect();
        let v = fibre_velocity(&l, rate, Some(Hz(6.0))).unwrap();
        assert!(v.iter().all(|v| (v - 0.02).abs() < 1e-9), "{v:?}");
        let mut gappy = l.clone();
        gappy[50] = f64::NAN;
        let v = fibre_velocity(&gappy, rate, None).unwrap();
        assert!(v[50].is_nan() && (v[49] - 0.02).abs() < 1e-9 && (v[51] - 0.02).abs() < 1e-9);
    }
}
