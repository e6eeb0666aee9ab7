//! Independent data: the JSBSim flights in ../shared/flights, made with a simulator nobody
//! on the team wrote.

use aerofit_model::Axis;
use aerofit_sysid::{IdentifyConfig, Silent, identify_axis, validate_axis};

fn flight(name: &str) -> aerofit_flightlog::FlightLog {
    let path = aerofit_testkit::shared_flights_dir().join(name);
    aerofit_flightlog::read(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn holdout_theil(id: &[&str], holdout: &str) -> Vec<(String, f64)> {
    let cfg = IdentifyConfig::default();
    let logs: Vec<_> = id.iter().map(|n| flight(n)).collect();
    let hold = flight(holdout);
    let mut out = Vec::new();
    for axis in [Axis::Longitudinal, Axis::Lateral] {
        let fit = identify_axis(axis, &logs, &cfg, &mut Silent)
            .unwrap_or_else(|e| panic!("{axis:?}: {e}"));
        assert!(
            fit.oe.iterations <= 15,
            "{axis:?}: {} iterations",
            fit.oe.iterations
        );
        let model_axis = fit.axis_model();
        let trim_of = |name: &str| fit.trim_value(name);
        for m in validate_axis(axis, &model_axis, &trim_of, &hold, &cfg)
            .unwrap_or_else(|e| panic!("{e}"))
        {
            out.push((m.name, m.theil_u));
        }
    }
    out
}

/// Theil U at or below 0.3 is the acceptance line the field uses (Jategaonkar 2015, §11.3).
const THEIL_ACCEPT: f64 = 0.3;

#[test]
fn jsbsim_c172_model_from_45_mps_predicts_the_50_mps_holdout() {
    for (output, u) in holdout_theil(&["c172p_v45_all.csv"], "c172p_v50_holdout.csv") {
        assert!(u <= THEIL_ACCEPT, "holdout {output}: Theil U {u:.3}");
    }
}
