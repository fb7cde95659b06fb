//! Geometric constructions that turn marker positions into joint centres and segment frames
//! (FORMATS.md §3.3; METHODS.md §2: "segment frames come from joint centres plus a third point").
//!
//! Every function is pure and works on one sample. Positions are in metres in the lab frame,
//! except where a regression is published in millimetres (Davis, Harrington): those functions
//! take and return millimetres, and say so. A construction that is undefined for the given
//! geometry (coincident points, collinear axes, an offset longer than the chord) returns `None`,
//! which the caller turns into an invalid sample: never a zero.

use nalgebra::{Matrix3, Rotation3, Unit};

use crate::session::Vec3;

/// Below this length (m) a direction is treated as undefined.
const MIN_LENGTH: f64 = 1e-9;

/// Unit vector along `v`, `None` when `v` is (near) zero or not finite.
pub fn unit(v: Vec3) -> Option<Vec3> {
    let n = v.norm();
    (n.is_finite() && n > MIN_LENGTH).then(|| v / n)
}

/// One of the three axes of a frame, with a sign: `x`, `-y`, `+z`, …
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SignedAxis {
    /// 0 = x, 1 = y, 2 = z.
    pub index: usize,
    /// `true` when the direction points along the positive axis.
    pub positive: bool,
}

impl SignedAxis {
    /// Parses `x`, `+y`, `-z` (case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        let s = s.trim();
        let (positive, rest) = match s.strip_prefix('-') {
            Some(r) => (false, r),
            None => (true, s.strip_prefix('+').unwrap_or(s)),
        };
        let index = match rest.to_ascii_lowercase().as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return None,
        };
        Some(Self { index, positive })
    }

    fn sign(self) -> f64 {
        if self.positive { 1.0 } else { -1.0 }
    }
}

/// A right-handed orthonormal frame from two directions (Gram–Schmidt).
///
/// `primary` becomes exactly the axis it names; `secondary` is made orthogonal to it and becomes
/// its axis; the third axis completes a right-handed frame. The columns of the result are the
/// frame's x, y and z axes in the lab frame. `None` when the axes name the same index or the
/// directions are (near) parallel.
pub fn frame_from_directions(primary: (SignedAxis, Vec3), secondary: (SignedAxis, Vec3)) -> Option<Matrix3<f64>> {
    let (pa, pv) = primary;
    let (sa, sv) = secondary;
    if pa.index == sa.index {
        return None;
    }
    let p = unit(pv)? * pa.sign();
    let s = unit(sv - p * sv.dot(&p))? * sa.sign();
    // Right-handed: e[i] × e[i+1] = e[i+2] (indices mod 3).
    let third = 3 - pa.index - sa.index;
    let mut axes = [Vec3::zeros(); 3];
    axes[pa.index] = p;
    axes[sa.index] = s;
    axes[third] = axes[(third + 1) % 3].cross(&axes[(third + 2) % 3]);
    Some(Matrix3::from_columns(&axes))
}

/// The Plug-in Gait chord function (FORMATS.md §3.3).
///
/// Given a proximal joint centre `j`, a wand marker `w` and a joint marker `k`, returns the point
/// `P` in the plane (j, w, k) with |P − k| = `delta` and (j − P) ⟂ (k − P), on the side of the
/// line k–j away from the wand (the side pyCGM's `findJointC` picks for a positive offset). A
/// negative `delta` puts the point on the wand's side at distance |delta|.
///
/// `P` lies on the circle with diameter k–j (Thales), at angle α from k→j with cos α = δ/|j − k|.
/// `None` when |delta| ≥ |j − k| or the three points are collinear.
pub fn chord(j: Vec3, w: Vec3, k: Vec3, delta: f64) -> Option<Vec3> {
    let jk = j - k;
    let d = jk.norm();
    let e = unit(jk)?;
    let toward_wand = unit((w - k) - e * (w - k).dot(&e))?;
    let (side, delta) = if delta >= 0.0 { (-1.0, delta) } else { (1.0, -delta) };
    if delta.is_nan() || delta >= d {
        return None;
    }
    let cos_a = delta / d;
    let sin_a = (1.0 - cos_a * cos_a).sqrt();
    Some(k + delta * (cos_a * e + side * sin_a * toward_wand))
}

/// `v` rotated by `angle` (rad, right-hand rule) about the direction `axis`; `None` when the
/// axis is undefined.
pub fn rotate_about(v: Vec3, axis: Vec3, angle: f64) -> Option<Vec3> {
    let a = Unit::new_normalize(unit(axis)?);
    Some(Rotation3::from_axis_angle(&a, angle) * v)
}

/// Which side of the body a construction is for.
pub use super::segments::Side;

impl Side {
    /// +1 for left, −1 for right: the sign of a lateral offset along an axis pointing left.
    pub fn left_sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// Inputs of the Davis et al. (1991) hip regression as Plug-in Gait uses it, in millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DavisInputs {
    /// Mean of the left and right leg lengths (mm).
    pub mean_leg_length: f64,
    /// Inter-ASIS distance (mm).
    pub inter_asis: f64,
    /// ASIS-to-trochanter distance of this side (mm).
    pub asis_trocanter: f64,
    /// Marker radius (mm).
    pub marker_radius: f64,
}

/// Plug-in Gait's θ (rad) in the Davis regression (Davis's paper used 28.4°).
pub const DAVIS_THETA: f64 = 0.5;
/// Plug-in Gait's β (rad) in the Davis regression (Davis's paper used 18°).
pub const DAVIS_BETA: f64 = 0.314;

/// Default ASIS-to-trochanter distance (mm) from the leg length (mm): Plug-in Gait's VSK
/// expression `0.1288·LegLength − 48.56` (FORMATS.md §3.2).
pub fn default_asis_trocanter(leg_length_mm: f64) -> f64 {
    0.1288 * leg_length_mm - 48.56
}

/// Hip joint centre in the Plug-in Gait pelvis frame (x forward, y left, z up; origin mid-ASIS),
/// in millimetres: Davis et al. 1991 with PiG's constants (FORMATS.md §3.3).
pub fn davis_hip(inputs: &DavisInputs, side: Side) -> Vec3 {
    let c = 0.115 * inputs.mean_leg_length - 15.3;
    let aa = inputs.inter_asis / 2.0;
    let (st, ct) = DAVIS_THETA.sin_cos();
    let (sb, cb) = DAVIS_BETA.sin_cos();
    let back = -inputs.asis_trocanter - inputs.marker_radius;
    let x = back * cb + c * ct * sb;
    // Lateral: aa − C·sinθ from the midline, toward the side's ASIS.
    let y = side.left_sign() * (aa - c * st);
    let z = back * sb - c * ct * cb;
    Vec3::new(x, y, z)
}

/// Inputs of the Harrington et al. (2007) hip regression, in millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarringtonInputs {
    /// Pelvis width: inter-ASIS distance (mm).
    pub pelvis_width: f64,
    /// Pelvis depth: mid-ASIS to mid-PSIS distance (mm).
    pub pelvis_depth: f64,
    /// Leg length (mm); `None` selects the published PW-only equations for y and z.
    pub leg_length: Option<f64>,
}

/// Hip joint centre in the Plug-in Gait pelvis frame (x forward, y left, z up; origin mid-ASIS),
/// in millimetres, from Harrington et al. 2007 (FORMATS.md §3.3). The paper's ISB frame (x
/// anterior, y superior, z right) maps to this one as x → x, y → z, z → −y.
pub fn harrington_hip(inputs: &HarringtonInputs, side: Side) -> Vec3 {
    let pw = inputs.pelvis_width;
    let pd = inputs.pelvis_depth;
    let x = -0.24 * pd - 9.9;
    let (superior, lateral) = match inputs.leg_length {
        Some(ll) => (-0.16 * pw - 0.04 * ll - 7.1, 0.28 * pd + 0.16 * pw + 7.9),
        None => (-0.30 * pw - 10.9, 0.33 * pw + 7.3),
    };
    Vec3::new(x, side.left_sign() * lateral, superior)
}

/// Hip joint centre of a model whose hip is a point fixed in the pelvis and scaled with it, as
/// in OpenSim's musculoskeletal models (Gait2354: the hip joint's `location` in the pelvis body,
/// scaled with the pelvis from marker distances). Offsets from mid-ASIS, as fractions of the
/// pelvis depth PD (posterior) and width PW (lateral, inferior).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledHipRatios {
    /// Posterior offset / PD.
    pub posterior: f64,
    /// Lateral offset / PW.
    pub lateral: f64,
    /// Inferior offset / PW.
    pub inferior: f64,
}

/// Hip joint centre in the Plug-in Gait pelvis frame (x forward, y left, z up; origin mid-ASIS)
/// from [`ScaledHipRatios`]; `pelvis_width` and `pelvis_depth` in any length unit, the result in
/// the same unit.
pub fn scaled_hip(ratios: &ScaledHipRatios, pelvis_width: f64, pelvis_depth: f64, side: Side) -> Vec3 {
    Vec3::new(
        -ratios.posterior * pelvis_depth,
        side.left_sign() * ratios.lateral * pelvis_width,
        -ratios.inferior * pelvis_width,
    )
}

/// Technical frame of a marker cluster: origin `a`, x along a→b, y in the plane (a, b, c)
/// toward c. Used to carry a point calibrated in a static trial into a movement trial.
pub fn cluster_frame(a: Vec3, b: Vec3, c: Vec3) -> Option<Matrix3<f64>> {
    let x = SignedAxis { index: 0, positive: true };
    let y = SignedAxis { index: 1, positive: true };
    frame_from_directions((x, b - a), (y, c - a))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chord_right_angle_geometry() {
        // J on the +y axis 0.4 m above K, wand off to +x: P must sit at −x side.
        let k = Vec3::new(0.1, 0.2, 0.3);
        let j = k + Vec3::new(0.0, 0.4, 0.0);
        let w = k + Vec3::new(0.1, 0.2, 0.0);
        let delta = 0.06;
        let p = chord(j, w, k, delta).unwrap();
        assert!(((p - k).norm() - delta).abs() < 1e-12);
        assert!((j - p).dot(&(k - p)).abs() < 1e-12);
        // In the plane of (J, W, K): z unchanged.
        assert!((p.z - k.z).abs() < 1e-12);
        // Away from the wand.
        assert!(p.x < k.x);
        // Closed form: cos α = δ/d, P = K + δ(cos α ê − sin α f̂).
        let (c, s) = (delta / 0.4, (1.0 - (delta / 0.4f64).powi(2)).sqrt());
        let expect = k + delta * Vec3::new(-s, c, 0.0);
        assert!((p - expect).norm() < 1e-12);
        // Negative delta: the wand's side.
        let q = chord(j, w, k, -delta).unwrap();
        assert!(q.x > k.x && ((q - k).norm() - delta).abs() < 1e-12);
    }

    #[test]
    fn chord_matches_pycgm_doc_example() {
        // pyCGM `findJointC` docstring example (mm): a = wand, b = proximal JC, c = marker.
        let a = Vec3::new(468.14, 325.09, 673.12);
        let b = Vec3::new(355.90, 365.38, 940.69);
        let c = Vec3::new(452.35, 329.06, 524.77);
        let p = chord(b, a, c, 59.5).unwrap();
        let expect = Vec3::new(396.25, 347.92, 518.63);
        assert!((p - expect).norm() < 0.01, "{p:?}");
    }

    #[test]
    fn chord_undefined_cases() {
        let k = Vec3::zeros();
        let j = Vec3::new(0.0, 0.1, 0.0);
        assert!(chord(j, Vec3::new(1.0, 0.0, 0.0), k, 0.2).is_none());
        assert!(chord(j, Vec3::new(0.0, 0.5, 0.0), k, 0.01).is_none());
        assert!(chord(j, Vec3::new(f64::NAN, 0.0, 0.0), k, 0.01).is_none());
    }

    #[test]
    fn davis_hand_computed() {
        // Leg 800 mm, inter-ASIS 200 mm, ASIS–troc 54.48 mm, radius 7 mm.
        let i = DavisInputs { mean_leg_length: 800.0, inter_asis: 200.0, asis_trocanter: 54.48, marker_radius: 7.0 };
        // C = 0.115·800 − 15.3 = 76.7
        // cos 0.314 = 0.951105, sin 0.314 = 0.308866, cos 0.5 = 0.877583, sin 0.5 = 0.479426
        // X = −61.48·0.951105 + 76.7·0.877583·0.308866 = −58.4739 + 20.7897 = −37.6842
        // Y(left) = 100 − 76.7·0.479426 = 100 − 36.7720 = 63.2280
        // Z = −61.48·0.308866 − 76.7·0.877583·0.951105 = −18.9891 − 64.0194 = −83.0085
        let l = davis_hip(&i, Side::Left);
        let r = davis_hip(&i, Side::Right);
        let c = 76.7f64;
        let x = -61.48 * 0.314f64.cos() + c * 0.5f64.cos() * 0.314f64.sin();
        let z = -61.48 * 0.314f64.sin() - c * 0.5f64.cos() * 0.314f64.cos();
        assert!((l.x - x).abs() < 1e-12 && (l.z - z).abs() < 1e-12);
        assert!((l.x - -37.6842).abs() < 2e-4, "{l:?}");
        assert!((l.y - 63.2280).abs() < 2e-4);
        assert!((l.z - -83.0085).abs() < 2e-4);
        assert_eq!(r.x, l.x);
        assert_eq!(r.y, -l.y);
        assert_eq!(r.z, l.z);
        assert!((default_asis_trocanter(860.0) - 62.208).abs() < 1e-9);
    }

    #[test]
    fn harrington_reference() {
        // PW 250, PD 150, LL 900 (mm):
        // x = −0.24·150 − 9.9 = −45.9; sup = −40 − 36 − 7.1 = −83.1; lat = 42 + 40 + 7.9 = 89.9
        let i = HarringtonInputs { pelvis_width: 250.0, pelvis_depth: 150.0, leg_length: Some(900.0) };
        let r = harrington_hip(&i, Side::Right);
        assert!((r - Vec3::new(-45.9, -89.9, -83.1)).norm() < 1e-9, "{r:?}");
        let l = harrington_hip(&i, Side::Left);
        assert!((l - Vec3::new(-45.9, 89.9, -83.1)).norm() < 1e-9);
        // PW-only: sup = −75 − 10.9 = −85.9; lat = 82.5 + 7.3 = 89.8
        let i = HarringtonInputs { leg_length: None, ..i };
        let l = harrington_hip(&i, Side::Left);
        assert!((l - Vec3::new(-45.9, 89.8, -85.9)).norm() < 1e-9);
    }

    #[test]
    fn scaled_hip_hand_computed() {
        // PW 0.26 m, PD 0.20 m; ratios 0.5 / 0.3 / 0.4 → (−0.10, ±0.078, −0.104).
        let k = ScaledHipRatios { posterior: 0.5, lateral: 0.3, inferior: 0.4 };
        let l = scaled_hip(&k, 0.26, 0.20, Side::Left);
        assert!((l - Vec3::new(-0.10, 0.078, -0.104)).norm() < 1e-12, "{l:?}");
        let r = scaled_hip(&k, 0.26, 0.20, Side::Right);
        assert!((r - Vec3::new(-0.10, -0.078, -0.104)).norm() < 1e-12, "{r:?}");
    }

    #[test]
    fn frames_are_right_handed_and_orthonormal() {
        let y = SignedAxis::parse("y").unwrap();
        let mx = SignedAxis::parse("-x").unwrap();
        let r = frame_from_directions((y, Vec3::new(0.0, 2.0, 0.1)), (mx, Vec3::new(1.0, 0.3, 0.0))).unwrap();
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        assert!(r.column(0).x < 0.0);
        assert!(frame_from_directions((y, Vec3::y()), (mx, Vec3::y() * 3.0)).is_none());
        assert!(frame_from_directions((y, Vec3::y()), (y, Vec3::x())).is_none());
        assert!(SignedAxis::parse("w").is_none());
    }

    #[test]
    fn rotation_about_axis() {
        let v = rotate_about(Vec3::x(), Vec3::z() * 5.0, std::f64::consts::FRAC_PI_2).unwrap();
        assert!((v - Vec3::y()).norm() < 1e-12);
        assert!(rotate_about(Vec3::x(), Vec3::zeros(), 1.0).is_none());
    }
}
