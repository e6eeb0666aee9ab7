//! Input delays in the estimator (issue 17): a model whose inputs act `input_delay_s` after
//! they are logged gives, on a flight, what the same model without delays gives on the
//! flight with its logged inputs moved that delay later.

use aerofit_airdata::{EstimateRow, EstimatorConfig, ModelDynamics, ModelSchedule, run_estimator};
use aerofit_flightlog::FlightLog;
use aerofit_model::LinearModel;
use aerofit_testkit::{bundled_flights_dir, workspace_root};

const SURFACES: [&str; 3] = ["elevator_rad", "aileron_rad", "rudder_rad"];

fn run(log: &FlightLog, model: &LinearModel) -> Vec<EstimateRow> {
    let (d, c) = ModelDynamics::from_model(model, "v19").expect("both axes");
    let mut rows = Vec::new();
    run_estimator(
        log,
        &ModelSchedule::single(d, c),
        &EstimatorConfig::default(),
        |r| {
            rows.push(*r);
            Ok(())
        },
    )
    .expect("runs");
    rows
}

/// The flight with every surface column moved `lag` rows later (the first value held over
/// the first rows, as the estimator holds a delayed input before the record begins).
fn with_surfaces_lagging(log: &FlightLog, lag: usize) -> FlightLog {
    let mut out = FlightLog::new(log.time_s().to_vec()).expect("time");
    for name in log.column_names().into_iter().filter(|n| *n != "time_s") {
        let x = log.column(name).expect("column");
        let values = if SURFACES.contains(&name) {
            (0..x.len()).map(|i| x[i.saturating_sub(lag)]).collect()
        } else {
            x.to_vec()
        };
        out.push_column(name, values).expect("column");
    }
    out
}

#[test]
fn a_model_with_input_delays_takes_each_input_its_delay_late() {
    let path = bundled_flights_dir().join("us120_v19_holdout.parquet");
    let log = aerofit_flightlog::read(&path).expect("bundled flight");
    let text = std::fs::read_to_string(workspace_root().join("models/ultrastick120_v19.json"))
        .expect("bundled model");
    // The bundled model without the delays it was identified with (its aileron's), so that
    // the two runs differ by the test's delay alone.
    let mut model = LinearModel::from_json_str(&text, "v19").expect("valid");
    for axis in [model.longitudinal.as_mut(), model.lateral.as_mut()] {
        let axis = axis.expect("both axes");
        axis.input_delay_s = None;
        axis.input_delay_std_s = None;
    }
    let dt = log.median_dt_s();
    let lag = 2;
    let mut delayed = model.clone();
    for axis in [delayed.longitudinal.as_mut(), delayed.lateral.as_mut()] {
        let axis = axis.expect("both axes");
        axis.input_delay_s = Some(
            axis.inputs
                .iter()
                .map(|i| {
                    if SURFACES.contains(&i.as_str()) {
                        lag as f64 * dt
                    } else {
                        0.0
                    }
                })
                .collect(),
        );
    }
    let reference = run(&with_surfaces_lagging(&log, lag), &model);
    let delayed_run = run(&log, &delayed);
    assert_eq!(reference.len(), delayed_run.len());
    let mut worst = [0.0f64; 3];
    for (a, b) in reference.iter().zip(&delayed_run) {
        assert_eq!(a.row, b.row);
        worst[0] = worst[0].max((a.air.airspeed_mps - b.air.airspeed_mps).abs());
        worst[1] = worst[1].max((a.air.alpha_rad - b.air.alpha_rad).abs());
        worst[2] = worst[2].max((a.air.beta_rad - b.air.beta_rad).abs());
    }
    assert!(
        worst[0] < 1e-6 && worst[1] < 1e-8 && worst[2] < 1e-8,
        "largest differences: V {:.2e} m/s, alpha {:.2e} rad, beta {:.2e} rad",
        worst[0],
        worst[1],
        worst[2]
    );
    // And the delay matters: the model without it on the flight as logged is off.
    let undelayed = run(&log, &model);
    let off = reference
        .iter()
        .zip(&undelayed)
        .map(|(a, b)| (a.air.alpha_rad - b.air.alpha_rad).abs())
        .fold(0.0, f64::max);
    assert!(off > 1e-4, "alpha differs by only {off:.2e} rad");
}
