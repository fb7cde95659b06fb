//! The derived channels of a run: [`DerivedChannels`] lays the stage products of a
//! [`Derived`] down as channels (beside [`super::channels::RawChannels`] for the session), and
//! [`load_derived`] reads them back into a [`Derived`], so that `validate` and `report` use the
//! products `process` computed instead of running stages again.
//!
//! What the file does not hold cannot come back: [`load_derived`] documents, per product, the
//! fields it rebuilds from what is stored and those it leaves empty or NaN.

use super::channels::{EmgEnvelopeChannel, ForcePlateChannel, JointLoadChannel, PointChannel, SegmentChannel};
use super::writer::ChannelSource;
use crate::pipeline::Derived;
use crate::topics;

/// Every derived channel of a [`Derived`], in writing order: filtered markers, joint centres,
/// segments, joint angles, joint loads (bottom-up, top-down), EMG envelopes and channel record,
/// gait events and phases, gait cycles, fatigue, estimated ground reactions, muscle forces, activations.
pub struct DerivedChannels<'a> {
    channels: Vec<Box<dyn ChannelSource + 'a>>,
}

impl<'a> DerivedChannels<'a> {
    pub fn new(d: &'a Derived) -> Self {
        let mut v: Vec<Box<dyn ChannelSource + 'a>> = Vec::new();
        if let Some(p) = &d.filtered_markers {
            v.push(Box::new(PointChannel { series: p, topic: topics::KINEMATICS_MARKERS.into() }));
        }
        if let Some(p) = &d.joint_centres {
            v.push(Box::new(PointChannel { series: p, topic: topics::KINEMATICS_JOINTS.into() }));
        }
        if let Some(s) = &d.segments {
            v.push(Box::new(SegmentChannel { segments: s }));
        }
        if let Some(a) = &d.joint_angles {
            v.push(Box::new(PointChannel { series: a, topic: topics::KINEMATICS_ANGLES.into() }));
        }
        if let Some(j) = &d.joint_loads {
            v.push(Box::new(JointLoadChannel { series: j }));
        }
        if let Some(j) = &d.joint_loads_top_down {
            v.push(Box::new(JointLoadChannel { series: j }));
        }
        if let Some(e) = &d.emg {
            v.push(Box::new(EmgEnvelopeChannel { envelopes: e }));
            v.push(Box::new(super::channels::emg_channels_record(e)));
        }
        if let Some(e) = &d.gait_events {
            v.push(Box::new(super::channels::GaitEventChannel { events: e }));
            v.push(Box::new(super::channels::GaitPhaseChannel {
                time: e.time,
                phases: crate::gait::split::phases(&e.contact),
                extra_metadata: phase_metadata(Some(e.directions.forward)),
            }));
        }
        if let Some(c) = &d.gait_cycles {
            v.push(Box::new(super::cycle_channels::CycleChannel { cycles: c }));
        }
        if let Some(f) = &d.fatigue {
            for set in &f.sets {
                v.push(Box::new(super::fatigue_channels::FatigueChannel::new(set)));
            }
        }
        if let Some(g) = &d.estimated_grf {
            for plate in &g.plates {
                let topic = topics::grf_estimated(&plate.name);
                v.push(Box::new(ForcePlateChannel { plate, block: 1, topic }));
            }
        }
        if let Some(m) = &d.muscle_forces {
            for c in super::muscle_channels::force_channels(m) {
                v.push(Box::new(c));
            }
        }
        if let Some(a) = &d.muscle_activations {
            v.extend(super::activation_channels::activation_channels(a));
        }
        Self { channels: v }
    }

    /// Moves the channels out (for a caller that puts other channels before them).
    pub fn into_boxes(self) -> Vec<Box<dyn ChannelSource + 'a>> {
        self.channels
    }
}

pub use super::derived_load::{DerivedFile, load_derived, load_derived_file, provenance_config};

/// `/gait/phase`'s metadata besides its time base: the events' walking direction `forward`
/// (unit, horizontal, lab frame) as `walking_forward` = "x y z" (shortest round-trip decimals),
/// so that a reader gets the stage's own directions rather than ones detected again from
/// `/kinematics/segments` (the events are made from the segments at
/// `grf_estimate.marker_cutoff_hz`).
fn phase_metadata(forward: Option<crate::session::Vec3>) -> std::collections::BTreeMap<String, String> {
    let mut m = std::collections::BTreeMap::new();
    if let Some(f) = forward.filter(|f| f.iter().all(|x| x.is_finite())) {
        m.insert("walking_forward".into(), format!("{} {} {}", f.x, f.y, f.z));
    }
    m
}
