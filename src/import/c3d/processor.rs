//! Processor types (C3D parameter-header byte 4) and number decoding for each: Intel (little-endian
//! IEEE), DEC/VAX (little-endian integers, VAX F-floats) and SGI/MIPS (big-endian). FORMATS.md §1.4.

/// The machine that wrote the file; decides byte order and float format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Processor {
    /// 84: little-endian integers, IEEE-754 little-endian floats.
    Intel,
    /// 85: little-endian integers, VAX F-floats.
    Dec,
    /// 86: big-endian integers and IEEE-754 floats.
    Mips,
}

impl Processor {
    /// Processor from the parameter-header byte (83 + n).
    pub fn from_byte(b: u8) -> Option<Processor> {
        match b {
            84 => Some(Processor::Intel),
            85 => Some(Processor::Dec),
            86 => Some(Processor::Mips),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Processor::Intel => "Intel",
            Processor::Dec => "DEC",
            Processor::Mips => "MIPS",
        }
    }

    #[inline]
    pub fn u16(self, b: [u8; 2]) -> u16 {
        match self {
            Processor::Mips => u16::from_be_bytes(b),
            _ => u16::from_le_bytes(b),
        }
    }

    #[inline]
    pub fn i16(self, b: [u8; 2]) -> i16 {
        self.u16(b) as i16
    }

    #[inline]
    pub fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => dec_to_f32(b),
        }
    }

    /// Reads a u16 at `offset` of `bytes`, `None` past the end.
    pub fn u16_at(self, bytes: &[u8], offset: usize) -> Option<u16> {
        let s = bytes.get(offset..offset.checked_add(2)?)?;
        Some(self.u16([s[0], s[1]]))
    }

    /// Reads an f32 at `offset` of `bytes`, `None` past the end.
    pub fn f32_at(self, bytes: &[u8], offset: usize) -> Option<f32> {
        let s = bytes.get(offset..offset.checked_add(4)?)?;
        Some(self.f32([s[0], s[1], s[2], s[3]]))
    }
}

/// Converts a VAX F-float, as stored in a C3D file (two little-endian 16-bit words, the first
/// holding sign, exponent and high fraction bits), to an IEEE `f32`.
///
/// VAX F has a hidden-bit mantissa in [0.5, 1) and exponent bias 128, so after swapping the two
/// words the bit pattern read as IEEE is 4× the value: subtracting 1 from the top byte (sign +
/// 7 high exponent bits) divides by 4. An exponent of 0 is zero (or the VAX "reserved operand"
/// when the sign is set, decoded as 0). Exponents 1 and 2 would underflow that byte trick
/// (the naive `top != 0` test flips the sign of negative numbers with a zero exponent field,
/// FORMATS.md §1.4), so those tiny values are computed exactly.
#[inline]
pub fn dec_to_f32(b: [u8; 4]) -> f32 {
    let mut t = [b[2], b[3], b[0], b[1]];
    let bits = u32::from_le_bytes(t);
    let exponent = (bits >> 23) & 0xFF;
    if exponent == 0 {
        return 0.0;
    }
    if t[3] & 0x7F > 1 {
        t[3] -= 1;
        return f32::from_le_bytes(t);
    }
    // Exponent 1..=3 (top byte's exponent bits ≤ 1): value = ±(0.5 + frac/2^24)·2^(e−128).
    let sign = if bits & 0x8000_0000 != 0 { -1.0 } else { 1.0 };
    let frac = f64::from(bits & 0x7F_FFFF);
    let mantissa = 0.5 + frac / f64::from(1u32 << 24);
    (sign * mantissa * 2f64.powi(exponent as i32 - 128)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Encodes an f32 as VAX F bytes (the inverse of `dec_to_f32`, for normal numbers).
    fn to_dec(v: f32) -> [u8; 4] {
        let mut t = v.to_le_bytes();
        if v != 0.0 {
            t[3] += 1;
        }
        [t[2], t[3], t[0], t[1]]
    }

    #[test]
    fn dec_known_values() {
        // 1.0 in VAX F: exponent 129, fraction 0 → words 0x4080, 0x0000.
        assert_eq!(dec_to_f32([0x80, 0x40, 0x00, 0x00]), 1.0);
        assert_eq!(dec_to_f32([0x80, 0xC0, 0x00, 0x00]), -1.0);
        assert_eq!(dec_to_f32([0x00, 0x00, 0x00, 0x00]), 0.0);
        for v in [0.08333f32, -123.25, 1500.0, 2.5e-20, -3.0e20, 0.5] {
            assert_eq!(dec_to_f32(to_dec(v)), v, "{v}");
        }
    }

    #[test]
    fn dec_negative_with_zero_exponent_is_not_flipped() {
        // Sign set, exponent 0 (VAX reserved operand): the naive rule makes 0x80 → 0x7F, a
        // huge positive number. We decode it as zero.
        let v = dec_to_f32([0x00, 0x80, 0x00, 0x00]);
        assert_eq!(v, 0.0);
        // Sign set, exponent 1: a tiny negative number, never positive.
        let v = dec_to_f32([0x80, 0x80, 0x00, 0x00]);
        assert!(v <= 0.0 && v.abs() < 1e-37, "{v}");
        // Exponent 2 (top byte 0x81 with sign): −0.5·2^−126.
        let v = dec_to_f32([0x00, 0x81, 0x00, 0x00]);
        assert_eq!(f64::from(v), -0.5 * 2f64.powi(-126));
    }

    #[test]
    fn byte_orders() {
        assert_eq!(Processor::Intel.u16([0x34, 0x12]), 0x1234);
        assert_eq!(Processor::Dec.u16([0x34, 0x12]), 0x1234);
        assert_eq!(Processor::Mips.u16([0x12, 0x34]), 0x1234);
        assert_eq!(Processor::Mips.f32(1.5f32.to_be_bytes()), 1.5);
        assert_eq!(Processor::Intel.i16([0xFF, 0xFF]), -1);
        assert_eq!(Processor::Intel.u16_at(&[1], 0), None);
    }
}
