//! `/fatigue/<model>`: the per-muscle three-compartment state of stages `fatigue` and
//! `fatigue_emg` ([`crate::stages::fatigue`]), one `FatigueFrame` per sample of every repetition.
//!
//! `<model>` is the drive's name ([`crate::stages::fatigue::FatigueDrive::as_str`]):
//! `coordination_control`, `static_optimisation` or `emg_envelope`. Repetition k's sample j is
//! logged at `start + k·period + j/rate` (period = trial plus rest), so the repetitions follow one
//! another as one long curve; `frame` is j (the trial's frame) and `repetition` is k.

use std::borrow::Cow;
use std::collections::BTreeMap;

use prost::Message as _;

use super::McapIoError;
use super::muscle_channels::muscle_name_fields;
use super::read_fields::{invalid, meta_time, muscle_id, sharing_model};
use super::writer::ChannelSource;
use crate::fatigue::states::{FatigueDrive, FatigueSet, MuscleFatigueSeries};
use crate::fatigue::three_compartment::{Compartments, FatigueRates, Joint, ThreeCompartmentParams};
use crate::proto::v1 as pb;
use crate::units::Seconds;

/// `/fatigue/<model>` of one [`FatigueSet`].
pub struct FatigueChannel<'a> {
    pub set: &'a FatigueSet,
    /// Per muscle, the encoded name fields of its `MuscleFatigue` (key, name, side, limb: tags
    /// 1–4, which prost writes first), built once instead of four `String`s per muscle per frame
    /// (the largest encoding cost of `process` on the longer walks, issue #19).
    names: Vec<Vec<u8>>,
}

impl<'a> FatigueChannel<'a> {
    pub fn new(set: &'a FatigueSet) -> Self {
        let names = set.traces.iter().map(|t| muscle_name_fields(&t.muscle)).collect();
        Self { set, names }
    }
}

impl ChannelSource for FatigueChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Owned(crate::topics::fatigue(self.set.drive.as_str()))
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.FatigueFrame"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let s = self.set;
        let mut m = BTreeMap::new();
        m.insert("rate_hz".to_string(), format!("{}", s.time.rate.0));
        m.insert("start_s".to_string(), format!("{}", s.time.start.0));
        m.insert("samples".to_string(), s.len().to_string());
        m.insert("samples_per_repetition".to_string(), s.time.len.to_string());
        m.insert("repetitions".to_string(), s.repetitions.to_string());
        m.insert("rest_samples".to_string(), s.rest_samples.to_string());
        m.insert("period_s".to_string(), format!("{}", s.period().0));
        m.insert("unit".to_string(), "1".to_string());
        m.insert("items".to_string(), s.traces.len().to_string());
        for t in &s.traces {
            m.insert(
                format!("muscle.{}", t.muscle.key()),
                format!(
                    "joint {}; F {} /s; R {} /s; L_D {} /s; L_R {} /s",
                    t.joint.as_str(),
                    t.params.rates.f,
                    t.params.rates.r,
                    t.params.l_d,
                    t.params.l_r
                ),
            );
        }
        m
    }
    fn len(&self) -> usize {
        self.set.len()
    }
    fn time(&self, i: usize) -> Seconds {
        self.set.sample_time(i)
    }
    /// The bytes prost writes for `FatigueFrame { frame, time_s, model, repetition, muscles }`
    /// (fields in tag order, proto3 defaults left out: `v != 0.0`, so `-0.0` too), with each
    /// muscle's name fields from [`Self::names`]; held to prost's bytes by a unit test.
    fn encode(&self, i: usize, buf: &mut Vec<u8>) {
        use prost::encoding::encode_varint;
        let s = self.set;
        let (k, j) = s.split_index(i);
        let head = pb::FatigueFrame {
            frame: j as u64,
            time_s: s.sample_time(i).0,
            model: s.drive.as_str().to_string(),
            repetition: u32::try_from(k).unwrap_or(u32::MAX),
            muscles: Vec::new(),
        };
        head.encode(buf).ok();
        let at = |v: &[f64]| v.get(i).copied().unwrap_or(f64::NAN);
        for (t, names) in s.traces.iter().zip(&self.names) {
            // Tags 5–9, in order: active, fatigued, resting, residual_capacity, target_load.
            let values = [at(&t.active), at(&t.fatigued), at(&t.resting), at(&t.residual_capacity), at(&t.target_load)];
            let valid = t.valid.get(i).copied().unwrap_or(false);
            let len = names.len() + 9 * values.iter().filter(|v| **v != 0.0).count() + if valid { 2 } else { 0 };
            buf.push((5 << 3) | 2);
            encode_varint(len as u64, buf);
            buf.extend_from_slice(names);
            for (tag, v) in (5u8..).zip(values) {
                if v != 0.0 {
                    buf.push((tag << 3) | 1);
                    buf.extend_from_slice(&v.to_le_bytes());
                }
            }
            if valid {
                buf.extend_from_slice(&[10 << 3, 1]);
            }
        }
    }
}

/// `/fatigue/<model>` read back into a [`FatigueSet`] ([`super::derived_load::load_derived`]):
/// the time base, repetitions and rest from the channel metadata, each muscle's joint and
/// parameters from its `muscle.<key>` entry, the states and validity per sample. The final state
/// is the last sample's (NaN when that sample is invalid); `invalid_samples` counts the first
/// repetition's invalid samples, as the stage does; `clamped_samples`, which the file does not
/// hold, is 0.
pub(super) struct FatigueReader {
    drive: FatigueDrive,
    metadata: BTreeMap<String, String>,
    traces: Vec<MuscleFatigueSeries>,
    frames: usize,
}

/// The drive of a `/fatigue/<model>` topic's model name.
fn drive(topic: &str, model: &str) -> Result<FatigueDrive, McapIoError> {
    if model == FatigueDrive::EmgEnvelope.as_str() {
        return Ok(FatigueDrive::EmgEnvelope);
    }
    Ok(FatigueDrive::Activation(sharing_model(topic, 0, model)?))
}

/// `joint J; F f /s; R r /s; L_D l /s; L_R l /s` (the writer's `muscle.<key>` value).
fn muscle_params(topic: &str, key: &str, text: &str) -> Result<(Joint, ThreeCompartmentParams), McapIoError> {
    let bad = || invalid(topic, 0, format!("metadata muscle.{key} = {text:?}: not `joint J; F f /s; R r /s; …`"));
    let mut joint = None;
    let mut values = BTreeMap::new();
    for part in text.split(';').map(str::trim) {
        let (name, value) = part.split_once(' ').ok_or_else(bad)?;
        if name == "joint" {
            joint = Some(Joint::from_name(value.trim()).ok_or_else(bad)?);
        } else {
            let v = value.trim().strip_suffix("/s").ok_or_else(bad)?.trim().parse::<f64>().map_err(|_| bad())?;
            values.insert(name, v);
        }
    }
    let get = |k: &str| values.get(k).copied().ok_or_else(bad);
    let params = ThreeCompartmentParams {
        rates: FatigueRates { f: get("F")?, r: get("R")? },
        l_d: get("L_D")?,
        l_r: get("L_R")?,
    };
    Ok((joint.ok_or_else(bad)?, params))
}

impl FatigueReader {
    pub(super) fn new(topic: &str, model: &str, metadata: BTreeMap<String, String>) -> Result<Self, McapIoError> {
        Ok(Self { drive: drive(topic, model)?, metadata, traces: Vec::new(), frames: 0 })
    }

    pub(super) fn push(&mut self, topic: &str, index: u64, f: pb::FatigueFrame) -> Result<(), McapIoError> {
        if self.frames == 0 {
            for m in &f.muscles {
                let muscle = muscle_id(topic, index, &m.name, &m.side, &m.limb)?;
                let text = self
                    .metadata
                    .get(&format!("muscle.{}", m.key))
                    .ok_or_else(|| invalid(topic, index, format!("no metadata muscle.{}", m.key)))?;
                let (joint, params) = muscle_params(topic, &m.key, text)?;
                self.traces.push(MuscleFatigueSeries {
                    muscle,
                    joint,
                    params,
                    target_load: Vec::new(),
                    active: Vec::new(),
                    fatigued: Vec::new(),
                    resting: Vec::new(),
                    residual_capacity: Vec::new(),
                    valid: Vec::new(),
                    final_state: Compartments::fresh(),
                    clamped_samples: 0,
                    invalid_samples: 0,
                });
            }
        }
        if f.muscles.len() != self.traces.len() {
            return Err(invalid(
                topic,
                index,
                format!("{} muscles where frame 0 has {}", f.muscles.len(), self.traces.len()),
            ));
        }
        for (t, m) in self.traces.iter_mut().zip(f.muscles) {
            if m.key != t.muscle.key() {
                return Err(invalid(topic, index, format!("muscle {} where frame 0 has {}", m.key, t.muscle.key())));
            }
            t.target_load.push(m.target_load);
            t.active.push(m.active);
            t.fatigued.push(m.fatigued);
            t.resting.push(m.resting);
            t.residual_capacity.push(m.residual_capacity);
            t.valid.push(m.valid);
        }
        self.frames += 1;
        Ok(())
    }

    pub(super) fn into_set(self, topic: &str) -> Result<FatigueSet, McapIoError> {
        let count = |k: &str| -> Result<usize, McapIoError> {
            self.metadata
                .get(k)
                .and_then(|v| v.parse::<usize>().ok())
                .ok_or_else(|| invalid(topic, 0, format!("channel metadata {k} missing or not a count")))
        };
        let (per_repetition, repetitions, rest_samples) =
            (count("samples_per_repetition")?, count("repetitions")?, count("rest_samples")?);
        if per_repetition.checked_mul(repetitions) != Some(self.frames) {
            return Err(invalid(
                topic,
                0,
                format!("{} samples where the metadata states {repetitions} × {per_repetition}", self.frames),
            ));
        }
        let mut time = meta_time(topic, &self.metadata, self.frames)?;
        time.len = per_repetition;
        let mut traces = self.traces;
        for t in &mut traces {
            t.final_state = match t.valid.last() {
                Some(true) => Compartments {
                    resting: t.resting.last().copied().unwrap_or(f64::NAN),
                    active: t.active.last().copied().unwrap_or(f64::NAN),
                    fatigued: t.fatigued.last().copied().unwrap_or(f64::NAN),
                },
                _ => Compartments { resting: f64::NAN, active: f64::NAN, fatigued: f64::NAN },
            };
            t.invalid_samples = t.valid.iter().take(per_repetition).filter(|v| !**v).count();
        }
        Ok(FatigueSet { drive: self.drive, time, repetitions, rest_samples, traces })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::segments::Side;
    use crate::muscle::{LimbModel, MuscleId, SharingModel};
    use crate::session::TimeBase;
    use crate::units::Hz;

    /// What prost writes for the whole message (the encoder used before the name prefixes).
    fn prost_bytes(s: &FatigueSet, i: usize) -> Vec<u8> {
        let (k, j) = s.split_index(i);
        let at = |v: &[f64]| v.get(i).copied().unwrap_or(f64::NAN);
        let muscles = s
            .traces
            .iter()
            .map(|t| pb::MuscleFatigue {
                key: t.muscle.key(),
                name: t.muscle.name.clone(),
                side: t.muscle.side.name().to_string(),
                limb: t.muscle.limb.as_str().to_string(),
                active: at(&t.active),
                fatigued: at(&t.fatigued),
                resting: at(&t.resting),
                residual_capacity: at(&t.residual_capacity),
                target_load: at(&t.target_load),
                valid: t.valid.get(i).copied().unwrap_or(false),
            })
            .collect();
        pb::FatigueFrame {
            frame: j as u64,
            time_s: s.sample_time(i).0,
            model: s.drive.as_str().to_string(),
            repetition: u32::try_from(k).unwrap_or(u32::MAX),
            muscles,
        }
        .encode_to_vec()
    }

    /// Every field at zero, minus zero, NaN, infinite, subnormal and ordinary values, valid and
    /// not, short series (missing samples NaN / invalid), three repetitions, an empty name.
    #[test]
    fn same_bytes_as_prost() {
        let odd = [0.0, -0.0, 0.25, f64::NAN, f64::INFINITY, -3e-310, 1e300, 1.0];
        let (per, reps) = (30, 3);
        let series = |k: usize, shift: usize| -> Vec<f64> {
            (0..per * reps - 7 * k).map(|i| odd[(i * (shift + 1) + k) % odd.len()]).collect()
        };
        let traces = [
            ("GMAX", Side::Left, LimbModel::Thigh),
            ("SOL", Side::Right, LimbModel::LowerLeg),
            ("", Side::Right, LimbModel::Arm),
        ]
        .iter()
        .enumerate()
        .map(|(k, (name, side, limb))| MuscleFatigueSeries {
            muscle: MuscleId { name: name.to_string(), side: *side, limb: *limb },
            joint: Joint::Knee,
            params: ThreeCompartmentParams { rates: FatigueRates { f: 0.01, r: 0.002 }, l_d: 10.0, l_r: 10.0 },
            target_load: series(k, 0),
            active: series(k, 1),
            fatigued: series(k, 2),
            resting: series(k, 3),
            residual_capacity: series(k, 4),
            valid: (0..per * reps - 5 * k).map(|i| (i + k) % 3 != 0).collect(),
            final_state: Compartments::fresh(),
            clamped_samples: 0,
            invalid_samples: 0,
        })
        .collect();
        let set = FatigueSet {
            drive: FatigueDrive::Activation(SharingModel::StaticOptimisation),
            time: TimeBase::new(Hz(100.0), Seconds(-0.1), per),
            repetitions: reps,
            rest_samples: 4,
            traces,
        };
        let ch = FatigueChannel::new(&set);
        assert_eq!(ch.len(), per * reps);
        for i in 0..ch.len() {
            let mut buf = vec![7];
            ch.encode(i, &mut buf);
            assert_eq!(&buf[1..], prost_bytes(&set, i).as_slice(), "sample {i}");
        }
    }
}
