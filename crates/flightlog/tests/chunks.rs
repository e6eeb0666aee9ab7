//! Reading a flight log in chunks gives exactly the rows of the whole read, and refuses what
//! the whole read refuses, naming the same file row.

use aerofit_flightlog::{FlightLog, FlightLogError, LogChunks, columns as col, read, write};
use std::path::{Path, PathBuf};

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("aerofit-chunks-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Every chunk's rows, in order, against the whole read: same names, bit-identical values.
fn assert_chunks_match_whole(path: &Path, rows_per_chunk: usize) {
    let whole = read(path).unwrap_or_else(|e| panic!("{e}"));
    let mut chunks = LogChunks::open(path, rows_per_chunk).unwrap_or_else(|e| panic!("{e}"));
    let mut row = 0usize;
    let mut n_chunks = 0usize;
    while let Some(chunk) = chunks.next_chunk().unwrap_or_else(|e| panic!("{e}")) {
        assert_eq!(chunk.first_row(), row);
        assert!(chunk.len() <= rows_per_chunk);
        for name in whole.column_names() {
            let a = chunk
                .column(name)
                .unwrap_or_else(|| panic!("{name} in a chunk"));
            let full = whole
                .column(name)
                .map_or_else(|| vec![f64::NAN; whole.len()], <[f64]>::to_vec);
            let b = &full[row..row + chunk.len()];
            assert!(
                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{}: column {name} differs in rows {row}..",
                path.display()
            );
        }
        row += chunk.len();
        n_chunks += 1;
    }
    assert_eq!(row, whole.len());
    assert_eq!(chunks.rows_read(), whole.len());
    assert!(n_chunks >= whole.len() / rows_per_chunk);
    assert_eq!(
        chunks.duration_s().to_bits(),
        whole.duration_s().to_bits(),
        "duration"
    );
}

#[test]
fn a_bundled_flight_reads_the_same_in_chunks_as_parquet_and_csv() {
    let parquet = aerofit_testkit::bundled_flights_dir().join("us120_v19_holdout.parquet");
    assert_chunks_match_whole(&parquet, 1000);
    let dir = temp_dir("csv");
    let csv = dir.join("holdout.csv");
    write(&read(&parquet).expect("reads"), &csv).expect("writes");
    assert_chunks_match_whole(&csv, 777);
    // A Parquet file of several row groups (as `write` makes long ones) read across them.
    let long = dir.join("long.parquet");
    let log = read(&csv).expect("reads");
    let mut t = log.time_s().to_vec();
    let mut gyro = log.column(col::GYRO_X).expect("gyro").to_vec();
    for _ in 0..3 {
        let dt = t[t.len() - 1] + 0.02 - t[0];
        t.extend(t[..log.len()].iter().map(|x| x + dt).collect::<Vec<_>>());
        gyro.extend(gyro[..log.len()].to_vec());
    }
    let mut longer = FlightLog::new(t).expect("time");
    longer.push_column(col::GYRO_X, gyro).expect("fits");
    write(&longer, &long).expect("writes");
    assert!(
        longer.len() > 16_384,
        "{} rows span two row groups of 16384",
        longer.len()
    );
    assert_chunks_match_whole(&long, 5000);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn errors_in_a_later_chunk_name_the_files_row() {
    let dir = temp_dir("errors");
    let path = dir.join("bad.csv");
    let mut text = String::from("time_s,gyro_x_radps,rpm\n");
    for k in 0..100 {
        let rpm = if k < 50 { "" } else { "2000" };
        text.push_str(&format!("{},{},{rpm}\n", 0.02 * k as f64, 0.01));
    }
    // Row 73 goes back in time: in the third chunk of 30 rows.
    text = text.replace("\n1.44,", "\n1.40,");
    std::fs::write(&path, &text).expect("writes");
    let whole = read(&path).expect_err("refused");
    let mut chunks = LogChunks::open(&path, 30).expect("opens");
    let first = chunks.next_chunk().expect("rows 1-30").expect("some");
    // The rpm column has no sample in the first chunk, and is still a column there.
    assert!(first.column(col::RPM).is_some());
    chunks.next_chunk().expect("rows 31-60");
    let chunked = chunks.next_chunk().expect_err("refused");
    assert!(
        matches!(
            (&whole, &chunked),
            (
                FlightLogError::TimeNotIncreasing { row: 73, .. },
                FlightLogError::TimeNotIncreasing { row: 73, .. }
            )
        ),
        "whole: {whole}; chunked: {chunked}"
    );
    assert!(chunks.next_chunk().expect("stops").is_none());
    // A drop in time exactly at a chunk boundary is seen too.
    let boundary = dir.join("boundary.csv");
    std::fs::write(&boundary, "time_s\n0\n1\n0.5\n2\n").expect("writes");
    let mut chunks = LogChunks::open(&boundary, 2).expect("opens");
    chunks.next_chunk().expect("rows 1-2");
    assert!(matches!(
        chunks.next_chunk(),
        Err(FlightLogError::TimeNotIncreasing { row: 3, .. })
    ));
    // A header-only file has no rows, in chunks as whole.
    let header_only = dir.join("header.csv");
    std::fs::write(&header_only, "time_s,rpm\n").expect("writes");
    assert!(matches!(
        LogChunks::open(&header_only, 10).and_then(|mut c| c.next_chunk()),
        Err(FlightLogError::NoRows { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}
