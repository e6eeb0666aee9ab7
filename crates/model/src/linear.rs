//! One linear model about one trim: `aerofit-linear-model`, schema version 1.

use crate::{ModelError, Trim};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The `format` value of a linear model file.
pub const FORMAT_LINEAR_MODEL: &str = "aerofit-linear-model";

/// The schema version this build writes and reads.
pub const SCHEMA_VERSION: u32 = 1;

/// The propulsion inputs of the longitudinal axis, in the order flight-log-v1 takes the
/// first one a log has: propeller rpm, thrust, a jet's fan speed N1, the throttle command.
/// Each enters the X row only (it acts through the CG).
pub const PROPULSION_INPUTS: [&str; 4] = ["rpm", "thrust_n", "engine_n1_pct", "throttle"];

/// The two decoupled axes of model-file-v1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// States `u w q theta`, inputs elevator and rpm (or thrust).
    Longitudinal,
    /// States `v p r phi`, inputs aileron and rudder.
    Lateral,
}

impl Axis {
    /// The key of the axis in the model file.
    pub fn key(self) -> &'static str {
        match self {
            Axis::Longitudinal => "longitudinal",
            Axis::Lateral => "lateral",
        }
    }

    /// The state names model-file-v1 fixes for the axis, in order.
    pub fn states(self) -> [&'static str; 4] {
        match self {
            Axis::Longitudinal => ["u_mps", "w_mps", "q_radps", "theta_rad"],
            Axis::Lateral => ["v_mps", "p_radps", "r_radps", "phi_rad"],
        }
    }

    /// Every input name the axis may have (model-file-v1), required ones first.
    pub fn input_names(self) -> Vec<&'static str> {
        let (required, optional) = self.allowed_inputs();
        required.iter().chain(optional).copied().collect()
    }

    /// The inputs the axis may have: every one of `required`, and any of `optional`.
    fn allowed_inputs(self) -> (&'static [&'static str], &'static [&'static str]) {
        match self {
            Axis::Longitudinal => (&["elevator_rad"], &PROPULSION_INPUTS),
            Axis::Lateral => (&["aileron_rad", "rudder_rad"], &[]),
        }
    }
}

/// `x_dot = A x + B u + bias` for one axis, in perturbations from the trim.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisModel {
    /// State names, in order (model-file-v1 fixes them per axis).
    pub states: Vec<String>,
    /// Input names (flight-log-v1 columns), in order.
    pub inputs: Vec<String>,
    /// State matrix A, row-major rows [1/s, mixed units].
    pub a: Vec<Vec<f64>>,
    /// Input matrix B, row-major rows.
    pub b: Vec<Vec<f64>>,
    /// Constant bias of x_dot (state units per second); zeros where the file has none (a
    /// model written by hand from wind-tunnel or textbook derivatives).
    #[serde(default)]
    pub bias: Vec<f64>,
    /// Cramer-Rao standard errors of `a` (0 for fixed entries).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_std: Option<Vec<Vec<f64>>>,
    /// Cramer-Rao standard errors of `b`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_std: Option<Vec<Vec<f64>>>,
    /// Cramer-Rao standard errors of `bias`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_std: Option<Vec<f64>>,
    /// Pure time delay of each input [s], one per input (model-file-v1 `input_delay_s`):
    /// `u(t - delay)` drives the model. Absent means zero delays.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_delay_s: Option<Vec<f64>>,
    /// Standard errors of `input_delay_s` [s] (extension; 0 for a delay held fixed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_delay_std_s: Option<Vec<f64>>,
    /// Keys this version does not know, kept for round trips.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl AxisModel {
    /// A as a matrix.
    pub fn a_matrix(&self) -> DMatrix<f64> {
        rows_to_matrix(&self.a, self.states.len())
    }

    /// B as a matrix.
    pub fn b_matrix(&self) -> DMatrix<f64> {
        rows_to_matrix(&self.b, self.inputs.len())
    }

    /// The bias as a vector.
    pub fn bias_vector(&self) -> DVector<f64> {
        DVector::from_column_slice(&self.bias)
    }

    /// Each input's delay [s], in `inputs` order (zeros where the file gives none).
    pub fn input_delays_s(&self) -> Vec<f64> {
        self.input_delay_s
            .clone()
            .unwrap_or_else(|| vec![0.0; self.inputs.len()])
    }

    /// An axis model from matrices (no standard errors).
    pub fn from_matrices(
        states: &[&str],
        inputs: &[&str],
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        bias: &DVector<f64>,
    ) -> Self {
        Self {
            states: states.iter().map(|s| (*s).to_owned()).collect(),
            inputs: inputs.iter().map(|s| (*s).to_owned()).collect(),
            a: matrix_to_rows(a),
            b: matrix_to_rows(b),
            bias: bias.iter().copied().collect(),
            a_std: None,
            b_std: None,
            bias_std: None,
            input_delay_s: None,
            input_delay_std_s: None,
            extra: Map::new(),
        }
    }

    fn check(&self, axis: Axis, source_name: &str) -> Result<(), ModelError> {
        let key = axis.key();
        let names_err = |what: &'static str, message: String| ModelError::Names {
            source_name: source_name.to_owned(),
            axis: key,
            what,
            message,
        };
        let expected_states = axis.states();
        if self.states.iter().map(String::as_str).ne(expected_states) {
            return Err(names_err(
                "states",
                format!("must be {expected_states:?}, found {:?}", self.states),
            ));
        }
        let (required, optional) = axis.allowed_inputs();
        for name in required {
            if !self.inputs.iter().any(|i| i == name) {
                return Err(names_err("inputs", format!("`{name}` is missing")));
            }
        }
        for (k, name) in self.inputs.iter().enumerate() {
            if !required.contains(&name.as_str()) && !optional.contains(&name.as_str()) {
                return Err(names_err(
                    "inputs",
                    format!("`{name}` is not an input of this axis"),
                ));
            }
            if self.inputs[..k].contains(name) {
                return Err(names_err("inputs", format!("`{name}` is listed twice")));
            }
        }
        let (n, m) = (self.states.len(), self.inputs.len());
        check_rows(&self.a, n, n, key, "a", source_name)?;
        check_rows(&self.b, n, m, key, "b", source_name)?;
        check_vec(&self.bias, n, key, "bias", source_name)?;
        if let Some(a_std) = &self.a_std {
            check_rows(a_std, n, n, key, "a_std", source_name)?;
        }
        if let Some(b_std) = &self.b_std {
            check_rows(b_std, n, m, key, "b_std", source_name)?;
        }
        if let Some(bias_std) = &self.bias_std {
            check_vec(bias_std, n, key, "bias_std", source_name)?;
        }
        if let Some(delays) = &self.input_delay_s {
            check_vec(delays, m, key, "input_delay_s", source_name)?;
            if let Some(k) = delays
                .iter()
                .position(|d| !(0.0..=MAX_INPUT_DELAY_S).contains(d))
            {
                return Err(ModelError::Delay {
                    source_name: source_name.to_owned(),
                    axis: key,
                    input: self.inputs[k].clone(),
                    delay_s: delays[k],
                });
            }
        }
        if let Some(std) = &self.input_delay_std_s {
            check_vec(std, m, key, "input_delay_std_s", source_name)?;
        }
        Ok(())
    }
}

/// Longest input delay a model may carry [s]: real chains lag 10-100 ms (surface sensors,
/// AHRS filters, pneumatic lines); a second is a misplaced time base, not a delay.
pub const MAX_INPUT_DELAY_S: f64 = 1.0;

fn rows_to_matrix(rows: &[Vec<f64>], ncols: usize) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j])
}

fn matrix_to_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn check_rows(
    rows: &[Vec<f64>],
    nrows: usize,
    ncols: usize,
    axis: &'static str,
    field: &'static str,
    source_name: &str,
) -> Result<(), ModelError> {
    let shape_ok = rows.len() == nrows && rows.iter().all(|r| r.len() == ncols);
    if !shape_ok {
        let found = match rows.iter().map(Vec::len).collect::<Vec<_>>().as_slice() {
            [] => "empty".to_owned(),
            lens if lens.iter().all(|&l| l == lens[0]) => format!("{}x{}", rows.len(), lens[0]),
            lens => format!("{} rows of lengths {lens:?}", rows.len()),
        };
        return Err(ModelError::Shape {
            source_name: source_name.to_owned(),
            axis,
            field,
            expected: format!("{nrows}x{ncols}"),
            found,
        });
    }
    for (i, row) in rows.iter().enumerate() {
        for (j, &value) in row.iter().enumerate() {
            if !value.is_finite() {
                return Err(ModelError::NonFinite {
                    source_name: source_name.to_owned(),
                    location: format!("{axis}.{field}[{i}][{j}]"),
                    value,
                });
            }
        }
    }
    Ok(())
}

fn check_vec(
    values: &[f64],
    n: usize,
    axis: &'static str,
    field: &'static str,
    source_name: &str,
) -> Result<(), ModelError> {
    if values.len() != n {
        return Err(ModelError::Shape {
            source_name: source_name.to_owned(),
            axis,
            field,
            expected: format!("{n}"),
            found: format!("{}", values.len()),
        });
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(ModelError::NonFinite {
            source_name: source_name.to_owned(),
            location: format!("{axis}.{field}[{i}]"),
            value: values[i],
        }),
        None => Ok(()),
    }
}

/// How the model's gravity and kinematic terms are meant to be completed when it is used
/// (a compatible extension of model-file-v1: the key `kinematics`, absent meaning `linear`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kinematics {
    /// A and B hold the linearised gravity and kinematics at the trim (thesis App. C, the
    /// thesis's models as they stand); the estimator adds the full gravity and Euler
    /// kinematics (thesis (3.43), (3.16)) and nothing more.
    Linear,
    /// A and B were identified with the gravity, Euler-kinematic and rate-velocity terms
    /// beyond the linear ones as a known forcing; the estimator adds all of them.
    Nonlinear,
}

impl std::fmt::Display for Kinematics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Nonlinear => "nonlinear",
            Self::Linear => "linear",
        })
    }
}

/// The airspeed range the model was identified over.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// [low, high] true airspeed [m/s].
    pub airspeed_mps: [f64; 2],
    /// Keys this version does not know.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// Where a model came from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Tool and version, e.g. `aerofit 0.1.0`.
    #[serde(default)]
    pub tool: String,
    /// Input flights.
    #[serde(default)]
    pub flights: Vec<String>,
    /// Creation time, ISO 8601 UTC.
    #[serde(default)]
    pub created_utc: String,
    /// Settings, hashes and anything else the writer added.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// A linear model about one trim (model-file-v1 `aerofit-linear-model`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearModel {
    /// Always [`FORMAT_LINEAR_MODEL`].
    pub format: String,
    /// Always [`SCHEMA_VERSION`] when written by this build.
    pub schema_version: u64,
    /// Aircraft name, e.g. `ultrastick120`.
    pub aircraft: String,
    /// Trim values of every state and input used.
    pub trim: Trim,
    /// Longitudinal axis, if identified.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub longitudinal: Option<AxisModel>,
    /// Lateral-directional axis, if identified.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateral: Option<AxisModel>,
    /// Airspeed envelope seen in the identification data; `None` where the file has none
    /// (a model written by hand): nothing is then flagged as outside it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub envelope: Option<Envelope>,
    /// How the kinematics complete the model (absent: [`Kinematics::Linear`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kinematics: Option<Kinematics>,
    /// Fit metrics on the identification data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<Value>,
    /// Tool, inputs, settings.
    #[serde(default)]
    pub provenance: Provenance,
    /// Keys this version does not know, kept for round trips.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl LinearModel {
    /// A model with no axes yet.
    pub fn new(aircraft: &str, trim: Trim, envelope_airspeed_mps: [f64; 2]) -> Self {
        Self {
            format: FORMAT_LINEAR_MODEL.to_owned(),
            schema_version: u64::from(SCHEMA_VERSION),
            aircraft: aircraft.to_owned(),
            trim,
            longitudinal: None,
            lateral: None,
            envelope: Some(Envelope {
                airspeed_mps: envelope_airspeed_mps,
                extra: Map::new(),
            }),
            kinematics: None,
            fit: None,
            provenance: Provenance::default(),
            extra: Map::new(),
        }
    }

    /// How the kinematics complete this model ([`Kinematics::Linear`] when the file does not
    /// say).
    pub fn kinematics(&self) -> Kinematics {
        self.kinematics.unwrap_or(Kinematics::Linear)
    }

    /// The largest per-sample noise the identifier measured on `input` of `axis` over its
    /// flights (`fit.<axis>.inputs[].noise`, in the input's unit), if the file records it.
    pub fn identified_input_noise(&self, axis: Axis, input: &str) -> Option<f64> {
        self.fit
            .as_ref()?
            .get(axis.key())?
            .get("inputs")?
            .as_array()?
            .iter()
            .filter(|entry| entry.get("input").and_then(Value::as_str) == Some(input))
            .filter_map(|entry| entry.get("noise").and_then(Value::as_f64))
            .filter(|noise| noise.is_finite() && *noise >= 0.0)
            .reduce(f64::max)
    }

    /// How far the maneuvers `axis` was identified on took `name`, one of its states or
    /// inputs, from the trim, in its unit (`fit.<axis>.excursions` for a state,
    /// `fit.<axis>.input_excursions` for an input), if the file records it.
    pub fn fitted_excursion(&self, axis: Axis, name: &str) -> Option<f64> {
        let fit = self.fit.as_ref()?.get(axis.key())?;
        ["excursions", "input_excursions"]
            .iter()
            .find_map(|key| fit.get(key)?.get(name)?.as_f64())
            .filter(|x| x.is_finite() && *x >= 0.0)
    }

    /// Parses and checks a model file's text; `source_name` names it in errors.
    ///
    /// # Errors
    /// Every way the text can differ from model-file-v1: see [`ModelError`].
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Self, ModelError> {
        let value: Value = serde_json::from_str(text).map_err(|e| parse_err(&e, source_name))?;
        check_header(&value, FORMAT_LINEAR_MODEL, source_name)?;
        let has_bias = |axis: Axis| value.get(axis.key()).and_then(|a| a.get("bias")).is_some();
        let biases_given = [has_bias(Axis::Longitudinal), has_bias(Axis::Lateral)];
        let mut model: Self = serde_json::from_value(value).map_err(|e| ModelError::Parse {
            source_name: source_name.to_owned(),
            line: 0,
            column: 0,
            message: e.to_string(),
        })?;
        model.fill_absent_biases(biases_given);
        model.check(source_name)?;
        Ok(model)
    }

    /// Pretty JSON text of the model (checked first).
    ///
    /// # Errors
    /// The model breaks model-file-v1 (for example a NaN entry), so writing it would make a file
    /// no reader accepts.
    pub fn to_json_string(&self) -> Result<String, ModelError> {
        self.check("model to be written")?;
        Ok(serde_json::to_string_pretty(self).expect("invariant: a checked model serialises"))
    }

    /// An axis given without `bias` (`given` false, per axis, longitudinal first) gets a zero
    /// bias of its state count: model-file-v1 makes `bias` optional. A `bias` given empty stays
    /// empty and is refused by the shape check.
    fn fill_absent_biases(&mut self, given: [bool; 2]) {
        for (axis, given) in [&mut self.longitudinal, &mut self.lateral]
            .into_iter()
            .zip(given)
        {
            if let Some(axis) = axis
                && !given
            {
                axis.bias = vec![0.0; axis.states.len()];
            }
        }
    }

    /// The airspeed envelope `[low, high]` \[m/s\], or `None` when the model has none.
    pub fn envelope_airspeed_mps(&self) -> Option<[f64; 2]> {
        self.envelope.as_ref().map(|e| e.airspeed_mps)
    }

    /// `envelope 17.50 to 21.00 m/s`, or `envelope unknown` for a model without one: the
    /// phrase reports and messages use.
    pub fn envelope_phrase(&self) -> String {
        match self.envelope_airspeed_mps() {
            Some([low, high]) => format!("envelope {low:.2} to {high:.2} m/s"),
            None => "envelope unknown (the model file has none)".to_owned(),
        }
    }

    /// `input delays: elevator_rad 30.1 ms`, naming each input with a non-zero delay, or
    /// `None` when the model has none.
    pub fn delay_phrase(&self) -> Option<String> {
        let delays: Vec<String> = [self.longitudinal.as_ref(), self.lateral.as_ref()]
            .into_iter()
            .flatten()
            .flat_map(|axis| axis.inputs.iter().zip(axis.input_delays_s()))
            .filter(|(_, d)| *d > 0.0)
            .map(|(name, d)| format!("{name} {:.1} ms", 1e3 * d))
            .collect();
        (!delays.is_empty()).then(|| format!("input delays: {}", delays.join(", ")))
    }

    /// The axis model, if present.
    pub fn axis(&self, axis: Axis) -> Option<&AxisModel> {
        match axis {
            Axis::Longitudinal => self.longitudinal.as_ref(),
            Axis::Lateral => self.lateral.as_ref(),
        }
    }

    /// The axis model, or an error naming the file and the axis.
    ///
    /// # Errors
    /// [`ModelError::AxisAbsent`].
    pub fn require_axis(&self, axis: Axis, source_name: &str) -> Result<&AxisModel, ModelError> {
        self.axis(axis).ok_or_else(|| ModelError::AxisAbsent {
            source_name: source_name.to_owned(),
            axis: axis.key(),
        })
    }

    /// Checks everything model-file-v1 asks of a model.
    ///
    /// # Errors
    /// The first problem found, see [`ModelError`].
    pub fn check(&self, source_name: &str) -> Result<(), ModelError> {
        if self.longitudinal.is_none() && self.lateral.is_none() {
            return Err(ModelError::NoAxis {
                source_name: source_name.to_owned(),
            });
        }
        for (name, value) in self.trim.iter() {
            if !value.is_finite() {
                return Err(ModelError::NonFinite {
                    source_name: source_name.to_owned(),
                    location: format!("trim.{name}"),
                    value,
                });
            }
        }
        let mut missing = Vec::new();
        if self.trim.get("airspeed_mps").is_none() {
            missing.push("airspeed_mps".to_owned());
        }
        for axis in [Axis::Longitudinal, Axis::Lateral] {
            if let Some(m) = self.axis(axis) {
                m.check(axis, source_name)?;
                for name in m.states.iter().chain(&m.inputs) {
                    // Body rates trim at zero by definition of a steady trim; a file may omit them.
                    let rate = matches!(name.as_str(), "p_radps" | "q_radps" | "r_radps");
                    if !rate && self.trim.get(name).is_none() {
                        missing.push(name.clone());
                    }
                }
            }
        }
        if !missing.is_empty() {
            return Err(ModelError::MissingTrim {
                source_name: source_name.to_owned(),
                names: missing,
            });
        }
        if let Some([low, high]) = self.envelope_airspeed_mps()
            && !(low.is_finite() && high.is_finite() && low > 0.0 && low <= high)
        {
            return Err(ModelError::Envelope {
                source_name: source_name.to_owned(),
                found: [low, high],
            });
        }
        Ok(())
    }

    /// Trim value of a state or input; body rates default to zero.
    pub fn trim_value(&self, name: &str) -> Option<f64> {
        self.trim.get(name).or(match name {
            "p_radps" | "q_radps" | "r_radps" => Some(0.0),
            _ => None,
        })
    }
}

pub(crate) fn parse_err(e: &serde_json::Error, source_name: &str) -> ModelError {
    ModelError::Parse {
        source_name: source_name.to_owned(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    }
}

/// Checks `format` and `schema_version` before anything else, so that a newer file is refused
/// by naming both versions rather than by whatever field it changed.
pub(crate) fn check_header(
    value: &Value,
    expected: &'static str,
    source_name: &str,
) -> Result<(), ModelError> {
    let format = value.get("format").and_then(Value::as_str).unwrap_or("");
    if format != expected {
        return Err(ModelError::WrongFormat {
            source_name: source_name.to_owned(),
            found: format.to_owned(),
            expected,
        });
    }
    let version = value.get("schema_version").and_then(Value::as_u64);
    if version != Some(u64::from(SCHEMA_VERSION)) {
        return Err(ModelError::UnsupportedSchema {
            source_name: source_name.to_owned(),
            found: version.unwrap_or(0),
            supported: SCHEMA_VERSION,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> LinearModel {
        let mut trim = Trim::new();
        for (k, v) in [
            ("airspeed_mps", 19.2),
            ("u_mps", 19.14),
            ("w_mps", 1.49),
            ("theta_rad", 0.095),
            ("elevator_rad", -0.076),
            ("rpm", 1974.0),
        ] {
            trim.set(k, v);
        }
        let mut model = LinearModel::new("ultrastick120", trim, [17.5, 21.0]);
        model.longitudinal = Some(AxisModel::from_matrices(
            &Axis::Longitudinal.states(),
            &["elevator_rad", "rpm"],
            &DMatrix::from_fn(4, 4, |i, j| (i * 4 + j) as f64 * 0.1),
            &DMatrix::from_fn(4, 2, |i, j| (i + j) as f64),
            &DVector::zeros(4),
        ));
        model
    }

    #[test]
    fn json_round_trip_is_identical() {
        let model = example();
        let text = model.to_json_string().expect("valid");
        let back = LinearModel::from_json_str(&text, "t").expect("parses");
        assert_eq!(back, model);
        assert_eq!(back.to_json_string().expect("valid"), text);
    }

    #[test]
    fn newer_schema_is_refused_naming_both_versions() {
        let text = example()
            .to_json_string()
            .expect("valid")
            .replace("\"schema_version\": 1", "\"schema_version\": 2");
        let err = LinearModel::from_json_str(&text, "m.json").expect_err("refused");
        let msg = err.to_string();
        assert!(
            msg.contains("schema_version 2") && msg.contains("schema_version 1"),
            "{msg}"
        );
    }

    #[test]
    fn wrong_shape_names_axis_and_field() {
        let mut model = example();
        model.longitudinal.as_mut().expect("lon").b[2].pop();
        let err = model.check("m.json").expect_err("refused");
        assert!(matches!(err, ModelError::Shape { field: "b", .. }), "{err}");
    }

    #[test]
    fn nan_entry_is_refused_with_location() {
        let mut model = example();
        model.longitudinal.as_mut().expect("lon").a[1][3] = f64::NAN;
        let err = model.to_json_string().expect_err("refused");
        assert!(err.to_string().contains("longitudinal.a[1][3]"), "{err}");
    }

    #[test]
    fn missing_trim_values_are_all_named() {
        let mut model = example();
        model.trim = Trim::new();
        model.trim.set("airspeed_mps", 19.0);
        let err = model.check("m.json").expect_err("refused");
        match err {
            ModelError::MissingTrim { names, .. } => {
                assert_eq!(
                    names,
                    ["u_mps", "w_mps", "theta_rad", "elevator_rad", "rpm"]
                );
            }
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn truncated_file_reports_position() {
        let text = example().to_json_string().expect("valid");
        let err =
            LinearModel::from_json_str(&text[..text.len() / 2], "m.json").expect_err("refused");
        assert!(
            matches!(err, ModelError::Parse { line, .. } if line > 0),
            "{err}"
        );
    }

    /// A model written by hand from textbook derivatives: only the keys model-file-v1 requires.
    const HAND_WRITTEN: &str = r#"{
  "format": "aerofit-linear-model", "schema_version": 1, "aircraft": "textbook",
  "trim": {"airspeed_mps": 20.0, "v_mps": 0.0, "phi_rad": 0.0,
           "aileron_rad": 0.0, "rudder_rad": 0.0},
  "lateral": {
    "states": ["v_mps", "p_radps", "r_radps", "phi_rad"], "inputs": ["aileron_rad", "rudder_rad"],
    "a": [[-0.6,1.9,-18.6,9.8],[-1.2,-7.7,0.3,0.0],[0.4,-0.4,-1.7,0.0],[0.0,1.0,0.08,0.0]],
    "b": [[1.6,2.2],[66.0,-2.9],[-0.3,-12.5],[0.0,0.0]]
  }
}"#;

    #[test]
    fn a_model_with_only_the_required_keys_loads_with_zero_bias_and_no_envelope() {
        let model = LinearModel::from_json_str(HAND_WRITTEN, "hand.json").expect("loads");
        let lat = model.lateral.as_ref().expect("lateral");
        assert_eq!(lat.bias_vector(), DVector::zeros(4));
        assert!(lat.a_std.is_none() && model.fit.is_none());
        assert_eq!(model.envelope_airspeed_mps(), None);
        assert!(model.envelope_phrase().contains("unknown"));
        // Written back, it stays without an envelope and reads the same.
        let text = model.to_json_string().expect("valid");
        assert!(!text.contains("envelope"), "{text}");
        assert_eq!(
            LinearModel::from_json_str(&text, "t").expect("parses"),
            model
        );
    }

    #[test]
    fn a_bias_given_empty_is_refused_not_taken_as_absent() {
        let text = HAND_WRITTEN.replace("[0.0,0.0]]\n  }", "[0.0,0.0]], \"bias\": []\n  }");
        assert_ne!(text, HAND_WRITTEN, "the edit applies");
        let err = LinearModel::from_json_str(&text, "m.json").expect_err("refused");
        assert!(
            matches!(err, ModelError::Shape { field: "bias", .. }),
            "{err}"
        );
    }

    #[test]
    fn input_delays_load_one_per_input_and_negative_or_long_ones_are_refused() {
        let with = |delays: &str| {
            HAND_WRITTEN.replace(
                "[0.0,0.0]]\n  }",
                &format!("[0.0,0.0]], \"input_delay_s\": {delays}\n  }}"),
            )
        };
        let model = LinearModel::from_json_str(&with("[0.0, 0.05]"), "m.json").expect("loads");
        let lat = model.lateral.as_ref().expect("lateral");
        assert_eq!(lat.input_delays_s(), vec![0.0, 0.05]);
        let text = model.to_json_string().expect("valid");
        assert_eq!(
            LinearModel::from_json_str(&text, "t").expect("reads"),
            model
        );
        let without = LinearModel::from_json_str(HAND_WRITTEN, "m.json").expect("loads");
        assert_eq!(
            without.lateral.expect("lateral").input_delays_s(),
            vec![0.0, 0.0]
        );
        for bad in ["[0.0, -0.01]", "[0.0, 2.0]"] {
            let msg = LinearModel::from_json_str(&with(bad), "m.json")
                .expect_err("refused")
                .to_string();
            assert!(
                msg.contains("input_delay_s") && msg.contains("rudder_rad"),
                "{msg}"
            );
        }
        assert!(LinearModel::from_json_str(&with("[0.0]"), "m.json").is_err());
    }
}
