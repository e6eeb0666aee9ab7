//! Fuzz the model-file and model-set readers with arbitrary bytes: Ok or a typed error,
//! never a panic; an accepted model passes its checks and writes back.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(model) = aerofit_model::LinearModel::from_json_str(&text, "fuzz") {
        assert!(model.check("fuzz").is_ok());
        let written = model.to_json_string().expect("an accepted model writes");
        aerofit_model::LinearModel::from_json_str(&written, "again").expect("and reads back");
    }
    if let Ok(set) = aerofit_model::ModelSet::from_json_str(&text, "fuzz") {
        assert!(set.check("fuzz").is_ok());
    }
});
