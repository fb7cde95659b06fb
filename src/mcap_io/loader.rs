//! Reading an MCAP file written by biomcap back into a [`Session`].
//!
//! The `/session` message gives each series its time base and names; the data topics fill the
//! samples. Topics we do not know (derived channels, scenes) are counted and left alone.

use std::collections::BTreeMap;
use std::path::Path;

use super::McapIoError;
use crate::proto::v1 as pb;
use crate::session::{
    AnalogChannel, Axis, Dynamometer, Event, ForcePlate, LabAxes, PointKind, PointSeries, Session, SessionMeta,
    SourceFile, Subject, TimeBase, Vec3,
};
use crate::topics::{
    ANALOG_PREFIX, DYNAMOMETER as DYNAMOMETER_TOPIC, EVENTS as EVENTS_TOPIC, FORCEPLATE_PREFIX,
    SESSION as SESSION_TOPIC,
};
use crate::units::{Hz, Seconds};

/// The topic of the provenance record written by `process` (its name here before
/// [`crate::topics`]).
pub use crate::topics::PROVENANCE as PROVENANCE_TOPIC;

/// A file read back: its session, its provenance (derived files), and what else it holds.
#[derive(Debug, Clone, Default)]
pub struct LoadedFile {
    pub session: Session,
    /// The `/session` record as stored.
    pub record: Option<pb::Session>,
    pub provenance: Option<pb::Provenance>,
    /// Message counts of topics that are not raw session channels.
    pub other_topics: BTreeMap<String, u64>,
}

/// Reads and loads an MCAP file.
pub fn load_file(path: &Path) -> Result<LoadedFile, McapIoError> {
    let bytes = std::fs::read(path).map_err(|source| McapIoError::Io { path: path.to_path_buf(), source })?;
    load_bytes(&bytes).map_err(|e| e.with_path(path))
}

#[derive(Default)]
struct PointsAcc {
    names: Vec<String>,
    unit: String,
    first_time: Option<f64>,
    values: Vec<Vec3>,
    valid: Vec<bool>,
    residual: Vec<f64>,
    mask: Vec<u8>,
    frames: usize,
}

impl PointsAcc {
    /// Appends one `PointFrame` decoded by prost (the first frame also gives the names, unit and
    /// start time).
    fn push_decoded(&mut self, f: &pb::PointFrame) {
        if self.frames == 0 {
            self.names = f.points.iter().map(|p| p.name.clone()).collect();
            self.unit = f.unit.clone();
            self.first_time = Some(f.time_s);
        }
        for p in &f.points {
            self.values.push(Vec3::new(p.x, p.y, p.z));
            self.valid.push(p.valid);
            self.residual.push(p.residual);
            self.mask.push(u8::try_from(p.camera_mask).unwrap_or(u8::MAX));
        }
    }

    /// Appends one `PointFrame` read straight from its protobuf bytes, the same values prost
    /// would decode, without building the message: prost allocates a `String` per point name per
    /// frame, the largest allocation cost of loading (issue #19); here the names are read once,
    /// from the first frame (later frames' names are checked to be UTF-8, as prost checks, and
    /// not kept: the loader has always taken the first frame's). False, with nothing appended,
    /// when the bytes are not in the form read here (a field of an unexpected wire type, a
    /// truncated or overlong varint, a group): the caller then decodes with prost.
    fn push_wire(&mut self, data: &[u8]) -> bool {
        let lens = (self.names.len(), self.values.len());
        let ok = self.read_frame(data).is_some();
        if !ok {
            if self.frames == 0 {
                self.names.truncate(lens.0);
            }
            self.values.truncate(lens.1);
            self.valid.truncate(lens.1);
            self.residual.truncate(lens.1);
            self.mask.truncate(lens.1);
        }
        ok
    }

    fn read_frame(&mut self, data: &[u8]) -> Option<()> {
        let first = self.frames == 0;
        let mut r = WireReader(data);
        let (mut time, mut unit) = (0.0, "");
        while !r.0.is_empty() {
            match r.key()? {
                (1, 0) => {
                    r.varint()?;
                }
                (2, 1) => time = r.double()?,
                (3, 2) => unit = std::str::from_utf8(r.bytes()?).ok()?,
                (4, 2) => self.read_point(r.bytes()?, first)?,
                (_, wire) => r.skip(wire)?,
            }
        }
        if first {
            self.unit = unit.to_string();
            self.first_time = Some(time);
        }
        Some(())
    }

    fn read_point(&mut self, data: &[u8], first: bool) -> Option<()> {
        let mut r = WireReader(data);
        let (mut name, mut v, mut valid, mut residual, mut mask) = ("", Vec3::zeros(), false, 0.0, 0u32);
        while !r.0.is_empty() {
            match r.key()? {
                (1, 2) => name = std::str::from_utf8(r.bytes()?).ok()?,
                (2, 1) => v.x = r.double()?,
                (3, 1) => v.y = r.double()?,
                (4, 1) => v.z = r.double()?,
                (5, 0) => valid = r.varint()? != 0,
                (6, 1) => residual = r.double()?,
                // uint32 from a varint: prost keeps the low 32 bits.
                (7, 0) => mask = r.varint()? as u32,
                (_, wire) => r.skip(wire)?,
            }
        }
        if first {
            self.names.push(name.to_string());
        }
        self.values.push(v);
        self.valid.push(valid);
        self.residual.push(residual);
        self.mask.push(u8::try_from(mask).unwrap_or(u8::MAX));
        Some(())
    }
}

/// Protobuf wire-format reading over a message's bytes; `None` on anything malformed.
struct WireReader<'a>(&'a [u8]);

impl<'a> WireReader<'a> {
    fn varint(&mut self) -> Option<u64> {
        let mut v = 0u64;
        for (i, &b) in self.0.iter().enumerate().take(10) {
            if i == 9 && b > 1 {
                return None;
            }
            v |= u64::from(b & 0x7f) << (7 * i);
            if b < 0x80 {
                self.0 = &self.0[i + 1..];
                return Some(v);
            }
        }
        None
    }

    /// A field's tag and wire type.
    fn key(&mut self) -> Option<(u64, u8)> {
        let k = self.varint()?;
        let tag = k >> 3;
        (tag > 0 && k <= u64::from(u32::MAX)).then_some((tag, (k & 7) as u8))
    }

    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let (head, rest) = self.0.split_at_checked(n)?;
        self.0 = rest;
        Some(head)
    }

    fn double(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    fn bytes(&mut self) -> Option<&'a [u8]> {
        let n = usize::try_from(self.varint()?).ok()?;
        self.take(n)
    }

    /// Skips an unknown field (groups are left to prost).
    fn skip(&mut self, wire: u8) -> Option<()> {
        match wire {
            0 => self.varint().map(|_| ()),
            1 => self.take(8).map(|_| ()),
            2 => self.bytes().map(|_| ()),
            5 => self.take(4).map(|_| ()),
            _ => None,
        }
    }
}

#[derive(Default)]
pub(crate) struct PlateAcc {
    name: String,
    rate: f64,
    first_time: Option<f64>,
    force: Vec<Vec3>,
    moment: Vec<Vec3>,
    cop: Vec<Vec3>,
    free_moment: Vec<Vec3>,
    valid: Vec<bool>,
    cop_valid: Vec<bool>,
}

impl PlateAcc {
    /// Appends the samples of one `ForcePlateFrame` block (missing values NaN / invalid).
    pub(crate) fn push(&mut self, f: &pb::ForcePlateFrame) {
        if self.first_time.is_none() {
            self.first_time = Some(f.time_s);
            self.rate = f.sample_rate;
            self.name = f.name.clone();
        }
        let get = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        for i in 0..f.force_x.len() {
            self.force.push(Vec3::new(get(&f.force_x, i), get(&f.force_y, i), get(&f.force_z, i)));
            self.moment.push(Vec3::new(get(&f.moment_x, i), get(&f.moment_y, i), get(&f.moment_z, i)));
            self.cop.push(Vec3::new(get(&f.cop_x, i), get(&f.cop_y, i), get(&f.cop_z, i)));
            self.free_moment.push(Vec3::new(
                get(&f.free_moment_x, i),
                get(&f.free_moment_y, i),
                get(&f.free_moment_z, i),
            ));
            self.valid.push(f.sample_valid.get(i).copied().unwrap_or(false));
            self.cop_valid.push(f.sample_cop_valid.get(i).copied().unwrap_or(false));
        }
    }

    /// The time base the blocks themselves give (first block's time, its sample rate).
    pub(crate) fn own_time(&self) -> TimeBase {
        TimeBase::new(Hz(self.rate), Seconds(self.first_time.unwrap_or(0.0)), self.force.len())
    }

    pub(crate) fn into_plate(self, time: TimeBase, plate_type: u16, corners: Option<[Vec3; 4]>) -> ForcePlate {
        ForcePlate {
            name: self.name,
            plate_type,
            corners,
            time,
            force: fit(self.force),
            moment: fit(self.moment),
            cop: fit(self.cop),
            free_moment: fit(self.free_moment),
            valid: fit(self.valid),
            cop_valid: fit(self.cop_valid),
        }
    }
}

/// `v` without the spare capacity its growth left (up to as much again as it holds): the
/// session is kept for the whole of `process`, and this slack was a third of its heap (heaptrack
/// of `process` on HC030A22: 10.1 MB held for a 6.8 MiB decoded session; issue #19, peak RSS).
fn fit<T>(mut v: Vec<T>) -> Vec<T> {
    v.shrink_to_fit();
    v
}

#[derive(Default)]
struct AnalogAcc {
    name: String,
    unit: String,
    rate: f64,
    first_time: Option<f64>,
    samples: Vec<f64>,
}

#[derive(Default)]
struct DynAcc {
    times: Vec<f64>,
    force: Vec<Vec3>,
    torque: Vec<Vec3>,
    has_torque: bool,
    label: Vec<String>,
}

/// Calls `f` with every message of an MCAP file in log order: its topic, its index within that
/// topic (for error messages) and its bytes. The first error, of the file or of `f`, stops it.
pub(crate) fn for_each_message<E: From<McapIoError>>(
    bytes: &[u8],
    f: impl FnMut(&str, u64, &[u8]) -> Result<(), E>,
) -> Result<(), E> {
    for_each_message_tapped(bytes, |_| {}, f)
}

/// [`for_each_message`], showing each whole message (channel, log time, bytes) to `tap` first.
fn for_each_message_tapped<E: From<McapIoError>>(
    bytes: &[u8],
    mut tap: impl FnMut(&mcap::Message<'_>),
    mut f: impl FnMut(&str, u64, &[u8]) -> Result<(), E>,
) -> Result<(), E> {
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for msg in super::read::messages(bytes) {
        let msg = msg.map_err(McapIoError::from)?;
        tap(&msg);
        let topic = msg.channel.topic.as_str();
        let c = counts.entry(topic.to_string()).or_insert(0);
        let index = *c;
        *c += 1;
        f(topic, index, msg.data.as_ref())?;
    }
    Ok(())
}

/// A message of `topic` (its `index`-th) decoded as `M`, or an error naming both.
pub(crate) fn decode<M: prost::Message + Default>(topic: &str, index: u64, data: &[u8]) -> Result<M, McapIoError> {
    M::decode(data).map_err(|e| McapIoError::Decode {
        path: None,
        topic: topic.to_string(),
        index,
        what: e.to_string(),
    })
}

fn vec3(v: &Option<pb::Vector3>) -> Vec3 {
    v.as_ref().map_or_else(crate::session::nan3, |v| Vec3::new(v.x, v.y, v.z))
}

fn point_kind(topic: &str) -> Option<PointKind> {
    PointKind::all().into_iter().find(|k| k.topic() == topic)
}

/// Loads a session from MCAP bytes.
pub fn load_bytes(bytes: &[u8]) -> Result<LoadedFile, McapIoError> {
    load_bytes_tapped(bytes, |_| {})
}

/// Loads a session from MCAP bytes and, when they can be copied as stored
/// ([`super::copy::RawCopy::plan`]), keeps the raw channels' messages for writing them again
/// unchanged: one pass over the file for both.
pub fn load_bytes_with_copy(bytes: &[u8]) -> Result<(LoadedFile, Option<super::copy::RawCopy<'_>>), McapIoError> {
    let mut copy = super::copy::RawCopy::plan(bytes)?;
    let loaded = load_bytes_tapped(bytes, |m| {
        if let Some(c) = copy.as_mut() {
            c.keep(m);
        }
    })?;
    Ok((loaded, copy.and_then(super::copy::RawCopy::complete)))
}

fn load_bytes_tapped(bytes: &[u8], tap: impl FnMut(&mcap::Message<'_>)) -> Result<LoadedFile, McapIoError> {
    let mut record: Option<pb::Session> = None;
    let mut provenance = None;
    let mut points: BTreeMap<String, PointsAcc> = BTreeMap::new();
    let mut plates: BTreeMap<String, PlateAcc> = BTreeMap::new();
    let mut analogs: BTreeMap<String, AnalogAcc> = BTreeMap::new();
    let mut events = Vec::new();
    let mut dyn_acc: Option<DynAcc> = None;
    let mut other: BTreeMap<String, u64> = BTreeMap::new();

    for_each_message_tapped(bytes, tap, |topic, index, data| -> Result<(), McapIoError> {
        if topic == SESSION_TOPIC {
            record = Some(decode(topic, index, data)?);
        } else if topic == PROVENANCE_TOPIC {
            provenance = Some(decode(topic, index, data)?);
        } else if point_kind(topic).is_some() {
            let acc = points.entry(topic.to_string()).or_default();
            if !acc.push_wire(data) {
                // Not the plain form `push_wire` reads: prost decides (and names the error).
                let f: pb::PointFrame = decode(topic, index, data)?;
                acc.push_decoded(&f);
            }
            if acc.values.len() != (acc.frames + 1) * acc.names.len() {
                let got = acc.values.len() - acc.frames * acc.names.len();
                return Err(McapIoError::Decode {
                    path: None,
                    topic: topic.to_string(),
                    index,
                    what: format!("{got} points where earlier frames had {}", acc.names.len()),
                });
            }
            acc.frames += 1;
        } else if let Some(name) = topic.strip_prefix(FORCEPLATE_PREFIX) {
            let f: pb::ForcePlateFrame = decode(topic, index, data)?;
            plates.entry(name.to_string()).or_default().push(&f);
        } else if let Some(name) = topic.strip_prefix(ANALOG_PREFIX) {
            let b: pb::AnalogBlock = decode(topic, index, data)?;
            let acc = analogs.entry(name.to_string()).or_default();
            if acc.first_time.is_none() {
                acc.first_time = Some(b.time_s);
                acc.rate = b.sample_rate;
                acc.name = b.name.clone();
                acc.unit = b.unit.clone();
            }
            acc.samples.extend_from_slice(&b.samples);
        } else if topic == EVENTS_TOPIC {
            let e: pb::Event = decode(topic, index, data)?;
            events.push(Event {
                time: Seconds(e.time_s),
                context: e.context,
                label: e.label,
                description: e.description,
                subject: e.subject,
            });
        } else if topic == DYNAMOMETER_TOPIC {
            let s: pb::DynamometerSample = decode(topic, index, data)?;
            let acc = dyn_acc.get_or_insert_with(DynAcc::default);
            acc.times.push(s.time_s);
            acc.force.push(vec3(&s.force));
            acc.has_torque |= s.has_torque;
            acc.torque.push(vec3(&s.torque));
            acc.label.push(s.label);
        } else {
            *other.entry(topic.to_string()).or_insert(0) += 1;
        }
        Ok(())
    })?;

    let rec = record.clone().ok_or_else(|| McapIoError::Invalid {
        path: None,
        what: "no /session record: not a biomcap session file".to_string(),
    })?;
    let infos: BTreeMap<&str, &pb::SeriesInfo> = rec.series.iter().map(|s| (s.topic.as_str(), s)).collect();
    let timebase = |topic: &str, first: Option<f64>, rate: f64, len: usize| -> Result<TimeBase, McapIoError> {
        let info = infos.get(topic);
        let rate = info.map_or(rate, |i| i.rate_hz);
        let start = info.map_or(first.unwrap_or(0.0), |i| i.start_s);
        check_time_base(topic, rate, start, len)
    };

    let mut session = Session { meta: meta_from_record(&rec), ..Session::default() };
    for kind in PointKind::all() {
        if let Some(acc) = points.remove(kind.topic()) {
            let time = timebase(kind.topic(), acc.first_time, 0.0, acc.frames)?;
            session.points.push(PointSeries {
                kind,
                time,
                names: acc.names,
                unit: acc.unit,
                values: fit(acc.values),
                valid: fit(acc.valid),
                residual: fit(acc.residual),
                camera_mask: fit(acc.mask),
            });
        }
    }
    // Plates and analogs in the order the session record lists them.
    let positions = series_positions(&rec);
    let order = |topic: &str| positions.get(topic).copied().unwrap_or(usize::MAX);
    let mut plate_list: Vec<(String, PlateAcc)> = plates.into_iter().collect();
    plate_list.sort_by_cached_key(|(k, _)| order(&format!("{FORCEPLATE_PREFIX}{k}")));
    for (key, acc) in plate_list {
        let topic = format!("{FORCEPLATE_PREFIX}{key}");
        let info = infos.get(topic.as_str());
        let corners = info.and_then(|i| {
            let c = &i.corners;
            (c.len() == 12).then(|| [0, 1, 2, 3].map(|k| Vec3::new(c[3 * k], c[3 * k + 1], c[3 * k + 2])))
        });
        let time = timebase(&topic, acc.first_time, acc.rate, acc.force.len())?;
        let plate_type = info.map_or(0, |i| u16::try_from(i.plate_type).unwrap_or(0));
        session.force_plates.push(acc.into_plate(time, plate_type, corners));
    }
    let mut analog_list: Vec<(String, AnalogAcc)> = analogs.into_iter().collect();
    analog_list.sort_by_cached_key(|(k, _)| order(&format!("{ANALOG_PREFIX}{k}")));
    for (key, acc) in analog_list {
        let topic = format!("{ANALOG_PREFIX}{key}");
        let description = infos.get(topic.as_str()).and_then(|i| i.names.get(1).cloned()).unwrap_or_default();
        session.analogs.push(AnalogChannel {
            name: acc.name,
            description,
            unit: acc.unit,
            time: timebase(&topic, acc.first_time, acc.rate, acc.samples.len())?,
            samples: fit(acc.samples),
        });
    }
    session.events = events;
    if let Some(d) = dyn_acc {
        let rate = infos.get(DYNAMOMETER_TOPIC).map_or_else(
            || match d.times.as_slice() {
                [a, b, ..] if b > a => 1.0 / (b - a),
                _ => 0.0,
            },
            |i| i.rate_hz,
        );
        let start = d.times.first().copied().unwrap_or(0.0);
        session.dynamometer = Some(Dynamometer {
            time: check_time_base(DYNAMOMETER_TOPIC, rate, start, d.times.len())?,
            force: d.force,
            torque: d.has_torque.then_some(d.torque),
            label: d.label,
        });
    }
    Ok(LoadedFile { session, record, provenance, other_topics: other })
}

/// Highest sample rate a file may state (Hz); far above any capture system.
pub const MAX_RATE_HZ: f64 = 1e7;
/// Largest start time a file may state (s from the session start); about 317 years.
pub const MAX_START_S: f64 = 1e10;

/// A series' time base as the file states it, checked where it enters: a rate that is finite,
/// not negative, at most [`MAX_RATE_HZ`] and non-zero when there is more than one sample, and a
/// finite start within ±[`MAX_START_S`]. A flipped byte in a rate once reached the stages as a
/// rate of 1e-300 Hz or NaN, and a resampling grid was sized from it.
pub(crate) fn check_time_base(topic: &str, rate: f64, start: f64, len: usize) -> Result<TimeBase, McapIoError> {
    let bad = |what: String| McapIoError::Invalid { path: None, what: format!("topic {topic}: {what}") };
    if !(rate.is_finite() && (0.0..=MAX_RATE_HZ).contains(&rate)) || (rate == 0.0 && len > 1) {
        return Err(bad(format!("sample rate {rate} Hz is out of range (0 < rate ≤ {MAX_RATE_HZ:e} Hz)")));
    }
    if !(start.is_finite() && start.abs() <= MAX_START_S) {
        return Err(bad(format!("start time {start} s is out of range (finite, |t| ≤ {MAX_START_S:e} s)")));
    }
    Ok(TimeBase::new(Hz(rate), Seconds(start), len))
}

/// Each topic's position in the session record's series list (its first, for a repeated
/// topic), for putting plates and analogs in the record's order. One map built once: a scan of
/// the record per sort comparison made loading quadratic in the channel count (a damaged C3D
/// with `ANALOG:USED` 65,534 took 6.5 minutes in `process`).
fn series_positions(rec: &pb::Session) -> BTreeMap<&str, usize> {
    let mut positions = BTreeMap::new();
    for (i, s) in rec.series.iter().enumerate() {
        positions.entry(s.topic.as_str()).or_insert(i);
    }
    positions
}

fn meta_from_record(rec: &pb::Session) -> SessionMeta {
    let s = rec.subject.clone().unwrap_or_default();
    SessionMeta {
        start_time_ns: rec.start_time_ns,
        first_frame: (rec.first_frame > 0).then_some(rec.first_frame),
        subject: Subject {
            name: (!s.name.is_empty()).then_some(s.name),
            body_mass: s.body_mass_kg,
            height: s.height_m,
            leg_length_left: s.leg_length_left_m,
            leg_length_right: s.leg_length_right_m,
            knee_width_left: s.knee_width_left_m,
            knee_width_right: s.knee_width_right_m,
            ankle_width_left: s.ankle_width_left_m,
            ankle_width_right: s.ankle_width_right_m,
            other: s.other.into_iter().collect(),
        },
        subject_prefixes: rec.subject_prefixes.clone(),
        sources: rec
            .sources
            .iter()
            .map(|f| SourceFile {
                name: f.name.clone(),
                sha256: f.sha256.clone(),
                size: f.size,
                format: f.format.clone(),
                software: (!f.software.is_empty()).then(|| f.software.clone()),
                time_offset: Seconds(f.time_offset_s),
            })
            .collect(),
        lab: LabAxes {
            vertical: Axis::parse(&rec.vertical_axis).unwrap_or(Axis::PosZ),
            walking: Axis::parse(&rec.walking_axis),
            recorded_vertical: Axis::parse(&rec.recorded_vertical_axis),
        },
        warnings: rec.warnings.clone(),
        held_object: rec
            .held_object
            .as_ref()
            .map(|h| crate::session::HeldObject { mass: h.mass_kg, segments: h.segments.clone() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message as _;

    fn via_prost(frames: &[Vec<u8>]) -> PointsAcc {
        let mut acc = PointsAcc::default();
        for b in frames {
            acc.push_decoded(&pb::PointFrame::decode(b.as_slice()).unwrap());
            acc.frames += 1;
        }
        acc
    }

    fn same(a: &PointsAcc, b: &PointsAcc) {
        assert_eq!(a.names, b.names);
        assert_eq!(a.unit, b.unit);
        assert_eq!(a.first_time.map(f64::to_bits), b.first_time.map(f64::to_bits));
        let bits =
            |v: &[Vec3]| v.iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect::<Vec<_>>();
        assert_eq!(bits(&a.values), bits(&b.values));
        assert_eq!(a.valid, b.valid);
        assert_eq!(
            a.residual.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
            b.residual.iter().map(|r| r.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(a.mask, b.mask);
    }

    /// The wire reader gives prost's values: defaults left out, NaN and ±0, masks past u8 (kept
    /// as 255) and past u32 (low bits), unknown fields of every wire type, fields out of order;
    /// bytes it does not read (a group, a bad wire type, truncation) are left to prost, with
    /// nothing appended.
    #[test]
    fn wire_reader_matches_prost() {
        let point = |i: u32| pb::Point {
            name: if i == 2 { String::new() } else { format!("P{i}é") },
            x: [0.0, -0.0, f64::NAN, 1.25, -7e-300][i as usize % 5],
            y: f64::from(i) * 0.5,
            z: f64::INFINITY,
            valid: i.is_multiple_of(2),
            residual: if i == 1 { f64::NAN } else { 0.0 },
            camera_mask: [0, 3, 255, 256, u32::MAX][i as usize % 5],
        };
        let mut frames: Vec<Vec<u8>> = (0..3)
            .map(|f| {
                pb::PointFrame {
                    frame: f,
                    time_s: 0.01 * f as f64,
                    unit: "m".into(),
                    points: (0..5).map(point).collect(),
                }
                .encode_to_vec()
            })
            .collect();
        // Unknown fields (varint, fixed64, bytes, fixed32) and a repeated time (the last counts).
        frames[1]
            .extend_from_slice(&[0x48, 0x96, 0x01, 0x51, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f, 0x5a, 1, 7, 0x65, 1, 2, 3, 4]);
        frames[0].extend_from_slice(&[0x11, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f]);
        let mut acc = PointsAcc::default();
        for b in &frames {
            assert!(acc.push_wire(b));
            acc.frames += 1;
        }
        same(&acc, &via_prost(&frames));

        // A group (wire type 3), a bad wire type, a truncated double: not read, nothing kept.
        for bad in [vec![0x4b, 0x4c], vec![0x0e], vec![0x11, 0, 0]] {
            let mut b = frames[2].clone();
            b.extend_from_slice(&bad);
            let mut acc = PointsAcc::default();
            assert!(!acc.push_wire(&b), "{bad:?}");
            assert!(acc.names.is_empty() && acc.values.is_empty() && acc.mask.is_empty());
        }
    }

    #[test]
    fn series_positions_are_first_occurrences_and_fast_for_many_channels() {
        // 200,000 series: the per-comparison scan this replaced needed ~10^11 string compares.
        let n = 200_000;
        let rec = pb::Session {
            series: (0..n)
                .rev()
                .map(|i| pb::SeriesInfo { topic: format!("{ANALOG_PREFIX}{i:06}"), ..Default::default() })
                .chain(std::iter::once(pb::SeriesInfo {
                    topic: format!("{ANALOG_PREFIX}{:06}", 5),
                    ..Default::default()
                }))
                .collect(),
            ..Default::default()
        };
        let t0 = std::time::Instant::now();
        let positions = series_positions(&rec);
        let mut keys: Vec<String> = (0..n).map(|i| format!("{i:06}")).collect();
        keys.sort_by_cached_key(|k| {
            positions.get(format!("{ANALOG_PREFIX}{k}").as_str()).copied().unwrap_or(usize::MAX)
        });
        assert!(t0.elapsed().as_secs_f64() < 30.0, "{:?}", t0.elapsed());
        // The record lists them in reverse; the repeated topic keeps its first position.
        assert_eq!(keys.first().map(String::as_str), Some("199999"));
        assert_eq!(keys.last().map(String::as_str), Some("000000"));
        assert_eq!(positions.get(format!("{ANALOG_PREFIX}{:06}", 5).as_str()), Some(&(n - 1 - 5)));
    }
}
