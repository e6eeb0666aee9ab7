//! Data safety and determinism (issue 7): the same inputs give byte-identical outputs, with
//! one thread or several; a run killed mid-write leaves the old output intact.

mod common;
use common::{root, temp_dir};

use std::process::{Command, Output};

fn aerofit_with(args: &[&str], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aerofit"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .env("SOURCE_DATE_EPOCH", "1797120000")
        .output()
        .expect("the aerofit binary runs")
}

#[test]
fn outputs_are_byte_identical_across_runs_and_thread_counts() {
    let dir = temp_dir("determinism");
    let p = |n: &str| dir.join(n).to_str().expect("utf-8").to_owned();
    let flight = root().join("flights/us120_v19_id.parquet");
    let flight = flight.to_str().expect("utf-8");
    for (name, threads) in [("m1.json", "1"), ("m2.json", "2"), ("m3.json", "2")] {
        let out = aerofit_with(&["identify", flight, "-o", &p(name)], threads);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let read = |n: &str| std::fs::read(dir.join(n)).expect("written");
    assert!(
        read("m1.json") == read("m2.json"),
        "identify differs between 1 and 2 threads"
    );
    assert!(
        read("m2.json") == read("m3.json"),
        "identify differs between two runs"
    );
    let sweep = root().join("flights/us120_sweep_21_13.parquet");
    let set = root().join("models/ultrastick120_set.json");
    for (name, threads) in [("e1.csv", "1"), ("e2.csv", "2")] {
        let out = aerofit_with(
            &[
                "estimate",
                "--model",
                set.to_str().expect("utf-8"),
                sweep.to_str().expect("utf-8"),
                "-o",
                &p(name),
            ],
            threads,
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(
        read("e1.csv") == read("e2.csv"),
        "estimate differs between runs"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Kills `aerofit estimate` (SIGKILL, and SIGINT) while it works on a long flight writing
/// over an existing file: the old file is still whole afterwards.
#[test]
fn an_interrupted_run_leaves_the_old_output_intact() {
    let dir = temp_dir("interrupt");
    let long = dir.join("long.parquet");
    let out = aerofit_with(
        &[
            "simulate",
            "--aircraft",
            "ultrastick120",
            "--maneuver",
            "mixed",
            "--airspeed-mps",
            "19",
            "--duration-s",
            "1800",
            "--seed",
            "77",
            "-o",
            long.to_str().expect("utf-8"),
        ],
        "2",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let target = dir.join("estimate.csv");
    let model = root().join("models/ultrastick120_v19.json");
    // A shell starts background jobs with SIGINT ignored, and children inherit that; so that
    // the test means the same however it is launched, the run gets SIGINT's default action
    // back through GNU env where that is available.
    let reset_sigint = Command::new("env")
        .args(["--default-signal=INT", "true"])
        .status()
        .is_ok_and(|s| s.success());
    for signal in ["-KILL", "-INT"] {
        std::fs::write(&target, "old estimate\n").expect("write");
        let mut command = if reset_sigint {
            let mut c = Command::new("env");
            c.args(["--default-signal=INT", env!("CARGO_BIN_EXE_aerofit")]);
            c
        } else {
            Command::new(env!("CARGO_BIN_EXE_aerofit"))
        };
        let mut child = command
            .args([
                "estimate",
                "--model",
                model.to_str().expect("utf-8"),
                long.to_str().expect("utf-8"),
                "-o",
                target.to_str().expect("utf-8"),
            ])
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawns");
        // Long enough to be writing rows (reading the flight takes part of it), short of the
        // end of a 30-minute flight.
        std::thread::sleep(std::time::Duration::from_millis(400));
        let killed = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(killed.success());
        let status = child.wait().expect("waits");
        assert!(
            !status.success(),
            "{signal}: the run was to be interrupted, it finished"
        );
        assert_eq!(
            std::fs::read_to_string(&target).expect("still there"),
            "old estimate\n",
            "{signal}: the old output changed"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
