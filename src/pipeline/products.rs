//! Derived series produced by the stages, kept apart from the raw [`crate::session::Session`] so
//! that a stage's output is only what it adds (no copies of raw channels per stage).

use nalgebra::Matrix3;

use crate::session::{PointSeries, TimeBase, Vec3};

/// Poses of named segments over time. Frame-major: segment `s` at frame `f` is at
/// `f * names.len() + s`.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentSeries {
    pub time: TimeBase,
    pub names: Vec<String>,
    /// Segment origin (m, lab frame): its proximal joint centre.
    pub origin: Vec<Vec3>,
    /// Columns are the segment's axes in the lab frame (`lab_from_segment`).
    pub rotation: Vec<Matrix3<f64>>,
    pub valid: Vec<bool>,
}

/// Net loads at named joints over time (exerted by the proximal segment on the distal one, lab
/// frame, moment about the joint centre). Frame-major like [`SegmentSeries`].
#[derive(Debug, Clone, PartialEq)]
pub struct JointLoadSeries {
    pub time: TimeBase,
    /// `bottom_up` (from measured plates) or `top_down` (from the free ends).
    pub solution: String,
    pub names: Vec<String>,
    /// Force (N).
    pub force: Vec<Vec3>,
    /// Moment (N·m) about the joint centre, lab frame.
    pub moment: Vec<Vec3>,
    /// Moment in the distal segment's frame: (flexion, abduction, rotation), N·m.
    pub moment_local: Vec<Vec3>,
    pub valid: Vec<bool>,
}

/// Everything the stages have produced so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Derived {
    /// Gap-filled, low-pass filtered markers (m).
    pub filtered_markers: Option<PointSeries>,
    /// Joint centres (m).
    pub joint_centres: Option<PointSeries>,
    pub segments: Option<SegmentSeries>,
    pub joint_loads: Option<JointLoadSeries>,
}

impl Derived {
    /// Takes every product `other` has.
    pub fn absorb(&mut self, other: Derived) {
        let Derived { filtered_markers, joint_centres, segments, joint_loads } = other;
        if filtered_markers.is_some() {
            self.filtered_markers = filtered_markers;
        }
        if joint_centres.is_some() {
            self.joint_centres = joint_centres;
        }
        if segments.is_some() {
            self.segments = segments;
        }
        if joint_loads.is_some() {
            self.joint_loads = joint_loads;
        }
    }
}
