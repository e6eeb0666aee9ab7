//! Peak memory of `aerofit estimate` on long flights, CSV and Parquet: simulates a flight of
//! each length with `aerofit simulate`, then runs `aerofit estimate` on it in a child process
//! and reads the child's peak resident set (`VmHWM` in `/proc/PID/status`, polled every 2 ms
//! until it exits; memory that is flat peaks early, so the last reading is the peak).
//!
//! `cargo bench -p aerofit --bench memory` (10 minutes and 2 hours; `-- --quick` for 10 and
//! 20 minutes). The estimate streams the flight from its file a chunk of rows at a time, so
//! the peak should not grow with the flight.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const AEROFIT: &str = env!("CARGO_BIN_EXE_aerofit");

fn vm_hwm_kib(pid: u32) -> Option<u64> {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()?
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// Runs `aerofit ARGS`, returning (wall time, peak RSS of the child in KiB).
fn run_measured(args: &[&str]) -> (Duration, u64) {
    let start = Instant::now();
    let mut child = Command::new(AEROFIT)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("aerofit starts");
    let mut peak = 0;
    loop {
        if let Some(kib) = vm_hwm_kib(child.id()) {
            peak = peak.max(kib);
        }
        if let Some(status) = child.try_wait().expect("waits") {
            assert!(status.success(), "aerofit {args:?} failed: {status}");
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    (start.elapsed(), peak)
}

fn simulate(path: &Path, duration_s: f64) {
    let status = Command::new(AEROFIT)
        .args([
            "simulate",
            "--aircraft",
            "ultrastick120",
            "--maneuver",
            "mixed",
        ])
        .args([
            "--airspeed-mps",
            "19",
            "--duration-s",
            &duration_s.to_string(),
        ])
        .arg("-o")
        .arg(path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("aerofit simulate starts");
    assert!(status.success(), "simulate {}", path.display());
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let durations: &[f64] = if quick {
        &[600.0, 1200.0]
    } else {
        &[600.0, 7200.0]
    };
    let model: PathBuf = [
        env!("CARGO_MANIFEST_DIR"),
        "..",
        "..",
        "models",
        "ultrastick120_v19.json",
    ]
    .iter()
    .collect();
    let dir = std::env::temp_dir().join(format!("aerofit-memory-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for &duration_s in durations {
        for ext in ["csv", "parquet"] {
            let flight = dir.join(format!("flight_{duration_s:.0}.{ext}"));
            simulate(&flight, duration_s);
            let size_mb = std::fs::metadata(&flight).map_or(0, |m| m.len()) as f64 / 1e6;
            let out = dir.join("estimate.csv");
            let (wall, peak_kib) = run_measured(&[
                "estimate",
                "--model",
                &model.display().to_string(),
                &flight.display().to_string(),
                "-o",
                &out.display().to_string(),
            ]);
            println!(
                "estimate {duration_s:>5.0} s flight, {ext:>7} ({size_mb:.0} MB): {:.2} s, peak RSS {:.1} MiB",
                wall.as_secs_f64(),
                peak_kib as f64 / 1024.0
            );
            std::fs::remove_file(&flight).ok();
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
