//! Protobuf encoding of the per-frame raw messages straight from the session: `PointFrame` from
//! a [`PointSeries`], `ForcePlateFrame` from a [`ForcePlate`] and `AnalogBlock` from an
//! [`AnalogChannel`], without building the message first.
//!
//! `PointChannel` wrote each frame by building a `pb::PointFrame` (a `Vec` of points, a cloned
//! `String` per point name) and encoding it: two allocations per point per frame, the largest
//! share of allocation in `import` (issue #19). The bytes written here are those prost writes for
//! the same message, field for field (fields in tag order, proto3 defaults left out with prost's
//! own test, `value != 0.0`, so `-0.0` is left out as prost leaves it): the unit test holds the
//! two encoders to the same bytes, NaN, ±0 and infinities included.
//!
//! The plate and analog blocks were built as `pb::ForcePlateFrame` (18 `Vec<f64>`, two
//! `Vec<bool>` and a name per block) and `pb::AnalogBlock` (a copy of the samples, name and
//! unit per block): after the points, the largest allocation and copying cost of `import`
//! (issue #19). Packed repeated fields are written as prost writes them: key, byte length,
//! values; left out when empty.

use prost::encoding::{encode_varint, encoded_len_varint};

use crate::session::{AnalogChannel, ForcePlate, PointSeries, Vec3};

// Keys (tag << 3 | wire type) of the fields of `Point` and `PointFrame` (points.proto).
const POINT_NAME: u8 = (1 << 3) | 2;
const POINT_X: u8 = (2 << 3) | 1;
const POINT_Y: u8 = (3 << 3) | 1;
const POINT_Z: u8 = (4 << 3) | 1;
const POINT_VALID: u8 = 5 << 3;
const POINT_RESIDUAL: u8 = (6 << 3) | 1;
const POINT_CAMERA_MASK: u8 = 7 << 3;
const FRAME_FRAME: u8 = 1 << 3;
const FRAME_TIME: u8 = (2 << 3) | 1;
const FRAME_UNIT: u8 = (3 << 3) | 2;
const FRAME_POINTS: u8 = (4 << 3) | 2;

/// One point's fields, as `pb::Point` holds them.
struct PointFields<'a> {
    name: &'a str,
    x: f64,
    y: f64,
    z: f64,
    valid: bool,
    residual: f64,
    camera_mask: u32,
}

fn string_len(s: &str) -> usize {
    if s.is_empty() { 0 } else { 1 + encoded_len_varint(s.len() as u64) + s.len() }
}

fn double_len(v: f64) -> usize {
    if v != 0.0 { 9 } else { 0 }
}

impl PointFields<'_> {
    fn encoded_len(&self) -> usize {
        string_len(self.name)
            + double_len(self.x)
            + double_len(self.y)
            + double_len(self.z)
            + if self.valid { 2 } else { 0 }
            + double_len(self.residual)
            + if self.camera_mask != 0 { 1 + encoded_len_varint(u64::from(self.camera_mask)) } else { 0 }
    }

    fn encode(&self, buf: &mut Vec<u8>) {
        put_string(buf, POINT_NAME, self.name);
        put_double(buf, POINT_X, self.x);
        put_double(buf, POINT_Y, self.y);
        put_double(buf, POINT_Z, self.z);
        if self.valid {
            buf.extend_from_slice(&[POINT_VALID, 1]);
        }
        put_double(buf, POINT_RESIDUAL, self.residual);
        if self.camera_mask != 0 {
            buf.push(POINT_CAMERA_MASK);
            encode_varint(u64::from(self.camera_mask), buf);
        }
    }
}

fn put_string(buf: &mut Vec<u8>, key: u8, s: &str) {
    if !s.is_empty() {
        buf.push(key);
        encode_varint(s.len() as u64, buf);
        buf.extend_from_slice(s.as_bytes());
    }
}

fn put_double(buf: &mut Vec<u8>, key: u8, v: f64) {
    if v != 0.0 {
        buf.push(key);
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

fn point(s: &PointSeries, f: usize, p: usize) -> PointFields<'_> {
    let i = f * s.names.len() + p;
    let v = s.values.get(i).copied().unwrap_or_else(crate::session::nan3);
    PointFields {
        name: &s.names[p],
        x: v.x,
        y: v.y,
        z: v.z,
        valid: s.valid.get(i).copied().unwrap_or(false),
        residual: s.residual.get(i).copied().unwrap_or(f64::NAN),
        camera_mask: u32::from(s.camera_mask.get(i).copied().unwrap_or(0)),
    }
}

/// Appends the `PointFrame` of frame `f` of `s` to `buf`: the bytes of
/// `pb::PointFrame { frame: f, time_s, unit, points }.encode(buf)`.
pub fn encode_point_frame(s: &PointSeries, f: usize, buf: &mut Vec<u8>) {
    let frame = f as u64;
    if frame != 0 {
        buf.push(FRAME_FRAME);
        encode_varint(frame, buf);
    }
    put_double(buf, FRAME_TIME, s.time.time(f).0);
    put_string(buf, FRAME_UNIT, &s.unit);
    for p in 0..s.names.len() {
        let fields = point(s, f, p);
        buf.push(FRAME_POINTS);
        encode_varint(fields.encoded_len() as u64, buf);
        fields.encode(buf);
    }
}

/// Key of field `tag` with wire type `wire` (a varint: two bytes from tag 16 on).
fn put_key(buf: &mut Vec<u8>, tag: u32, wire: u8) {
    encode_varint(u64::from((tag << 3) | u32::from(wire)), buf);
}

/// A packed `repeated double` of `n` values (left out when empty, as prost does).
fn put_packed_doubles(buf: &mut Vec<u8>, tag: u32, n: usize, values: impl Iterator<Item = f64>) {
    if n == 0 {
        return;
    }
    put_key(buf, tag, 2);
    encode_varint(8 * n as u64, buf);
    for v in values.take(n) {
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// A packed `repeated bool` of `n` values (left out when empty).
fn put_packed_bools(buf: &mut Vec<u8>, tag: u32, n: usize, values: impl Iterator<Item = bool>) {
    if n == 0 {
        return;
    }
    put_key(buf, tag, 2);
    encode_varint(n as u64, buf);
    buf.extend(values.take(n).map(u8::from));
}

/// A `Vector3` message field (tags below 16), written when present even if all zero.
fn put_vector3(buf: &mut Vec<u8>, key: u8, v: Option<&Vec3>) {
    let Some(v) = v else { return };
    buf.push(key);
    encode_varint((double_len(v.x) + double_len(v.y) + double_len(v.z)) as u64, buf);
    put_double(buf, 1 << 3 | 1, v.x);
    put_double(buf, 2 << 3 | 1, v.y);
    put_double(buf, 3 << 3 | 1, v.z);
}

/// Appends the `ForcePlateFrame` of samples `first .. first + count` of `plate` (clipped to
/// its time base) to `buf`: the bytes prost writes for the message the channel built before
/// (each packed column NaN where a vector is shorter than the time base, `false` for flags;
/// the singular fields from sample `first`, absent when there is none).
pub fn encode_plate_block(plate: &ForcePlate, first: usize, count: usize, buf: &mut Vec<u8>) {
    let end = (first + count).min(plate.time.len);
    let n = end.saturating_sub(first);
    put_string(buf, 1 << 3 | 2, &plate.name);
    put_double(buf, 2 << 3 | 1, plate.time.time(first).0);
    put_double(buf, 3 << 3 | 1, plate.time.rate.0);
    put_vector3(buf, 4 << 3 | 2, plate.force.get(first));
    put_vector3(buf, 5 << 3 | 2, plate.moment.get(first));
    put_vector3(buf, 6 << 3 | 2, plate.cop.get(first));
    put_vector3(buf, 7 << 3 | 2, plate.free_moment.get(first));
    if plate.valid.get(first).copied().unwrap_or(false) {
        buf.extend_from_slice(&[8 << 3, 1]);
    }
    if plate.cop_valid.get(first).copied().unwrap_or(false) {
        buf.extend_from_slice(&[9 << 3, 1]);
    }
    let columns: [&[Vec3]; 4] = [&plate.force, &plate.moment, &plate.cop, &plate.free_moment];
    for (c, v) in columns.iter().enumerate() {
        for k in 0..3 {
            let tag = 10 + 3 * c as u32 + k as u32;
            put_packed_doubles(buf, tag, n, (first..end).map(|i| v.get(i).map_or(f64::NAN, |x| x[k])));
        }
    }
    for (tag, flags) in [(22, &plate.valid), (23, &plate.cop_valid)] {
        put_packed_bools(buf, tag, n, (first..end).map(|i| flags.get(i).copied().unwrap_or(false)));
    }
}

/// Appends the `AnalogBlock` of samples `first .. first + count` of `c` (clipped to its
/// samples) to `buf`: the bytes prost writes for the message the channel built before.
pub fn encode_analog_block(c: &AnalogChannel, first: usize, count: usize, buf: &mut Vec<u8>) {
    let end = (first + count).min(c.samples.len());
    let samples = c.samples.get(first..end).unwrap_or(&[]);
    put_string(buf, 1 << 3 | 2, &c.name);
    put_string(buf, 2 << 3 | 2, &c.unit);
    put_double(buf, 3 << 3 | 1, c.time.time(first).0);
    put_double(buf, 4 << 3 | 1, c.time.rate.0);
    put_double(buf, 5 << 3 | 1, samples.first().copied().unwrap_or(f64::NAN));
    put_packed_doubles(buf, 6, samples.len(), samples.iter().copied());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto::v1 as pb;
    use crate::session::{PointKind, TimeBase, Vec3};
    use crate::units::{Hz, Seconds};
    use prost::Message as _;

    /// What prost writes for the same frame (the encoder `PointChannel` used before).
    fn prost_bytes(s: &PointSeries, f: usize) -> Vec<u8> {
        let n = s.names.len();
        let points = (0..n)
            .map(|p| {
                let i = f * n + p;
                let v = s.values.get(i).copied().unwrap_or_else(crate::session::nan3);
                pb::Point {
                    name: s.names[p].clone(),
                    x: v.x,
                    y: v.y,
                    z: v.z,
                    valid: s.valid.get(i).copied().unwrap_or(false),
                    residual: s.residual.get(i).copied().unwrap_or(f64::NAN),
                    camera_mask: u32::from(s.camera_mask.get(i).copied().unwrap_or(0)),
                }
            })
            .collect();
        pb::PointFrame { frame: f as u64, time_s: s.time.time(f).0, unit: s.unit.clone(), points }.encode_to_vec()
    }

    #[test]
    fn same_bytes_as_prost_for_every_kind_of_value() {
        let odd = [0.0, -0.0, 1.5, -2.25e-300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300];
        let names: Vec<String> =
            ["LASI", "", "a name longer than one hundred and twenty-eight bytes ".repeat(3).as_str()]
                .iter()
                .map(|s| s.to_string())
                .collect();
        let frames = 200;
        let n = names.len();
        let mut values = Vec::new();
        let mut valid = Vec::new();
        let mut residual = Vec::new();
        let mut mask = Vec::new();
        for i in 0..frames * n {
            let k = i % odd.len();
            values.push(Vec3::new(odd[k], odd[(k + 3) % odd.len()], odd[(k + 5) % odd.len()]));
            valid.push(i % 3 != 0);
            residual.push(odd[(k + 1) % odd.len()]);
            mask.push((i * 37 % 256) as u8);
        }
        // Missing tails (shorter vectors than frames × points) take the defaults.
        values.truncate(frames * n - 2);
        residual.truncate(frames * n - 5);
        for unit in ["m", ""] {
            let s = PointSeries {
                kind: PointKind::Markers,
                time: TimeBase::new(Hz(100.0), Seconds(-0.5), frames),
                names: names.clone(),
                unit: unit.to_string(),
                values: values.clone(),
                valid: valid.clone(),
                residual: residual.clone(),
                camera_mask: mask.clone(),
            };
            for f in 0..frames {
                let mut buf = vec![0xAB];
                encode_point_frame(&s, f, &mut buf);
                assert_eq!(&buf[1..], prost_bytes(&s, f).as_slice(), "frame {f}, unit {unit:?}");
            }
        }
    }

    /// What prost writes for a plate block (the message `ForcePlateChannel` built before).
    fn prost_plate(plate: &ForcePlate, first: usize, count: usize) -> Vec<u8> {
        let end = (first + count).min(plate.time.len);
        let range = first..end;
        let v3 = |v: &Vec3| pb::Vector3 { x: v.x, y: v.y, z: v.z };
        let col =
            |v: &[Vec3], k: usize| -> Vec<f64> { range.clone().map(|i| v.get(i).map_or(f64::NAN, |x| x[k])).collect() };
        let at = |v: &[Vec3]| v.get(first).map(v3);
        let flag = |v: &[bool]| -> Vec<bool> { range.clone().map(|i| v.get(i).copied().unwrap_or(false)).collect() };
        pb::ForcePlateFrame {
            name: plate.name.clone(),
            time_s: plate.time.time(first).0,
            sample_rate: plate.time.rate.0,
            force: at(&plate.force),
            moment: at(&plate.moment),
            cop: at(&plate.cop),
            free_moment: at(&plate.free_moment),
            valid: plate.valid.get(first).copied().unwrap_or(false),
            cop_valid: plate.cop_valid.get(first).copied().unwrap_or(false),
            force_x: col(&plate.force, 0),
            force_y: col(&plate.force, 1),
            force_z: col(&plate.force, 2),
            moment_x: col(&plate.moment, 0),
            moment_y: col(&plate.moment, 1),
            moment_z: col(&plate.moment, 2),
            cop_x: col(&plate.cop, 0),
            cop_y: col(&plate.cop, 1),
            cop_z: col(&plate.cop, 2),
            free_moment_x: col(&plate.free_moment, 0),
            free_moment_y: col(&plate.free_moment, 1),
            free_moment_z: col(&plate.free_moment, 2),
            sample_valid: flag(&plate.valid),
            sample_cop_valid: flag(&plate.cop_valid),
        }
        .encode_to_vec()
    }

    /// What prost writes for an analog block (the message `AnalogChannelSource` built before).
    fn prost_analog(c: &AnalogChannel, first: usize, count: usize) -> Vec<u8> {
        let end = (first + count).min(c.samples.len());
        let samples = c.samples.get(first..end).unwrap_or(&[]).to_vec();
        pb::AnalogBlock {
            name: c.name.clone(),
            unit: c.unit.clone(),
            time_s: c.time.time(first).0,
            sample_rate: c.time.rate.0,
            value: samples.first().copied().unwrap_or(f64::NAN),
            samples,
        }
        .encode_to_vec()
    }

    /// Plate and analog blocks: the same bytes as prost for NaN, ±0, infinities, all-zero
    /// vectors, vectors shorter than the time base, empty names, a last short block and blocks
    /// past the end.
    #[test]
    fn plate_and_analog_blocks_same_bytes_as_prost() {
        let odd = [0.0, -0.0, 1.5, -2.25e-300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, 0.0];
        let len = 137;
        let v = |shift: usize, n: usize| -> Vec<Vec3> {
            (0..n)
                .map(|i| Vec3::new(odd[(i + shift) % 9], odd[(i * 2 + shift) % 9], odd[(i * 5 + shift) % 9]))
                .collect()
        };
        for (name, short) in [("1", 0), ("", 7)] {
            let plate = ForcePlate {
                name: name.to_string(),
                plate_type: 2,
                corners: None,
                time: TimeBase::new(Hz(1000.0), Seconds(-0.25), len),
                force: v(0, len),
                moment: v(1, len - short),
                cop: v(2, len),
                free_moment: v(3, len - 2 * short),
                valid: (0..len - short).map(|i| i % 3 != 1).collect(),
                cop_valid: (0..len).map(|i| i % 4 == 0).collect(),
            };
            let analog = AnalogChannel {
                name: name.to_string(),
                description: String::new(),
                unit: if short == 0 { "V".into() } else { String::new() },
                time: TimeBase::new(Hz(2000.0), Seconds(0.0), len),
                samples: (0..len - short).map(|i| odd[(i * 7) % 9]).collect(),
            };
            for count in [1, 10, 20] {
                for first in (0..len + 2 * count).step_by(count) {
                    let mut buf = vec![0xAB];
                    encode_plate_block(&plate, first, count, &mut buf);
                    assert_eq!(&buf[1..], prost_plate(&plate, first, count).as_slice(), "plate {first}+{count}");
                    let mut buf = vec![0xCD];
                    encode_analog_block(&analog, first, count, &mut buf);
                    assert_eq!(&buf[1..], prost_analog(&analog, first, count).as_slice(), "analog {first}+{count}");
                }
            }
        }
    }
}
