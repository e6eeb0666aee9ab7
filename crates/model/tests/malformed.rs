//! Property tests: malformed model files never make the reader panic, and what it accepts
//! passes every model-file-v1 check and round-trips. (Also the CI-sized run of the fuzz
//! target in `crates/model/fuzz`.)

use aerofit_model::{LinearModel, ModelSet};
use proptest::prelude::*;

const VALID: &str = r#"{
  "format": "aerofit-linear-model", "schema_version": 1, "aircraft": "demo",
  "trim": {"airspeed_mps": 20.0, "u_mps": 20.0, "w_mps": 1.0, "theta_rad": 0.05,
           "elevator_rad": -0.05, "rpm": 3000.0, "v_mps": 0.0, "phi_rad": 0.0,
           "aileron_rad": 0.0, "rudder_rad": 0.0},
  "longitudinal": {
    "states": ["u_mps", "w_mps", "q_radps", "theta_rad"], "inputs": ["elevator_rad", "rpm"],
    "a": [[-0.1,0.1,-1.0,-9.8],[-0.6,-4.0,19.0,-0.5],[0.0,-2.0,-3.5,0.0],[0.0,0.0,1.0,0.0]],
    "b": [[0.0,0.002],[-1.0,0.0],[-37.0,0.0],[0.0,0.0]], "bias": [0.0,0.0,0.0,0.0]
  },
  "lateral": {
    "states": ["v_mps", "p_radps", "r_radps", "phi_rad"], "inputs": ["aileron_rad", "rudder_rad"],
    "a": [[-0.6,1.9,-18.6,9.8],[-1.2,-7.7,0.3,0.0],[0.4,-0.4,-1.7,0.0],[0.0,1.0,0.08,0.0]],
    "b": [[1.6,2.2],[66.0,-2.9],[-0.3,-12.5],[0.0,0.0]], "bias": [0.0,0.0,0.0,0.0]
  },
  "envelope": {"airspeed_mps": [18.0, 22.0]}
}"#;

#[derive(Clone, Debug)]
enum Edit {
    Flip(usize, u8),
    Delete(usize, usize),
    Insert(usize, String),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        (any::<usize>(), 1usize..30).prop_map(|(i, n)| Edit::Delete(i, n)),
        (
            any::<usize>(),
            prop_oneof![
                Just("1e999".to_owned()),
                Just("-0".to_owned()),
                Just("null".to_owned()),
                Just("[]".to_owned()),
                Just(",".to_owned()),
                Just("\"schema_version\": 2,".to_owned()),
                Just("]".to_owned()),
                "[ -~]{0,10}",
            ]
        )
            .prop_map(|(i, s)| Edit::Insert(i, s)),
    ]
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match e {
            Edit::Flip(i, b) => {
                let at = i % n;
                if at < bytes.len() {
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
        }
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    #[test]
    fn malformed_model_files_never_panic(edits in proptest::collection::vec(edit(), 1..5)) {
        let bytes = apply(VALID.as_bytes().to_vec(), &edits);
        let text = String::from_utf8_lossy(&bytes);
        if let Ok(model) = LinearModel::from_json_str(&text, "case") {
            prop_assert!(model.check("case").is_ok());
            let written = model.to_json_string().expect("an accepted model writes");
            prop_assert!(!written.contains("NaN"));
            let again = LinearModel::from_json_str(&written, "again").expect("and reads back");
            prop_assert_eq!(again, model);
        }
        // The same text as a member of a set.
        let set = format!(
            r#"{{"format": "aerofit-model-set", "schema_version": 1, "aircraft": "demo",
               "schedule": {{"variable": "airspeed_mps", "interpolation": "linear"}},
               "models": [{text}]}}"#
        );
        if let Ok(s) = ModelSet::from_json_str(&set, "set") {
            prop_assert!(s.check("set").is_ok());
        }
    }
}

#[test]
fn the_unedited_model_reads() {
    LinearModel::from_json_str(VALID, "valid").expect("the base case is valid");
}
