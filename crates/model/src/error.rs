//! Errors of reading and checking model files.

/// Everything that can be wrong with a model file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The text is not JSON of the expected shape.
    #[error("{source_name}: not a valid model file (line {line}, column {column}): {message}")]
    Parse {
        /// File or other source the text came from.
        source_name: String,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the JSON parser said.
        message: String,
    },
    /// The `format` key names another kind of file.
    #[error("{source_name}: format is `{found}`, expected `{expected}`")]
    WrongFormat {
        /// File the text came from.
        source_name: String,
        /// The `format` value found.
        found: String,
        /// The format that was expected.
        expected: &'static str,
    },
    /// The `schema_version` is one this build does not read.
    #[error(
        "{source_name}: schema_version {found} is not supported by this aerofit (it reads schema_version {supported}); upgrade aerofit to read this file"
    )]
    UnsupportedSchema {
        /// File the text came from.
        source_name: String,
        /// Version in the file.
        found: u64,
        /// Version this build reads.
        supported: u32,
    },
    /// A matrix or vector has the wrong shape for its states and inputs.
    #[error("{source_name}: {axis} `{field}` should be {expected} but is {found}")]
    Shape {
        /// File the text came from.
        source_name: String,
        /// `longitudinal` or `lateral`.
        axis: &'static str,
        /// Field name (`a`, `b_std`, ...).
        field: &'static str,
        /// Expected shape, e.g. `4x4`.
        expected: String,
        /// Shape found.
        found: String,
    },
    /// A NaN or infinite number.
    #[error("{source_name}: {location} is not a finite number ({value})")]
    NonFinite {
        /// File the text came from.
        source_name: String,
        /// Where, e.g. `lateral.a[1][2]` or `trim.rpm`.
        location: String,
        /// The value.
        value: f64,
    },
    /// States or inputs are not the ones model-file-v1 allows for the axis.
    #[error("{source_name}: {axis} {what}: {message}")]
    Names {
        /// File the text came from.
        source_name: String,
        /// `longitudinal` or `lateral`.
        axis: &'static str,
        /// `states` or `inputs`.
        what: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The trim lacks a value for a state or input the model uses.
    #[error("{source_name}: trim has no value for {names:?}")]
    MissingTrim {
        /// File the text came from.
        source_name: String,
        /// All missing names.
        names: Vec<String>,
    },
    /// Neither axis is present.
    #[error("{source_name}: the model has neither a longitudinal nor a lateral axis")]
    NoAxis {
        /// File the text came from.
        source_name: String,
    },
    /// The airspeed envelope is not an increasing pair of positive speeds.
    #[error(
        "{source_name}: envelope.airspeed_mps {found:?} must be [low, high] with 0 < low <= high"
    )]
    Envelope {
        /// File the text came from.
        source_name: String,
        /// The values found.
        found: [f64; 2],
    },
    /// The model needs an axis that the file does not have.
    #[error("{source_name}: the model has no {axis} axis, which this command needs")]
    AxisAbsent {
        /// File the text came from.
        source_name: String,
        /// `longitudinal` or `lateral`.
        axis: &'static str,
    },
    /// An input delay is negative or longer than [`crate::MAX_INPUT_DELAY_S`].
    #[error(
        "{source_name}: {axis}.input_delay_s: {delay_s} s on `{input}` must lie in [0, {max}] s",
        max = crate::linear::MAX_INPUT_DELAY_S
    )]
    Delay {
        /// File the text came from.
        source_name: String,
        /// `longitudinal` or `lateral`.
        axis: &'static str,
        /// The input.
        input: String,
        /// The delay found [s].
        delay_s: f64,
    },
    /// A model set breaks the rules of model-file-v1.
    #[error("{source_name}: {message}")]
    Set {
        /// The set (or its first model) in the message.
        source_name: String,
        /// What is wrong, naming the models.
        message: String,
    },
}
