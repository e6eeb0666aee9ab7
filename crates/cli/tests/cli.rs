//! The `aerofit` binary end to end: what a user types, what lands on disk, exit statuses.

mod common;
use common::{aerofit, root, stderr, temp_dir, validate_theil_u};

use std::path::{Path, PathBuf};

/// The bundled 19 m/s identification flight without the named columns, written to `dir`.
fn bundled_without(dir: &Path, drop: &[&str], file: &str) -> PathBuf {
    let log =
        aerofit_flightlog::read(&root().join("flights/us120_v19_id.parquet")).expect("bundled");
    let mut cut = aerofit_flightlog::FlightLog::new(log.time_s().to_vec()).expect("time");
    for name in log.column_names() {
        if name != "time_s" && !drop.contains(&name) {
            let values = log
                .column(name)
                .map(<[f64]>::to_vec)
                .unwrap_or_else(|| vec![f64::NAN; log.len()]);
            cut.push_column(name, values).expect("column");
        }
    }
    let path = dir.join(file);
    aerofit_flightlog::write(&cut, &path).expect("writes");
    path
}

#[test]
fn simulate_writes_a_flight_log_that_reads_back() {
    let dir = temp_dir("simulate");
    let path = dir.join("f.csv");
    let out = aerofit(&[
        "simulate",
        "--aircraft",
        "ultrastick120",
        "--maneuver",
        "doublets",
        "--airspeed-mps",
        "19",
        "--duration-s",
        "20",
        "--wind-ned",
        "3,-1,0",
        "--turbulence",
        "light",
        "-o",
        path.to_str().expect("utf-8 path"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let log = aerofit_flightlog::read(&path).expect("reads back");
    assert_eq!(log.len(), 1001, "20 s at 50 Hz plus the first row");
    log.require(&[
        "gyro_x_radps",
        "accel_z_mps2",
        "elevator_rad",
        "rpm",
        "gps_lat_deg",
        "airspeed_mps",
        "truth_alpha_rad",
    ])
    .expect("has the columns identify and estimate need");
    let wind_n = log.column("truth_wind_n_mps").expect("truth wind");
    let mean = wind_n.iter().sum::<f64>() / wind_n.len() as f64;
    assert!(
        (mean - 3.0).abs() < 1.0,
        "mean north wind {mean} for --wind-ned 3,-1,0"
    );
    assert!(log.meta().and_then(|m| m.aircraft.as_deref()) == Some("ultrastick120"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `aerofit simulate` arguments: a valid C172 flight to `out`, with `changes` (flag, value)
/// replacing or adding flags.
fn simulate_args(out: &str, changes: &[(&str, &str)]) -> Vec<String> {
    let mut flags: Vec<(String, String)> = [
        ("--aircraft", "c172"),
        ("--maneuver", "doublets"),
        ("--airspeed-mps", "50"),
        ("--duration-s", "5"),
        ("-o", out),
    ]
    .iter()
    .map(|(f, v)| ((*f).to_owned(), (*v).to_owned()))
    .collect();
    for (flag, value) in changes {
        match flags.iter_mut().find(|(f, _)| f == flag) {
            Some(entry) => entry.1 = (*value).to_owned(),
            None => flags.push(((*flag).to_owned(), (*value).to_owned())),
        }
    }
    let mut args = vec!["simulate".to_owned()];
    args.extend(flags.into_iter().flat_map(|(f, v)| [f, v]));
    args
}

#[test]
fn bad_usage_exits_2_and_leaves_no_file() {
    let dir = temp_dir("bad");
    let path = dir.join("never.csv");
    let p = path.to_str().expect("utf-8 path");
    let cases: [(&[(&str, &str)], &str); 6] = [
        (&[("--aircraft", "glider")], "unknown aircraft"),
        (&[("--maneuver", "loops")], "--maneuver"),
        (&[("--airspeed-mps", "12")], "lowest it trims at"),
        (&[("--duration-s", "-5")], "duration"),
        (&[("--wind-ned", "1,2")], "three numbers"),
        (&[("-o", "x.txt")], ".csv or .parquet"),
    ];
    for (changes, needle) in cases {
        let args = simulate_args(p, changes);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = aerofit(&refs);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains(needle),
            "{args:?}: message `{}` lacks `{needle}`",
            stderr(&out)
        );
        assert!(!path.exists(), "{args:?} left a file behind");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_failed_simulation_leaves_an_existing_file_intact() {
    let dir = temp_dir("intact");
    let path = dir.join("keep.csv");
    std::fs::write(&path, "time_s\n0\n").expect("seed file");
    let args = simulate_args(
        path.to_str().expect("utf-8 path"),
        &[("--airspeed-mps", "10")],
    );
    let out = aerofit(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(&path).expect("still there"),
        "time_s\n0\n"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Every `sim ...` line of flights/generate.sh, as argument lists.
fn generate_script_invocations() -> Vec<Vec<String>> {
    let script =
        std::fs::read_to_string(root().join("flights/generate.sh")).expect("flights/generate.sh");
    script
        .lines()
        .filter_map(|l| l.strip_prefix("sim "))
        .map(|l| l.split_whitespace().map(str::to_owned).collect())
        .collect()
}

#[test]
fn bundled_flights_regenerate_bit_for_bit() {
    let dir = temp_dir("regen");
    let invocations = generate_script_invocations();
    assert!(
        invocations.len() >= 12,
        "generate.sh lists the bundled flights"
    );
    for mut args in invocations {
        let o = args
            .iter()
            .position(|a| a == "-o")
            .expect("-o in every line");
        let bundled = root().join(&args[o + 1]);
        let fresh = dir.join(bundled.file_name().expect("file name"));
        args[o + 1] = fresh.to_string_lossy().into_owned();
        let mut full = vec!["simulate".to_owned()];
        full.extend(args);
        let refs: Vec<&str> = full.iter().map(String::as_str).collect();
        let out = aerofit(&refs);
        assert!(out.status.success(), "{full:?}: {}", stderr(&out));
        let same = std::fs::read(&bundled).expect("bundled flight")
            == std::fs::read(&fresh).expect("fresh flight");
        assert!(
            same,
            "{} differs from a fresh `aerofit {}`",
            bundled.display(),
            full.join(" ")
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn demo_runs_and_prints_the_summary_table() {
    let dir = temp_dir("demo");
    let flights = root().join("flights");
    let out = aerofit(&[
        "demo",
        "--out",
        dir.to_str().expect("utf-8 path"),
        "--flights",
        flights.to_str().expect("utf-8 path"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("ultrastick120") && table.contains("c172"),
        "{table}"
    );
    // Both tables: the models, and the estimates with the single model and with the set.
    assert!(
        table.contains("holdout U") && table.contains("slow b deg"),
        "{table}"
    );
    assert!(
        table
            .lines()
            .any(|l| l.starts_with("us120_sweep_21_13.parquet") && l.contains(" set ")),
        "{table}"
    );
    // The paths follow the tables, none between their rows, and nothing is drawn on a pipe
    // (no progress line).
    let lines: Vec<&str> = table.lines().collect();
    let first_wrote = lines
        .iter()
        .position(|l| l.starts_with("wrote "))
        .expect("the paths written");
    let last_row = lines
        .iter()
        .rposition(|l| l.starts_with("us120_") || l.starts_with("c172_"))
        .expect("table rows");
    assert!(first_wrote > last_row, "{table}");
    let err = stderr(&out);
    assert!(!err.contains("wrote") && !err.contains('\r'), "{err}");
    let model =
        std::fs::read_to_string(dir.join("models/ultrastick120_v19.json")).expect("model written");
    aerofit_model::LinearModel::from_json_str(&model, "demo").expect("loads");
    let set = std::fs::read_to_string(dir.join("models/ultrastick120_set.json")).expect("set");
    let set = aerofit_model::ModelSet::from_json_str(&set, "demo set").expect("loads");
    assert_eq!(set.models.len(), 4);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).expect("summary written"),
    )
    .expect("json");
    // The sweep with the set, as the issue asks: alpha <= 0.7 deg, beta <= 1.5 deg.
    let sweep_set = summary["estimates"]
        .as_array()
        .expect("estimates")
        .iter()
        .find(|e| e["flight"] == "us120_sweep_21_13.parquet" && e["model"] == "set")
        .expect("the sweep with the set");
    assert!(sweep_set["alpha_deg"]["rms"].as_f64().expect("rms") <= 0.7);
    assert!(sweep_set["beta_deg"]["rms"].as_f64().expect("rms") <= 1.5);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn identify_writes_a_model_that_loads_and_names_its_inputs() {
    let dir = temp_dir("identify");
    let model_path = dir.join("m.json");
    let flight = root().join("flights/us120_v19_id.parquet");
    let out = aerofit(&[
        "identify",
        flight.to_str().expect("utf-8 path"),
        "-o",
        model_path.to_str().expect("utf-8 path"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("iteration  1") && err.contains("B[q_radps,elevator_rad]"),
        "progress and table on stderr: {err}"
    );
    let text = std::fs::read_to_string(&model_path).expect("model written");
    let model =
        aerofit_model::LinearModel::from_json_str(&text, "m.json").expect("loads under schema 1");
    let lon = model.longitudinal.as_ref().expect("longitudinal");
    assert_eq!(lon.inputs, ["elevator_rad", "rpm"]);
    // M_de within 10% of the simulator's linearisation at 19 m/s (-36.6 1/s^2).
    let m_de = lon.b[2][0];
    assert!((m_de + 36.6).abs() < 3.7, "M_de {m_de}");
    assert!(lon.b_std.as_ref().expect("b_std")[2][0] > 0.0);
    assert!(
        model.provenance.extra["inputs"][0]["sha256"]
            .as_str()
            .is_some_and(|h| h.len() == 64)
    );
    let [low, high] = model
        .envelope_airspeed_mps()
        .expect("an identified model has an envelope");
    assert!(low < 19.0 && high > 19.0, "envelope {low}..{high}");
    // Each maneuver's residual power over the axis's mean: weighted by its samples (50 Hz
    // rows, t0 to t1 inclusive) the ratios average to 1, and each maneuver's airspeed range
    // lies within the envelope.
    let value: serde_json::Value = serde_json::from_str(&text).expect("json");
    for axis in ["longitudinal", "lateral"] {
        let maneuvers = value["fit"][axis]["maneuvers"]
            .as_array()
            .expect("maneuvers");
        let (mut weighted, mut rows) = (0.0, 0.0);
        for m in maneuvers {
            let n = ((m["t1_s"].as_f64().expect("t1") - m["t0_s"].as_f64().expect("t0")) / 0.02)
                .round()
                + 1.0;
            weighted += m["residual_ratio"].as_f64().expect("residual_ratio") * n;
            rows += n;
            let v = &m["airspeed_mps"];
            let (lo, hi) = (v[0].as_f64().expect("lo"), v[1].as_f64().expect("hi"));
            assert!(
                low <= lo && lo <= hi && hi <= high,
                "{axis}: {v} in {low}..{high}"
            );
        }
        assert!(
            (weighted / rows - 1.0).abs() < 1e-9,
            "{axis}: {}",
            weighted / rows
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn identify_refuses_flights_it_cannot_use() {
    let dir = temp_dir("identify-bad");
    let model_path = dir.join("m.json");
    let m = model_path.to_str().expect("utf-8 path");
    // A turns flight has no doublets: there is nothing to identify, and identify ends in no
    // convergence or in a model that predicts the pitch rate worse than its mean (exit 1,
    // not a usage error).
    let turns = root().join("flights/us120_v19_turns.parquet");
    let out = aerofit(&[
        "identify",
        turns.to_str().expect("utf-8"),
        "-o",
        m,
        "--axes",
        "lon",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(!model_path.exists());
    // A flight without alpha identifies from its accelerometers; without them too it is
    // bad input (exit 2) naming the missing columns.
    let no_alpha = bundled_without(&dir, &["alpha_rad", "accel_x_mps2"], "no_alpha.csv");
    let out = aerofit(&["identify", no_alpha.to_str().expect("utf-8"), "-o", m]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("accel_x_mps2"), "{}", stderr(&out));
    assert!(!model_path.exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn identify_holds_fixed_entries_and_estimates_freed_ones() {
    let dir = temp_dir("identify-fix");
    let model_path = dir.join("m.json");
    let flight = root().join("flights/us120_v19_id.parquet");
    let out = aerofit(&[
        "identify",
        flight.to_str().expect("utf-8 path"),
        "-o",
        model_path.to_str().expect("utf-8 path"),
        "--axes",
        "lon",
        "--fix",
        "A[u_mps,q_radps]=6.66",
        "--free",
        "B[q_radps,rpm]",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&model_path).expect("model written");
    let model = aerofit_model::LinearModel::from_json_str(&text, "m.json").expect("loads");
    assert!(model.lateral.is_none(), "--axes lon writes no lateral axis");
    let lon = model.longitudinal.expect("longitudinal");
    let (a_std, b_std) = (lon.a_std.expect("a_std"), lon.b_std.expect("b_std"));
    assert!(
        (lon.a[0][2] - 6.66).abs() < 1e-12 && a_std[0][2] == 0.0,
        "fixed: {} +- {}",
        lon.a[0][2],
        a_std[0][2]
    );
    assert!(b_std[2][1] > 0.0, "freed M_rpm has a standard error");
    let bad = aerofit(&[
        "identify",
        flight.to_str().expect("utf-8"),
        "-o",
        model_path.to_str().expect("utf-8"),
        "--fix",
        "A[u_mps,nope]=1",
    ]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
    std::fs::remove_dir_all(&dir).ok();
}

/// Without attitude columns, identify takes the attitude from the INS/GPS filter and still
/// finds the dominant derivatives.
#[test]
fn identify_uses_ins_attitude_when_the_flight_has_none() {
    let dir = temp_dir("identify-ins");
    let flight = bundled_without(
        &dir,
        &["phi_rad", "theta_rad", "psi_rad"],
        "no_attitude.parquet",
    );
    let model_path = dir.join("m.json");
    let out = aerofit(&[
        "identify",
        flight.to_str().expect("utf-8"),
        "-o",
        model_path.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let model = aerofit_model::LinearModel::from_json_str(
        &std::fs::read_to_string(&model_path).expect("written"),
        "m",
    )
    .expect("loads");
    // M_de and L_da within 10% of the simulator's linearisation at 19 m/s (-36.6, 67.5).
    let m_de = model.longitudinal.as_ref().expect("lon").b[2][0];
    let l_da = model.lateral.as_ref().expect("lat").b[1][0];
    assert!((m_de + 36.6).abs() < 3.7, "M_de {m_de}");
    assert!((l_da - 67.5).abs() < 6.8, "L_da {l_da}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Identifies the bundled 19 m/s model into `dir` (what a user runs first).
fn identified_model(dir: &Path) -> PathBuf {
    let model = dir.join("us19.json");
    let flight = root().join("flights/us120_v19_id.parquet");
    let out = aerofit(&[
        "identify",
        flight.to_str().expect("utf-8 path"),
        "-o",
        model.to_str().expect("utf-8 path"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    model
}

#[test]
fn estimate_writes_estimate_v1_rows_and_json_statistics() {
    let dir = temp_dir("estimate");
    let model = identified_model(&dir);
    let csv = dir.join("est.csv");
    let flight = root().join("flights/us120_v19_turns.parquet");
    let (_, json) = common::estimate_json(&model, &flight, &csv);
    let text = std::fs::read_to_string(&csv).expect("estimate written");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(
        header.starts_with(
            "time_s,airspeed_mps,alpha_rad,beta_rad,airspeed_sigma_mps,alpha_sigma_rad,\
             beta_sigma_rad,wind_n_mps,wind_e_mps,wind_d_mps"
        ),
        "{header}"
    );
    let columns = header.split(',').count();
    let rows: Vec<&str> = lines.collect();
    // 120 s at 50 Hz, from the second row on.
    assert!(rows.len() > 5900, "{} rows", rows.len());
    assert!(rows.iter().all(|r| r.split(',').count() == columns));
    assert_eq!(json["reference"], "truth");
    assert_eq!(json["architecture"], "cascaded");
    let rms_v = json["airspeed_mps"]["rms"].as_f64().expect("rms");
    // The same limit as the library test of this flight (issue 4: 0.5 m/s).
    assert!(rms_v > 0.0 && rms_v < 0.5, "RMS V {rms_v}");
    assert!(json["transient"]["settle_s"].as_f64() == Some(30.0));
    // The covariance step by default: half the time constant of the model's fastest mode,
    // whole 20 ms rows.
    let step = &json["covariance_step"];
    let fastest = step["fastest_mode_radps"].as_f64().expect("fastest mode");
    let limit = step["limit_s"].as_f64().expect("limit");
    assert!((limit - 0.5 / fastest).abs() < 1e-12, "{step}");
    let steps = step["steps"].as_f64().expect("steps");
    let rows_per_step = rows.len() as f64 / steps;
    assert!(
        rows_per_step > 1.0 && rows_per_step <= (limit / 0.02).floor(),
        "{rows_per_step} rows per step, up to {limit} s"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn estimate_refuses_bad_input_with_exit_2_and_no_output() {
    let dir = temp_dir("estimate-bad");
    let model = identified_model(&dir);
    let flight = root().join("flights/us120_v19_turns.parquet");
    let csv = dir.join("est.csv");
    let run = |extra: &[&str], flight: &Path, model: &Path| {
        let mut args = vec![
            "estimate",
            "--model",
            model.to_str().expect("utf-8 path"),
            flight.to_str().expect("utf-8 path"),
            "-o",
            csv.to_str().expect("utf-8 path"),
        ];
        args.extend_from_slice(extra);
        aerofit(&args)
    };
    let out = run(&["--architecture", "triple"], &flight, &model);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--architecture"), "{}", stderr(&out));
    let out = run(&["--turbulence", "severe"], &flight, &model);
    assert_eq!(out.status.code(), Some(2));
    // Negative, not a number, and longer than the model's fastest mode's time constant.
    for step in [
        "--covariance-step=-0.1",
        "--covariance-step=fast",
        "--covariance-step=0.3",
    ] {
        let out = run(&[step], &flight, &model);
        assert_eq!(out.status.code(), Some(2), "{step}");
        assert!(
            stderr(&out).contains("--covariance-step"),
            "{}",
            stderr(&out)
        );
    }
    // A flight without the rpm column the model's input needs.
    let no_rpm = bundled_without(&dir, &["rpm"], "no_rpm.parquet");
    let out = run(&[], &no_rpm, &model);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("rpm"), "{}", stderr(&out));
    // A model without the lateral axis.
    let text = std::fs::read_to_string(&model).expect("model");
    let mut value: serde_json::Value = serde_json::from_str(&text).expect("json");
    value.as_object_mut().expect("object").remove("lateral");
    let lon_only = dir.join("lon_only.json");
    std::fs::write(&lon_only, value.to_string()).expect("write");
    let out = run(&[], &flight, &lon_only);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("lateral"), "{}", stderr(&out));
    // A tuning file with a typo.
    let tuning = dir.join("tuning.json");
    std::fs::write(&tuning, r#"{"gate_chi": 30}"#).expect("write");
    let out = run(
        &["--tuning", tuning.to_str().expect("utf-8")],
        &flight,
        &model,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("gate_chi"), "{}", stderr(&out));
    assert!(!csv.exists(), "a refused run leaves no output");
    std::fs::remove_dir_all(&dir).ok();
}

/// `validate --json` on a model's identification flight and its holdout.
fn validate_json(model: &Path, flights: &[&str]) -> serde_json::Value {
    let model = model.to_str().expect("utf-8");
    let paths: Vec<String> = flights
        .iter()
        .map(|f| {
            root()
                .join("flights")
                .join(f)
                .to_str()
                .expect("utf-8")
                .to_owned()
        })
        .collect();
    let mut args = vec!["validate", "--model", model, "--json"];
    args.extend(paths.iter().map(String::as_str));
    let out = aerofit(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_slice(&out.stdout).expect("--json prints JSON")
}

/// `validate` takes the accelerometers as outputs where the flight logs them, as `identify`
/// fits them; `--accel-outputs off` validates the states alone.
#[test]
fn validate_takes_the_logged_accelerometers_unless_told_not_to() {
    let model = root().join("models/ultrastick120_v19.json");
    let flight = root().join("flights/us120_v19_holdout.parquet");
    let names = |extra: &[&str]| -> Vec<String> {
        validate_theil_u(&model, &flight, extra)
            .into_iter()
            .map(|(name, _)| name)
            .collect()
    };
    let all = names(&[]);
    for a in ["accel_x_mps2", "accel_z_mps2", "accel_y_mps2"] {
        assert!(all.iter().any(|n| n == a), "{a} in {all:?}");
    }
    let states = names(&["--accel-outputs", "off"]);
    assert_eq!(states.len(), 8, "{states:?}");
    assert!(
        states.iter().all(|n| !n.starts_with("accel_")),
        "{states:?}"
    );
}

#[test]
fn validate_prints_the_metrics_and_the_holdout_is_predicted_worse() {
    let model = root().join("models/ultrastick120_v19.json");
    let v = validate_json(
        &model,
        &["us120_v19_id.parquet", "us120_v19_holdout.parquet"],
    );
    let flights = v["flights"].as_array().expect("flights");
    assert_eq!(flights.len(), 2);
    let states = [
        "u_mps",
        "w_mps",
        "q_radps",
        "theta_rad",
        "v_mps",
        "p_radps",
        "r_radps",
        "phi_rad",
    ];
    for f in flights {
        for s in states {
            for key in ["rms", "theil_u", "r2", "max_abs", "theil_bias"] {
                assert!(f["outputs"][s][key].is_number(), "{s}.{key} in {f}");
            }
        }
        assert_eq!(f["outside_envelope"], false);
        assert_eq!(f["initial_state"], "first_sample");
    }
    assert!(
        v["worst_theil_u"]
            .as_f64()
            .is_some_and(|u| u > 0.0 && u < 0.4)
    );
    // The model predicts the flight it was fitted to better than one it was not: the
    // holdout's prediction error is larger on every output (Theil U is not the measure
    // here: it divides by the excitation, and the holdout's inputs excite more).
    for s in states {
        let (id, hold) = (
            flights[0]["outputs"][s]["rms"].as_f64().expect("rms"),
            flights[1]["outputs"][s]["rms"].as_f64().expect("rms"),
        );
        assert!(
            hold > id,
            "{s}: holdout RMS {hold} <= identification RMS {id}"
        );
    }
}

#[test]
fn validate_exposes_a_wrong_derivative_and_a_flight_outside_the_envelope() {
    let dir = temp_dir("validate-wrong");
    let model_path = root().join("models/ultrastick120_v19.json");
    let text = std::fs::read_to_string(&model_path).expect("bundled model");
    let mut model: serde_json::Value = serde_json::from_str(&text).expect("json");
    // M_de, the pitch control derivative, off by 50%.
    let m_de = model["longitudinal"]["b"][2][0].as_f64().expect("M_de");
    model["longitudinal"]["b"][2][0] = serde_json::json!(0.5 * m_de);
    let wrong = dir.join("wrong.json");
    std::fs::write(&wrong, model.to_string()).expect("write");
    let right = validate_json(&model_path, &["us120_v19_holdout.parquet"]);
    let bad = validate_json(&wrong, &["us120_v19_holdout.parquet"]);
    let u = |v: &serde_json::Value, s: &str| {
        v["flights"][0]["outputs"][s]["theil_u"]
            .as_f64()
            .expect("U")
    };
    // Exposed: over the field's acceptance line of 0.3 (Jategaonkar 2015, 11.3), and twice
    // the right model's.
    assert!(
        u(&bad, "q_radps") > 0.3,
        "q: Theil U {}",
        u(&bad, "q_radps")
    );
    assert!(u(&bad, "q_radps") > 2.0 * u(&right, "q_radps"));
    assert!(u(&bad, "theta_rad") > 0.3);
    // The lateral axis does not see it.
    assert!((u(&bad, "p_radps") - u(&right, "p_radps")).abs() < 1e-12);
    // A 13 m/s flight is outside the 19 m/s model's envelope: flagged, with a warning.
    let out = aerofit(&[
        "validate",
        "--model",
        model_path.to_str().expect("utf-8"),
        root()
            .join("flights/us120_v13_id.parquet")
            .to_str()
            .expect("utf-8"),
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("outside the model's envelope"),
        "{}",
        stderr(&out)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["flights"][0]["outside_envelope"], true);
    std::fs::remove_dir_all(&dir).ok();
}
