//! Reading the derived channels of a processed file back into a [`Derived`] ([`load_derived`]).
//!
//! Per product, what comes back (everything else is exactly what `process` held):
//! - `filtered_markers`, `joint_centres`, `joint_angles`: every field; the point kind, which the
//!   file does not state, is the one the kinematics stage gives (markers and joint centres
//!   `Markers`, angles `Scalars`).
//! - `segments`: name, time, origin, validity; the rotation from its quaternion (to ~1e-15);
//!   the proximal and distal points and their names are the joint centres or filtered markers
//!   the frame was built on, recognised in the file (the proximal point is the origin, the
//!   distal one lies on the frame's −y axis); NaN and empty names when none matches.
//! - `joint_loads`, `joint_loads_top_down`: every field.
//! - `emg`: time, envelopes, validity, unit, status, reason, the measured quality figures that
//!   `/emg/channels` holds, normalisation and band-pass; the clipping and burst figures, which it
//!   does not hold, are NaN.
//! - `gait_events`: events and time base as written; the per-frame contact rebuilt from the events
//!   ([`crate::gait::events::contact_from_events`], as the stage does); the walking directions
//!   as `/gait/phase` records them (`walking_forward`), else (files written before) from the
//!   pelvis track of the segments read back and the session's lab axes
//!   ([`crate::gait::events::Directions::detect`], as the stage does).
//! - `estimated_grf`: the two plates as written; the feet wrenches from them (at the CoP where
//!   the plate has one, else about the lab origin), `at_cop`, the phases from the gait events, the
//!   split from the provenance's configuration, the directions of the gait events; the centre of
//!   mass, which the file does not hold, is empty.
//! - `muscle_forces`, `muscle_activations` (with the clamp counts of `/muscles/activation_info`).
//! - `fatigue`: every `/fatigue/<drive>` set, its states, validity, time base, repetitions, rest
//!   and per-muscle parameters; the final state from the last sample; the clamp count, which the
//!   file does not hold, is 0 ([`super::fatigue_channels`]).
//! - Not read back: `marker_model` (no channel names it), and the run's inputs `emg_mvc` and
//!   `static_markers`.

use std::collections::BTreeMap;

use super::McapIoError;
use super::fatigue_channels::FatigueReader;
use super::loader::{LoadedFile, PlateAcc, decode};
use super::read_fields::{invalid, meta_time, muscle_id, sharing_model, side};
use crate::dynamics::{Side, Wrench};
use crate::emg::envelope::{BandPass, ChannelEnvelope, ChannelQuality, ChannelStatus, EmgEnvelopes, Normalisation};
use crate::fatigue::states::FatigueStates;
use crate::gait::estimate::EstimatedGrf;
use crate::gait::events::{Directions, EventKind, GaitEvent, GaitEvents, contact_from_events};
use crate::muscle::series::ClampCount;
use crate::muscle::{MuscleActivations, MuscleForces, MuscleSet, MuscleTrace, SharingModel};
use crate::pipeline::products::{JointLoadSeries, SegmentFrames};
use crate::pipeline::{Config, Derived};
use crate::proto::v1 as pb;
use crate::session::{ForcePlate, PointKind, PointSeries, Vec3, nan3};
use crate::topics;
use crate::units::Hz;

/// A processed file read back: its session and provenance ([`super::load_bytes`]) and its stage
/// products ([`load_derived`]).
#[derive(Debug, Clone)]
pub struct DerivedFile {
    pub loaded: LoadedFile,
    pub derived: Derived,
}

impl DerivedFile {
    /// The configuration the file was processed with (its provenance); `None` for a file
    /// without provenance (not written by `process`).
    pub fn config(&self) -> Result<Option<Config>, McapIoError> {
        provenance_config(&self.loaded)
    }
}

/// The configuration `loaded` was processed with (its provenance's); `None` without provenance.
pub fn provenance_config(loaded: &LoadedFile) -> Result<Option<Config>, McapIoError> {
    provenance_record_config(loaded.provenance.as_ref())
}

/// [`super::load_bytes`] and [`load_derived`] of the same bytes.
pub fn load_derived_file(bytes: &[u8]) -> Result<DerivedFile, McapIoError> {
    Ok(DerivedFile { loaded: super::load_bytes(bytes)?, derived: load_derived(bytes)? })
}

fn provenance_record_config(p: Option<&pb::Provenance>) -> Result<Option<Config>, McapIoError> {
    match p {
        Some(p) if !p.config_toml.trim().is_empty() => Config::from_toml(&p.config_toml, "provenance")
            .map(Some)
            .map_err(|e| McapIoError::Invalid { path: None, what: format!("{}: {e}", topics::PROVENANCE) }),
        _ => Ok(None),
    }
}

#[derive(Default)]
struct Points {
    metadata: BTreeMap<String, String>,
    names: Vec<String>,
    unit: String,
    values: Vec<Vec3>,
    valid: Vec<bool>,
    residual: Vec<f64>,
    mask: Vec<u8>,
    frames: usize,
}

impl Points {
    fn push(&mut self, topic: &str, index: u64, f: pb::PointFrame) -> Result<(), McapIoError> {
        if self.frames == 0 {
            self.names = f.points.iter().map(|p| p.name.clone()).collect();
            self.unit = f.unit.clone();
        } else if f.points.len() != self.names.len() {
            return Err(invalid(
                topic,
                index,
                format!("{} points where earlier frames had {}", f.points.len(), self.names.len()),
            ));
        }
        for p in f.points {
            self.values.push(Vec3::new(p.x, p.y, p.z));
            self.valid.push(p.valid);
            self.residual.push(p.residual);
            self.mask.push(u8::try_from(p.camera_mask).unwrap_or(u8::MAX));
        }
        self.frames += 1;
        Ok(())
    }

    fn into_series(self, topic: &str, kind: PointKind) -> Result<PointSeries, McapIoError> {
        Ok(PointSeries {
            kind,
            time: meta_time(topic, &self.metadata, self.frames)?,
            names: self.names,
            unit: self.unit,
            values: self.values,
            valid: self.valid,
            residual: self.residual,
            camera_mask: self.mask,
        })
    }
}

/// One segment's name, origins, rotations and validity, as read.
type SegmentTracks = (String, Vec<Vec3>, Vec<nalgebra::Matrix3<f64>>, Vec<bool>);

#[derive(Default)]
struct Segments {
    metadata: BTreeMap<String, String>,
    /// Per segment, in the first frame's order.
    items: Vec<SegmentTracks>,
    frames: usize,
}

fn rotation(p: &pb::SegmentPose) -> nalgebra::Matrix3<f64> {
    let q = [p.qw, p.qx, p.qy, p.qz];
    if !p.valid || !q.iter().all(|v| v.is_finite()) {
        return nalgebra::Matrix3::from_element(f64::NAN);
    }
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(p.qw, p.qx, p.qy, p.qz));
    q.to_rotation_matrix().into_inner()
}

impl Segments {
    fn push(&mut self, topic: &str, index: u64, f: pb::SegmentFrame) -> Result<(), McapIoError> {
        if self.frames == 0 {
            self.items = f.segments.iter().map(|s| (s.name.clone(), Vec::new(), Vec::new(), Vec::new())).collect();
        } else if f.segments.len() != self.items.len() {
            return Err(invalid(
                topic,
                index,
                format!("{} segments where earlier frames had {}", f.segments.len(), self.items.len()),
            ));
        }
        for (item, s) in self.items.iter_mut().zip(&f.segments) {
            item.1.push(Vec3::new(s.x, s.y, s.z));
            item.2.push(rotation(s));
            item.3.push(s.valid);
        }
        self.frames += 1;
        Ok(())
    }

    /// The segment frames, their end points recognised among `points` (module doc).
    fn into_frames(self, topic: &str, points: &[&PointSeries]) -> Result<Vec<SegmentFrames>, McapIoError> {
        let time = meta_time(topic, &self.metadata, self.frames)?;
        Ok(self
            .items
            .into_iter()
            .map(|(name, origin, rotation, valid)| {
                let mut s = SegmentFrames {
                    name,
                    proximal_name: String::new(),
                    distal_name: String::new(),
                    time,
                    proximal: origin.clone(),
                    distal: vec![nan3(); origin.len()],
                    origin,
                    rotation,
                    valid,
                };
                recognise_end_points(&mut s, points);
                s
            })
            .collect())
    }
}

/// Sets `s`'s proximal and distal points from the first series point that is its origin at every
/// valid frame, and the first that lies on its −y axis (the long axis, distal to proximal) at
/// every valid frame.
fn recognise_end_points(s: &mut SegmentFrames, points: &[&PointSeries]) {
    let frames: Vec<usize> = (0..s.time.len).filter(|&f| s.valid.get(f).copied().unwrap_or(false)).collect();
    if frames.is_empty() {
        return;
    }
    let track = |p: &PointSeries, k: usize| -> Vec<Vec3> {
        let n = p.names.len();
        (0..s.time.len).map(|f| p.values.get(f * n + k).copied().unwrap_or_else(nan3)).collect()
    };
    let same_time = |p: &PointSeries| p.time.len == s.time.len && p.time.start.0 == s.time.start.0;
    let mut proximal = None;
    let mut distal = None;
    for p in points.iter().filter(|p| same_time(p)) {
        for (k, name) in p.names.iter().enumerate() {
            let t = track(p, k);
            if proximal.is_none() && frames.iter().all(|&f| t[f] == s.origin[f]) {
                proximal = Some((name.clone(), t.clone()));
            }
            let on_axis = |f: usize| {
                let v = s.origin[f] - t[f];
                let y = s.rotation[f].column(1).into_owned();
                let len = v.norm();
                len > 1e-6 && (v / len - y).norm() < 1e-9
            };
            if distal.is_none() && frames.iter().all(|&f| on_axis(f)) {
                distal = Some((name.clone(), t));
            }
        }
    }
    if let Some((name, t)) = proximal {
        s.proximal_name = name;
        s.proximal = t;
    }
    if let Some((name, t)) = distal {
        s.distal_name = name;
        s.distal = t;
    }
}

#[derive(Default)]
struct Loads {
    metadata: BTreeMap<String, String>,
    solution: String,
    names: Vec<String>,
    force: Vec<Vec3>,
    moment: Vec<Vec3>,
    local: Vec<Vec3>,
    valid: Vec<bool>,
    source: Vec<crate::pipeline::products::GroundSource>,
    frames: usize,
}

impl Loads {
    fn push(&mut self, topic: &str, index: u64, f: pb::JointLoadFrame) -> Result<(), McapIoError> {
        if self.frames == 0 {
            self.names = f.joints.iter().map(|j| j.name.clone()).collect();
            self.solution = f.solution.clone();
        } else if f.joints.len() != self.names.len() {
            return Err(invalid(
                topic,
                index,
                format!("{} joints where earlier frames had {}", f.joints.len(), self.names.len()),
            ));
        }
        for j in f.joints {
            self.force.push(Vec3::new(j.fx, j.fy, j.fz));
            self.moment.push(Vec3::new(j.mx, j.my, j.mz));
            self.local.push(Vec3::new(j.flexion, j.abduction, j.rotation));
            self.valid.push(j.valid);
            use crate::pipeline::products::GroundSource;
            self.source.push(match pb::GroundReactionSource::try_from(j.ground_source) {
                Ok(pb::GroundReactionSource::Plates) => GroundSource::Plates,
                Ok(pb::GroundReactionSource::Estimated) => GroundSource::Estimated,
                _ => GroundSource::None,
            });
        }
        self.frames += 1;
        Ok(())
    }

    fn into_series(self, topic: &str) -> Result<JointLoadSeries, McapIoError> {
        Ok(JointLoadSeries {
            time: meta_time(topic, &self.metadata, self.frames)?,
            solution: self.solution,
            names: self.names,
            force: self.force,
            moment: self.moment,
            moment_local: self.local,
            valid: self.valid,
            source: self.source,
        })
    }
}

/// One muscle set (`/muscles/force/<model>` or `/muscles/activation/<model>`) being read.
struct Muscles {
    metadata: BTreeMap<String, String>,
    model: SharingModel,
    traces: Vec<MuscleTrace>,
    frames: usize,
}

impl Muscles {
    fn new(topic: &str, index: u64, model: &str, metadata: BTreeMap<String, String>) -> Result<Self, McapIoError> {
        Ok(Self { metadata, model: sharing_model(topic, index, model)?, traces: Vec::new(), frames: 0 })
    }

    fn push(&mut self, topic: &str, index: u64, f: pb::MuscleFrame) -> Result<(), McapIoError> {
        if self.frames == 0 {
            for m in &f.muscles {
                let muscle = muscle_id(topic, index, &m.name, &m.side, &m.limb)?;
                self.traces.push(MuscleTrace { muscle, values: Vec::new() });
            }
        } else if f.muscles.len() != self.traces.len() {
            return Err(invalid(
                topic,
                index,
                format!("{} muscles where earlier frames had {}", f.muscles.len(), self.traces.len()),
            ));
        }
        for (t, m) in self.traces.iter_mut().zip(&f.muscles) {
            t.values.push(m.value);
        }
        self.frames += 1;
        Ok(())
    }

    fn into_set(self, topic: &str) -> Result<MuscleSet, McapIoError> {
        Ok(MuscleSet { time: meta_time(topic, &self.metadata, self.frames)?, model: self.model, traces: self.traces })
    }
}

#[derive(Default)]
struct Emg {
    metadata: BTreeMap<String, String>,
    names: Vec<String>,
    values: Vec<Vec<f64>>,
    valid: Vec<Vec<bool>>,
    frames: usize,
}

fn channel_status(s: &str) -> Option<ChannelStatus> {
    use ChannelStatus::*;
    [Ok, Dead, Saturated, Floating, Noise].into_iter().find(|x| x.as_str() == s)
}

/// A channel's `/emg/channels` entry with its name and mapping fields set (`muscle`, `side`,
/// `muscle_from`, `side_from`; empty when unmapped), the others default: completed by
/// [`super::channels::emg_channels_record`], read back by [`carried_mapping`].
pub(crate) fn name_and_mapping(c: &ChannelEnvelope) -> pb::EmgChannelInfo {
    let info = pb::EmgChannelInfo { name: c.name.clone(), ..pb::EmgChannelInfo::default() };
    let Some(m) = &c.mapping else { return info };
    pb::EmgChannelInfo {
        muscle: m.muscle.abbreviation().to_string(),
        side: m.side.name().to_string(),
        muscle_from: m.muscle_from.as_str().to_string(),
        side_from: m.side_from.as_str().to_string(),
        ..info
    }
}

/// The mapping `/emg/channels` carries for channel `name` (`muscle`, `side`, `muscle_from`,
/// `side_from`); a file written before the fields existed (all empty) gets the built-in map's
/// reading of the name and the described side (`side.<name>`), as its readers made then.
fn carried_mapping(
    name: &str,
    i: &pb::EmgChannelInfo,
    described_side: Option<crate::body::segments::Side>,
) -> Result<Option<crate::emg::ChannelMuscle>, String> {
    use crate::emg::{MuscleSource, SideSource};
    if i.muscle.is_empty() && i.side.is_empty() && i.muscle_from.is_empty() && i.side_from.is_empty() {
        return Ok(crate::emg::ChannelMap::builtin().map_described(name, described_side));
    }
    let muscle = crate::emg::Muscle::from_abbreviation(&i.muscle).ok_or_else(|| format!("muscle {:?}", i.muscle))?;
    let side = match i.side.as_str() {
        "left" => crate::body::segments::Side::Left,
        "right" => crate::body::segments::Side::Right,
        other => return Err(format!("side {other:?}")),
    };
    let muscle_from = MuscleSource::parse(&i.muscle_from).ok_or_else(|| format!("muscle_from {:?}", i.muscle_from))?;
    let side_from = SideSource::parse(&i.side_from).ok_or_else(|| format!("side_from {:?}", i.side_from))?;
    Ok(Some(crate::emg::ChannelMuscle {
        channel: name.to_string(),
        side,
        side_from,
        muscle,
        muscle_from,
        configured: muscle_from == MuscleSource::Configured,
    }))
}

impl Emg {
    fn push(&mut self, topic: &str, index: u64, f: pb::EmgEnvelopeFrame) -> Result<(), McapIoError> {
        if self.frames == 0 {
            self.names = f.channels.iter().map(|c| c.name.clone()).collect();
            self.values = vec![Vec::new(); self.names.len()];
            self.valid = vec![Vec::new(); self.names.len()];
        } else if f.channels.len() != self.names.len() {
            return Err(invalid(
                topic,
                index,
                format!("{} channels where earlier frames had {}", f.channels.len(), self.names.len()),
            ));
        }
        for (k, c) in f.channels.iter().enumerate() {
            self.values[k].push(c.value);
            self.valid[k].push(c.valid);
        }
        self.frames += 1;
        Ok(())
    }

    fn into_envelopes(self, topic: &str, info: Option<&pb::EmgChannels>) -> Result<EmgEnvelopes, McapIoError> {
        let time = meta_time(topic, &self.metadata, self.frames)?;
        let mut channels = Vec::new();
        for ((name, values), valid) in self.names.into_iter().zip(self.values).zip(self.valid) {
            let i = info.and_then(|r| r.channels.iter().find(|c| c.name == name));
            let status = match i {
                Some(i) => channel_status(&i.status).ok_or_else(|| {
                    invalid(topics::EMG_CHANNELS, 0, format!("channel {name}: status {:?}", i.status))
                })?,
                None => {
                    return Err(McapIoError::Invalid {
                        path: None,
                        what: format!("{topic}: channel {name} has no entry in {}", topics::EMG_CHANNELS),
                    });
                }
            };
            let i = i.cloned().unwrap_or_default();
            let normalisation = match i.normalisation.as_str() {
                "mvc" => Normalisation::Mvc { max: i.divisor },
                "session_max" => Normalisation::SessionMax { max: i.divisor },
                _ => Normalisation::None,
            };
            let described_side = match self.metadata.get(&format!("side.{name}")).map(String::as_str) {
                Some("left") => Some(crate::body::segments::Side::Left),
                Some("right") => Some(crate::body::segments::Side::Right),
                _ => None,
            };
            let mapping = carried_mapping(&name, &i, described_side)
                .map_err(|what| invalid(topics::EMG_CHANNELS, 0, format!("channel {name}: {what}")))?;
            let quality = ChannelQuality {
                status,
                reason: i.reason,
                rms: i.rms,
                mains_fraction: i.mains_fraction,
                flatness: i.spectral_flatness,
                low_fraction: i.low_frequency_fraction,
                median_frequency: i.median_frequency_hz,
                clipped_fraction: f64::NAN,
                clipped_windows: f64::NAN,
                burst_depth: f64::NAN,
                burst_peak: f64::NAN,
            };
            channels.push(ChannelEnvelope {
                name,
                unit: i.unit,
                quality,
                normalisation,
                described_side,
                mapping,
                values,
                valid,
            });
        }
        let band_pass = info
            .filter(|r| r.band_low_hz > 0.0)
            .map(|r| BandPass { low: Hz(r.band_low_hz), high: (r.band_high_hz > 0.0).then_some(Hz(r.band_high_hz)) });
        Ok(EmgEnvelopes { time, channels, band_pass })
    }
}

/// Ground-on-foot wrench of one sample of an estimated plate: at the CoP where it has one, else
/// the force with its moment about the lab origin (how `grf_estimate` writes the plates).
pub fn plate_wrench(p: &ForcePlate, f: usize) -> Option<Wrench> {
    if !p.valid.get(f).copied().unwrap_or(false) {
        return None;
    }
    let (force, moment) = (*p.force.get(f)?, *p.moment.get(f)?);
    if p.cop_valid.get(f).copied().unwrap_or(false) {
        Some(Wrench::from_plate(*p.cop.get(f)?, force, *p.free_moment.get(f)?))
    } else {
        Some(Wrench::new(force, moment, Vec3::zeros()))
    }
}

/// Reads every derived channel of a processed file back into a [`Derived`] (module doc for what
/// each product holds). Channels the file lacks leave their product `None`.
pub fn load_derived(bytes: &[u8]) -> Result<Derived, McapIoError> {
    let mut record: Option<pb::Session> = None;
    let mut provenance: Option<pb::Provenance> = None;
    let mut points: BTreeMap<&'static str, Points> = BTreeMap::new();
    let mut segments: Option<Segments> = None;
    let mut loads: BTreeMap<&'static str, Loads> = BTreeMap::new();
    let mut emg: Option<Emg> = None;
    let mut emg_info: Option<pb::EmgChannels> = None;
    let mut events: Option<Vec<GaitEvent>> = None;
    let mut phase_meta: Option<(BTreeMap<String, String>, usize)> = None;
    let mut estimated: [Option<PlateAcc>; 2] = [None, None];
    let mut forces: Vec<(String, Muscles)> = Vec::new();
    let mut activations: Vec<(String, Muscles)> = Vec::new();
    let mut excitations: Vec<(String, Muscles)> = Vec::new();
    let mut activation_info: Option<pb::ActivationInfo> = None;
    let mut fatigue: Vec<(String, FatigueReader)> = Vec::new();
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();

    for msg in super::read::messages(bytes) {
        let msg = msg.map_err(McapIoError::from)?;
        let topic = msg.channel.topic.as_str();
        let c = counts.entry(topic.to_string()).or_insert(0);
        let index = *c;
        *c += 1;
        let data = msg.data.as_ref();
        let md = || msg.channel.metadata.clone();
        match topic {
            topics::SESSION => record = Some(decode(topic, index, data)?),
            topics::PROVENANCE => provenance = Some(decode(topic, index, data)?),
            topics::KINEMATICS_MARKERS | topics::KINEMATICS_JOINTS | topics::KINEMATICS_ANGLES => {
                let key = match topic {
                    topics::KINEMATICS_MARKERS => topics::KINEMATICS_MARKERS,
                    topics::KINEMATICS_JOINTS => topics::KINEMATICS_JOINTS,
                    _ => topics::KINEMATICS_ANGLES,
                };
                let acc = points.entry(key).or_insert_with(|| Points { metadata: md(), ..Points::default() });
                acc.push(topic, index, decode(topic, index, data)?)?;
            }
            topics::KINEMATICS_SEGMENTS => {
                let acc = segments.get_or_insert_with(|| Segments { metadata: md(), ..Segments::default() });
                acc.push(topic, index, decode(topic, index, data)?)?;
            }
            topics::KINETICS_JOINTS | topics::KINETICS_JOINTS_TOP_DOWN => {
                let key = if topic == topics::KINETICS_JOINTS {
                    topics::KINETICS_JOINTS
                } else {
                    topics::KINETICS_JOINTS_TOP_DOWN
                };
                let acc = loads.entry(key).or_insert_with(|| Loads { metadata: md(), ..Loads::default() });
                acc.push(topic, index, decode(topic, index, data)?)?;
            }
            topics::EMG_ENVELOPE => {
                let acc = emg.get_or_insert_with(|| Emg { metadata: md(), ..Emg::default() });
                acc.push(topic, index, decode(topic, index, data)?)?;
            }
            topics::EMG_CHANNELS => emg_info = Some(decode(topic, index, data)?),
            topics::GAIT_EVENTS => {
                let e: pb::GaitEvent = decode(topic, index, data)?;
                let kind = match e.kind.as_str() {
                    "touch_down" => EventKind::TouchDown,
                    "toe_off" => EventKind::ToeOff,
                    k => return Err(invalid(topic, index, format!("event kind {k:?}"))),
                };
                let side = side(topic, index, &e.side)?;
                events.get_or_insert_with(Vec::new).push(GaitEvent { side, kind, time: e.time_s });
            }
            topics::GAIT_PHASE => {
                let _: pb::GaitPhase = decode(topic, index, data)?;
                phase_meta.get_or_insert_with(|| (md(), 0)).1 += 1;
            }
            topics::ACTIVATION_INFO => activation_info = Some(decode(topic, index, data)?),
            _ => {
                if let Some(s) = topic.strip_prefix(topics::GRF_ESTIMATED_PREFIX) {
                    let k = match s {
                        "left" => 0,
                        "right" => 1,
                        _ => continue,
                    };
                    let f: pb::ForcePlateFrame = decode(topic, index, data)?;
                    estimated[k].get_or_insert_with(PlateAcc::default).push(&f);
                } else if let Some(model) = topic.strip_prefix(topics::MUSCLE_FORCE_PREFIX) {
                    push_muscles(&mut forces, topic, index, model, md, decode(topic, index, data)?)?;
                } else if let Some(model) = topic.strip_prefix(topics::ACTIVATION_PREFIX) {
                    push_muscles(&mut activations, topic, index, model, md, decode(topic, index, data)?)?;
                } else if let Some(model) = topic.strip_prefix(topics::EXCITATION_PREFIX) {
                    push_muscles(&mut excitations, topic, index, model, md, decode(topic, index, data)?)?;
                } else if let Some(model) = topic.strip_prefix(topics::FATIGUE_PREFIX) {
                    if !fatigue.iter().any(|(t, _)| t == topic) {
                        fatigue.push((topic.to_string(), FatigueReader::new(topic, model, md())?));
                    }
                    if let Some((_, acc)) = fatigue.iter_mut().find(|(t, _)| t == topic) {
                        acc.push(topic, index, decode(topic, index, data)?)?;
                    }
                }
            }
        }
    }

    let mut d = Derived::default();
    let mut take_points = |topic: &'static str, kind: PointKind| -> Result<Option<PointSeries>, McapIoError> {
        points.remove(topic).map(|p| p.into_series(topic, kind)).transpose()
    };
    d.filtered_markers = take_points(topics::KINEMATICS_MARKERS, PointKind::Markers)?;
    d.joint_centres = take_points(topics::KINEMATICS_JOINTS, PointKind::Markers)?;
    d.joint_angles = take_points(topics::KINEMATICS_ANGLES, PointKind::Scalars)?;
    if let Some(s) = segments {
        let candidates: Vec<&PointSeries> = d.joint_centres.iter().chain(d.filtered_markers.iter()).collect();
        d.segments = Some(s.into_frames(topics::KINEMATICS_SEGMENTS, &candidates)?);
    }
    let mut take_loads = |topic: &'static str| loads.remove(topic).map(|l| l.into_series(topic)).transpose();
    d.joint_loads = take_loads(topics::KINETICS_JOINTS)?;
    d.joint_loads_top_down = take_loads(topics::KINETICS_JOINTS_TOP_DOWN)?;
    d.emg = emg.map(|e| e.into_envelopes(topics::EMG_ENVELOPE, emg_info.as_ref())).transpose()?;

    let lab = record.as_ref().map(|r| {
        (
            crate::session::Axis::parse(&r.vertical_axis).unwrap_or(crate::session::Axis::PosZ),
            crate::session::Axis::parse(&r.walking_axis),
        )
    });
    // As stage gait_events: the pelvis's travel, else (walking in place) the way the feet point.
    let directions = d.segments.as_deref().and_then(|s| {
        let (pelvis, valid) = crate::gait::events::pelvis_track(s)?;
        let (vertical, walking) = lab?;
        Directions::detect(&pelvis, &valid, vertical, walking).or_else(|| {
            use crate::body::segments::SegmentId;
            let foot = |side| s.iter().find(|g| SegmentId::from_short_name(&g.name) == Some(SegmentId::Foot(side)));
            Directions::from_feet([foot(Side::Left)?, foot(Side::Right)?], vertical)
        })
    });
    // The stage's own walking direction where the file records it (`walking_forward`).
    let recorded = phase_meta.as_ref().and_then(|(md, _)| {
        let v: Vec<f64> = md.get("walking_forward")?.split(' ').map(str::parse).collect::<Result<_, _>>().ok()?;
        let (vertical, _) = lab?;
        let (forward, up) = (Vec3::new(*v.first()?, *v.get(1)?, *v.get(2)?), vertical.unit());
        (v.len() == 3 && (forward.norm() - 1.0).abs() < 1e-9 && forward.dot(&up).abs() < 1e-9).then(|| Directions {
            forward,
            lateral: up.cross(&forward),
            up,
        })
    });
    let directions = recorded.or(directions);
    if let (Some((md, n)), Some(directions)) = (phase_meta, directions) {
        let time = meta_time(topics::GAIT_PHASE, &md, n)?;
        let mut events = events.unwrap_or_default();
        events.sort_by(|a, b| a.time.total_cmp(&b.time));
        let contact = Side::BOTH.map(|side| contact_from_events(&events, side, &time));
        d.gait_events = Some(GaitEvents { time, directions, events, contact });
    }

    if let [Some(left), Some(right)] = estimated {
        let plates = [left, right].map(|acc| {
            let time = acc.own_time();
            acc.into_plate(time, 0, None)
        });
        if let Some(e) = &d.gait_events {
            let split = provenance_record_config(provenance.as_ref())?
                .map(|c| c.grf_estimate.split)
                .unwrap_or(crate::gait::split::SplitMethod::Pivot);
            let time = plates[0].time;
            let feet = [0, 1].map(|k| (0..time.len).map(|f| plate_wrench(&plates[k], f)).collect());
            let at_cop = [0, 1].map(|k| plates[k].cop_valid.clone());
            // As the stage: on a curved walk the axes follow each stride of the pelvis's travel.
            let forward = d
                .segments
                .as_deref()
                .map(|s| crate::gait::events::stride_directions_of(s, &time, &e.directions))
                .unwrap_or_default();
            d.estimated_grf = Some(EstimatedGrf {
                time,
                split,
                directions: e.directions,
                forward,
                feet,
                at_cop,
                phase: crate::gait::split::phases(&e.contact),
                com: Vec::new(),
                plates,
            });
        }
    }

    if !forces.is_empty() {
        let sets = forces.into_iter().map(|(t, m)| m.into_set(&t)).collect::<Result<_, _>>()?;
        d.muscle_forces = Some(MuscleForces { sets });
    }
    if !activations.is_empty() {
        let sets: Vec<MuscleSet> = activations.into_iter().map(|(t, m)| m.into_set(&t)).collect::<Result<_, _>>()?;
        let mut clamped = Vec::new();
        for m in activation_info.map(|i| i.models).unwrap_or_default() {
            let model = sharing_model(topics::ACTIVATION_INFO, 0, &m.model)?;
            for c in m.muscles {
                let muscle = muscle_id(topics::ACTIVATION_INFO, 0, &c.name, &c.side, &c.limb)?;
                clamped.push(ClampCount { model, muscle, below: c.below as usize, above: c.above as usize });
            }
        }
        let excitations: Vec<MuscleSet> =
            excitations.into_iter().map(|(t, m)| m.into_set(&t)).collect::<Result<_, _>>()?;
        // The excitation clamp counts are in the stage's warnings, not in a channel.
        d.muscle_activations = Some(MuscleActivations { sets, clamped, excitations, excitation_clamped: Vec::new() });
    }
    if !fatigue.is_empty() {
        let mut states = FatigueStates::default();
        for (t, acc) in fatigue {
            states.merge(FatigueStates { sets: vec![acc.into_set(&t)?] });
        }
        d.fatigue = Some(states);
    }
    Ok(d)
}

fn push_muscles(
    sets: &mut Vec<(String, Muscles)>,
    topic: &str,
    index: u64,
    model: &str,
    md: impl FnOnce() -> BTreeMap<String, String>,
    frame: pb::MuscleFrame,
) -> Result<(), McapIoError> {
    let k = match sets.iter().position(|(t, _)| t == topic) {
        Some(k) => k,
        None => {
            sets.push((topic.to_string(), Muscles::new(topic, index, model, md())?));
            sets.len() - 1
        }
    };
    sets[k].1.push(topic, index, frame)
}
