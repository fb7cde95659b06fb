//! The data section (FORMATS.md §1.5): per frame, `4·P` point words then `S·A` analog words
//! (sample-major), int16 or float32 in the file's processor format. Decoded into preallocated
//! vectors in one pass, with no per-sample allocation.

use super::processor::Processor;

/// Where the data are and how they are laid out, after header/parameter reconciliation.
#[derive(Debug, Clone, PartialEq)]
pub struct DataLayout {
    /// Byte offset of frame 0.
    pub offset: usize,
    /// Points per frame (POINT:USED).
    pub points: usize,
    /// Analog channels (ANALOG:USED).
    pub analog_channels: usize,
    /// Analog samples per point frame.
    pub samples_per_frame: usize,
    /// Frames decoded (complete frames present in the file, at most the declared count).
    pub frames: usize,
    /// Float (POINT:SCALE < 0) or int16 storage.
    pub float: bool,
    /// POINT:SCALE (signed).
    pub scale: f64,
    /// Treat integer analog values as u16 (ANALOG:FORMAT = UNSIGNED).
    pub analog_unsigned: bool,
}

impl DataLayout {
    /// Bytes per stored word.
    pub fn word_bytes(&self) -> usize {
        if self.float { 4 } else { 2 }
    }

    /// Words per frame, `None` on overflow.
    pub fn frame_words(&self) -> Option<usize> {
        self.points.checked_mul(4)?.checked_add(self.samples_per_frame.checked_mul(self.analog_channels)?)
    }

    /// Bytes per frame, `None` on overflow.
    pub fn frame_bytes(&self) -> Option<usize> {
        self.frame_words()?.checked_mul(self.word_bytes())
    }
}

/// Decoded point samples in file units, frame-major (`frame * points + point`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointData {
    pub points: usize,
    pub frames: usize,
    /// X, Y, Z in POINT:UNITS (NaN where invalid).
    pub xyz: Vec<[f64; 3]>,
    /// Mean residual in POINT:UNITS (NaN where invalid).
    pub residual: Vec<f64>,
    /// Cameras that saw the point (bit 0 = camera 1).
    pub camera_mask: Vec<u8>,
    pub valid: Vec<bool>,
}

/// Unscaled analog values, sample-major (`sample * channels + channel`), one sample every
/// 1/ANALOG:RATE seconds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AnalogData {
    pub channels: usize,
    pub samples: usize,
    pub raw: Vec<f64>,
}

/// Decodes word 4 of a float file: the float holds an integer; its low 16 bits read as i16
/// (so Qualisys' 65535.0 and Vicon's −1.0 both mean "invalid"). NaN/inf give −1.
#[inline]
pub fn float_word4(f: f32) -> i16 {
    if !f.is_finite() {
        return -1;
    }
    (f.round() as i64 as u16) as i16
}

/// Residual (in SCALE units, not yet × |SCALE|) and camera mask of a valid word 4.
#[inline]
pub fn split_word4(w: i16) -> (u8, u8) {
    let u = w as u16;
    ((u & 0xFF) as u8, ((u >> 8) & 0x7F) as u8)
}

/// Cortex writes occluded markers as 9 999 999 instead of setting word 4 (FORMATS.md §1.5).
const CORTEX_MISSING: f64 = 9_999_999.0;

/// Decodes all frames of `bytes[layout.offset..]`. The caller guarantees the frames fit.
pub fn decode(bytes: &[u8], layout: &DataLayout, p: Processor) -> (PointData, AnalogData) {
    let n_points = layout.points * layout.frames;
    let n_analog = layout.analog_channels * layout.samples_per_frame * layout.frames;
    let mut pts = PointData {
        points: layout.points,
        frames: layout.frames,
        xyz: Vec::with_capacity(n_points),
        residual: Vec::with_capacity(n_points),
        camera_mask: Vec::with_capacity(n_points),
        valid: Vec::with_capacity(n_points),
    };
    let mut ana = AnalogData {
        channels: layout.analog_channels,
        samples: layout.samples_per_frame * layout.frames,
        raw: Vec::with_capacity(n_analog),
    };
    let Some(frame_bytes) = layout.frame_bytes().filter(|&b| b > 0) else {
        return (pts, ana);
    };
    let Some(data) = bytes.get(layout.offset..) else {
        return (pts, ana);
    };
    let abs_scale = layout.scale.abs();
    let point_bytes = layout.points * 4 * layout.word_bytes();
    for frame in data.chunks_exact(frame_bytes).take(layout.frames) {
        let (point_part, analog_part) = frame.split_at(point_bytes);
        if layout.float {
            for c in point_part.chunks_exact(16) {
                let f = |o: usize| p.f32([c[o], c[o + 1], c[o + 2], c[o + 3]]);
                let xyz = [f64::from(f(0)), f64::from(f(4)), f64::from(f(8))];
                push_point(&mut pts, xyz, float_word4(f(12)), abs_scale);
            }
            for c in analog_part.chunks_exact(4) {
                ana.raw.push(f64::from(p.f32([c[0], c[1], c[2], c[3]])));
            }
        } else {
            for c in point_part.chunks_exact(8) {
                let w = |o: usize| p.i16([c[o], c[o + 1]]);
                let xyz =
                    [f64::from(w(0)) * layout.scale, f64::from(w(2)) * layout.scale, f64::from(w(4)) * layout.scale];
                push_point(&mut pts, xyz, w(6), abs_scale);
            }
            if layout.analog_unsigned {
                for c in analog_part.chunks_exact(2) {
                    ana.raw.push(f64::from(p.u16([c[0], c[1]])));
                }
            } else {
                for c in analog_part.chunks_exact(2) {
                    ana.raw.push(f64::from(p.i16([c[0], c[1]])));
                }
            }
        }
    }
    (pts, ana)
}

#[inline]
fn push_point(pts: &mut PointData, xyz: [f64; 3], w4: i16, abs_scale: f64) {
    let finite = xyz.iter().all(|v| v.is_finite() && v.abs() < CORTEX_MISSING);
    if w4 < 0 || !finite {
        pts.xyz.push([f64::NAN; 3]);
        pts.residual.push(f64::NAN);
        pts.camera_mask.push(0);
        pts.valid.push(false);
    } else {
        let (res, mask) = split_word4(w4);
        pts.xyz.push(xyz);
        pts.residual.push(f64::from(res) * abs_scale);
        pts.camera_mask.push(mask);
        pts.valid.push(true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn word4_float_files() {
        assert_eq!(float_word4(-1.0), -1);
        assert_eq!(float_word4(65535.0), -1);
        assert_eq!(float_word4(-32768.0), i16::MIN);
        assert_eq!(float_word4(15888.0), 0x3E10);
        assert_eq!(float_word4(f32::NAN), -1);
        assert_eq!(float_word4(0.0), 0);
    }

    #[test]
    fn word4_integer_files() {
        // Eb015pi point 0 frame 1: 0x3E10 → residual byte 0x10, cameras 2–6.
        assert_eq!(split_word4(0x3E10), (0x10, 0x3E));
        // Residual bytes ≥ 128 stay positive (Nexus writes up to 253).
        assert_eq!(split_word4(0x00FD), (253, 0));
        assert!(-32768i16 < 0 && (-1i16) < 0);
    }

    #[test]
    fn decode_float_frame_with_invalid_and_cortex() {
        let mut b = Vec::new();
        for v in [1.0f32, 2.0, 3.0, 15888.0, 0.0, 0.0, 0.0, 65535.0, 9_999_999.0, 1.0, 1.0, 0.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&0.5f32.to_le_bytes());
        let layout = DataLayout {
            offset: 0,
            points: 3,
            analog_channels: 1,
            samples_per_frame: 1,
            frames: 1,
            float: true,
            scale: -0.1,
            analog_unsigned: false,
        };
        let (p, a) = decode(&b, &layout, Processor::Intel);
        assert_eq!(p.valid, vec![true, false, false]);
        assert_eq!(p.xyz[0], [1.0, 2.0, 3.0]);
        assert!((p.residual[0] - 1.6).abs() < 1e-12);
        assert_eq!(p.camera_mask[0], 0x3E);
        assert_eq!(a.raw, vec![0.5]);
    }
}
