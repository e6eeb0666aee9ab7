//! CSV: one streaming pass over the file, record by record, that checks the layout and
//! parses every cell itself, so that each refusal names file, row and column, and memory
//! holds the parsed columns and one record, never the file's text (a 2-hour flight's CSV is
//! a quarter of a gigabyte).
//!
//! (Polars tokenised the cells before; it pads a short row with nulls exactly as it reads a
//! row of empty trailing cells and renames a duplicated header name to `NAME_duplicated_0`,
//! so a structural pre-scan of the whole text had to run first anyway, and its string frame
//! tripled the memory a read took.)

use std::borrow::Cow;
use std::fmt::Write as _;
use std::io::{BufRead, BufReader, Read, Write as _};
use std::path::Path;

use crate::atomic::write_file_atomic;
use crate::error::{FlightLogError, io_err};
use crate::log::FlightLog;

/// A table read from a file: names in file order, values (`NaN` = empty), no checks on time.
#[derive(Debug)]
pub(crate) struct RawTable {
    pub(crate) names: Vec<String>,
    pub(crate) columns: Vec<Vec<f64>>,
}

/// Separators that, found in a one-field header, mean the file is not comma separated.
const OTHER_SEPARATORS: [char; 3] = [';', '\t', '|'];

/// Splits one record (no line terminator) into raw fields, honouring `"` quoting.
fn split_record(record: &str) -> Vec<String> {
    fields(record).map(Cow::into_owned).collect()
}

/// One field's text without its quoting: a `"` opens or closes a quoted run, and `""`
/// inside one is a literal quote.
fn unquote(field: &str) -> String {
    let mut text = String::with_capacity(field.len());
    let mut in_quotes = false;
    let mut chars = field.chars().peekable();
    while let Some(ch) = chars.next() {
        match ch {
            '"' if in_quotes && chars.peek() == Some(&'"') => {
                text.push('"');
                chars.next();
            }
            '"' => in_quotes = !in_quotes,
            _ => text.push(ch),
        }
    }
    text
}

/// Parses one cell: empty (or blank) is `NaN`, otherwise a Rust `f64` literal (which includes
/// `NaN` and `inf`, refused later by [`FlightLog::require`]).
fn parse_cell(text: Option<&str>) -> Result<f64, ()> {
    let t = text.map(str::trim).unwrap_or("");
    if t.is_empty() {
        return Ok(f64::NAN);
    }
    t.parse::<f64>().map_err(|_| ())
}

/// The fields of one record (no line terminator), honouring `"` quoting: unquoted fields
/// borrow the record, quoted ones are unescaped.
fn fields(record: &str) -> impl Iterator<Item = Cow<'_, str>> {
    let mut rest = Some(record);
    std::iter::from_fn(move || {
        let text = rest?;
        let bytes = text.as_bytes();
        let mut in_quotes = false;
        let mut quoted = false;
        let mut end = bytes.len();
        for (i, &b) in bytes.iter().enumerate() {
            match b {
                b'"' => {
                    in_quotes = !in_quotes;
                    quoted = true;
                }
                b',' if !in_quotes => {
                    end = i;
                    break;
                }
                _ => {}
            }
        }
        let field = &text[..end];
        rest = (end < bytes.len()).then(|| &text[end + 1..]);
        Some(if quoted {
            Cow::Owned(unquote(field))
        } else {
            Cow::Borrowed(field)
        })
    })
}

/// Reads a file's records one at a time: `\n`-terminated (a trailing `\r` dropped), a
/// newline inside quotes not ending one, with the file's first line number of each.
struct Records<R> {
    reader: R,
    bytes: Vec<u8>,
    /// Lines read so far.
    lines: usize,
    file: std::path::PathBuf,
}

impl<R: BufRead> Records<R> {
    /// The next record's text and the 1-based line it starts on, or `None` at the end.
    fn next_record(&mut self) -> Result<Option<(&str, usize)>, FlightLogError> {
        self.bytes.clear();
        let first_line = self.lines + 1;
        let mut in_quotes = false;
        loop {
            let start = self.bytes.len();
            let n = self
                .reader
                .read_until(b'\n', &mut self.bytes)
                .map_err(|e| io_err(&self.file, "reading", e))?;
            if n == 0 {
                if self.bytes.is_empty() {
                    return Ok(None);
                }
                break;
            }
            self.lines += 1;
            in_quotes ^= self.bytes[start..].iter().filter(|&&b| b == b'"').count() % 2 == 1;
            if !in_quotes || !self.bytes.ends_with(b"\n") {
                break;
            }
        }
        if self.bytes.ends_with(b"\n") {
            self.bytes.pop();
        }
        if self.bytes.ends_with(b"\r") {
            self.bytes.pop();
        }
        match std::str::from_utf8(&self.bytes) {
            Ok(text) => Ok(Some((text, first_line))),
            Err(e) => Err(FlightLogError::NotText {
                file: self.file.clone(),
                line: first_line
                    + self.bytes[..e.valid_up_to()]
                        .iter()
                        .filter(|b| **b == b'\n')
                        .count(),
            }),
        }
    }

    /// Whether everything left in the file is whitespace.
    fn rest_is_whitespace(&mut self) -> Result<bool, FlightLogError> {
        let mut rest = Vec::new();
        (&mut self.reader)
            .take(1 << 20)
            .read_to_end(&mut rest)
            .map_err(|e| io_err(&self.file, "reading", e))?;
        Ok(rest.iter().all(u8::is_ascii_whitespace))
    }
}

/// Checks the header's names: one field holding another separator means the file is not
/// comma separated; names must be non-empty and distinct.
fn check_header(file: &Path, names: &[String]) -> Result<(), FlightLogError> {
    if names.len() == 1
        && let Some(found) = OTHER_SEPARATORS.into_iter().find(|c| names[0].contains(*c))
    {
        return Err(FlightLogError::WrongDelimiter {
            file: file.to_path_buf(),
            found,
        });
    }
    for (i, name) in names.iter().enumerate() {
        if name.is_empty() {
            return Err(FlightLogError::InvalidColumnName {
                file: file.to_path_buf(),
                column: name.clone(),
                reason: "empty column name in the header (trailing comma?)",
            });
        }
        if names[..i].contains(name) {
            return Err(FlightLogError::DuplicateColumn {
                file: file.to_path_buf(),
                column: name.clone(),
            });
        }
    }
    Ok(())
}

/// A CSV file read a number of rows at a time: the header on opening, then
/// [`CsvRows::next_rows`] (memory holds one record and the rows asked for). All layout and
/// cell checks, none on time, in one pass: the first problem in reading order (row, then
/// column) is the one reported.
/// How a CSV file is compressed (by its name: `.csv`, `.csv.gz`, `.csv.zst`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Compression {
    /// Plain text.
    None,
    /// gzip (RFC 1952), through flate2's pure-Rust backend.
    Gzip,
    /// Zstandard, through the zstd crate polars already builds.
    Zstd,
}

pub(crate) struct CsvRows {
    records: Records<BufReader<Box<dyn Read + Send>>>,
    names: Vec<String>,
    /// Data rows read so far.
    row: usize,
    /// The first of a run of blank lines, refused unless only blank lines follow.
    pending_blank: Option<usize>,
}

impl CsvRows {
    /// Opens `file`, decompressing it as `compression` says, and reads its header.
    pub(crate) fn open(file: &Path, compression: Compression) -> Result<Self, FlightLogError> {
        let handle = std::fs::File::open(file).map_err(|e| io_err(file, "reading", e))?;
        let source: Box<dyn Read + Send> = match compression {
            Compression::None => Box::new(handle),
            // Multi-member gzip (several files concatenated, as `cat a.gz b.gz` makes) reads
            // as one stream, as `zcat` does.
            Compression::Gzip => Box::new(flate2::read::MultiGzDecoder::new(
                std::io::BufReader::new(handle),
            )),
            Compression::Zstd => Box::new(
                zstd::stream::read::Decoder::new(handle)
                    .map_err(|e| io_err(file, "starting the zstd decoder", e))?,
            ),
        };
        Self::from_reader(file, source)
    }

    /// As [`CsvRows::open`] on `source`, with `file` the name the errors give.
    fn from_reader(file: &Path, source: Box<dyn Read + Send>) -> Result<Self, FlightLogError> {
        let mut reader = BufReader::with_capacity(1 << 16, source);
        let head = reader.fill_buf().map_err(|e| io_err(file, "reading", e))?;
        if head.starts_with(b"\xEF\xBB\xBF") {
            reader.consume(3);
        }
        let mut records = Records {
            reader,
            bytes: Vec::with_capacity(1024),
            lines: 0,
            file: file.to_path_buf(),
        };
        let empty = || FlightLogError::EmptyFile {
            file: file.to_path_buf(),
        };
        let names: Vec<String> = match records.next_record()? {
            None => return Err(empty()),
            Some((header, _)) => {
                let blank = header.trim().is_empty();
                let names = split_record(header);
                if blank && records.rest_is_whitespace()? {
                    return Err(empty());
                }
                names
            }
        };
        check_header(file, &names)?;
        Ok(Self {
            records,
            names,
            row: 0,
            pending_blank: None,
        })
    }

    /// The header's names.
    pub(crate) fn names(&self) -> &[String] {
        &self.names
    }

    /// Up to `max_rows` more rows, or `None` at the end of the file.
    pub(crate) fn next_rows(
        &mut self,
        max_rows: usize,
    ) -> Result<Option<RawTable>, FlightLogError> {
        let file = self.records.file.clone();
        let width = self.names.len();
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); width];
        let mut taken = 0usize;
        // Blank lines are tolerated at the end of the file only; in the middle they would
        // shift every later row number, so they are refused like any short row.
        while taken < max_rows {
            let Some((record, _)) = self.records.next_record()? else {
                break;
            };
            self.row += 1;
            let row = self.row;
            if record.is_empty() {
                self.pending_blank.get_or_insert(row);
                continue;
            }
            if let Some(blank) = self.pending_blank.take() {
                return Err(FlightLogError::RaggedRow {
                    file,
                    row: blank,
                    expected: width,
                    found: 0,
                });
            }
            let mut n_fields = 0usize;
            let mut bad: Option<(usize, String)> = None;
            for (j, field) in fields(record).enumerate() {
                n_fields += 1;
                if j >= width || bad.is_some() {
                    continue;
                }
                match parse_cell(Some(&field)) {
                    Ok(v) => columns[j].push(v),
                    Err(()) => bad = Some((j, field.into_owned())),
                }
            }
            if n_fields != width {
                return Err(FlightLogError::RaggedRow {
                    file,
                    row,
                    expected: width,
                    found: n_fields,
                });
            }
            if let Some((j, text)) = bad {
                return Err(FlightLogError::NonNumeric {
                    file,
                    row,
                    column: self.names[j].clone(),
                    text,
                });
            }
            taken += 1;
        }
        if taken == 0 {
            return Ok(None);
        }
        Ok(Some(RawTable {
            names: self.names.clone(),
            columns,
        }))
    }
}

/// Appends `x` so that parsing the text gives back the identical `f64` bits (NaN aside).
///
/// Rust's `Display` and `LowerExp` both print the shortest digits that round-trip; `Display`
/// is used in the range where it is also short (no long runs of zeros), `LowerExp` elsewhere.
/// `NaN` is an empty cell; infinities are `inf` / `-inf`.
pub(crate) fn push_f64(out: &mut String, x: f64) {
    if x.is_nan() {
        return;
    }
    if x.is_infinite() {
        out.push_str(if x > 0.0 { "inf" } else { "-inf" });
        return;
    }
    let a = x.abs();
    // `write!` to a String cannot fail.
    let _ = if a == 0.0 || (1e-5..1e16).contains(&a) {
        write!(out, "{x}")
    } else {
        write!(out, "{x:e}")
    };
}

/// Quotes a header name if it holds a separator, a quote or a line break.
fn push_name(out: &mut String, name: &str) {
    if name.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&name.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(name);
    }
}

/// The CSV text of a log: header, then one line per row, `\n` line ends.
pub(crate) fn to_csv_string(log: &FlightLog) -> String {
    let cols: Vec<(&str, &[f64])> = log.raw_columns().collect();
    let mut out = String::with_capacity(16 * cols.len() * (log.len() + 1));
    for (k, (name, _)) in cols.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        push_name(&mut out, name);
    }
    out.push('\n');
    for i in 0..log.len() {
        for (k, (_, values)) in cols.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            push_f64(&mut out, values[i]);
        }
        out.push('\n');
    }
    out
}

/// Writes a log as CSV, atomically.
pub(crate) fn write(log: &FlightLog, file: &Path) -> Result<(), FlightLogError> {
    let text = to_csv_string(log);
    write_file_atomic(file, |f| f.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(x: f64) -> f64 {
        let mut s = String::new();
        push_f64(&mut s, x);
        parse_cell(Some(&s)).expect("parses")
    }

    #[test]
    fn floats_round_trip_bit_exactly() {
        for x in [
            0.0,
            -0.0,
            0.1,
            0.1 + 0.2,
            -93.07592767,
            1.0 / 3.0,
            1e-5,
            9.999_999_999_999e-6,
            1e16,
            9_999_999_999_999_998.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            -1.234_567_890_123_456_7e-300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(roundtrip(x).to_bits(), x.to_bits(), "{x:e}");
        }
        assert!(roundtrip(f64::NAN).is_nan());
    }

    #[test]
    fn float_text_is_short() {
        let mut s = String::new();
        push_f64(&mut s, 45.066);
        s.push(' ');
        push_f64(&mut s, 1e-7);
        s.push(' ');
        push_f64(&mut s, 1e300);
        assert_eq!(s, "45.066 1e-7 1e300");
    }

    #[test]
    fn cells() {
        assert!(parse_cell(None).expect("empty").is_nan());
        assert!(parse_cell(Some("  ")).expect("blank").is_nan());
        assert!(parse_cell(Some("NaN")).expect("literal").is_nan());
        assert!(parse_cell(Some("inf")).expect("literal").is_infinite());
        assert_eq!(
            parse_cell(Some(" 1.5 ")).expect("trimmed").to_bits(),
            1.5f64.to_bits()
        );
        assert!(parse_cell(Some("1,5")).is_err());
        assert!(parse_cell(Some("abc")).is_err());
    }

    #[test]
    fn split_and_records() {
        assert_eq!(
            split_record(r#"a,"b,c","d""e",f"#),
            vec!["a", "b,c", "d\"e", "f"]
        );
        let quoted: Vec<String> = fields(r#"a,"b,c","d""e",,f"#)
            .map(Cow::into_owned)
            .collect();
        assert_eq!(quoted, vec!["a", "b,c", "d\"e", "", "f"]);
        let mut r = Records {
            reader: BufReader::new("a,b\r\n1,\"x\ny\"\n\n3,4".as_bytes()),
            bytes: Vec::new(),
            lines: 0,
            file: "t.csv".into(),
        };
        let mut all = Vec::new();
        while let Some((text, line)) = r.next_record().expect("text") {
            all.push((text.to_owned(), line));
        }
        let expected = [("a,b", 1), ("1,\"x\ny\"", 2), ("", 4), ("3,4", 5)];
        assert_eq!(
            all,
            expected.map(|(t, l)| (t.to_owned(), l)).to_vec(),
            "a quoted newline stays in its record"
        );
    }

    /// The whole table of `bytes`, as [`read_raw`] reads a file.
    fn read_from(f: &Path, bytes: &[u8]) -> Result<RawTable, FlightLogError> {
        CsvRows::from_reader(f, Box::new(std::io::Cursor::new(bytes.to_vec())))?
            .next_rows(usize::MAX)?
            .ok_or_else(|| FlightLogError::NoRows {
                file: f.to_path_buf(),
            })
    }

    #[test]
    fn rows_come_in_chunks_numbered_in_the_file() {
        let f = Path::new("t.csv");
        let text = b"time_s,a\n0,1\n1,2\n2,3\n3,x\n";
        let mut rows =
            CsvRows::from_reader(f, Box::new(std::io::Cursor::new(text.to_vec()))).expect("header");
        assert_eq!(rows.names(), ["time_s", "a"]);
        let first = rows.next_rows(2).expect("rows 1-2").expect("some");
        assert_eq!(first.columns, vec![vec![0.0, 1.0], vec![1.0, 2.0]]);
        // The bad cell is in the second chunk; its row is the file's fourth.
        assert!(matches!(
            rows.next_rows(2),
            Err(FlightLogError::NonNumeric { row: 4, .. })
        ));
        let mut rows =
            CsvRows::from_reader(f, Box::new(std::io::Cursor::new(b"time_s\n0\n\n".to_vec())))
                .expect("header");
        assert!(rows.next_rows(1).expect("row").is_some());
        assert!(rows.next_rows(1).expect("the end").is_none());
    }

    #[test]
    fn layout() {
        let f = Path::new("t.csv");
        let read = |text: &str| read_from(f, text.as_bytes());
        let t = read("time_s,a\n0,1\n1,2\n\n\n").expect("trailing blanks ok");
        assert_eq!(t.names, vec!["time_s", "a"]);
        assert_eq!(t.columns, vec![vec![0.0, 1.0], vec![1.0, 2.0]]);
        assert!(matches!(
            read("time_s,a\n0,1\n\n1,2\n"),
            Err(FlightLogError::RaggedRow {
                row: 2,
                found: 0,
                ..
            })
        ));
        assert!(matches!(
            read("time_s;a\n0;1\n"),
            Err(FlightLogError::WrongDelimiter { found: ';', .. })
        ));
        assert!(matches!(
            read("time_s,a,\n0,1,\n"),
            Err(FlightLogError::InvalidColumnName { .. })
        ));
        assert!(matches!(
            read("  \n\n "),
            Err(FlightLogError::EmptyFile { .. })
        ));
        assert!(matches!(
            read("time_s,a\n"),
            Err(FlightLogError::NoRows { .. })
        ));
        assert!(matches!(
            read("time_s,a\n0,1\n1,x\n"),
            Err(FlightLogError::NonNumeric { row: 2, ref column, ref text, .. })
                if column == "a" && text == "x"
        ));
        assert!(matches!(
            read("time_s,a\n0,1\n1\n"),
            Err(FlightLogError::RaggedRow {
                row: 2,
                found: 1,
                expected: 2,
                ..
            })
        ));
        assert!(matches!(
            read_from(f, &b"time_s,a\n0,1\n1,\xff\n"[..]),
            Err(FlightLogError::NotText { line: 3, .. })
        ));
        let quoted = read("\u{feff}\"time_s\",\"a b\"\r\n0,\" 1.5 \"\r\n").expect("quoted cells");
        assert_eq!(quoted.names, vec!["time_s", "a b"]);
        assert_eq!(quoted.columns[1], vec![1.5]);
    }

    #[test]
    fn header_names_are_quoted_when_needed() {
        let mut s = String::new();
        push_name(&mut s, "a,\"b\"");
        assert_eq!(s, "\"a,\"\"b\"\"\"");
        assert_eq!(split_record(&s), vec!["a,\"b\""]);
    }
}
