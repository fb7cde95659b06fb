//! `/muscles/force/<model>` (stage `muscles`): one `MuscleFrame` per frame with every muscle of
//! one sharing model. The same source serves `/muscles/activation/<model>` (same message).

use std::borrow::Cow;
use std::collections::BTreeMap;

use prost::Message as _;

use super::writer::ChannelSource;
use crate::muscle::{MuscleForces, MuscleId, MuscleSet};
use crate::proto::v1 as pb;
use crate::units::Seconds;

/// A muscle's encoded name fields (key, name, side, limb: tags 1–4, strings, which prost writes
/// first), shared by `MuscleValue` and `MuscleFatigue`, which number them alike: built once per
/// muscle instead of four `String`s per muscle per frame.
pub(super) fn muscle_name_fields(muscle: &MuscleId) -> Vec<u8> {
    // value 0.0 and valid false are proto3 defaults: only the four strings are written.
    pb::MuscleValue {
        key: muscle.key(),
        name: muscle.name.clone(),
        side: muscle.side.name().to_string(),
        limb: muscle.limb.as_str().to_string(),
        value: 0.0,
        valid: false,
    }
    .encode_to_vec()
}

/// One [`MuscleSet`] as a channel.
pub struct MuscleSetChannel<'a> {
    pub set: &'a MuscleSet,
    pub topic: String,
    /// `N` for forces, `1` for activations.
    pub unit: &'static str,
    /// Per muscle, the encoded name fields of its `MuscleValue` (key, name, side, limb: tags 1–4,
    /// which prost writes first), built once instead of four `String`s per muscle per frame.
    names: Vec<Vec<u8>>,
}

impl<'a> MuscleSetChannel<'a> {
    pub fn new(set: &'a MuscleSet, topic: String, unit: &'static str) -> Self {
        let names = set.traces.iter().map(|t| muscle_name_fields(&t.muscle)).collect();
        Self { set, topic, unit, names }
    }
}

impl ChannelSource for MuscleSetChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(&self.topic)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.MuscleFrame"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let t = &self.set.time;
        let mut m = BTreeMap::new();
        m.insert("rate_hz".to_string(), format!("{}", t.rate.0));
        m.insert("start_s".to_string(), format!("{}", t.start.0));
        m.insert("samples".to_string(), t.len.to_string());
        m.insert("model".to_string(), self.set.model.as_str().to_string());
        m.insert("items".to_string(), self.set.traces.len().to_string());
        if !self.unit.is_empty() {
            m.insert("unit".to_string(), self.unit.to_string());
        }
        m
    }
    fn len(&self) -> usize {
        self.set.time.len
    }
    fn time(&self, i: usize) -> Seconds {
        self.set.time.time(i)
    }
    /// The bytes prost writes for `MuscleFrame { frame, time_s, model, muscles }` (fields in tag
    /// order, proto3 defaults left out), with each muscle's name fields from [`Self::names`].
    fn encode(&self, f: usize, buf: &mut Vec<u8>) {
        use prost::encoding::encode_varint;
        let head = pb::MuscleFrame {
            frame: f as u64,
            time_s: self.set.time.time(f).0,
            model: self.set.model.as_str().to_string(),
            muscles: Vec::new(),
        };
        head.encode(buf).ok();
        for (t, names) in self.set.traces.iter().zip(&self.names) {
            let value = t.values.get(f).copied().unwrap_or(f64::NAN);
            let valid = value.is_finite();
            let len = names.len() + if value != 0.0 { 9 } else { 0 } + if valid { 2 } else { 0 };
            buf.push((4 << 3) | 2);
            encode_varint(len as u64, buf);
            buf.extend_from_slice(names);
            if value != 0.0 {
                buf.push((5 << 3) | 1);
                buf.extend_from_slice(&value.to_le_bytes());
            }
            if valid {
                buf.extend_from_slice(&[6 << 3, 1]);
            }
        }
    }
}

/// `/muscles/force/<model>` for every set of `forces`.
pub fn force_channels(forces: &MuscleForces) -> Vec<MuscleSetChannel<'_>> {
    forces
        .sets
        .iter()
        .map(|set| MuscleSetChannel::new(set, crate::topics::muscle_force(set.model.as_str()), "N"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::segments::Side;
    use crate::muscle::{LimbModel, MuscleId, MuscleTrace, SharingModel};
    use crate::session::TimeBase;
    use crate::units::Hz;

    /// What prost writes for the whole message (the encoder used before the name prefixes).
    fn prost_bytes(set: &MuscleSet, f: usize) -> Vec<u8> {
        let muscles = set
            .traces
            .iter()
            .map(|t| {
                let value = t.values.get(f).copied().unwrap_or(f64::NAN);
                pb::MuscleValue {
                    key: t.muscle.key(),
                    name: t.muscle.name.clone(),
                    side: t.muscle.side.name().to_string(),
                    limb: t.muscle.limb.as_str().to_string(),
                    value,
                    valid: value.is_finite(),
                }
            })
            .collect();
        pb::MuscleFrame { frame: f as u64, time_s: set.time.time(f).0, model: set.model.as_str().to_string(), muscles }
            .encode_to_vec()
    }

    #[test]
    fn same_bytes_as_prost() {
        let odd = [0.0, -0.0, 12.5, f64::NAN, f64::INFINITY, -3e-310, 1e300];
        let frames = 40;
        let traces = [
            ("GMAX", Side::Left, LimbModel::Thigh),
            ("SOL", Side::Right, LimbModel::LowerLeg),
            ("", Side::Right, LimbModel::Arm),
        ]
        .iter()
        .enumerate()
        .map(|(k, (name, side, limb))| MuscleTrace {
            muscle: MuscleId { name: name.to_string(), side: *side, limb: *limb },
            // The last trace is short: missing samples are NaN.
            values: (0..frames - 3 * k).map(|i| odd[(i + k) % odd.len()]).collect(),
        })
        .collect();
        let set = MuscleSet {
            time: TimeBase::new(Hz(100.0), Seconds(-0.1), frames),
            model: SharingModel::StaticOptimisation,
            traces,
        };
        let ch = MuscleSetChannel::new(&set, format!("{}static_optimisation", crate::topics::MUSCLE_FORCE_PREFIX), "N");
        for f in 0..frames {
            let mut buf = vec![7];
            ch.encode(f, &mut buf);
            assert_eq!(&buf[1..], prost_bytes(&set, f).as_slice(), "frame {f}");
        }
    }
}
