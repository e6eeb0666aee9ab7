//! Property tests: malformed flight logs never make the reader panic, and what it accepts
//! holds what the format promises. (These are also the short, CI-sized run of the fuzz
//! target in `crates/flightlog/fuzz`; see its README for the long runs.)

use aerofit_flightlog::{FlightLog, columns as col};
use proptest::prelude::*;

/// A small valid log: 12 rows of a few dense columns and a sparse rpm.
fn valid_csv() -> String {
    let mut s = String::from("time_s,gyro_x_radps,accel_z_mps2,elevator_rad,rpm\n");
    for k in 0..12 {
        let rpm = if k % 5 == 0 { "2700.5" } else { "" };
        s.push_str(&format!(
            "{:.2},{:.4},{:.3},{:.4},{rpm}\n",
            0.02 * k as f64,
            0.01 * (k as f64).sin(),
            -9.8 + 0.01 * k as f64,
            -0.05 + 0.001 * k as f64
        ));
    }
    s
}

#[derive(Clone, Debug)]
enum Edit {
    Flip(usize, u8),
    Delete(usize, usize),
    Insert(usize, String),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        (any::<usize>(), 1usize..20).prop_map(|(i, n)| Edit::Delete(i, n)),
        (
            any::<usize>(),
            prop_oneof![
                Just(",".to_owned()),
                Just("\n".to_owned()),
                Just("NaN".to_owned()),
                Just("inf".to_owned()),
                Just("-1e400".to_owned()),
                Just("\"".to_owned()),
                Just("time_s".to_owned()),
                "[ -~]{0,12}",
            ]
        )
            .prop_map(|(i, s)| Edit::Insert(i, s)),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match e {
            Edit::Flip(i, b) => {
                if !bytes.is_empty() {
                    let at = i % n;
                    bytes[at] = *b;
                }
            }
            Edit::Delete(i, len) => {
                let at = i % n;
                let end = (at + len).min(bytes.len());
                if at < end {
                    bytes.drain(at..end);
                }
            }
            Edit::Insert(i, s) => {
                let at = (i % n).min(bytes.len());
                bytes.splice(at..at, s.bytes());
            }
            Edit::Truncate(i) => bytes.truncate(i % n),
        }
    }
    bytes
}

/// What an accepted log must hold: strictly increasing finite time; a dense column may hold
/// NaN or infinity after reading (flight-log-v1: refused by `require`, which a command calls
/// on the columns it uses), so `require` must refuse exactly those.
fn check_accepted(log: &FlightLog) {
    let t = log.time_s();
    assert!(t.iter().all(|x| x.is_finite()));
    assert!(t.windows(2).all(|w| w[1] > w[0]));
    for name in log.column_names() {
        if name == col::TIME_S {
            continue;
        }
        // An all-empty sparse column is listed but counts as absent (flight-log-v1).
        let Some(values) = log.column(name) else {
            assert!(
                col::is_sparse(name),
                "dense column {name} listed but absent"
            );
            continue;
        };
        if !col::is_sparse(name) && log.require(&[name]).is_ok() {
            assert!(
                values.iter().all(|v| v.is_finite()),
                "require accepted {name} holding a non-finite value"
            );
        }
    }
}

/// Writes `bytes` as `name` in this test process's folder `tag` (each property its own, as
/// the properties run in parallel) and returns the path.
fn case_file(tag: &str, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("aerofit-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write");
    path
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn malformed_csv_never_panics(edits in proptest::collection::vec(edit(), 1..6)) {
        let path = case_file("prop", "case.csv", &apply(valid_csv().into_bytes(), &edits));
        if let Ok(log) = aerofit_flightlog::read(&path) {
            check_accepted(&log);
        }
    }

    /// Read in chunks of 3 rows, a mutated file is accepted exactly when the whole read
    /// accepts it, with the same values bit for bit.
    #[test]
    fn malformed_csv_reads_the_same_in_chunks(edits in proptest::collection::vec(edit(), 1..6)) {
        let path = case_file("propc", "case.csv", &apply(valid_csv().into_bytes(), &edits));
        let whole = aerofit_flightlog::read(&path);
        let chunked: Result<Vec<FlightLog>, _> = aerofit_flightlog::LogChunks::open(&path, 3)
            .and_then(|chunks| chunks.collect());
        prop_assert_eq!(whole.is_ok(), chunked.is_ok(), "whole {:?}", whole.as_ref().err());
        if let (Ok(whole), Ok(chunks)) = (whole, chunked) {
            prop_assert_eq!(chunks.iter().map(FlightLog::len).sum::<usize>(), whole.len());
            let mut row = 0;
            for chunk in &chunks {
                prop_assert_eq!(chunk.first_row(), row);
                for name in whole.column_names() {
                    let full = whole.column(name).map_or_else(|| vec![f64::NAN; whole.len()], <[f64]>::to_vec);
                    let part = chunk.column(name).expect("a chunk keeps every column");
                    prop_assert!(part.iter().zip(&full[row..]).all(|(a, b)| a.to_bits() == b.to_bits()));
                }
                row += chunk.len();
            }
        }
    }

    #[test]
    fn random_bytes_as_parquet_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        // Half the cases start with the Parquet magic, so the reader gets past the header.
        let mut data = if bytes.len() % 2 == 0 { b"PAR1".to_vec() } else { Vec::new() };
        data.extend(&bytes);
        let path = case_file("propq", "case.parquet", &data);
        if let Ok(log) = aerofit_flightlog::read(&path) {
            check_accepted(&log);
        }
    }
}

#[test]
fn the_unedited_log_reads() {
    let dir = std::env::temp_dir().join(format!("aerofit-prop-ok-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("ok.csv");
    std::fs::write(&path, valid_csv()).expect("write");
    let log = aerofit_flightlog::read(&path).expect("the valid base case reads");
    assert_eq!(log.len(), 12);
    check_accepted(&log);
}

/// Found by the `read_parquet` fuzz target: a Parquet file whose page runs past its buffer
/// made polars panic in a worker thread (caught as `Corrupt` since). The walk of its page
/// headers now refuses it before polars decodes anything, the same way every run.
#[test]
fn a_parquet_file_that_made_polars_panic_is_a_read_error() {
    use aerofit_flightlog::FlightLogError;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz_corrupt_page.parquet");
    match aerofit_flightlog::read(&path) {
        Err(FlightLogError::Corrupt { action, detail, .. }) => {
            assert_eq!(action, "checking the Parquet declared sizes");
            assert!(detail.starts_with("row group 0 column 4"), "{detail}");
        }
        other => panic!("expected the size check to refuse it, got {other:?}"),
    }
}

/// Parquet files the `read_parquet` fuzz target made abort the process for want of memory:
/// polars reserved what a field declared, 17 GB for a footer list, 2.3 GB for a page
/// header's statistics string, 86 GB for a schema list. Each time the field had another
/// Thrift type than its schema gives, which the decoder does not check (it reads a known
/// field id as its schema type); the size check walks the same structures with the schema
/// and refuses them before polars decodes anything. (Its length bounds are tested on
/// synthetic footers in `parquet_sizes`.)
#[test]
fn parquet_files_that_exhausted_memory_are_refused_before_decoding() {
    use aerofit_flightlog::FlightLogError;
    let cases = [
        (
            "fuzz_oom_declared_size.parquet",
            "FileMetaData field 4 has Thrift type 6",
        ),
        (
            "fuzz_oom_page_header.parquet",
            "row group 0 column 8: PageHeader field 4 has Thrift type 13",
        ),
        (
            "fuzz_oom_field_type.parquet",
            "FileMetaData field 2 has Thrift type 7",
        ),
    ];
    for (name, expected) in cases {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(name);
        match aerofit_flightlog::read(&path) {
            Err(FlightLogError::Corrupt { action, detail, .. }) => {
                assert_eq!(action, "checking the Parquet declared sizes", "{name}");
                assert!(detail.contains(expected), "{name}: {detail}");
            }
            other => panic!("{name}: expected the size check to refuse it, got {other:?}"),
        }
    }
}
