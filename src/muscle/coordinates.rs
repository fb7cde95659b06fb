//! The coordinates of OpenSim's Rajagopal 2016 model (and arm26) from our segment frames, the
//! posture the musculotendon surrogates of [`crate::muscle::geometry`] are fitted over
//! (issue 14). A separate, model-specific set: the joint-angle channels `process` writes are
//! untouched.
//!
//! Why not our joint angles: our pelvis *segment* has its long axis from the mid hip centre to
//! the pelvis centre (or the lower thorax), which leans back by 25–30° from the model's pelvis
//! frame; our hip flexion therefore read ~30° below OpenSim's inverse kinematics. The model's
//! bodies are placed by landmarks instead:
//!
//! - **pelvis**: x anterior, y up, z right, the ASIS and PSIS in its x–z plane (the ISB pelvis of
//!   [`crate::body::pelvis`], [`PELVIS_ASIS_PSIS_TILT_RAD`] = 0). We build the frame from the ASIS
//!   and PSIS (or a sacral marker) of the conditioned markers, named as any lab names them
//!   ([`crate::body::landmark_names`]). Why no tilt: the generic model's markers put the PSIS→ASIS
//!   line 5.87° below its x axis ([`GENERIC_MARKERS_ASIS_PSIS_TILT_RAD`]), but those are one
//!   modeller's skin-marker placement, not bone: on the Rajagopal walk, turning our frame by it
//!   tilted our pelvis 4.4° away from OpenSim's inverse kinematics of the same markers and lowered
//!   our hip flexion by 8.6° (right) / 11.5° (left) against OpenSim's; without it the pelvis sits
//!   within 1.5° and the hip flexion within 2.7° / 5.6° (the rest is the femur: test
//!   `internal::activation::`), and the subject's scaled model itself (OpenSim's marker placer
//!   on its static trial) has the line 0.6° from its x axis;
//! - **femur**: y from the knee centre (mid epicondyles) to the hip centre (in the model the
//!   epicondyle markers sit at x = 0 below the hip centre), its axial rotation from the knee's
//!   hinge axis ([`model_femur`]: the shank's malleolar axis turned by the trial's tibial torsion),
//!   not from the lateral knee marker of our thigh segment;
//! - **tibia**: our shank segment (model: KJC→mid malleoli within 0.2° of the tibia's y).
//!
//! Joints, as the model defines them (right side; the left mirrors):
//! - `hip_flexion`, `hip_adduction`, `hip_rotation`: femur in pelvis, body-fixed Z–X–Y
//!   ([`crate::body::joint_angles::cardan_zxy`]); on the left the adduction and rotation axes are
//!   −x and −y, so their signs flip;
//! - `knee_angle` (flexion +): the rotation of the tibia in the femur about the walker knee's
//!   axis [`KNEE_AXIS_IN_FEMUR`] (the twist of the relative rotation about it; the model couples
//!   small ab/adduction and rotation to it, which the twist leaves out);
//! - `ankle_angle` (dorsiflexion +): our ankle flexion minus the ankle's neutral (foot-flat
//!   calibration, [`crate::muscle::musculotendon::ankle_neutral_from_foot_flat`]);
//! - arm26 `r_shoulder_elev`, `r_elbow_flex`: our shoulder and elbow flexion (not checked
//!   against OpenSim: no arm inverse kinematics in the data).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::body::joint_angles::{cardan_zxy, relative};
use crate::body::marker_model::SegmentFrames;
use crate::body::pelvis::asis_psis_pelvis;
use crate::body::segments::Side;
use crate::muscle::musculotendon::coordinate_from_flexion;
use crate::muscle::params::Joint;
use crate::session::{PointSeries, TimeBase};
use crate::signal::{FilterError, resample_linear};

/// Angle (rad) of the PSIS→ASIS line below the model pelvis's x axis that [`model_pelvis`] uses:
/// 0, the ASIS and PSIS in the pelvis's x–z plane (module doc: why not
/// [`GENERIC_MARKERS_ASIS_PSIS_TILT_RAD`]).
pub const PELVIS_ASIS_PSIS_TILT_RAD: f64 = 0.0;

/// The same angle as the generic Rajagopal 2016 model's markers give it: RASI (0.00953, 0.01808)
/// and RPSI (−0.155, 0.035) m in pelvis x, y, atan(0.01692 / 0.16453) = 5.87° (used before
/// issue 14's coordinate check; kept to measure against).
#[cfg_attr(not(test), allow(dead_code))] // only the measurement tests use it
pub const GENERIC_MARKERS_ASIS_PSIS_TILT_RAD: f64 = 0.102_49;

/// The walker knee's flexion axis in the right femur frame: the joint frame's x axis, frame
/// orientation body-fixed XYZ (−1.64157, 1.44618, 1.5708) rad; knee flexion turns the tibia
/// about it by `knee_angle_r`.
pub const KNEE_AXIS_IN_FEMUR: [f64; 3] = [0.0, -0.070_711, -0.997_497];

/// Model coordinates per frame (rad, model conventions), NaN where unknown.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelCoordinates {
    pub time: TimeBase,
    /// Model names with side suffix (`hip_flexion_r`, `knee_angle_l`, `r_elbow_flex`, …).
    pub names: Vec<String>,
    /// One series per name.
    pub values: Vec<Vec<f64>>,
    /// What was found and what was missing (stage notes).
    pub notes: Vec<String>,
}

impl ModelCoordinates {
    /// The coordinate `name` on `time` (resampled linearly when the time bases differ).
    pub fn on(&self, name: &str, time: TimeBase) -> Result<Option<Vec<f64>>, FilterError> {
        let Some(k) = self.names.iter().position(|n| n == name) else { return Ok(None) };
        let x = &self.values[k];
        let same = self.time.len == time.len
            && (self.time.rate.0 - time.rate.0).abs() < 1e-9 * time.rate.0
            && (self.time.start.0 - time.start.0).abs() < 1e-9;
        if same { Ok(Some(x.clone())) } else { resample_linear(x, self.time, time).map(Some) }
    }

    fn push(&mut self, name: String, values: Vec<f64>) {
        self.names.push(name);
        self.values.push(values);
    }
}

/// The model-side name of a table coordinate for `side` (`hip_flexion_r` → `hip_flexion_l`).
pub fn sided(model_coordinate: &str, side: Side) -> String {
    match (model_coordinate.strip_suffix("_r"), side) {
        (Some(base), Side::Left) => format!("{base}_l"),
        _ => model_coordinate.to_string(),
    }
}

/// Lab-from-pelvis rotation per marker frame, the model's pelvis placed on the ASIS and PSIS
/// (or sacrum) markers of `markers`; `None` when the markers lack either ASIS or both the PSIS
/// and a sacral marker. Returns the frames and the marker names used.
#[cfg_attr(not(test), allow(dead_code))] // the stages call model_coordinates_tilted
pub fn model_pelvis(markers: &PointSeries) -> Option<(Vec<Option<Matrix3<f64>>>, String)> {
    model_pelvis_tilted(markers, PELVIS_ASIS_PSIS_TILT_RAD)
}

/// [`model_pelvis`] with the PSIS→ASIS line `tilt` (rad) below the pelvis x axis instead of
/// [`PELVIS_ASIS_PSIS_TILT_RAD`] (to measure what the constant does).
pub fn model_pelvis_tilted(markers: &PointSeries, tilt: f64) -> Option<(Vec<Option<Matrix3<f64>>>, String)> {
    let pelvis = asis_psis_pelvis(markers)?;
    let tilt = Rotation3::from_axis_angle(&Vector3::z_axis(), tilt);
    let frames = pelvis.rotation.into_iter().map(|r| r.map(|r| r * tilt.matrix())).collect();
    Some((frames, pelvis.markers.join(", ")))
}

/// The angle (rad) of `rotation` about the unit `axis` (swing–twist decomposition: the twist).
pub fn twist_about(rotation: &Matrix3<f64>, axis: &Vector3<f64>) -> f64 {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rotation));
    let (w, v) = (q.w, q.imag());
    let (w, p) = if w < 0.0 { (-w, -v.dot(axis)) } else { (w, v.dot(axis)) };
    2.0 * p.atan2(w)
}

/// Lab-from-femur rotation per frame (`None` where unknown), the torsion angle (rad) turning the
/// shank's z onto the hinge axis, and the number of frames it was measured on.
pub type FemurFrames = (Vec<Option<Matrix3<f64>>>, f64, usize);

/// Knee flexion (deg) above which the hip–knee–ankle plane defines the knee's hinge axis well
/// enough to calibrate the femur's axial rotation on ([`model_femur`]).
pub const HINGE_CALIBRATION_MIN_FLEXION_DEG: f64 = 20.0;

/// The model's femur per frame (lab from femur) and the calibration behind it, or `None` when no
/// frame flexes the knee enough (the thigh segment is used then).
///
/// Why not our thigh segment: its axial rotation rests on one lateral knee marker, and a marker
/// that moves on the skin or was placed off the epicondyle turns the femur about its long axis
/// (Rajagopal walk, left: the walk's `L.Knee` sits 41 mm from where the static trial's thigh
/// cluster puts it, and the left hip rotation reached 70° against OpenSim's −3…8°). The model's
/// knee is a hinge (walker knee: one coordinate), so, as OpenSim's inverse kinematics does with
/// the shank markers, the femur's axial rotation follows the knee's flexion axis:
/// - y: from the knee centre to the hip centre (the thigh segment's long axis);
/// - z: the shank's z axis (malleoli) made ⟂ y and turned about y by a constant angle, the median
///   over the frames flexed beyond [`HINGE_CALIBRATION_MIN_FLEXION_DEG`] of the angle from it to
///   the normal of the hip–knee–ankle plane (the hinge axis, pointing right): the tibial torsion
///   between the malleolar and the knee axis, measured on the trial itself;
/// - x = y × z.
pub fn model_femur(thigh: &SegmentFrames, shank: &SegmentFrames) -> Option<FemurFrames> {
    let n = thigh.valid.len().min(shank.valid.len());
    // Per frame: femur y, the shank's z made ⟂ y (oriented like the thigh's z), and the hinge normal.
    let mut axes: Vec<Option<(Vector3<f64>, Vector3<f64>)>> = Vec::with_capacity(n);
    let mut offsets = Vec::new();
    let min_sin = HINGE_CALIBRATION_MIN_FLEXION_DEG.to_radians().sin();
    for f in 0..n {
        let (Some(t), Some(k)) = (valid_rotation(thigh, f), valid_rotation(shank, f)) else {
            axes.push(None);
            continue;
        };
        let (hip, knee, ankle) = (thigh.proximal[f], thigh.distal[f], shank.distal[f]);
        let (Some(y), Some(down)) = ((hip - knee).try_normalize(1e-9), (ankle - knee).try_normalize(1e-9)) else {
            axes.push(None);
            continue;
        };
        let right = t.column(2).into_owned();
        let mut zs = k.column(2).into_owned();
        zs -= y * y.dot(&zs);
        let Some(mut zs) = zs.try_normalize(1e-9) else {
            axes.push(None);
            continue;
        };
        if zs.dot(&right) < 0.0 {
            zs = -zs;
        }
        let normal = y.cross(&down);
        if normal.norm() > min_sin {
            let mut h = normal.normalize();
            if h.dot(&right) < 0.0 {
                h = -h;
            }
            h -= y * y.dot(&h);
            if let Some(h) = h.try_normalize(1e-9) {
                offsets.push(y.dot(&zs.cross(&h)).atan2(zs.dot(&h)));
            }
        }
        axes.push(Some((y, zs)));
    }
    let used = offsets.len();
    let offset = crate::signal::finite_median(offsets)?;
    let (c, s) = (offset.cos(), offset.sin());
    let frames = axes
        .into_iter()
        .map(|a| {
            let (y, zs) = a?;
            let z = zs * c + y.cross(&zs) * s;
            Some(Matrix3::from_columns(&[y.cross(&z), y, z]))
        })
        .collect();
    Some((frames, offset, used))
}

fn segment<'a>(segments: &'a [SegmentFrames], name: &str) -> Option<&'a SegmentFrames> {
    segments.iter().find(|s| s.name == name)
}

fn valid_rotation(s: &SegmentFrames, f: usize) -> Option<&Matrix3<f64>> {
    let r = s.rotation.get(f)?;
    if *s.valid.get(f)? && r.iter().all(|x| x.is_finite()) { Some(r) } else { None }
}

/// The Rajagopal 2016 leg coordinates (both sides) and the arm26 ones (right arm, from our joint
/// angles) on the segments' time base. `markers` are the conditioned markers the segments were
/// built from (for the pelvis); `angles` our joint angles (ankle, shoulder, elbow);
/// `ankle_neutral` [left, right] (rad). Coordinates that cannot be computed are left out, with a
/// note saying why.
pub fn model_coordinates(
    segments: &[SegmentFrames],
    markers: Option<&PointSeries>,
    angles: &PointSeries,
    ankle_neutral: [f64; 2],
) -> ModelCoordinates {
    model_coordinates_tilted(segments, markers, angles, ankle_neutral, PELVIS_ASIS_PSIS_TILT_RAD)
}

/// [`model_coordinates`] with the pelvis placed by [`model_pelvis_tilted`] (`pelvis_tilt`, rad).
pub fn model_coordinates_tilted(
    segments: &[SegmentFrames],
    markers: Option<&PointSeries>,
    angles: &PointSeries,
    ankle_neutral: [f64; 2],
    pelvis_tilt: f64,
) -> ModelCoordinates {
    let time = segments.first().map_or(angles.time, |s| s.time);
    let n = time.len;
    let mut out = ModelCoordinates { time, names: Vec::new(), values: Vec::new(), notes: Vec::new() };
    let pelvis = markers.filter(|m| m.time.len == n).and_then(|m| model_pelvis_tilted(m, pelvis_tilt));
    match &pelvis {
        Some((_, used)) => out.notes.push(format!(
            "model coordinates (Rajagopal 2016): pelvis from markers {used} turned {:.2}° (ASIS–PSIS line below the pelvis x axis); femur on the thigh axis turned to the knee hinge (below), tibia = shank segment; knee about the walker knee axis",
            pelvis_tilt.to_degrees()
        )),
        None => out.notes.push(
            "model coordinates (Rajagopal 2016): no ASIS and PSIS/sacrum markers on the segments' time base: hip coordinates unknown (invalid)".into(),
        ),
    }
    for side in Side::BOTH {
        let s = if side == Side::Left { "l" } else { "r" };
        let mirror = if side == Side::Left { -1.0 } else { 1.0 };
        let thigh = segment(segments, &format!("thigh_{s}"));
        let shank = segment(segments, &format!("shank_{s}"));
        // The femur on the knee's hinge axis where the trial flexes the knee; else the thigh.
        let femur: Vec<Option<Matrix3<f64>>> = match (thigh, shank) {
            (Some(t), Some(k)) => match model_femur(t, k) {
                Some((frames, offset, used)) => {
                    out.notes.push(format!(
                        "model coordinates: femur_{s} axial rotation from the knee's hinge axis: shank z turned {:.1}° (median over {used} frames flexed > {:.0}°)",
                        offset.to_degrees(),
                        HINGE_CALIBRATION_MIN_FLEXION_DEG
                    ));
                    frames
                }
                None => {
                    out.notes.push(format!(
                        "model coordinates: femur_{s}: no frame flexes the knee > {:.0}°: thigh segment frame",
                        HINGE_CALIBRATION_MIN_FLEXION_DEG
                    ));
                    (0..n).map(|f| valid_rotation(t, f).copied()).collect()
                }
            },
            (Some(t), None) => (0..n).map(|f| valid_rotation(t, f).copied()).collect(),
            _ => Vec::new(),
        };
        if let (Some((frames, _)), Some(_)) = (&pelvis, thigh) {
            let mut hip = [vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]];
            #[allow(clippy::needless_range_loop)] // the index runs over several per-frame arrays
            for f in 0..n {
                let (Some(Some(p)), Some(Some(t))) = (frames.get(f), femur.get(f)) else { continue };
                if let Some((a, b, c)) = cardan_zxy(&relative(p, t)) {
                    hip[0][f] = a;
                    hip[1][f] = mirror * b;
                    hip[2][f] = mirror * c;
                }
            }
            let [flex, add, rot] = hip;
            out.push(format!("hip_flexion_{s}"), flex);
            out.push(format!("hip_adduction_{s}"), add);
            out.push(format!("hip_rotation_{s}"), rot);
        }
        if let (Some(_), Some(shank)) = (thigh, shank) {
            // Mirrored axis on the left: flexion turns both tibias the same way about −z.
            let [x, y, z] = KNEE_AXIS_IN_FEMUR;
            let axis = Vector3::new(mirror * x, mirror * y, z).normalize();
            let knee = (0..n)
                .map(|f| match (femur.get(f).copied().flatten(), valid_rotation(shank, f)) {
                    (Some(t), Some(k)) => twist_about(&relative(&t, k), &axis),
                    _ => f64::NAN,
                })
                .collect();
            out.push(format!("knee_angle_{s}"), knee);
        }
        let neutral = ankle_neutral[usize::from(side == Side::Right)];
        if let Some(ankle) = angle_component(angles, &format!("ankle_{s}"), 0, time) {
            out.push(
                format!("ankle_angle_{s}"),
                ankle.into_iter().map(|v| coordinate_from_flexion(Joint::Ankle, v, neutral)).collect(),
            );
        }
    }
    for (joint, name) in [("shoulder_r", "r_shoulder_elev"), ("elbow_r", "r_elbow_flex")] {
        if let Some(v) = angle_component(angles, joint, 0, time) {
            out.push(name.into(), v);
        }
    }
    out
}

/// Component `component` of joint angle `name` on `time` (only when the time bases agree: the
/// joint angles are computed on the segments' time base), NaN where invalid.
fn angle_component(angles: &PointSeries, name: &str, component: usize, time: TimeBase) -> Option<Vec<f64>> {
    let k = angles.index_of(name)?;
    if angles.time.len != time.len {
        return None;
    }
    Some((0..time.len).map(|f| angles.get(f, k).map_or(f64::NAN, |v| v[component])).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{PointKind, Vec3};
    use crate::units::{Hz, Seconds};

    fn rot(axis: Vector3<f64>, angle: f64) -> Matrix3<f64> {
        *Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle).matrix()
    }

    #[test]
    fn twist_recovers_the_angle_about_its_axis_despite_a_small_swing() {
        let a = Vector3::new(0.0, -0.07, -0.99).normalize();
        let r = rot(a, 1.1) * rot(Vector3::x(), 0.02);
        assert!((twist_about(&r, &a) - 1.1).abs() < 2e-3, "{}", twist_about(&r, &a));
        assert!((twist_about(&rot(a, -0.4), &a) + 0.4).abs() < 1e-12);
    }

    #[test]
    fn the_model_pelvis_sits_on_the_asis_psis_plane_turned_by_the_tilt() {
        // Pelvis tilted forward 10° about the lab z (x forward, y up, z right): ASIS and PSIS of
        // a pelvis whose ASIS–PSIS line is level in its own frame.
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), 2);
        let names: Vec<String> = ["LASI", "RASI", "LPSI", "RPSI"].iter().map(|s| s.to_string()).collect();
        let mut m = PointSeries::new_invalid(PointKind::Markers, time, names, "m");
        let tilt = rot(Vector3::z(), -0.1745);
        let local = [
            Vec3::new(0.0, 0.0, -0.12),
            Vec3::new(0.0, 0.0, 0.12),
            Vec3::new(-0.16, 0.0, -0.04),
            Vec3::new(-0.16, 0.0, 0.04),
        ];
        for f in 0..2 {
            for (k, p) in local.iter().enumerate() {
                m.values[f * 4 + k] = tilt * p;
                m.valid[f * 4 + k] = true;
            }
        }
        let (frames, used) = model_pelvis(&m).unwrap();
        assert_eq!(used, "LASI, RASI, LPSI, RPSI");
        let expect = tilt * rot(Vector3::z(), PELVIS_ASIS_PSIS_TILT_RAD);
        assert!((frames[0].unwrap() - expect).norm() < 1e-12);
        let (turned, _) = model_pelvis_tilted(&m, GENERIC_MARKERS_ASIS_PSIS_TILT_RAD).unwrap();
        let expect = tilt * rot(Vector3::z(), GENERIC_MARKERS_ASIS_PSIS_TILT_RAD);
        assert!((turned[0].unwrap() - expect).norm() < 1e-12);
        m.valid[4] = false;
        assert!(frames[0].is_some() && model_pelvis(&m).unwrap().0[1].is_none());
    }
}
