//! The body model inverse dynamics and the kinematic GRF estimate share (METHODS.md §2–3): each
//! segment's inertia (2.3) from the body mass, the configured table and the segment's measured
//! length (median over the trial), and its differentiated motion from the kinematics stage's
//! segment frames.

use std::collections::BTreeMap;

use crate::body::marker_model::SegmentFrames;
use crate::body::segment_properties;
use crate::body::segments::{SegmentId, SegmentKind, SegmentTable, Sex};
use crate::dynamics::chain::BodyMotion;
use crate::dynamics::kinematics::{PointTrack, SegmentPoses};
use crate::dynamics::newton_euler::SegmentInertia;
use crate::dynamics::{JointId, PerJoint, PerSegment};
use crate::session::{Vec3, nan3};
use crate::signal::finite_median as median;
use crate::units::{Kilograms, Metres};

/// The body's inertias and motion built from the kinematics stage's segment frames (module doc).
pub struct BodyModel {
    pub inertia: PerSegment<SegmentInertia>,
    pub poses: PerSegment<Option<SegmentPoses>>,
    pub motion: BodyMotion,
}

/// The segment frame named for `id`, if tracked.
pub fn segment_by_id(segments: &[SegmentFrames], id: SegmentId) -> Option<&SegmentFrames> {
    segments.iter().find(|s| SegmentId::from_short_name(&s.name) == Some(id))
}

/// Inertias (2.3) and differentiated motion of every tracked segment. With `lump_untracked`, an
/// untracked segment above the pelvis (upper trunk, head, arm segments) moves with its proximal
/// neighbour (its centre of mass and proximal joint centre at the neighbour's centre of mass), so
/// a lower-body marker set still gives the load at the hips from the free ends, with the missing
/// segments' mass carried rigidly by their neighbour.
/// `segment_mass_kg` replaces the table's mass of a segment kind (by [`SegmentKind::from_key`]
/// name, each side), its inertia scaled with it.
pub fn body_model(
    mass: f64,
    segments: &[SegmentFrames],
    table: SegmentTable,
    segment_mass_kg: &BTreeMap<String, f64>,
    lump_untracked: bool,
) -> Result<BodyModel, String> {
    let first = segments.first().ok_or_else(|| "no segments".to_string())?;
    let time = first.time;
    let by_id = |id: SegmentId| segment_by_id(segments, id);

    let mut inertia_error = None;
    let inertia: PerSegment<SegmentInertia> = PerSegment::from_fn(|id| {
        let length = by_id(id).and_then(|s| median(s.lengths())).unwrap_or(0.3);
        match segment_properties(table, Sex::Male, id, Kilograms(mass), Metres(length)) {
            Ok(p) => SegmentInertia { mass: p.mass.0, inertia_diag: Vec3::new(p.inertia.x, p.inertia.y, p.inertia.z) },
            Err(e) => {
                inertia_error.get_or_insert_with(|| e.to_string());
                SegmentInertia { mass: 1.0, inertia_diag: Vec3::new(1.0, 1.0, 1.0) }
            }
        }
    });
    if let Some(e) = inertia_error {
        return Err(e);
    }
    let mut inertia = inertia;
    for (key, &m) in segment_mass_kg {
        let kind =
            SegmentKind::from_key(key).ok_or_else(|| format!("kinetics.segment_mass_kg: unknown segment {key:?}"))?;
        for id in SegmentId::ALL.iter().filter(|id| id.kind() == kind) {
            let table = inertia[*id];
            let k = m / table.mass;
            inertia[*id] = SegmentInertia { mass: m, inertia_diag: table.inertia_diag * k };
        }
    }
    let mut poses: PerSegment<Option<SegmentPoses>> = PerSegment::from_fn(|id| {
        let s = by_id(id)?;
        let length = median(s.lengths())?;
        let com_fraction = segment_properties(table, Sex::Male, id, Kilograms(mass), Metres(length))
            .ok()
            .map(|p| p.com_from_origin.0 / length)?;
        let com = (0..time.len)
            .map(|f| if s.valid[f] { s.proximal[f] + (s.distal[f] - s.proximal[f]) * com_fraction } else { nan3() })
            .collect();
        Some(SegmentPoses { com, rotation: s.rotation.clone(), valid: s.valid.clone() })
    });
    let mut joints: PerJoint<Option<PointTrack>> = PerJoint::from_fn(|j| {
        let s = by_id(j.distal())?;
        Some(PointTrack { position: s.proximal.clone(), valid: s.valid.clone() })
    });
    if lump_untracked
        && poses[SegmentId::UpperTrunk].is_none()
        && let Some((trunk, lumbar)) = trunk_between_pelvis_and_shoulders(segments, &poses, &joints, table, mass)
    {
        poses[SegmentId::UpperTrunk] = Some(trunk);
        joints[JointId::Lumbar] = Some(lumbar);
    }
    if lump_untracked {
        // Proximal neighbours first, so a chain of untracked segments ends on a tracked one.
        // SegmentId::ALL runs from the feet up: from the upper trunk on, every segment comes after
        // its proximal neighbour.
        let order = SegmentId::ALL.iter().copied().skip_while(|s| *s != SegmentId::UpperTrunk);
        for id in order {
            let Some(joint) = id.proximal_joint() else { continue };
            if poses[id].is_some() {
                continue;
            }
            if let Some(parent) = poses[joint.proximal()].clone() {
                joints[joint] = Some(PointTrack { position: parent.com.clone(), valid: parent.valid.clone() });
                poses[id] = Some(parent);
            }
        }
    }
    let motion = BodyMotion::from_poses(time.rate, &poses, joints).map_err(|e| e.to_string())?;
    Ok(BodyModel { inertia, poses, motion })
}

/// An untracked upper trunk placed between the tracked pelvis and both tracked shoulder joints
/// (a marker set with acromion or clavicle markers but no thorax frame, e.g. an OpenSim TRC set
/// with arm markers): its long axis runs from the mid-point of the shoulder centres (top, the
/// table's origin end) down to the pelvis's proximal point, its centre of mass at the table's
/// fraction of that length from the top, its rotation the pelvis's (the trunk's own roll is not
/// tracked). Without it the trunk (about 30 % of the body mass) would ride at the pelvis's centre
/// of mass and the whole-body centre of mass would follow the pelvis's sway alone. Returns the
/// trunk's poses and the lumbar joint track (the pelvis's proximal point); `None` when a part is
/// missing.
fn trunk_between_pelvis_and_shoulders(
    segments: &[SegmentFrames],
    poses: &PerSegment<Option<SegmentPoses>>,
    joints: &PerJoint<Option<PointTrack>>,
    table: SegmentTable,
    mass: f64,
) -> Option<(SegmentPoses, PointTrack)> {
    let pelvis = segment_by_id(segments, SegmentId::LowerTrunk)?;
    let pelvis_pose = poses[SegmentId::LowerTrunk].as_ref()?;
    let left = joints[JointId::Shoulder(crate::dynamics::Side::Left)].as_ref()?;
    let right = joints[JointId::Shoulder(crate::dynamics::Side::Right)].as_ref()?;
    let n = pelvis.proximal.len();
    let ok = |f: usize| {
        pelvis.valid.get(f).copied().unwrap_or(false)
            && left.valid.get(f).copied().unwrap_or(false)
            && right.valid.get(f).copied().unwrap_or(false)
    };
    let top = |f: usize| (left.position[f] + right.position[f]) * 0.5;
    let length = median((0..n).filter(|&f| ok(f)).map(|f| (top(f) - pelvis.proximal[f]).norm()).collect())?;
    let fraction = segment_properties(table, Sex::Male, SegmentId::UpperTrunk, Kilograms(mass), Metres(length))
        .ok()
        .map(|p| p.com_from_origin.0 / length)?;
    let valid: Vec<bool> = (0..n).map(ok).collect();
    let com =
        (0..n).map(|f| if valid[f] { top(f) + (pelvis.proximal[f] - top(f)) * fraction } else { nan3() }).collect();
    let trunk = SegmentPoses { com, rotation: pelvis_pose.rotation.clone(), valid: valid.clone() };
    Some((trunk, PointTrack { position: pelvis.proximal.clone(), valid }))
}
