//! The channels of stage `activation`: `/muscles/activation/<model>` (one `MuscleFrame` per
//! frame, activation 0–1), `/muscles/excitation/<model>` (the same message: neural excitation
//! 0–1 by inverse activation dynamics, [`crate::muscle::excitation`]; `valid = false` where the
//! activation is invalid) and the `/muscles/activation_info` record (settings and clamp counts).

use prost::Message as _;

use super::channels::RecordChannel;
use super::muscle_channels::MuscleSetChannel;
use super::writer::ChannelSource;
use crate::muscle::MuscleActivations;
use crate::proto::v1 as pb;

/// The activation-info topic and the excitation topics' prefix (the model name follows).
pub use crate::topics::{ACTIVATION_INFO as ACTIVATION_INFO_TOPIC, EXCITATION_PREFIX};

/// The `/muscles/activation_info` record.
pub fn activation_info_record(a: &MuscleActivations) -> RecordChannel {
    let models = a
        .sets
        .iter()
        .map(|set| pb::ModelClamps {
            model: set.model.as_str().to_string(),
            muscles: a
                .clamped
                .iter()
                .filter(|c| c.model == set.model)
                .map(|c| pb::MuscleClamp {
                    key: c.muscle.key(),
                    name: c.muscle.name.clone(),
                    side: c.muscle.side.name().to_string(),
                    limb: c.muscle.limb.as_str().to_string(),
                    below: c.below as u64,
                    above: c.above as u64,
                    samples: set.time.len as u64,
                })
                .collect(),
        })
        .collect();
    let msg = pb::ActivationInfo { models };
    RecordChannel { topic: ACTIVATION_INFO_TOPIC, schema: "biomcap.v1.ActivationInfo", encoded: msg.encode_to_vec() }
}

/// Every activation channel of a run.
pub fn activation_channels<'a>(a: &'a MuscleActivations) -> Vec<Box<dyn ChannelSource + 'a>> {
    let mut v: Vec<Box<dyn ChannelSource + 'a>> = a
        .sets
        .iter()
        .map(|set| {
            let topic = crate::topics::activation(set.model.as_str());
            Box::new(MuscleSetChannel::new(set, topic, "1")) as Box<dyn ChannelSource + 'a>
        })
        .collect();
    for set in &a.excitations {
        let topic = format!("{EXCITATION_PREFIX}{}", set.model.as_str());
        v.push(Box::new(MuscleSetChannel::new(set, topic, "1")));
    }
    v.push(Box::new(activation_info_record(a)));
    v
}
