//! CSV: polars tokenises, this module checks the layout and parses every cell itself, so that
//! each refusal names file, row and column.
//!
//! Polars pads a short row with nulls exactly as it reads a row of empty trailing cells, and
//! renames a duplicated header name to `NAME_duplicated_0`. Neither can be told apart from
//! its output, so a cheap structural pre-scan (quote-aware field count per record, the raw
//! header names) runs first.

use std::fmt::Write as _;
use std::io::{Cursor, Write as _};
use std::path::Path;

use polars::prelude::{CsvParseOptions, CsvReadOptions, SerReader};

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

/// Header names and the number of data records, from a quote-aware scan of the text.
#[derive(Debug)]
struct Layout {
    names: Vec<String>,
    n_rows: usize,
}

/// Splits one record (no line terminator) into raw fields, honouring `"` quoting.
fn split_record(record: &str) -> Vec<String> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut in_quotes = false;
    let mut chars = record.chars().peekable();
    while let Some(ch) = chars.next() {
        match ch {
            '"' if in_quotes && chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            '"' => in_quotes = !in_quotes,
            ',' if !in_quotes => fields.push(std::mem::take(&mut field)),
            _ => field.push(ch),
        }
    }
    fields.push(field);
    fields
}

/// Iterates over records: yields `(text, n_fields)` for each `\n`-terminated (or final)
/// record, with a trailing `\r` removed. Newlines inside quotes do not end a record.
fn records(text: &str) -> impl Iterator<Item = (&str, usize)> {
    let bytes = text.as_bytes();
    let mut pos = 0usize;
    std::iter::from_fn(move || {
        if pos >= bytes.len() {
            return None;
        }
        let start = pos;
        let mut in_quotes = false;
        let mut n_fields = 1usize;
        let mut end = bytes.len();
        let mut next = bytes.len();
        for (k, &b) in bytes[start..].iter().enumerate() {
            let i = start + k;
            match b {
                b'"' => in_quotes = !in_quotes,
                b',' if !in_quotes => n_fields += 1,
                b'\n' if !in_quotes => {
                    end = i;
                    next = i + 1;
                    break;
                }
                _ => {}
            }
        }
        pos = next;
        let mut rec = &text[start..end];
        if let Some(r) = rec.strip_suffix('\r') {
            rec = r;
        }
        Some((rec, n_fields))
    })
}

fn scan(file: &Path, text: &str) -> Result<Layout, FlightLogError> {
    let mut recs = records(text);
    let Some((header, _)) = recs.next() else {
        return Err(FlightLogError::EmptyFile {
            file: file.to_path_buf(),
        });
    };
    let names = split_record(header);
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
    // Blank lines are tolerated at the end of the file only; in the middle they would
    // shift every later row number, so they are refused like any short row.
    let mut n_rows = 0usize;
    let mut pending_blank: Option<usize> = None;
    for (row0, (rec, n_fields)) in recs.enumerate() {
        let row = row0 + 1;
        if rec.is_empty() {
            pending_blank.get_or_insert(row);
            continue;
        }
        if let Some(blank) = pending_blank.take() {
            return Err(FlightLogError::RaggedRow {
                file: file.to_path_buf(),
                row: blank,
                expected: names.len(),
                found: 0,
            });
        }
        if n_fields != names.len() {
            return Err(FlightLogError::RaggedRow {
                file: file.to_path_buf(),
                row,
                expected: names.len(),
                found: n_fields,
            });
        }
        n_rows = row;
    }
    if n_rows == 0 {
        return Err(FlightLogError::NoRows {
            file: file.to_path_buf(),
        });
    }
    Ok(Layout { names, n_rows })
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

/// Reads a CSV file into a [`RawTable`] (all layout and cell checks, none on time).
pub(crate) fn read_raw(file: &Path) -> Result<RawTable, FlightLogError> {
    let mut bytes = std::fs::read(file).map_err(|e| io_err(file, "reading", e))?;
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(FlightLogError::EmptyFile {
            file: file.to_path_buf(),
        });
    }
    let text = match std::str::from_utf8(&bytes) {
        Ok(t) => t,
        Err(e) => {
            let line = 1 + bytes[..e.valid_up_to()]
                .iter()
                .filter(|b| **b == b'\n')
                .count();
            return Err(FlightLogError::NotText {
                file: file.to_path_buf(),
                line,
            });
        }
    };
    let layout = scan(file, text)?;

    let df = crate::panic_guard::guarded(file, "tokenising CSV", || {
        CsvReadOptions::default()
            .with_has_header(true)
            .with_infer_schema_length(Some(0)) // every column as String: cells are parsed below
            .with_parse_options(CsvParseOptions::default().with_missing_is_null(true))
            .into_reader_with_file_handle(Cursor::new(bytes.as_slice()))
            .finish()
            .map_err(|source| FlightLogError::Polars {
                file: file.to_path_buf(),
                action: "tokenising CSV",
                source,
            })
    })?;
    if df.width() != layout.names.len() || df.height() < layout.n_rows {
        return Err(FlightLogError::Polars {
            file: file.to_path_buf(),
            action: "tokenising CSV",
            source: polars::prelude::PolarsError::ComputeError(
                format!(
                    "polars read {} columns x {} rows, the layout scan found {} x {}",
                    df.width(),
                    df.height(),
                    layout.names.len(),
                    layout.n_rows
                )
                .into(),
            ),
        });
    }

    // Parse column by column; report the first bad cell in reading order (row, then column).
    let mut columns = Vec::with_capacity(layout.names.len());
    let mut first_bad: Option<(usize, usize, String)> = None;
    for (j, col) in df.columns().iter().enumerate() {
        let ca = col.str().map_err(|source| FlightLogError::Polars {
            file: file.to_path_buf(),
            action: "reading CSV cells as text",
            source,
        })?;
        let mut values = Vec::with_capacity(layout.n_rows);
        for (i, cell) in ca.iter().take(layout.n_rows).enumerate() {
            match parse_cell(cell) {
                Ok(v) => values.push(v),
                Err(()) => {
                    if first_bad.as_ref().is_none_or(|(r, _, _)| i < *r) {
                        first_bad = Some((i, j, cell.unwrap_or("").to_string()));
                    }
                    break;
                }
            }
        }
        columns.push(values);
    }
    if let Some((i, j, text)) = first_bad {
        return Err(FlightLogError::NonNumeric {
            file: file.to_path_buf(),
            row: i + 1,
            column: layout.names[j].clone(),
            text,
        });
    }
    Ok(RawTable {
        names: layout.names,
        columns,
    })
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
        let r: Vec<(&str, usize)> = records("a,b\r\n1,\"x\ny\"\n\n3,4").collect();
        assert_eq!(r, vec![("a,b", 2), ("1,\"x\ny\"", 2), ("", 1), ("3,4", 2)]);
    }

    #[test]
    fn scan_layout() {
        let f = Path::new("t.csv");
        let l = scan(f, "time_s,a\n0,1\n1,2\n\n\n").expect("trailing blanks ok");
        assert_eq!(l.names, vec!["time_s", "a"]);
        assert_eq!(l.n_rows, 2);
        assert!(matches!(
            scan(f, "time_s,a\n0,1\n\n1,2\n"),
            Err(FlightLogError::RaggedRow {
                row: 2,
                found: 0,
                ..
            })
        ));
        assert!(matches!(
            scan(f, "time_s;a\n0;1\n"),
            Err(FlightLogError::WrongDelimiter { found: ';', .. })
        ));
        assert!(matches!(
            scan(f, "time_s,a,\n0,1,\n"),
            Err(FlightLogError::InvalidColumnName { .. })
        ));
    }

    #[test]
    fn header_names_are_quoted_when_needed() {
        let mut s = String::new();
        push_name(&mut s, "a,\"b\"");
        assert_eq!(s, "\"a,\"\"b\"\"\"");
        assert_eq!(split_record(&s), vec!["a,\"b\""]);
    }
}
