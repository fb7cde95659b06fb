//! A hexagon from measured maximum end-point forces (METHODS.md §4, thesis 4.2; PARAMETERS.md §6):
//! the subject pushes as hard as possible in several directions against a dynamometer at the end
//! point, in one posture; the maxima replace the PCSA-based pair strengths.
//!
//! # File format (TOML; example `docs/hexagon-calibration-thigh.toml`)
//! ```toml
//! limb = "thigh"                # thigh, lower_leg or arm
//! side = "right"                # left, right, or both (applied to both sides)
//! [posture]                     # the posture of the measurement, in the limb plane
//! proximal_link_m = 0.42        # P–Q length (m)
//! distal_link_m = 0.40          # Q–E length (m)
//! proximal_angle_deg = 30.0     # proximal link from the downward vertical, + = forward (flexion)
//! middle_angle_deg = -60.0      # proximal → distal link, counter-clockwise seen from the right
//!                               # (knee: negative = flexed; elbow: positive = flexed; ankle: dorsiflexion + 90)
//! [[maximum]]
//! direction_deg = 0.0           # force direction in the limb plane: 0 = forward, 90 = up
//! force_n = 812.0               # the measured maximum (N)
//! ```
//!
//! # Fit
//! The side directions are fixed by the posture (`g_k = J⁻ᵀ ρ̂_k`, pair directions ρ̂ from the
//! muscle table), so only the six pair strengths `s = (F₁, E₁, F₂, E₂, F₃, E₃)` (N·m) are unknown.
//! A measured maximum `m_i` along `u_i` is the boundary point `x_i = m_i u_i`. If it lies on the
//! side with outward normal ν (⊥ g_k), then `ν · x_i = Σ_{j≠k} max(F_j ν·g_j, −E_j ν·g_j)`, which
//! is linear in `s`. Starting from the PCSA hexagon, each maximum is assigned to the side its ray
//! crosses, the linear system is solved by least squares, and the assignment is repeated until it
//! no longer changes (at most 50 times).
//!
//! A hexagon has only 5 degrees of freedom (three side lengths and a 2-D centre): shifting
//! strength between the f and e muscles of the three pairs along `Σ δ_k g_k = 0` leaves it
//! unchanged (the reason the Kumamoto patent needs one muscle "estimated"). The least-squares
//! solution is therefore the minimum-norm *change from the PCSA model* (SVD pseudo-inverse): the
//! unidentifiable direction keeps the PCSA model's value, and every identifiable one follows the
//! measurements. With fewer than 5 independent maxima more directions keep the PCSA values;
//! [`Calibration::rank`] says how many were determined.

use nalgebra::{DMatrix, DVector};
use serde::Deserialize;

use crate::body::segments::Side;
use crate::muscle::hexagon::{Hexagon, Jacobian, LimbPairs, PairStrength};
use crate::muscle::limb_plane::Vec2;
use crate::muscle::series::LimbModel;

/// Why a calibration file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: {what}")]
    Invalid { path: String, what: String },
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileRaw {
    limb: String,
    #[serde(default = "both")]
    side: String,
    posture: PostureRaw,
    maximum: Vec<MaximumRaw>,
}

fn both() -> String {
    "both".into()
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct PostureRaw {
    proximal_link_m: f64,
    distal_link_m: f64,
    proximal_angle_deg: f64,
    middle_angle_deg: f64,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct MaximumRaw {
    direction_deg: f64,
    force_n: f64,
}

/// The measurement posture in the limb plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationPosture {
    pub proximal_link: Vec2,
    pub distal_link: Vec2,
}

impl CalibrationPosture {
    /// From link lengths (m) and angles (deg) as in the file.
    pub fn from_angles(l1: f64, l2: f64, proximal_deg: f64, middle_deg: f64) -> Self {
        let a = proximal_deg.to_radians();
        let b = a + middle_deg.to_radians();
        Self { proximal_link: l1 * Vec2::new(a.sin(), -a.cos()), distal_link: l2 * Vec2::new(b.sin(), -b.cos()) }
    }
}

/// One measured maximum: the end force (N) in the limb plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredMaximum {
    pub force: Vec2,
}

/// A parsed calibration file.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationFile {
    pub limb: LimbModel,
    /// The sides it applies to.
    pub sides: Vec<Side>,
    pub posture: CalibrationPosture,
    pub maxima: Vec<MeasuredMaximum>,
}

/// The fitted pair strengths.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// (F_k, E_k) per pair (N·m).
    pub strengths: [(f64, f64); 3],
    /// RMS over the maxima of (fitted boundary radius − measured force) along each direction (N).
    pub rms_residual_n: f64,
    /// How many of the hexagon's 5 degrees of freedom the maxima determined.
    pub rank: usize,
    pub iterations: usize,
}

/// Parses a calibration file's text; `origin` names it in errors.
pub fn parse(text: &str, origin: &str) -> Result<CalibrationFile, CalibrationError> {
    let raw: FileRaw =
        toml::from_str(text).map_err(|e| CalibrationError::Parse { path: origin.into(), message: e.to_string() })?;
    let bad = |what: String| CalibrationError::Invalid { path: origin.into(), what };
    let limb = LimbModel::ALL
        .into_iter()
        .find(|l| l.as_str() == raw.limb)
        .ok_or_else(|| bad(format!("limb must be thigh, lower_leg or arm, got {:?}", raw.limb)))?;
    let sides = match raw.side.as_str() {
        "left" => vec![Side::Left],
        "right" => vec![Side::Right],
        "both" => vec![Side::Left, Side::Right],
        other => return Err(bad(format!("side must be left, right or both, got {other:?}"))),
    };
    let p = raw.posture;
    for (key, v) in [("proximal_link_m", p.proximal_link_m), ("distal_link_m", p.distal_link_m)] {
        if !(v.is_finite() && v > 0.0 && v < 3.0) {
            return Err(bad(format!("posture.{key} must be a length in (0, 3) m, got {v}")));
        }
    }
    for (key, v) in [("proximal_angle_deg", p.proximal_angle_deg), ("middle_angle_deg", p.middle_angle_deg)] {
        if !v.is_finite() {
            return Err(bad(format!("posture.{key} must be finite, got {v}")));
        }
    }
    let mut maxima = Vec::with_capacity(raw.maximum.len());
    for (i, m) in raw.maximum.iter().enumerate() {
        if !(m.direction_deg.is_finite() && m.force_n.is_finite() && m.force_n > 0.0) {
            return Err(bad(format!(
                "maximum {}: direction_deg must be finite and force_n > 0, got {} deg, {} N",
                i + 1,
                m.direction_deg,
                m.force_n
            )));
        }
        let d = m.direction_deg.to_radians();
        maxima.push(MeasuredMaximum { force: m.force_n * Vec2::new(d.cos(), d.sin()) });
    }
    if maxima.len() < 3 {
        return Err(bad(format!("needs at least 3 [[maximum]] entries, got {}", maxima.len())));
    }
    Ok(CalibrationFile {
        limb,
        sides,
        posture: CalibrationPosture::from_angles(
            p.proximal_link_m,
            p.distal_link_m,
            p.proximal_angle_deg,
            p.middle_angle_deg,
        ),
        maxima,
    })
}

/// Fits the pair strengths of `prior` (the PCSA model of the same limb) to the maxima measured
/// at `posture`. `origin` names the file in errors.
pub fn fit(
    prior: &LimbPairs,
    posture: &CalibrationPosture,
    maxima: &[MeasuredMaximum],
    origin: &str,
) -> Result<Calibration, CalibrationError> {
    let bad = |what: String| CalibrationError::Invalid { path: origin.into(), what };
    let jit = Jacobian::from_links(posture.proximal_link, posture.distal_link)
        .inverse_transpose(1e-3)
        .ok_or_else(|| bad("the calibration posture is a straight (singular) limb".into()))?;
    let prior_s: Vec<f64> = prior.pairs.iter().flat_map(|p| [p.f_torque, p.e_torque]).collect();
    let s0 = DVector::from_vec(prior_s);
    let mut s = s0.clone();
    let mut assignment: Vec<(usize, f64)> = Vec::new();
    let mut rank = 0;
    let mut iterations = 0;
    for it in 1..=50 {
        iterations = it;
        let hex = hexagon(prior, &s, &jit).ok_or_else(|| {
            bad("the fitted strengths are not a hexagon around the origin (a strength ≤ 0): check the maxima".into())
        })?;
        let current: Vec<(usize, f64)> = maxima
            .iter()
            .map(|m| side_hit(&hex, m.force))
            .collect::<Option<_>>()
            .ok_or_else(|| bad("a measured direction does not meet the hexagon's boundary".into()))?;
        if current == assignment {
            break;
        }
        assignment = current;
        let mut a = DMatrix::zeros(maxima.len(), 6);
        let mut b = DVector::zeros(maxima.len());
        for (i, (m, &(k, sign))) in maxima.iter().zip(&assignment).enumerate() {
            let g = hex.generators[k];
            let normal = Vec2::new(g.y, -g.x).normalize() * sign;
            b[i] = normal.dot(&m.force);
            for j in 0..3 {
                if j == k {
                    continue;
                }
                let c = normal.dot(&hex.generators[j]);
                if c > 0.0 {
                    a[(i, 2 * j)] = c;
                } else {
                    a[(i, 2 * j + 1)] = -c;
                }
            }
        }
        // Minimum-norm change from the prior.
        let rhs = &b - &a * &s0;
        let svd = a.clone().svd(true, true);
        let largest = svd.singular_values.max();
        let eps = 1e-10 * largest.max(f64::MIN_POSITIVE);
        rank = svd.singular_values.iter().filter(|v| **v > eps).count();
        let delta = svd.solve(&rhs, eps).map_err(|e| bad(format!("least squares: {e}")))?;
        s = &s0 + delta;
        if s.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(bad(format!(
                "the fitted strengths are not all positive ({:?} N·m): the maxima are not a hexagon in this posture",
                s.as_slice()
            )));
        }
    }
    let hex = hexagon(prior, &s, &jit).ok_or_else(|| bad("fitted strengths are not a hexagon".into()))?;
    let mut sum = 0.0;
    for m in maxima {
        let radius = hex.boundary(m.force).map_or(f64::NAN, |b| b.point.norm());
        sum += (radius - m.force.norm()).powi(2);
    }
    Ok(Calibration {
        strengths: [(s[0], s[1]), (s[2], s[3]), (s[4], s[5])],
        rms_residual_n: (sum / maxima.len() as f64).sqrt(),
        rank: rank.min(5),
        iterations,
    })
}

fn hexagon(prior: &LimbPairs, s: &DVector<f64>, jit: &nalgebra::Matrix2<f64>) -> Option<Hexagon> {
    let mut pairs: [PairStrength; 3] = prior.pairs;
    for (k, p) in pairs.iter_mut().enumerate() {
        p.f_torque = *s.get(2 * k)?;
        p.e_torque = *s.get(2 * k + 1)?;
    }
    Hexagon::new(jit, pairs)
}

/// Which side (pair k, sign of its outward normal (g.y, −g.x)) the ray along `force` crosses.
fn side_hit(hex: &Hexagon, force: Vec2) -> Option<(usize, f64)> {
    let b = hex.boundary(force)?;
    let mut best: Option<(usize, f64, f64)> = None;
    for k in 0..3 {
        let p = &hex.pairs[k];
        let t = b.pair_torques[k];
        // The pair that is strictly inside its range is the one whose side this is; at a vertex
        // take the pair farthest from its ends.
        let width = p.f_torque + p.e_torque;
        let inside = ((t + p.e_torque).min(p.f_torque - t)) / width.max(f64::MIN_POSITIVE);
        let g = hex.generators[k];
        let sign = if Vec2::new(g.y, -g.x).dot(&b.point) >= 0.0 { 1.0 } else { -1.0 };
        if best.is_none_or(|(_, _, v)| inside > v) {
            best = Some((k, sign, inside));
        }
    }
    best.map(|(k, s, _)| (k, s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::hexagon::limb_pairs;
    use crate::muscle::params::MuscleTable;

    fn boundary_radius(pairs: &LimbPairs, posture: &CalibrationPosture, d: Vec2) -> f64 {
        let jit = Jacobian::from_links(posture.proximal_link, posture.distal_link).inverse_transpose(1e-3).unwrap();
        Hexagon::new(&jit, pairs.pairs).unwrap().boundary(d).unwrap().point.norm()
    }

    #[test]
    fn a_sampled_hexagon_is_recovered() {
        let table = MuscleTable::default();
        let posture = CalibrationPosture::from_angles(0.42, 0.40, 30.0, -60.0);
        for limb in LimbModel::ALL {
            let prior = limb_pairs(&table, limb).unwrap();
            // The "subject": the PCSA model with every muscle's strength changed differently.
            let truth = prior.with_strengths([
                (prior.pairs[0].f_torque * 1.3, prior.pairs[0].e_torque * 0.8),
                (prior.pairs[1].f_torque * 0.7, prior.pairs[1].e_torque * 1.1),
                (prior.pairs[2].f_torque * 1.2, prior.pairs[2].e_torque * 0.9),
            ]);
            // Dense enough that every side and every vertex region holds samples: with few
            // directions a vertex between two samples is not determined by them.
            let n = 36;
            let maxima: Vec<MeasuredMaximum> = (0..n)
                .map(|i| {
                    let a = std::f64::consts::TAU * (i as f64 + 0.3) / n as f64;
                    let d = Vec2::new(a.cos(), a.sin());
                    MeasuredMaximum { force: d * boundary_radius(&truth, &posture, d) }
                })
                .collect();
            let cal = fit(&prior, &posture, &maxima, "test").unwrap();
            assert_eq!(cal.rank, 5, "{limb:?}");
            assert!(cal.rms_residual_n < 1e-6, "{limb:?}: rms {}", cal.rms_residual_n);
            let fitted = prior.with_strengths(cal.strengths);

            // The same hexagon (as a set) in every direction, and the same side lengths.
            for i in 0..90 {
                let a = std::f64::consts::TAU * i as f64 / 90.0;
                let d = Vec2::new(a.cos(), a.sin());
                let (r1, r2) = (boundary_radius(&fitted, &posture, d), boundary_radius(&truth, &posture, d));
                assert!((r1 - r2).abs() < 1e-6 * r2, "{limb:?} at {i}: {r1} vs {r2}");
            }
            for k in 0..3 {
                let w = |p: &LimbPairs| p.pairs[k].f_torque + p.pairs[k].e_torque;
                assert!((w(&fitted) - w(&truth)).abs() < 1e-6 * w(&truth));
            }
        }
    }

    #[test]
    fn example_file_parses_and_fits() {
        let text = include_str!("../../docs/hexagon-calibration-thigh.toml");
        let file = parse(text, "example").unwrap();
        assert_eq!(file.limb, LimbModel::Thigh);
        assert_eq!(file.sides, vec![Side::Right]);
        let prior = limb_pairs(&MuscleTable::default(), file.limb).unwrap();
        let cal = fit(&prior, &file.posture, &file.maxima, "example").unwrap();
        assert!(cal.strengths.iter().all(|(f, e)| *f > 0.0 && *e > 0.0));
        assert!(cal.rms_residual_n.is_finite());
    }

    #[test]
    fn bad_files_are_errors() {
        let e = parse("limb = \"hand\"\n[posture]\nproximal_link_m=0.4\ndistal_link_m=0.4\nproximal_angle_deg=0\nmiddle_angle_deg=-30\n[[maximum]]\ndirection_deg=0\nforce_n=1\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml") && e.contains("limb"), "{e}");
        let e = parse("limb = \"thigh\"\n[posture]\nproximal_link_m=0.4\ndistal_link_m=0.4\nproximal_angle_deg=0\nmiddle_angle_deg=-30\n[[maximum]]\ndirection_deg=0\nforce_n=1\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("at least 3"), "{e}");
        assert!(parse("limb = 3", "x").is_err());
    }
}
