//! Derived series produced by the stages, kept apart from the raw [`crate::session::Session`] so
//! that a stage's output is only what it adds (no copies of raw channels per stage).

pub use crate::body::marker_model::SegmentFrames;
use crate::session::{PointSeries, TimeBase, Vec3};

/// Net loads at named joints over time (exerted by the proximal segment on the distal one, lab
/// frame, moment about the joint centre). Frame-major: joint `j` at frame `f` is at
/// `f * names.len() + j`.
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
    /// Segment poses (one entry per tracked segment), with the marker model that built them.
    pub segments: Option<Vec<SegmentFrames>>,
    /// Name of the marker model applied.
    pub marker_model: Option<String>,
    pub joint_loads: Option<JointLoadSeries>,
    pub gait_events: Option<crate::gait::events::GaitEvents>,
    pub estimated_grf: Option<crate::stages::grf_estimate::EstimatedGrf>,
}

impl Derived {
    /// Takes every product `other` has.
    pub fn absorb(&mut self, other: Derived) {
        let Derived { filtered_markers, joint_centres, segments, marker_model, joint_loads, gait_events, estimated_grf } = other;
        if filtered_markers.is_some() {
            self.filtered_markers = filtered_markers;
        }
        if joint_centres.is_some() {
            self.joint_centres = joint_centres;
        }
        if segments.is_some() {
            self.segments = segments;
        }
        if marker_model.is_some() {
            self.marker_model = marker_model;
        }
        if joint_loads.is_some() {
            self.joint_loads = joint_loads;
        }
        if gait_events.is_some() {
            self.gait_events = gait_events;
        }
        if estimated_grf.is_some() {
            self.estimated_grf = estimated_grf;
        }
    }
}
