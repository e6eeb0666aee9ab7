//! A bounds check of a Parquet file's declared sizes before polars decodes it.
//!
//! A Parquet file describes itself in Thrift compact-protocol structures: the footer
//! (`FileMetaData`) and a header before every page. Their lists, maps, byte strings, page
//! sizes and value counts carry their own lengths, and the decoder reserves memory for what
//! they declare. Fuzzing found small files (12-150 kB) on which polars reserved 17 GB,
//! 2.3 GB and 86 GB and the process aborted for want of memory instead of returning an
//! error. Each time a known field came as another Thrift type than its schema gives: the
//! decoder reads a known field id as its schema type whatever the bytes say, so it took
//! other bytes for a list or string length. So before polars sees the file:
//!
//! - the footer and every page header are walked with the `parquet.thrift` schema of the
//!   structs the decoder reads (`expected`); a known field of the wrong type is refused,
//!   and so is any list, map or string that cannot fit in the bytes that remain (every
//!   element takes at least one byte, a string its length), and nesting deeper than
//!   Parquet uses;
//! - every column chunk must lie inside the file, every page inside its chunk;
//! - the walk reads the file piece by piece (the footer, then one page header at a time),
//!   so the check itself holds no more than those;
//! - what decoding would hold, declared rows x columns x 8 bytes, each page's uncompressed
//!   size and each page's value count x 8 bytes, must stay within a budget of
//!   max(256 MiB, 64 x the file's size). Flight data (noisy floats) compresses far less
//!   than 64:1, so a real log is never refused; a few-kB file cannot claim gigabytes.
//!
//! References: Apache Thrift, "Thrift Compact protocol encoding"
//! (thrift/doc/specs/thrift-compact-protocol.md); Apache Parquet, "File format" and
//! `parquet.thrift` (the field numbers used below).

/// Deepest struct/container nesting accepted. Parquet's footer nests about six deep
/// (FileMetaData > RowGroup > ColumnChunk > ColumnMetaData > Statistics / key-value lists).
const MAX_DEPTH: usize = 32;

/// The magic bytes that open and close a Parquet file.
const MAGIC: &[u8; 4] = b"PAR1";

/// Smallest decode budget [bytes], whatever the file's size.
const MIN_DECODE_BUDGET: u64 = 256 << 20;
/// Decode budget per byte of file.
const DECODE_BUDGET_PER_BYTE: u64 = 64;

/// Largest page header read [bytes]: Parquet writes tens of bytes (a few kB with long
/// statistics); a header that does not end within this is refused.
const MAX_PAGE_HEADER: usize = 16 << 20;

/// First read of a page header [bytes], doubled while the header runs past it.
const PAGE_HEADER_READ: usize = 1 << 10;

/// Random access to a file's bytes: held in memory, or read piece by piece from the file so
/// that the check holds the footer and one page header at a time, never the file.
pub(crate) trait ByteSource {
    /// Length of the file [bytes].
    fn len(&self) -> u64;
    /// The `n` bytes from `at` (the caller keeps `at + n <= len`).
    fn read(&mut self, at: u64, n: usize) -> Result<Vec<u8>, String>;
}

impl ByteSource for &[u8] {
    fn len(&self) -> u64 {
        <[u8]>::len(self) as u64
    }

    fn read(&mut self, at: u64, n: usize) -> Result<Vec<u8>, String> {
        let at = usize::try_from(at).map_err(|_| format!("offset {at} out of range"))?;
        self.get(at..at.saturating_add(n))
            .map(<[u8]>::to_vec)
            .ok_or_else(|| format!("bytes {at}..{} past the end", at.saturating_add(n)))
    }
}

/// A file read with `Seek` and `Read`.
pub(crate) struct FileSource<F> {
    file: F,
    len: u64,
}

impl<F: std::io::Read + std::io::Seek> FileSource<F> {
    /// `file`, of `len` bytes.
    pub(crate) fn new(file: F, len: u64) -> Self {
        Self { file, len }
    }
}

impl<F: std::io::Read + std::io::Seek> ByteSource for FileSource<F> {
    fn len(&self) -> u64 {
        self.len
    }

    fn read(&mut self, at: u64, n: usize) -> Result<Vec<u8>, String> {
        let mut buf = vec![0u8; n];
        self.file
            .seek(std::io::SeekFrom::Start(at))
            .and_then(|_| self.file.read_exact(&mut buf))
            .map_err(|e| format!("reading bytes {at}..{}: {e}", at.saturating_add(n as u64)))?;
        Ok(buf)
    }
}

/// Checks the declared sizes of the Parquet file held in `bytes` (see the module docs).
/// `Err` says what is wrong, for a [`crate::FlightLogError::Corrupt`].
#[cfg(test)]
pub(crate) fn check(bytes: &[u8]) -> Result<(), String> {
    check_source(&mut { bytes })
}

/// Checks the declared sizes of the Parquet file `source` reads (see the module docs).
/// `Err` says what is wrong, for a [`crate::FlightLogError::Corrupt`].
pub(crate) fn check_source(source: &mut impl ByteSource) -> Result<(), String> {
    let file_len = source.len();
    if file_len < 12 || source.read(0, 4)? != *MAGIC || source.read(file_len - 4, 4)? != *MAGIC {
        return Err("not a Parquet file (no PAR1 magic at both ends)".to_owned());
    }
    let length_at = file_len - 8;
    let mut length = [0u8; 4];
    length.copy_from_slice(&source.read(length_at, 4)?);
    let declared = u64::from(u32::from_le_bytes(length));
    if declared > length_at - 4 {
        return Err(format!(
            "the footer declares {declared} bytes but the file has {} before it",
            length_at - 4
        ));
    }
    // `declared` fits in u32, so in usize.
    let footer_bytes = source.read(length_at - declared, declared as usize)?;
    let footer = Reader {
        bytes: &footer_bytes,
        at: 0,
    }
    .read_struct(Kind::FileMetaData, 0)?;
    let budget = MIN_DECODE_BUDGET.max(DECODE_BUDGET_PER_BYTE.saturating_mul(file_len));
    check_row_groups(source, &footer, budget)
}

/// `FileMetaData.row_groups` (field 4): each group's rows, and each column chunk's pages.
fn check_row_groups(
    source: &mut impl ByteSource,
    footer: &Struct,
    budget: u64,
) -> Result<(), String> {
    let mut decoded: u64 = 0;
    for (g, group) in footer.list(4).iter().enumerate() {
        let Node::Struct(group) = group else {
            return Err(format!("row group {g} is not a struct"));
        };
        let rows = group.int(3).unwrap_or(0);
        let columns = group.list(1);
        let rows =
            u64::try_from(rows).map_err(|_| format!("row group {g} declares {rows} rows"))?;
        decoded = decoded.saturating_add(rows.saturating_mul(columns.len() as u64 * 8));
        if decoded > budget {
            return Err(format!(
                "row group {g} brings the declared table to {decoded} bytes decoded ({rows} rows x {} columns), more than {budget} for a file of {} bytes",
                columns.len(),
                source.len()
            ));
        }
        for (c, chunk) in columns.iter().enumerate() {
            let meta = match chunk {
                Node::Struct(chunk) => chunk.get(3),
                _ => None,
            };
            let Some(Node::Struct(meta)) = meta else {
                return Err(format!("row group {g} column {c} has no column metadata"));
            };
            check_chunk(source, meta, budget)
                .map_err(|why| format!("row group {g} column {c}: {why}"))?;
        }
    }
    Ok(())
}

/// The page header at `at` of a chunk ending at `end`, and its length: read in a window that
/// doubles while the header runs past it, up to the chunk's end or [`MAX_PAGE_HEADER`].
fn page_header_at(
    source: &mut impl ByteSource,
    at: u64,
    end: u64,
) -> Result<(Struct, usize), String> {
    let left = end - at;
    let mut window = PAGE_HEADER_READ;
    loop {
        let n = usize::try_from(left).map_or(window, |left| left.min(window));
        let bytes = source.read(at, n)?;
        let mut reader = Reader {
            bytes: &bytes,
            at: 0,
        };
        match reader.read_struct(Kind::PageHeader, 0) {
            Ok(header) => return Ok((header, reader.at)),
            Err(why) if (n as u64) == left || n >= MAX_PAGE_HEADER => {
                return Err(if n >= MAX_PAGE_HEADER {
                    format!("a page header runs past {MAX_PAGE_HEADER} bytes ({why})")
                } else {
                    why
                });
            }
            Err(_) => window = window.saturating_mul(2),
        }
    }
}

/// One column chunk (`ColumnMetaData`: 5 num_values, 7 total_compressed_size,
/// 9 data_page_offset, 11 dictionary_page_offset): its pages, up to its value count.
fn check_chunk(source: &mut impl ByteSource, meta: &Struct, budget: u64) -> Result<(), String> {
    let field = |id: i16| meta.int(id);
    let num_values = field(5).unwrap_or(0);
    let compressed = field(7).unwrap_or(0);
    let data_offset = field(9).unwrap_or(0);
    let start = match field(11) {
        Some(dict) if dict > 0 && dict < data_offset => dict,
        _ => data_offset,
    };
    let (Ok(start), Ok(compressed)) = (u64::try_from(start), u64::try_from(compressed)) else {
        return Err(format!("offset {start} or size {compressed} is negative"));
    };
    let file_len = source.len();
    let end = start
        .checked_add(compressed)
        .filter(|&e| e <= file_len)
        .ok_or_else(|| {
            format!(
                "chunk {start}..{} runs past the file's {file_len} bytes",
                start.saturating_add(compressed),
            )
        })?;
    let mut at = start;
    let mut seen_values: i64 = 0;
    while at < end && seen_values < num_values {
        let (header, header_len) = page_header_at(source, at, end)?;
        at += header_len as u64;
        // PageHeader: 2 uncompressed_page_size, 3 compressed_page_size; 5 data page, 7
        // dictionary page, 8 data page v2 headers, each with num_values as field 1.
        let uncompressed = header.int(2).unwrap_or(0);
        let page_size = header.int(3).unwrap_or(0);
        let page_values = [5, 7, 8]
            .iter()
            .find_map(|&id| match header.get(id) {
                Some(Node::Struct(h)) => h.int(1),
                _ => None,
            })
            .unwrap_or(0);
        let within =
            |v: i64, per: u64| u64::try_from(v).is_ok_and(|v| v.saturating_mul(per) <= budget);
        if !within(uncompressed, 1) || !within(page_values, 8) {
            return Err(format!(
                "a page declares {uncompressed} bytes uncompressed and {page_values} values, more than the decode budget of {budget} bytes"
            ));
        }
        let page_size = u64::try_from(page_size)
            .ok()
            .filter(|&p| p <= end - at)
            .ok_or_else(|| format!("a page of {page_size} bytes runs past its chunk"))?;
        at += page_size;
        if header.get(7).is_none() {
            seen_values = seen_values.saturating_add(page_values);
        }
    }
    Ok(())
}

/// The Parquet structs whose fields the decoder reads by field id (`parquet.thrift`). The
/// decoder takes a known field id as its declared type whatever type the bytes say, so a
/// field of the wrong type would be read as something else than this walk read: each known
/// field's type is checked against the schema, and a mismatch refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    FileMetaData,
    SchemaElement,
    LogicalType,
    DecimalType,
    TimeType,
    TimeUnit,
    IntType,
    RowGroup,
    SortingColumn,
    ColumnChunk,
    ColumnMetaData,
    Statistics,
    PageEncodingStats,
    KeyValue,
    ColumnOrder,
    PageHeader,
    DataPageHeader,
    DictionaryPageHeader,
    DataPageHeaderV2,
    /// A struct whose fields are not checked (empty marker structs, encryption metadata).
    Any,
}

/// What a known field holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Expect {
    /// i8, i16, i32 or i64 (all varints but i8).
    Int,
    Bool,
    Binary,
    Struct(Kind),
    ListOfInt,
    ListOfBinary,
    ListOf(Kind),
}

/// The type of field `id` of struct `kind`, per `parquet.thrift` (None: unknown, skipped).
fn expected(kind: Kind, id: i16) -> Option<Expect> {
    use Expect::{Binary, Bool, Int, ListOf, ListOfBinary, ListOfInt, Struct};
    Some(match (kind, id) {
        (Kind::FileMetaData, 1 | 3) => Int,
        (Kind::FileMetaData, 2) => ListOf(Kind::SchemaElement),
        (Kind::FileMetaData, 4) => ListOf(Kind::RowGroup),
        (Kind::FileMetaData, 5) => ListOf(Kind::KeyValue),
        (Kind::FileMetaData, 6 | 9) => Binary,
        (Kind::FileMetaData, 7) => ListOf(Kind::ColumnOrder),
        (Kind::FileMetaData, 8) => Struct(Kind::Any),
        (Kind::SchemaElement, 1 | 2 | 3 | 5 | 6 | 7 | 8 | 9) => Int,
        (Kind::SchemaElement, 4) => Binary,
        (Kind::SchemaElement, 10) => Struct(Kind::LogicalType),
        (Kind::LogicalType, 5) => Struct(Kind::DecimalType),
        (Kind::LogicalType, 7 | 8) => Struct(Kind::TimeType),
        (Kind::LogicalType, 10) => Struct(Kind::IntType),
        (Kind::LogicalType, 1..=17) => Struct(Kind::Any),
        (Kind::DecimalType, 1 | 2) | (Kind::IntType, 1) => Int,
        (Kind::TimeType, 1) | (Kind::IntType, 2) => Bool,
        (Kind::TimeType, 2) => Struct(Kind::TimeUnit),
        (Kind::TimeUnit, 1..=3) | (Kind::ColumnOrder, 1) => Struct(Kind::Any),
        (Kind::RowGroup, 1) => ListOf(Kind::ColumnChunk),
        (Kind::RowGroup, 2 | 3 | 5 | 6 | 7) => Int,
        (Kind::RowGroup, 4) => ListOf(Kind::SortingColumn),
        (Kind::SortingColumn, 1) => Int,
        (Kind::SortingColumn, 2 | 3) => Bool,
        (Kind::ColumnChunk, 1 | 9) => Binary,
        (Kind::ColumnChunk, 2 | 4 | 5 | 6 | 7) => Int,
        (Kind::ColumnChunk, 3) => Struct(Kind::ColumnMetaData),
        (Kind::ColumnChunk, 8) => Struct(Kind::Any),
        (Kind::ColumnMetaData, 1 | 4 | 5 | 6 | 7 | 9 | 10 | 11 | 14 | 15) => Int,
        (Kind::ColumnMetaData, 2) => ListOfInt,
        (Kind::ColumnMetaData, 3) => ListOfBinary,
        (Kind::ColumnMetaData, 8) => ListOf(Kind::KeyValue),
        (Kind::ColumnMetaData, 12) => Struct(Kind::Statistics),
        (Kind::ColumnMetaData, 13) => ListOf(Kind::PageEncodingStats),
        (Kind::ColumnMetaData, 16) => Struct(Kind::Any),
        (Kind::Statistics, 1 | 2 | 5 | 6) | (Kind::KeyValue, 1 | 2) => Binary,
        (Kind::Statistics, 3 | 4) | (Kind::PageEncodingStats, 1..=3) => Int,
        (Kind::Statistics, 7 | 8) => Bool,
        (Kind::PageHeader, 1..=4) => Int,
        (Kind::PageHeader, 5) => Struct(Kind::DataPageHeader),
        (Kind::PageHeader, 6) => Struct(Kind::Any),
        (Kind::PageHeader, 7) => Struct(Kind::DictionaryPageHeader),
        (Kind::PageHeader, 8) => Struct(Kind::DataPageHeaderV2),
        (Kind::DataPageHeader, 1..=4) | (Kind::DictionaryPageHeader, 1 | 2) => Int,
        (Kind::DataPageHeader, 5) | (Kind::DataPageHeaderV2, 8) => Struct(Kind::Statistics),
        (Kind::DictionaryPageHeader, 3) | (Kind::DataPageHeaderV2, 7) => Bool,
        (Kind::DataPageHeaderV2, 1..=6) => Int,
        _ => return None,
    })
}

/// Whether wire type `wire` (a struct field's, so booleans are 1 or 2) carries `expect`.
fn wire_matches(expect: Expect, wire: u8) -> bool {
    match expect {
        Expect::Int => matches!(wire, code::BYTE | code::I16 | code::I32 | code::I64),
        Expect::Bool => matches!(wire, code::BOOL_TRUE | code::BOOL_FALSE),
        Expect::Binary => wire == code::BINARY,
        Expect::Struct(_) => wire == code::STRUCT,
        Expect::ListOfInt | Expect::ListOfBinary | Expect::ListOf(_) => {
            matches!(wire, code::LIST | code::SET)
        }
    }
}

/// A decoded Thrift value, as much of it as the checks need.
enum Node {
    Int(i64),
    Struct(Struct),
    List(Vec<Node>),
    /// Strings, doubles, maps: length-checked and skipped.
    Other,
}

/// A struct's fields by id.
struct Struct(Vec<(i16, Node)>);

impl Struct {
    fn get(&self, id: i16) -> Option<&Node> {
        self.0.iter().find(|(i, _)| *i == id).map(|(_, n)| n)
    }

    fn int(&self, id: i16) -> Option<i64> {
        match self.get(id) {
            Some(Node::Int(v)) => Some(*v),
            _ => None,
        }
    }

    fn list(&self, id: i16) -> &[Node] {
        match self.get(id) {
            Some(Node::List(v)) => v,
            _ => &[],
        }
    }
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
            .ok_or_else(|| format!("header ends inside a value at byte {}", self.at))?;
        self.at += 1;
        Ok(b)
    }

    fn skip_bytes(&mut self, n: usize) -> Result<(), String> {
        if n > self.remaining() {
            return Err(format!(
                "header declares {n} bytes at byte {} but holds {} more",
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

    /// A zigzag-encoded signed varint (Thrift's i16, i32, i64).
    fn zigzag(&mut self) -> Result<i64, String> {
        let n = self.varint()?;
        Ok((n >> 1) as i64 ^ -((n & 1) as i64))
    }

    /// A declared element count, refused when `count` elements of at least `min_size` bytes
    /// each cannot fit in what remains.
    fn count(&mut self, count: u64, min_size: usize) -> Result<usize, String> {
        let fits = usize::try_from(count)
            .ok()
            .filter(|&c| c.saturating_mul(min_size) <= self.remaining());
        fits.ok_or_else(|| {
            format!(
                "header declares {count} elements at byte {} but holds {} bytes more",
                self.at,
                self.remaining()
            )
        })
    }

    fn read_struct(&mut self, kind: Kind, depth: usize) -> Result<Struct, String> {
        if depth > MAX_DEPTH {
            return Err(format!("header nests deeper than {MAX_DEPTH} levels"));
        }
        let mut fields = Vec::new();
        let mut last_id: i16 = 0;
        loop {
            let header = self.byte()?;
            let wire = header & 0x0f;
            if wire == 0 {
                return Ok(Struct(fields));
            }
            let delta = header >> 4;
            let id = if delta == 0 {
                // Long form: the field id follows as a zigzag varint.
                i16::try_from(self.zigzag()?).map_err(|_| "field id out of range".to_owned())?
            } else {
                last_id.wrapping_add(i16::from(delta))
            };
            last_id = id;
            let expect = if kind == Kind::Any {
                None
            } else {
                expected(kind, id)
            };
            if let Some(e) = expect
                && !wire_matches(e, wire)
            {
                return Err(format!(
                    "{kind:?} field {id} has Thrift type {wire} at byte {}, not the {e:?} it holds",
                    self.at
                ));
            }
            let value = match wire {
                // A struct field's booleans live in the header.
                code::BOOL_TRUE => Node::Int(1),
                code::BOOL_FALSE => Node::Int(0),
                _ => self.read_value(wire, expect, depth)?,
            };
            fields.push((id, value));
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

    /// One value of wire type `kind`; `expect` is what the schema says it holds, when known.
    fn read_value(
        &mut self,
        kind: u8,
        expect: Option<Expect>,
        depth: usize,
    ) -> Result<Node, String> {
        match kind {
            code::BOOL_TRUE | code::BOOL_FALSE | code::BYTE => {
                self.skip_bytes(1).map(|()| Node::Other)
            }
            code::I16 | code::I32 | code::I64 => self.zigzag().map(Node::Int),
            code::DOUBLE => self.skip_bytes(8).map(|()| Node::Other),
            code::UUID => self.skip_bytes(16).map(|()| Node::Other),
            code::BINARY => {
                let declared = self.varint()?;
                let n = self.count(declared, 1)?;
                self.skip_bytes(n).map(|()| Node::Other)
            }
            code::LIST | code::SET => {
                let header = self.byte()?;
                let element = header & 0x0f;
                let short = u64::from(header >> 4);
                let declared = if short == 15 { self.varint()? } else { short };
                let element_expect = match expect {
                    Some(Expect::ListOfInt) => Some(Expect::Int),
                    Some(Expect::ListOfBinary) => Some(Expect::Binary),
                    Some(Expect::ListOf(k)) => Some(Expect::Struct(k)),
                    _ => None,
                };
                // Inside a list a boolean is a byte of its own (1 or 2), so the match is
                // the struct-field one.
                if let Some(e) = element_expect
                    && !wire_matches(e, element)
                {
                    return Err(format!(
                        "a list of {e:?} has elements of Thrift type {element} at byte {}",
                        self.at
                    ));
                }
                let n = self.count(declared, Self::min_size(element))?;
                let mut items = Vec::with_capacity(n);
                for _ in 0..n {
                    items.push(self.read_value(element, element_expect, depth + 1)?);
                }
                Ok(Node::List(items))
            }
            code::MAP => {
                let declared = self.varint()?;
                if declared == 0 {
                    return Ok(Node::Other);
                }
                let types = self.byte()?;
                let (key, value) = (types >> 4, types & 0x0f);
                let n = self.count(declared, Self::min_size(key) + Self::min_size(value))?;
                for _ in 0..n {
                    self.read_value(key, None, depth + 1)?;
                    self.read_value(value, None, depth + 1)?;
                }
                Ok(Node::Other)
            }
            code::STRUCT => {
                let kind = match expect {
                    Some(Expect::Struct(k)) => k,
                    _ => Kind::Any,
                };
                self.read_struct(kind, depth + 1).map(Node::Struct)
            }
            other => Err(format!(
                "header has unknown Thrift type {other} at byte {}",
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
        // Fields the schema does not know (ids 11-16, skipped by their wire types): i32 = 5,
        // binary "ab", list<i64> [1, 2], bool true, struct { field 1 double },
        // map<binary, i32> {"k": 3}, stop.
        let mut m = vec![
            0xb5, 0x0a, 0x18, 0x02, b'a', b'b', 0x19, 0x26, 0x02, 0x04, 0x11,
        ];
        m.extend_from_slice(&[0x1c, 0x17]);
        m.extend_from_slice(&1.5f64.to_le_bytes());
        m.push(0x00);
        m.extend_from_slice(&[0x1b, 0x01, 0x85, 0x01, b'k', 0x06, 0x00]);
        assert_eq!(check(&file_with_footer(&m)), Ok(()));
    }

    #[test]
    fn refuses_a_list_longer_than_the_footer() {
        // Field 4 (row_groups): list<struct> declaring 2^34 elements (long-form count).
        let m = [0x49, 0xfc, 0x80, 0x80, 0x80, 0x80, 0x40, 0x00, 0x00];
        let err = check(&file_with_footer(&m)).expect_err("refused");
        assert!(err.contains("declares 17179869184 elements"), "{err}");
    }

    #[test]
    fn refuses_a_string_longer_than_the_footer() {
        // Field 6 (created_by): a string declaring 65535 bytes.
        let m = [0x68, 0xff, 0xff, 0x03, b'x', 0x00];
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
        // An unknown struct field (id 11) holding struct fields 100 deep.
        let mut m = vec![0xbc];
        m.extend_from_slice(&[0x1c; 100]);
        m.push(0x00);
        let err = check(&file_with_footer(&m)).expect_err("refused");
        assert!(err.contains("deeper than"), "{err}");
    }

    /// The decoder reads a known field as its schema type whatever the wire says: field 2
    /// (the schema list) sent as an i32 would be read as a list header, so it is refused.
    #[test]
    fn refuses_a_known_field_of_the_wrong_type() {
        let m = [0x25, 0x02, 0x00];
        let err = check(&file_with_footer(&m)).expect_err("refused");
        assert!(
            err.contains("FileMetaData field 2 has Thrift type 5"),
            "{err}"
        );
    }

    #[test]
    fn refuses_a_truncated_footer() {
        let err = check(&file_with_footer(&[0x15])).expect_err("refused");
        assert!(err.contains("ends inside a value"), "{err}");
    }

    #[test]
    fn refuses_a_row_group_declaring_more_rows_than_the_budget() {
        // row_groups (field 4): [ { columns (1): [ {} ], num_rows (3): 2^40 } ].
        let m = [
            0x49, 0x1c, 0x19, 0x1c, 0x00, 0x26, 0x80, 0x80, 0x80, 0x80, 0x80, 0x40, 0x00, 0x00,
        ];
        let err = check(&file_with_footer(&m)).expect_err("refused");
        assert!(err.contains("more than 268435456"), "{err}");
    }
}
