//! The raw channels of a [`Session`] as [`ChannelSource`]s, and the `session` record.
//!
//! High-rate analog data (force plates and analog channels at 1–2 kHz) is packed into blocks of
//! one point frame each (`analog rate / point rate` samples, e.g. 20 at 2000/100 Hz): one MCAP
//! message per sample would cost 16 bytes of uncompressed message index per sample, about half
//! the file, and the frame-aligned blocks line up with `/markers` in Foxglove. Each block repeats
//! its first sample in singular fields so the Plot panel can draw the channel at the frame rate
//! without unpacking. Without markers, or when the rates are not in an integer ratio, a block
//! covers 10 ms.

use std::borrow::Cow;
use std::collections::BTreeMap;

use prost::Message as _;

use super::writer::ChannelSource;
use crate::pipeline::products::GroundSource;
use crate::proto::v1 as pb;
use crate::session::{AnalogChannel, Dynamometer, Event, ForcePlate, PointSeries, Session, TimeBase, Vec3};
use crate::units::{Hz, Seconds};

use crate::topics;
// The names these topics had here; the definitions are in [`crate::topics`].
pub use crate::topics::{
    DYNAMOMETER as DYNAMOMETER_TOPIC, EMG_CHANNELS as EMG_CHANNELS_TOPIC, EMG_ENVELOPE as EMG_ENVELOPE_TOPIC,
    EVENTS as EVENTS_TOPIC, SESSION as SESSION_TOPIC,
};

/// Samples per block for a series at `rate` next to point frames at `frame_rate`.
pub fn block_size(rate: Hz, frame_rate: Option<Hz>) -> usize {
    if let Some(fr) = frame_rate.filter(|f| f.0 > 0.0) {
        let ratio = rate.0 / fr.0;
        let k = ratio.round();
        if k >= 1.0 && (ratio - k).abs() < 1e-6 * k {
            return k as usize;
        }
    }
    ((rate.0 / 100.0).round() as usize).max(1)
}

fn v3(v: &Vec3) -> pb::Vector3 {
    pb::Vector3 { x: v.x, y: v.y, z: v.z }
}

fn rate_metadata(tb: &TimeBase, unit: &str) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("rate_hz".to_string(), format!("{}", tb.rate.0));
    m.insert("start_s".to_string(), format!("{}", tb.start.0));
    m.insert("samples".to_string(), tb.len.to_string());
    if !unit.is_empty() {
        m.insert("unit".to_string(), unit.to_string());
    }
    m
}

/// `/markers` and `/model_outputs/<kind>`: one `PointFrame` per frame.
pub struct PointChannel<'a> {
    pub series: &'a PointSeries,
    pub topic: Cow<'a, str>,
}

impl ChannelSource for PointChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(&self.topic)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.PointFrame"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = rate_metadata(&self.series.time, &self.series.unit);
        m.insert("items".to_string(), self.series.names.len().to_string());
        m
    }
    fn len(&self) -> usize {
        self.series.time.len
    }
    fn time(&self, i: usize) -> Seconds {
        self.series.time.time(i)
    }
    fn encode(&self, f: usize, buf: &mut Vec<u8>) {
        // Straight to the wire: no per-frame `Vec` of points, no `String` per point name.
        super::wire::encode_point_frame(self.series, f, buf);
    }
}

/// `/forceplate/<name>`: one `ForcePlateFrame` per block.
pub struct ForcePlateChannel<'a> {
    pub plate: &'a ForcePlate,
    pub block: usize,
    pub topic: String,
}

impl ChannelSource for ForcePlateChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(&self.topic)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.ForcePlateFrame"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = rate_metadata(&self.plate.time, "");
        m.insert("samples_per_message".to_string(), self.block.to_string());
        m.insert("plate_type".to_string(), self.plate.plate_type.to_string());
        m
    }
    fn len(&self) -> usize {
        self.plate.time.len.div_ceil(self.block)
    }
    fn time(&self, b: usize) -> Seconds {
        self.plate.time.time(b * self.block)
    }
    fn encode(&self, b: usize, buf: &mut Vec<u8>) {
        // Straight to the wire: no per-block message with 20 `Vec`s.
        super::wire::encode_plate_block(self.plate, b * self.block, self.block, buf);
    }
}

/// `/analog/<name>`: one `AnalogBlock` per block.
pub struct AnalogChannelSource<'a> {
    pub channel: &'a AnalogChannel,
    pub block: usize,
    pub topic: String,
}

impl ChannelSource for AnalogChannelSource<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(&self.topic)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.AnalogBlock"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = rate_metadata(&self.channel.time, &self.channel.unit);
        m.insert("samples_per_message".to_string(), self.block.to_string());
        if !self.channel.description.is_empty() {
            m.insert("description".to_string(), self.channel.description.clone());
        }
        m
    }
    fn len(&self) -> usize {
        self.channel.time.len.div_ceil(self.block)
    }
    fn time(&self, b: usize) -> Seconds {
        self.channel.time.time(b * self.block)
    }
    fn encode(&self, b: usize, buf: &mut Vec<u8>) {
        // Straight to the wire: no copy of the block's samples, name and unit.
        super::wire::encode_analog_block(self.channel, b * self.block, self.block, buf);
    }
}

/// `/events`: one `Event` per event, in time order.
pub struct EventChannel<'a> {
    pub events: Vec<&'a Event>,
}

impl<'a> EventChannel<'a> {
    pub fn new(events: &'a [Event]) -> Self {
        let mut events: Vec<&Event> = events.iter().collect();
        events.sort_by(|a, b| a.time.0.total_cmp(&b.time.0));
        Self { events }
    }
}

impl ChannelSource for EventChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(EVENTS_TOPIC)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.Event"
    }
    fn len(&self) -> usize {
        self.events.len()
    }
    fn time(&self, i: usize) -> Seconds {
        self.events[i].time
    }
    fn encode(&self, i: usize, buf: &mut Vec<u8>) {
        let e = self.events[i];
        let msg = pb::Event {
            time_s: e.time.0,
            context: e.context.clone(),
            label: e.label.clone(),
            description: e.description.clone(),
            subject: e.subject.clone(),
        };
        msg.encode(buf).ok();
    }
}

/// `/dynamometer`: one `DynamometerSample` per sample.
pub struct DynamometerChannel<'a> {
    pub dyn_: &'a Dynamometer,
}

impl ChannelSource for DynamometerChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(DYNAMOMETER_TOPIC)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.DynamometerSample"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        rate_metadata(&self.dyn_.time, "N")
    }
    fn len(&self) -> usize {
        self.dyn_.time.len
    }
    fn time(&self, i: usize) -> Seconds {
        self.dyn_.time.time(i)
    }
    fn encode(&self, i: usize, buf: &mut Vec<u8>) {
        let d = self.dyn_;
        let torque = d.torque.as_ref().and_then(|t| t.get(i));
        let msg = pb::DynamometerSample {
            time_s: d.time.time(i).0,
            force: d.force.get(i).map(v3),
            torque: torque.map(v3),
            has_torque: torque.is_some(),
            label: d.label.get(i).cloned().unwrap_or_default(),
        };
        msg.encode(buf).ok();
    }
}

/// `/session`: the session record, once at t = 0.
pub struct SessionChannel {
    pub encoded: Vec<u8>,
}

impl ChannelSource for SessionChannel {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(SESSION_TOPIC)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.Session"
    }
    fn len(&self) -> usize {
        1
    }
    fn time(&self, _i: usize) -> Seconds {
        Seconds(0.0)
    }
    fn encode(&self, _i: usize, buf: &mut Vec<u8>) {
        buf.extend_from_slice(&self.encoded);
    }
}

/// All raw channels of a session, in a fixed order: session, points, plates, analogs, events,
/// dynamometer.
pub struct RawChannels<'a> {
    pub session: SessionChannel,
    pub points: Vec<PointChannel<'a>>,
    pub plates: Vec<ForcePlateChannel<'a>>,
    pub analogs: Vec<AnalogChannelSource<'a>>,
    pub events: Option<EventChannel<'a>>,
    pub dynamometer: Option<DynamometerChannel<'a>>,
}

impl<'a> RawChannels<'a> {
    pub fn new(session: &'a Session) -> Self {
        let frame_rate = session.markers().or(session.points.first()).map(|p| p.time.rate);
        let points =
            session.points.iter().map(|p| PointChannel { series: p, topic: Cow::Borrowed(p.kind.topic()) }).collect();
        let plates = session
            .force_plates
            .iter()
            .enumerate()
            .map(|(k, p)| ForcePlateChannel {
                plate: p,
                block: block_size(p.time.rate, frame_rate),
                topic: topics::forceplate_at(k, &p.name),
            })
            .collect();
        let analogs = session
            .analogs
            .iter()
            .map(|a| AnalogChannelSource {
                channel: a,
                block: block_size(a.time.rate, frame_rate),
                topic: topics::analog(&a.name),
            })
            .collect();
        let events = (!session.events.is_empty()).then(|| EventChannel::new(&session.events));
        let dynamometer = session.dynamometer.as_ref().map(|d| DynamometerChannel { dyn_: d });
        let record = session_record(session);
        Self {
            session: SessionChannel { encoded: record.encode_to_vec() },
            points,
            plates,
            analogs,
            events,
            dynamometer,
        }
    }

    /// The channels in writing order.
    pub fn sources(&self) -> Vec<&dyn ChannelSource> {
        let mut v: Vec<&dyn ChannelSource> = vec![&self.session];
        v.extend(self.points.iter().map(|c| c as &dyn ChannelSource));
        v.extend(self.plates.iter().map(|c| c as &dyn ChannelSource));
        v.extend(self.analogs.iter().map(|c| c as &dyn ChannelSource));
        if let Some(e) = &self.events {
            v.push(e);
        }
        if let Some(d) = &self.dynamometer {
            v.push(d);
        }
        v
    }
}

fn series_info(topic: String, tb: &TimeBase, unit: &str, names: Vec<String>) -> pb::SeriesInfo {
    pb::SeriesInfo {
        topic,
        rate_hz: tb.rate.0,
        start_s: tb.start.0,
        samples: tb.len as u64,
        unit: unit.to_string(),
        names,
        plate_type: 0,
        corners: Vec::new(),
    }
}

/// The `/session` message of a session.
pub fn session_record(session: &Session) -> pb::Session {
    let m = &session.meta;
    let s = &m.subject;
    let subject = pb::Subject {
        name: s.name.clone().unwrap_or_default(),
        body_mass_kg: s.body_mass,
        height_m: s.height,
        leg_length_left_m: s.leg_length_left,
        leg_length_right_m: s.leg_length_right,
        knee_width_left_m: s.knee_width_left,
        knee_width_right_m: s.knee_width_right,
        ankle_width_left_m: s.ankle_width_left,
        ankle_width_right_m: s.ankle_width_right,
        other: s.other.iter().map(|(k, v)| (k.clone(), *v)).collect(),
    };
    let mut series = Vec::new();
    for p in &session.points {
        series.push(series_info(p.kind.topic().to_string(), &p.time, &p.unit, p.names.clone()));
    }
    for (k, p) in session.force_plates.iter().enumerate() {
        let mut info = series_info(topics::forceplate_at(k, &p.name), &p.time, "", vec![p.name.clone()]);
        info.plate_type = u32::from(p.plate_type);
        if let Some(c) = &p.corners {
            info.corners = c.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
        }
        series.push(info);
    }
    for a in &session.analogs {
        series.push(series_info(
            topics::analog(&a.name),
            &a.time,
            &a.unit,
            vec![a.name.clone(), a.description.clone()],
        ));
    }
    if let Some(d) = &session.dynamometer {
        series.push(series_info(DYNAMOMETER_TOPIC.to_string(), &d.time, "N", Vec::new()));
    }
    pb::Session {
        start_time_ns: m.start_time_ns,
        first_frame: m.first_frame.unwrap_or(0),
        subject: Some(subject),
        subject_prefixes: m.subject_prefixes.clone(),
        sources: m.sources.iter().map(source_record).collect(),
        vertical_axis: m.lab.vertical.to_string(),
        walking_axis: m.lab.walking.map(|a| a.to_string()).unwrap_or_default(),
        warnings: m.warnings.clone(),
        series,
        written_by: crate::library_id(),
        held_object: m.held_object.as_ref().map(|h| pb::HeldObject { mass_kg: h.mass, segments: h.segments.clone() }),
        recorded_vertical_axis: m.lab.recorded_vertical.map(|a| a.to_string()).unwrap_or_default(),
    }
}

pub fn source_record(s: &crate::session::SourceFile) -> pb::SourceFile {
    pb::SourceFile {
        name: s.name.clone(),
        sha256: s.sha256.clone(),
        size: s.size,
        format: s.format.clone(),
        software: s.software.clone().unwrap_or_default(),
        time_offset_s: s.time_offset.0,
    }
}

/// The flat `session` metadata record (for generic MCAP tools; `/session` is the typed copy).
pub fn session_metadata(session: &Session) -> BTreeMap<String, String> {
    let m = &session.meta;
    let mut out = BTreeMap::new();
    let mut put = |k: String, v: String| {
        out.insert(k, v);
    };
    put("written_by".into(), crate::library_id());
    put("start_time_ns".into(), m.start_time_ns.to_string());
    if let Some(f) = m.first_frame {
        put("first_frame".into(), f.to_string());
    }
    put("lab.vertical_axis".into(), m.lab.vertical.to_string());
    if let Some(w) = m.lab.walking {
        put("lab.walking_axis".into(), w.to_string());
    }
    if let Some(r) = m.lab.recorded_vertical {
        put("lab.recorded_vertical_axis".into(), r.to_string());
    }
    let s = &m.subject;
    if let Some(n) = &s.name {
        put("subject.name".into(), n.clone());
    }
    let opt = [
        ("subject.body_mass_kg", s.body_mass),
        ("subject.height_m", s.height),
        ("subject.leg_length_left_m", s.leg_length_left),
        ("subject.leg_length_right_m", s.leg_length_right),
        ("subject.knee_width_left_m", s.knee_width_left),
        ("subject.knee_width_right_m", s.knee_width_right),
        ("subject.ankle_width_left_m", s.ankle_width_left),
        ("subject.ankle_width_right_m", s.ankle_width_right),
    ];
    for (k, v) in opt {
        if let Some(v) = v {
            put(k.into(), format!("{v}"));
        }
    }
    for (k, v) in &s.other {
        put(format!("subject.other.{k}"), format!("{v}"));
    }
    if !m.subject_prefixes.is_empty() {
        put("subject.prefixes".into(), m.subject_prefixes.join(","));
    }
    for (i, src) in m.sources.iter().enumerate() {
        put(format!("source.{i}.name"), src.name.clone());
        put(format!("source.{i}.sha256"), src.sha256.clone());
        put(format!("source.{i}.size"), src.size.to_string());
        put(format!("source.{i}.format"), src.format.clone());
        if let Some(sw) = &src.software {
            put(format!("source.{i}.software"), sw.clone());
        }
        if src.time_offset.0 != 0.0 {
            put(format!("source.{i}.time_offset_s"), format!("{}", src.time_offset.0));
        }
    }
    if let Some(h) = &m.held_object {
        put("held_object.mass_kg".into(), format!("{}", h.mass));
        put("held_object.segments".into(), h.segments.join(","));
    }
    put("warnings.count".into(), m.warnings.len().to_string());
    for (i, w) in m.warnings.iter().enumerate() {
        put(format!("warning.{i}"), w.clone());
    }
    out
}

/// `/kinematics/segments`: one `SegmentFrame` per frame.
pub struct SegmentChannel<'a> {
    pub segments: &'a [crate::pipeline::products::SegmentFrames],
}

impl ChannelSource for SegmentChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(topics::KINEMATICS_SEGMENTS)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.SegmentFrame"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = self.segments.first().map(|s| rate_metadata(&s.time, "m")).unwrap_or_default();
        m.insert("items".to_string(), self.segments.len().to_string());
        m
    }
    fn len(&self) -> usize {
        self.segments.first().map_or(0, |s| s.time.len)
    }
    fn time(&self, i: usize) -> Seconds {
        self.segments.first().map_or(Seconds(0.0), |s| s.time.time(i))
    }
    fn encode(&self, f: usize, buf: &mut Vec<u8>) {
        let segments = self
            .segments
            .iter()
            .map(|s| {
                let o = s.origin.get(f).copied().unwrap_or_else(crate::session::nan3);
                let valid = s.valid.get(f).copied().unwrap_or(false);
                let q = s
                    .rotation
                    .get(f)
                    .filter(|_| valid)
                    .map(|r| {
                        let rot = nalgebra::Rotation3::from_matrix_unchecked(*r);
                        let q = nalgebra::UnitQuaternion::from_rotation_matrix(&rot);
                        [q.i, q.j, q.k, q.w]
                    })
                    .unwrap_or([f64::NAN; 4]);
                pb::SegmentPose {
                    name: s.name.clone(),
                    x: o.x,
                    y: o.y,
                    z: o.z,
                    qx: q[0],
                    qy: q[1],
                    qz: q[2],
                    qw: q[3],
                    valid,
                }
            })
            .collect();
        let msg = pb::SegmentFrame { frame: f as u64, time_s: self.time(f).0, segments };
        msg.encode(buf).ok();
    }
}

/// `/kinetics/joints` (solution `bottom_up`) and `/kinetics/joints_top_down` (solution
/// `top_down`): one `JointLoadFrame` per frame.
pub struct JointLoadChannel<'a> {
    pub series: &'a crate::pipeline::products::JointLoadSeries,
}

impl ChannelSource for JointLoadChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        match self.series.solution.as_str() {
            "top_down" => Cow::Borrowed(topics::KINETICS_JOINTS_TOP_DOWN),
            _ => Cow::Borrowed(topics::KINETICS_JOINTS),
        }
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.JointLoadFrame"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = rate_metadata(&self.series.time, "N, N.m");
        m.insert("solution".to_string(), self.series.solution.clone());
        m.insert("items".to_string(), self.series.names.len().to_string());
        m
    }
    fn len(&self) -> usize {
        self.series.time.len
    }
    fn time(&self, i: usize) -> Seconds {
        self.series.time.time(i)
    }
    fn encode(&self, f: usize, buf: &mut Vec<u8>) {
        let s = self.series;
        let n = s.names.len();
        let nan = crate::session::nan3();
        let joints = (0..n)
            .map(|k| {
                let i = f * n + k;
                let (fo, mo, ml) = (
                    s.force.get(i).copied().unwrap_or(nan),
                    s.moment.get(i).copied().unwrap_or(nan),
                    s.moment_local.get(i).copied().unwrap_or(nan),
                );
                pb::JointLoad {
                    name: s.names[k].clone(),
                    fx: fo.x,
                    fy: fo.y,
                    fz: fo.z,
                    mx: mo.x,
                    my: mo.y,
                    mz: mo.z,
                    flexion: ml.x,
                    abduction: ml.y,
                    rotation: ml.z,
                    valid: s.valid.get(i).copied().unwrap_or(false),
                    ground_source: match s.source.get(i).copied().unwrap_or_default() {
                        GroundSource::None => pb::GroundReactionSource::None,
                        GroundSource::Plates => pb::GroundReactionSource::Plates,
                        GroundSource::Estimated => pb::GroundReactionSource::Estimated,
                    } as i32,
                }
            })
            .collect();
        let msg =
            pb::JointLoadFrame { frame: f as u64, time_s: s.time.time(f).0, solution: s.solution.clone(), joints };
        msg.encode(buf).ok();
    }
}

/// A record published once at t = 0 (e.g. `/provenance`).
pub struct RecordChannel {
    pub topic: &'static str,
    pub schema: &'static str,
    pub encoded: Vec<u8>,
}

impl ChannelSource for RecordChannel {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(self.topic)
    }
    fn schema_name(&self) -> &str {
        self.schema
    }
    fn len(&self) -> usize {
        1
    }
    fn time(&self, _i: usize) -> Seconds {
        Seconds(0.0)
    }
    fn encode(&self, _i: usize, buf: &mut Vec<u8>) {
        buf.extend_from_slice(&self.encoded);
    }
}

/// `/emg/envelope`: one `EmgEnvelopeFrame` per frame. The channel metadata carries each EMG channel's
/// status and normalisation (`channel.<name>` = `ok; mvc 1.2e-4 V`, also in `/emg/channels`,
/// [`emg_channels_record`]) and, for a name without a side, its description's (`side.<name>` = `left`).
pub struct EmgEnvelopeChannel<'a> {
    pub envelopes: &'a crate::emg::envelope::EmgEnvelopes,
}

impl ChannelSource for EmgEnvelopeChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(EMG_ENVELOPE_TOPIC)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.EmgEnvelopeFrame"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = rate_metadata(&self.envelopes.time, "1");
        for c in &self.envelopes.channels {
            let mut s = format!("{}; {}", c.quality.status.as_str(), c.normalisation.kind());
            if c.normalisation.divisor().is_finite() {
                s.push_str(&format!(" {:.6e} {}", c.normalisation.divisor(), c.unit));
            }
            if !c.quality.reason.is_empty() {
                s.push_str(&format!("; {}", c.quality.reason));
            }
            m.insert(format!("channel.{}", c.name), s);
            m.extend(c.described_side.map(|side| (format!("side.{}", c.name), side.name().to_string())));
        }
        m
    }
    fn len(&self) -> usize {
        self.envelopes.time.len
    }
    fn time(&self, i: usize) -> Seconds {
        self.envelopes.time.time(i)
    }
    fn encode(&self, f: usize, buf: &mut Vec<u8>) {
        let e = self.envelopes;
        let channels = e
            .channels
            .iter()
            .map(|c| pb::EmgValue {
                name: c.name.clone(),
                value: c.values.get(f).copied().unwrap_or(f64::NAN),
                valid: c.valid.get(f).copied().unwrap_or(false),
            })
            .collect();
        let msg = pb::EmgEnvelopeFrame { frame: f as u64, time_s: e.time.time(f).0, channels };
        msg.encode(buf).ok();
    }
}

/// The `/emg/channels` record: status, normalisation and mapping of every EMG channel.
pub fn emg_channels_record(e: &crate::emg::envelope::EmgEnvelopes) -> RecordChannel {
    let (lo, hi) = e.band_pass.map_or((0.0, 0.0), |b| (b.low.0, b.high.map_or(0.0, |h| h.0)));
    let msg = pb::EmgChannels {
        channels: e
            .channels
            .iter()
            .map(|c| pb::EmgChannelInfo {
                unit: c.unit.clone(),
                status: c.quality.status.as_str().to_string(),
                reason: c.quality.reason.clone(),
                normalisation: c.normalisation.kind().to_string(),
                divisor: c.normalisation.divisor(),
                rms: c.quality.rms,
                mains_fraction: c.quality.mains_fraction,
                spectral_flatness: c.quality.flatness,
                low_frequency_fraction: c.quality.low_fraction,
                median_frequency_hz: c.quality.median_frequency,
                ..super::derived_load::name_and_mapping(c)
            })
            .collect(),
        band_low_hz: lo,
        band_high_hz: hi,
    };
    RecordChannel { topic: EMG_CHANNELS_TOPIC, schema: "biomcap.v1.EmgChannels", encoded: msg.encode_to_vec() }
}

/// `/gait/events`: one `GaitEvent` per kinematic contact event, in time order.
pub struct GaitEventChannel<'a> {
    pub events: &'a crate::gait::events::GaitEvents,
}

fn side_name(side: crate::dynamics::Side) -> &'static str {
    if side == crate::dynamics::Side::Left { "left" } else { "right" }
}

impl ChannelSource for GaitEventChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(topics::GAIT_EVENTS)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.GaitEvent"
    }
    fn len(&self) -> usize {
        self.events.events.len()
    }
    fn time(&self, i: usize) -> Seconds {
        Seconds(self.events.events.get(i).map_or(0.0, |e| e.time.max(0.0)))
    }
    fn encode(&self, i: usize, buf: &mut Vec<u8>) {
        let Some(e) = self.events.events.get(i) else { return };
        let kind = match e.kind {
            crate::gait::events::EventKind::TouchDown => "touch_down",
            crate::gait::events::EventKind::ToeOff => "toe_off",
        };
        pb::GaitEvent { time_s: e.time, side: side_name(e.side).into(), kind: kind.into() }.encode(buf).ok();
    }
}

/// `/gait/phase`: one `GaitPhase` per frame; metadata: the time base, then `extra_metadata` (walking direction).
pub struct GaitPhaseChannel {
    pub time: TimeBase,
    pub phases: Vec<crate::gait::split::Phase>,
    pub extra_metadata: BTreeMap<String, String>,
}

impl ChannelSource for GaitPhaseChannel {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(topics::GAIT_PHASE)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.GaitPhase"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        rate_metadata(&self.time, "").into_iter().chain(self.extra_metadata.clone()).collect()
    }
    fn len(&self) -> usize {
        self.phases.len()
    }
    fn time(&self, f: usize) -> Seconds {
        self.time.time(f)
    }
    fn encode(&self, f: usize, buf: &mut Vec<u8>) {
        use crate::{dynamics::Side, gait::split::Phase};
        let (phase, leading) = match self.phases.get(f) {
            Some(Phase::Single(Side::Left)) => ("single_left", ""),
            Some(Phase::Single(Side::Right)) => ("single_right", ""),
            Some(Phase::Double { leading, .. }) => ("double", side_name(*leading)),
            Some(Phase::Flight) => ("flight", ""),
            _ => ("unknown", ""),
        };
        pb::GaitPhase { time_s: self.time.time(f).0, frame: f as u64, phase: phase.into(), leading: leading.into() }
            .encode(buf)
            .ok();
    }
}
