//! The 512-byte C3D header (block 1), FORMATS.md §1.2. Decoded after the processor type is known.

use super::processor::Processor;

/// One of the up-to-18 header events.
#[derive(Debug, Clone, PartialEq)]
pub struct HeaderEvent {
    /// Seconds, as stored (from capture frame 1).
    pub time: f32,
    pub displayed: bool,
    pub label: String,
}

/// The header words a reader needs. Parameters win where both say something (§1.2 rules).
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// Block (1-based) where the parameter section starts (byte 1).
    pub parameter_block: u8,
    /// Word 2: points per frame.
    pub point_count: u16,
    /// Word 3: analog values per 3-D frame (channels × samples per frame).
    pub analog_words_per_frame: u16,
    /// Word 4: first frame of the original capture (1-based).
    pub first_frame: u16,
    /// Word 5: last frame (Vicon clamps it at 65535).
    pub last_frame: u16,
    /// Word 6.
    pub max_interpolation_gap: u16,
    /// Words 7–8: POINT:SCALE; negative means float storage.
    pub scale: f32,
    /// Word 9: data section start block (1-based).
    pub data_start: u16,
    /// Word 10: analog samples per frame per channel.
    pub analog_samples_per_frame: u16,
    /// Words 11–12: point rate (Hz).
    pub frame_rate: f32,
    pub events: Vec<HeaderEvent>,
}

/// Size of the header block.
pub const BLOCK: usize = 512;

impl Header {
    /// Decodes a header from the first 512 bytes. `block` must be at least 512 bytes long.
    pub fn decode(block: &[u8], p: Processor) -> Option<Header> {
        if block.len() < BLOCK {
            return None;
        }
        let word = |n: usize| p.u16_at(block, 2 * (n - 1)).unwrap_or(0);
        let float = |n: usize| p.f32_at(block, 2 * (n - 1)).unwrap_or(0.0);
        let event_count = usize::from(word(151)).min(18);
        let events = (0..event_count)
            .map(|i| {
                let label_bytes = block.get(396 + 4 * i..400 + 4 * i).unwrap_or(&[]);
                HeaderEvent {
                    time: float(153 + 2 * i),
                    displayed: block.get(376 + i).is_some_and(|&b| b != 0),
                    label: super::parameters::decode_text(label_bytes),
                }
            })
            .collect();
        Some(Header {
            parameter_block: block[0],
            point_count: word(2),
            analog_words_per_frame: word(3),
            first_frame: word(4),
            last_frame: word(5),
            max_interpolation_gap: word(6),
            scale: float(7),
            data_start: word(9),
            analog_samples_per_frame: word(10),
            frame_rate: float(11),
            events,
        })
    }
}
