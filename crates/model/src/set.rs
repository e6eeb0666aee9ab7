//! Models of one aircraft at several trims, scheduled by airspeed: `aerofit-model-set`,
//! schema version 1 (model-file-v1).

use crate::linear::{SCHEMA_VERSION, check_header, parse_err};
use crate::{Axis, LinearModel, ModelError};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The `format` value of a model set file.
pub const FORMAT_MODEL_SET: &str = "aerofit-model-set";

/// The scheduling variable and how the estimator blends neighbouring models.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// `airspeed_mps` (model-file-v1), or `dynamic_pressure_pa` (this build's extension).
    pub variable: String,
    /// `linear` or `nearest`.
    pub interpolation: String,
    /// Keys this version does not know.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// The scheduling variables a set may name.
pub const SCHEDULE_VARIABLES: &[&str] = &["airspeed_mps", "dynamic_pressure_pa"];
/// The interpolations a set may name.
pub const SCHEDULE_INTERPOLATIONS: &[&str] = &["linear", "nearest"];

/// A set of linear models sorted by trim airspeed (model-file-v1 `aerofit-model-set`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelSet {
    /// Always [`FORMAT_MODEL_SET`].
    pub format: String,
    /// Always 1 when written by this build.
    pub schema_version: u64,
    /// Aircraft name, the same in every model.
    pub aircraft: String,
    /// Scheduling variable and interpolation.
    pub schedule: Schedule,
    /// The models, sorted by `trim.airspeed_mps`.
    pub models: Vec<LinearModel>,
    /// Whether neighbouring envelopes may leave a gap (this build's extension; without it a
    /// set's envelopes must meet or overlap). The estimator flags airspeeds in a gap as
    /// outside the envelope.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_envelope_gaps: bool,
    /// Keys this version does not know, kept for round trips.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

fn trim_airspeed(m: &LinearModel) -> f64 {
    m.trim.get("airspeed_mps").unwrap_or(f64::NAN)
}

impl ModelSet {
    /// A set of `models` (sorted here by trim airspeed), checked as [`ModelSet::check`] does.
    ///
    /// # Errors
    /// See [`ModelSet::check`]; `names` name the models in the messages, in the given order.
    pub fn new(
        mut models: Vec<(String, LinearModel)>,
        variable: &str,
        interpolation: &str,
        allow_envelope_gaps: bool,
    ) -> Result<Self, ModelError> {
        models.sort_by(|a, b| trim_airspeed(&a.1).total_cmp(&trim_airspeed(&b.1)));
        let names: Vec<String> = models.iter().map(|(n, _)| n.clone()).collect();
        let set = Self {
            format: FORMAT_MODEL_SET.to_owned(),
            schema_version: u64::from(SCHEMA_VERSION),
            aircraft: models
                .first()
                .map(|(_, m)| m.aircraft.clone())
                .unwrap_or_default(),
            schedule: Schedule {
                variable: variable.to_owned(),
                interpolation: interpolation.to_owned(),
                extra: Map::new(),
            },
            models: models.into_iter().map(|(_, m)| m).collect(),
            allow_envelope_gaps,
            extra: Map::new(),
        };
        set.check_named(&names)?;
        Ok(set)
    }

    /// Parses and checks a model set's text; `source_name` names it in errors.
    ///
    /// # Errors
    /// The text breaks model-file-v1, or a member model does (named by its index).
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Self, ModelError> {
        let value: Value = serde_json::from_str(text).map_err(|e| parse_err(&e, source_name))?;
        check_header(&value, FORMAT_MODEL_SET, source_name)?;
        if let Some(models) = value.get("models").and_then(Value::as_array) {
            for (k, m) in models.iter().enumerate() {
                check_header(
                    m,
                    crate::FORMAT_LINEAR_MODEL,
                    &format!("{source_name} models[{k}]"),
                )?;
            }
        }
        let set: Self = serde_json::from_value(value).map_err(|e| ModelError::Parse {
            source_name: source_name.to_owned(),
            line: 0,
            column: 0,
            message: e.to_string(),
        })?;
        set.check(source_name)?;
        Ok(set)
    }

    /// Pretty JSON text of the set (checked first).
    ///
    /// # Errors
    /// The set breaks model-file-v1.
    pub fn to_json_string(&self) -> Result<String, ModelError> {
        self.check("model set to be written")?;
        Ok(serde_json::to_string_pretty(self).expect("invariant: a checked set serialises"))
    }

    /// Checks everything model-file-v1 asks of a set: at least one model, each a valid
    /// model with both axes; one aircraft; the same states and inputs in
    /// every model; trims sorted and distinct; envelopes that meet or overlap (unless gaps
    /// are allowed); a known schedule.
    ///
    /// # Errors
    /// [`ModelError::Set`] naming the models involved.
    pub fn check(&self, source_name: &str) -> Result<(), ModelError> {
        let names: Vec<String> = (0..self.models.len())
            .map(|k| format!("{source_name} models[{k}]"))
            .collect();
        self.check_named(&names)
    }

    fn check_named(&self, names: &[String]) -> Result<(), ModelError> {
        let set_name = names.first().map_or("model set", String::as_str);
        let fail = |message: String| {
            Err(ModelError::Set {
                source_name: set_name.to_owned(),
                message,
            })
        };
        if self.models.is_empty() {
            return fail("a model set holds at least one model".to_owned());
        }
        if !SCHEDULE_VARIABLES.contains(&self.schedule.variable.as_str()) {
            return fail(format!(
                "schedule variable `{}`: expected one of {SCHEDULE_VARIABLES:?}",
                self.schedule.variable
            ));
        }
        if !SCHEDULE_INTERPOLATIONS.contains(&self.schedule.interpolation.as_str()) {
            return fail(format!(
                "schedule interpolation `{}`: expected one of {SCHEDULE_INTERPOLATIONS:?}",
                self.schedule.interpolation
            ));
        }
        for (m, name) in self.models.iter().zip(names) {
            m.check(name)?;
            for axis in [Axis::Longitudinal, Axis::Lateral] {
                m.require_axis(axis, name)?;
            }
        }
        let first = &self.models[0];
        for (m, name) in self.models.iter().zip(names).skip(1) {
            if m.aircraft != first.aircraft {
                return fail(format!(
                    "{name} is of aircraft `{}`, {} of `{}`: a set holds one aircraft",
                    m.aircraft, names[0], first.aircraft
                ));
            }
            for axis in [Axis::Longitudinal, Axis::Lateral] {
                let (a, b) = (m.axis(axis), first.axis(axis));
                if let (Some(a), Some(b)) = (a, b)
                    && (a.states != b.states || a.inputs != b.inputs)
                {
                    return fail(format!(
                        "{name} {} has states {:?} and inputs {:?}, {} has {:?} and {:?}",
                        axis.key(),
                        a.states,
                        a.inputs,
                        names[0],
                        b.states,
                        b.inputs
                    ));
                }
            }
        }
        if self.aircraft != first.aircraft {
            return fail(format!(
                "the set names aircraft `{}` but its models are of `{}`",
                self.aircraft, first.aircraft
            ));
        }
        for (k, pair) in self.models.windows(2).enumerate() {
            let (lo, hi) = (trim_airspeed(&pair[0]), trim_airspeed(&pair[1]));
            if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
                return fail(format!(
                    "{} and {} trim at {lo} and {hi} m/s: trims must be distinct and sorted by airspeed",
                    names[k],
                    names[k + 1]
                ));
            }
            // A model without an envelope (written by hand) cannot be checked for a gap: the
            // estimator flags nothing outside an unknown envelope.
            let (Some([_, top]), Some([bottom, _])) = (
                pair[0].envelope_airspeed_mps(),
                pair[1].envelope_airspeed_mps(),
            ) else {
                continue;
            };
            if bottom > top && !self.allow_envelope_gaps {
                return fail(format!(
                    "{}'s envelope ends at {top:.2} m/s and {}'s starts at {bottom:.2} m/s: the envelopes must meet or overlap (identify a trim in between, fly wider around these, or allow the gap)",
                    names[k],
                    names[k + 1]
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(aircraft: &str, v: f64, envelope: [f64; 2]) -> LinearModel {
        let text = format!(
            r#"{{
  "format": "aerofit-linear-model", "schema_version": 1, "aircraft": "{aircraft}",
  "trim": {{"airspeed_mps": {v}, "u_mps": {v}, "w_mps": 1.0, "theta_rad": 0.05,
           "elevator_rad": -0.05, "rpm": 3000.0, "v_mps": 0.0, "phi_rad": 0.0,
           "aileron_rad": 0.0, "rudder_rad": 0.0}},
  "longitudinal": {{
    "states": ["u_mps", "w_mps", "q_radps", "theta_rad"], "inputs": ["elevator_rad", "rpm"],
    "a": [[-0.1,0.1,-1.0,-9.8],[-0.6,-4.0,19.0,-0.5],[0.0,-2.0,-3.5,0.0],[0.0,0.0,1.0,0.0]],
    "b": [[0.0,0.002],[-1.0,0.0],[-37.0,0.0],[0.0,0.0]], "bias": [0.0,0.0,0.0,0.0]
  }},
  "lateral": {{
    "states": ["v_mps", "p_radps", "r_radps", "phi_rad"], "inputs": ["aileron_rad", "rudder_rad"],
    "a": [[-0.6,1.9,-18.6,9.8],[-1.2,-7.7,0.3,0.0],[0.4,-0.4,-1.7,0.0],[0.0,1.0,0.08,0.0]],
    "b": [[1.6,2.2],[66.0,-2.9],[-0.3,-12.5],[0.0,0.0]], "bias": [0.0,0.0,0.0,0.0]
  }},
  "envelope": {{"airspeed_mps": [{}, {}]}}
}}"#,
            envelope[0], envelope[1]
        );
        LinearModel::from_json_str(&text, "test").expect("valid model")
    }

    fn named(models: Vec<LinearModel>) -> Vec<(String, LinearModel)> {
        models
            .into_iter()
            .enumerate()
            .map(|(k, m)| (format!("m{k}.json"), m))
            .collect()
    }

    #[test]
    fn a_set_sorts_its_models_and_round_trips() {
        let set = ModelSet::new(
            named(vec![
                model("us", 19.0, [17.0, 21.0]),
                model("us", 13.0, [11.0, 15.0]),
                model("us", 16.0, [14.5, 17.5]),
            ]),
            "airspeed_mps",
            "linear",
            false,
        )
        .expect("a consistent set");
        let trims: Vec<f64> = set.models.iter().map(trim_airspeed).collect();
        assert_eq!(trims, [13.0, 16.0, 19.0]);
        let text = set.to_json_string().expect("writes");
        assert_eq!(
            ModelSet::from_json_str(&text, "set.json").expect("reads"),
            set
        );
    }

    fn refused(models: Vec<LinearModel>) -> String {
        ModelSet::new(named(models), "airspeed_mps", "linear", false)
            .expect_err("refused")
            .to_string()
    }

    #[test]
    fn inconsistent_sets_are_refused_naming_the_models() {
        let e = refused(vec![
            model("us", 13.0, [11.0, 15.0]),
            model("c172", 16.0, [14.0, 18.0]),
        ]);
        assert!(
            e.contains("m1.json") && e.contains("c172") && e.contains("one aircraft"),
            "{e}"
        );
        let e = refused(vec![
            model("us", 16.0, [14.0, 18.0]),
            model("us", 16.0, [14.0, 18.0]),
        ]);
        assert!(e.contains("distinct"), "{e}");
        let e = refused(vec![
            model("us", 13.0, [12.0, 14.0]),
            model("us", 19.0, [17.0, 21.0]),
        ]);
        assert!(e.contains("meet or overlap") && e.contains("14.00"), "{e}");
        let mut other_inputs = model("us", 16.0, [14.0, 18.0]);
        other_inputs.longitudinal.as_mut().expect("lon").inputs[1] = "thrust_n".to_owned();
        let e = refused(vec![model("us", 13.0, [11.0, 15.0]), other_inputs]);
        assert!(e.contains("thrust_n"), "{e}");
        let e = ModelSet::new(vec![], "airspeed_mps", "linear", false)
            .expect_err("empty")
            .to_string();
        assert!(e.contains("at least one"), "{e}");
        let e = ModelSet::new(
            named(vec![model("us", 13.0, [11.0, 15.0])]),
            "mach",
            "linear",
            false,
        )
        .expect_err("bad variable")
        .to_string();
        assert!(e.contains("mach"), "{e}");
    }

    #[test]
    fn a_member_of_a_newer_schema_is_refused_by_both_versions() {
        let set = ModelSet::new(
            named(vec![model("us", 13.0, [11.0, 15.0])]),
            "airspeed_mps",
            "nearest",
            false,
        )
        .expect("valid");
        let mut value: Value =
            serde_json::from_str(&set.to_json_string().expect("writes")).expect("json");
        value["models"][0]["schema_version"] = Value::from(2);
        let e = ModelSet::from_json_str(&value.to_string(), "set.json")
            .expect_err("newer member")
            .to_string();
        assert!(
            e.contains("models[0]") && e.contains('2') && e.contains('1'),
            "{e}"
        );
    }
}
