//! Helpers shared by the estimator's integration tests.

use aerofit_airdata::{ModelDynamics, ModelSchedule};
use aerofit_model::LinearModel;
use aerofit_testkit::workspace_root;

/// The bundled 19 m/s Ultra Stick model (as `aerofit demo` identified it), as a schedule of
/// one model.
pub fn v19_schedule() -> ModelSchedule {
    let path = workspace_root().join("models/ultrastick120_v19.json");
    let text = std::fs::read_to_string(&path).expect("bundled model");
    let model = LinearModel::from_json_str(&text, "v19").expect("valid");
    let (d, c) = ModelDynamics::from_model(&model, "v19").expect("both axes");
    ModelSchedule::single(d, c)
}
