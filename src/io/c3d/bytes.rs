//! Byte-level decoding and encoding for the three processor types a C3D file may declare, and the error helper
//! every section of the reader uses.

use crate::Error;

/// The processor type declared in byte 4 of the parameter section header: it fixes the byte order of every
/// integer and the encoding of every float in the file (header, parameters and data alike).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Processor {
    /// Code 84: little-endian integers, IEEE-754 floats (PC, the common case).
    Intel,
    /// Code 85: little-endian integers, VAX F-floating floats (DEC VAX and Alpha).
    Dec,
    /// Code 86: big-endian integers, IEEE-754 floats (SGI/MIPS, also most other big-endian machines).
    Mips,
}

impl Processor {
    /// The code stored in the parameter section header.
    pub fn code(self) -> u8 {
        match self {
            Processor::Intel => 84,
            Processor::Dec => 85,
            Processor::Mips => 86,
        }
    }

    /// The processor for a parameter-header code, `None` for an unknown code.
    pub fn from_code(code: u8) -> Option<Processor> {
        match code {
            84 => Some(Processor::Intel),
            85 => Some(Processor::Dec),
            86 => Some(Processor::Mips),
            _ => None,
        }
    }

    /// A short name for reports: `intel`, `dec` or `mips`.
    pub fn name(self) -> &'static str {
        match self {
            Processor::Intel => "intel",
            Processor::Dec => "dec",
            Processor::Mips => "mips",
        }
    }

    pub(crate) fn i16(self, b: [u8; 2]) -> i16 {
        match self {
            Processor::Mips => i16::from_be_bytes(b),
            _ => i16::from_le_bytes(b),
        }
    }

    /// Decodes a 4-byte float. VAX F-floating stores the 16-bit word holding sign, exponent and high mantissa
    /// first; its exponent bias is 128 with the hidden bit at 0.1₂, so once the words are swapped the IEEE bit
    /// pattern reads four times the value. A zero exponent is zero (or, with the sign set, the reserved operand,
    /// decoded as NaN).
    pub(crate) fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => {
                let bits = u32::from_le_bytes([b[2], b[3], b[0], b[1]]);
                if bits & 0x7f80_0000 == 0 {
                    return if bits & 0x8000_0000 == 0 { 0.0 } else { f32::NAN };
                }
                f32::from_bits(bits) / 4.0
            }
        }
    }

    pub(crate) fn put_i16(self, out: &mut Vec<u8>, v: i16) {
        match self {
            Processor::Mips => out.extend_from_slice(&v.to_be_bytes()),
            _ => out.extend_from_slice(&v.to_le_bytes()),
        }
    }

    /// Encodes a float; for DEC, values too large for VAX F-floating (above about 1.7e38) saturate and NaN,
    /// which VAX cannot represent, is written as the reserved operand.
    pub(crate) fn put_f32(self, out: &mut Vec<u8>, v: f32) {
        match self {
            Processor::Intel => out.extend_from_slice(&v.to_le_bytes()),
            Processor::Mips => out.extend_from_slice(&v.to_be_bytes()),
            Processor::Dec => {
                let b = if v.is_nan() {
                    0x8000_0000u32.to_le_bytes()
                } else if v == 0.0 || v.abs() < f32::MIN_POSITIVE {
                    [0; 4]
                } else {
                    let scaled = (v * 4.0).clamp(-f32::MAX, f32::MAX);
                    scaled.to_bits().to_le_bytes()
                };
                out.extend_from_slice(&[b[2], b[3], b[0], b[1]]);
            }
        }
    }
}

/// Builds an [`Error::C3d`].
pub(crate) fn err(file: &str, section: &str, field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::C3d { file: file.to_string(), section: section.to_string(), field: field.into(), message: message.into() }
}

/// Bounds-checked reads from the file's bytes; every failure names the byte offset and what was being read.
pub(crate) struct Bytes<'a> {
    pub data: &'a [u8],
    pub file: &'a str,
    pub processor: Processor,
}

impl<'a> Bytes<'a> {
    pub fn slice(&self, section: &str, what: &str, offset: usize, len: usize) -> crate::Result<&'a [u8]> {
        match offset.checked_add(len) {
            Some(end) if end <= self.data.len() => Ok(&self.data[offset..end]),
            _ => Err(err(
                self.file,
                section,
                format!("byte {offset}"),
                format!("{what}: needs {len} bytes, the file ends at byte {}", self.data.len()),
            )),
        }
    }

    pub fn u8(&self, section: &str, what: &str, offset: usize) -> crate::Result<u8> {
        Ok(self.slice(section, what, offset, 1)?[0])
    }

    pub fn i16(&self, section: &str, what: &str, offset: usize) -> crate::Result<i16> {
        let s = self.slice(section, what, offset, 2)?;
        Ok(self.processor.i16([s[0], s[1]]))
    }

    pub fn u16(&self, section: &str, what: &str, offset: usize) -> crate::Result<u16> {
        Ok(self.i16(section, what, offset)? as u16)
    }

    pub fn f32(&self, section: &str, what: &str, offset: usize) -> crate::Result<f32> {
        let s = self.slice(section, what, offset, 4)?;
        Ok(self.processor.f32([s[0], s[1], s[2], s[3]]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dec_floats_round_trip_and_decode_known_patterns() {
        // 1.0 in VAX F-floating is the word pair 0x4080, 0x0000 stored low byte first: 80 40 00 00.
        assert_eq!(Processor::Dec.f32([0x80, 0x40, 0x00, 0x00]), 1.0);
        assert_eq!(Processor::Dec.f32([0x00, 0x00, 0x00, 0x00]), 0.0);
        for v in [1.0f32, -2.5, 1234.5678, -0.000123, 3.0e30, 1.0e-30] {
            let mut out = Vec::new();
            Processor::Dec.put_f32(&mut out, v);
            assert_eq!(Processor::Dec.f32([out[0], out[1], out[2], out[3]]), v);
        }
    }

    #[test]
    fn mips_is_big_endian() {
        assert_eq!(Processor::Mips.i16([0x01, 0x02]), 0x0102);
        assert_eq!(Processor::Intel.i16([0x01, 0x02]), 0x0201);
        assert_eq!(Processor::Mips.f32(1.5f32.to_be_bytes()), 1.5);
    }
}
