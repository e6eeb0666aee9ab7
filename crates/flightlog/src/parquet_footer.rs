//! A bounds check of a Parquet file's footer before polars decodes it.
//!
//! The footer is a Thrift compact-protocol `FileMetaData` struct. Its lists, maps and byte
//! strings carry their own lengths, and the decoder reserves memory for what they declare:
//! fuzzing found a 69 kB file whose footer declares a list of ~17 GB, on which the process
//! aborts for want of memory instead of returning an error. This module walks the footer's
//! Thrift encoding without interpreting it and refuses any length that cannot fit in the
//! bytes that remain (every list element takes at least one byte, a string its length),
//! and nesting deeper than any Parquet footer uses. A footer that passes can declare no
//! more than its own size, so decoding it cannot ask for more memory than the file holds.
//!
//! Reference: Apache Thrift, "Thrift Compact protocol encoding" (thrift/doc/specs/
//! thrift-compact-protocol.md); Apache Parquet, "File format" (footer layout:
//! `<FileMetaData> <4-byte little-endian length> PAR1`).

/// Deepest struct/container nesting accepted. Parquet's footer nests about six deep
/// (FileMetaData > RowGroup > ColumnChunk > ColumnMetaData > Statistics / key-value lists).
const MAX_DEPTH: usize = 32;

/// The magic bytes that open and close a Parquet file.
const MAGIC: &[u8; 4] = b"PAR1";

/// Checks the footer of the Parquet file held in `bytes`. `Err` says what is wrong, for a
/// [`crate::FlightLogError::Corrupt`].
pub(crate) fn check(bytes: &[u8]) -> Result<(), String> {
    if bytes.len() < 12 || &bytes[..4] != MAGIC || &bytes[bytes.len() - 4..] != MAGIC {
        return Err("not a Parquet file (no PAR1 magic at both ends)".to_owned());
    }
    let length_at = bytes.len() - 8;
    let declared = u32::from_le_bytes(
        bytes[length_at..length_at + 4]
            .try_into()
            .map_err(|_| "footer length unreadable".to_owned())?,
    ) as usize;
    if declared > length_at - 4 {
        return Err(format!(
            "the footer declares {declared} bytes but the file has {} before it",
            length_at - 4
        ));
    }
    let footer = &bytes[length_at - declared..length_at];
    let mut reader = Reader {
        bytes: footer,
        at: 0,
    };
    reader.skip_struct(0)?;
    Ok(())
}

/// Compact-protocol type codes.
mod code {
    pub const BOOL_TRUE: u8 = 1;
    pub const BOOL_FALSE: u8 = 2;
    pub const BYTE: u8 = 3;
    pub const I16: u8 = 4;
    pub const I32: u8 = 5;
    pub const I64: u8 = 6;
    pub const DOUBLE: u8 = 7;
    pub const BINARY: u8 = 8;
    pub const LIST: u8 = 9;
    pub const SET: u8 = 10;
    pub const MAP: u8 = 11;
    pub const STRUCT: u8 = 12;
    pub const UUID: u8 = 13;
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    fn byte(&mut self) -> Result<u8, String> {
        let b = *self
            .bytes
            .get(self.at)
            .ok_or_else(|| format!("footer ends inside a value at byte {}", self.at))?;
        self.at += 1;
        Ok(b)
    }

    fn skip_bytes(&mut self, n: usize) -> Result<(), String> {
        if n > self.remaining() {
            return Err(format!(
                "footer declares {n} bytes at byte {} but holds {} more",
                self.at,
                self.remaining()
            ));
        }
        self.at += n;
        Ok(())
    }

    /// An unsigned LEB128 varint of at most 64 bits.
    fn varint(&mut self) -> Result<u64, String> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.byte()?;
            value |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(format!("varint longer than 64 bits at byte {}", self.at))
    }

    /// A declared element count, refused when `count` elements of at least `min_size` bytes
    /// each cannot fit in what remains.
    fn count(&mut self, count: u64, min_size: usize) -> Result<usize, String> {
        let fits = usize::try_from(count)
            .ok()
            .filter(|&c| c.saturating_mul(min_size) <= self.remaining());
        fits.ok_or_else(|| {
            format!(
                "footer declares {count} elements at byte {} but holds {} bytes more",
                self.at,
                self.remaining()
            )
        })
    }

    fn skip_struct(&mut self, depth: usize) -> Result<(), String> {
        if depth > MAX_DEPTH {
            return Err(format!("footer nests deeper than {MAX_DEPTH} levels"));
        }
        loop {
            let header = self.byte()?;
            let kind = header & 0x0f;
            if kind == 0 {
                return Ok(());
            }
            if header >> 4 == 0 {
                // Long form: the field id follows as a zigzag varint.
                self.varint()?;
            }
            match kind {
                // A struct field's booleans live in the header.
                code::BOOL_TRUE | code::BOOL_FALSE => {}
                _ => self.skip_value(kind, depth)?,
            }
        }
    }

    /// Minimum encoded size of one element of type `kind` inside a container.
    fn min_size(kind: u8) -> usize {
        match kind {
            code::DOUBLE => 8,
            code::UUID => 16,
            _ => 1,
        }
    }

    fn skip_value(&mut self, kind: u8, depth: usize) -> Result<(), String> {
        match kind {
            code::BOOL_TRUE | code::BOOL_FALSE | code::BYTE => self.skip_bytes(1),
            code::I16 | code::I32 | code::I64 => self.varint().map(|_| ()),
            code::DOUBLE => self.skip_bytes(8),
            code::UUID => self.skip_bytes(16),
            code::BINARY => {
                let declared = self.varint()?;
                let n = self.count(declared, 1)?;
                self.skip_bytes(n)
            }
            code::LIST | code::SET => {
                let header = self.byte()?;
                let element = header & 0x0f;
                let short = u64::from(header >> 4);
                let declared = if short == 15 { self.varint()? } else { short };
                let n = self.count(declared, Self::min_size(element))?;
                for _ in 0..n {
                    self.skip_value(element, depth + 1)?;
                }
                Ok(())
            }
            code::MAP => {
                let declared = self.varint()?;
                if declared == 0 {
                    return Ok(());
                }
                let types = self.byte()?;
                let (key, value) = (types >> 4, types & 0x0f);
                let n = self.count(declared, Self::min_size(key) + Self::min_size(value))?;
                for _ in 0..n {
                    self.skip_value(key, depth + 1)?;
                    self.skip_value(value, depth + 1)?;
                }
                Ok(())
            }
            code::STRUCT => self.skip_struct(depth + 1),
            other => Err(format!(
                "footer has unknown Thrift type {other} at byte {}",
                self.at
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A footer around `metadata`, with PAR1 at both ends.
    fn file_with_footer(metadata: &[u8]) -> Vec<u8> {
        let mut file = MAGIC.to_vec();
        file.extend_from_slice(metadata);
        file.extend_from_slice(&(metadata.len() as u32).to_le_bytes());
        file.extend_from_slice(MAGIC);
        file
    }

    #[test]
    fn accepts_a_struct_of_every_scalar_type_and_containers() {
        // Field 1 i32 = 5, field 2 binary "ab", field 3 list<i64> [1, 2], field 4 bool true,
        // field 5 struct { field 1 double }, field 6 map<binary, i32> {"k": 3}, stop.
        let mut m = vec![
            0x15, 0x0a, 0x18, 0x02, b'a', b'b', 0x19, 0x26, 0x02, 0x04, 0x11,
        ];
        m.extend_from_slice(&[0x1c, 0x17]);
        m.extend_from_slice(&1.5f64.to_le_bytes());
        m.push(0x00);
        m.extend_from_slice(&[0x1b, 0x01, 0x85, 0x01, b'k', 0x06, 0x00]);
        assert_eq!(check(&file_with_footer(&m)), Ok(()));
    }

    #[test]
    fn refuses_a_list_longer_than_the_footer() {
        // Field 1: list<struct> declaring 2^34 elements (long-form count) in a few bytes.
        let m = [0x19, 0xfc, 0x80, 0x80, 0x80, 0x80, 0x40, 0x00, 0x00];
        let err = check(&file_with_footer(&m)).expect_err("refused");
        assert!(err.contains("declares 17179869184 elements"), "{err}");
    }

    #[test]
    fn refuses_a_string_longer_than_the_footer() {
        let m = [0x18, 0xff, 0xff, 0x03, b'x', 0x00];
        let err = check(&file_with_footer(&m)).expect_err("refused");
        assert!(err.contains("declares 65535 elements"), "{err}");
    }

    #[test]
    fn refuses_a_footer_length_past_the_file() {
        let mut file = file_with_footer(&[0x00]);
        let at = file.len() - 8;
        file[at..at + 4].copy_from_slice(&1000u32.to_le_bytes());
        let err = check(&file).expect_err("refused");
        assert!(err.contains("declares 1000 bytes"), "{err}");
    }

    #[test]
    fn refuses_nesting_without_end() {
        let mut m = vec![0x1c; 100];
        m.push(0x00);
        let err = check(&file_with_footer(&m)).expect_err("refused");
        assert!(err.contains("deeper than"), "{err}");
    }

    #[test]
    fn refuses_a_truncated_footer() {
        let err = check(&file_with_footer(&[0x15])).expect_err("refused");
        assert!(err.contains("ends inside a value"), "{err}");
    }
}
