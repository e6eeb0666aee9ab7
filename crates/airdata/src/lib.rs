//! Synthetic air data estimation (thesis Ch. 4): V, alpha, beta and wind without a pitot tube.
//!
//! The cascade of thesis Fig. 4.2. Filter 1, [`Ins`], mechanises the IMU in a local NED frame
//! and corrects it with GPS position and velocity. Filter 2, [`AirDataFilter`], propagates the
//! identified linear model ([`ModelDynamics`]) with the measured surfaces and rpm and takes
//! Filter 1's velocity and attitude, with their covariance as R, as its measurement.
//! [`run_estimator`] runs both over a flight log, streaming rows, with one model or a set
//! scheduled by airspeed ([`ModelSchedule`]); [`SingleFilter`] is the thesis's single-filter
//! alternative (Sec. 4.1). The estimator never reads air data or truth columns: only IMU,
//! GPS, surfaces and rpm ([`ErrorStats`] reads truth afterwards, to evaluate).
//! Filter 1 is *not* a navigation-grade INS: flat, non-rotating earth (Earth rate, 7.3e-5
//! rad/s, is below a consumer gyro's noise), no lever arms.
//!
//! # Equation map
//!
//! | thesis | item |
//! |---|---|
//! | (4.13) 15-state INS/GPS error model | [`Ins::predict`] |
//! | (4.16)-(4.27) Filter 1 GPS update, error reset | [`Ins::update_gps`] |
//! | (4.14), (4.18) Filter 2's measurement and R | [`NavMeasurement::from_ins`] |
//! | (3.51), (3.52), (3.43) model dynamics, nonlinear gravity | [`ModelDynamics::derivative`] |
//! | (3.16) nonlinear attitude kinematics | [`ModelDynamics::midpoint_step`] |
//! | (C.2)-(C.7) dynamic block of the Jacobian | [`ModelDynamics::dynamic_jacobian`] |
//! | (C.1), (C.8), (C.9) transition and input noise, (3.29) covariance | [`AirDataFilter::predict`], [`AirDataFilter::settle_covariance`] |
//! | (3.46)-(3.49), (3.55)-(3.57) Gauss-Markov states, (5.1), (5.2) defaults | [`AirDataTuning`] |
//! | (4.19)-(4.27) Filter 2 update, error reset | [`AirDataFilter::update_nav`] |
//! | specific force against the model's force rows (extension) | [`AirDataFilter::update_specific_force`] |
//! | (4.1)-(4.3) single-filter architecture | [`SingleFilter`] |
//! | Sec. 6.2 model scheduling | [`ModelSchedule`], [`ModelDynamics::lerp`] |
//! | (4.28), (4.29) initialisation | [`AirDataFilter::new`] |
//! | Sec. 4.3 airborne detection | [`run_estimator`] |
#![deny(missing_docs)]

mod air_mass;
mod airdata_filter;
mod consistency;
mod dynamics;
mod error;
mod estimator;
mod evaluation;
mod input_noise;
mod ins;
mod kalman;
mod run;
mod schedule;
mod single;
mod tuning;

pub use air_mass::{
    AIR_MASS_MODE_NAMES, AIR_MASS_MODES, AirMass, AirMassConfig, AirMassModes, MEAN_SOJOURN_S,
    ModesUpdate, N_MODES, RATE_DISTURBANCE_MAX_OVER_UNIT, ROUGHEST_INTENSITY_MAX, RoughestMode,
};
pub use airdata_filter::{AirDataEstimate, AirDataFilter, NavMeasurement, idx2};
pub use consistency::{ConsistencyConfig, ConsistencyMonitor};
pub use dynamics::{
    InputColumns, Inputs, ModelDynamics, ModelErrorVariance, N_INPUTS, gravity_body_mps2,
};
pub use error::AirDataError;
pub use estimator::{
    AirMassSummary, Architecture, EstimateRow, Estimator, EstimatorConfig, FROZEN_INPUT_S,
    FROZEN_INPUT_STD_RAD, GPS_GAP_S, MAX_GPS_REJECTED_FRACTION, RowTally, RunSummary,
    run_estimator, run_estimator_on_chunks,
};
pub use evaluation::{
    BandStats, DEFAULT_SETTLE_S, ErrorStats, QuantityStats, Reference, ReferenceKind, ReferenceRow,
};
pub use ins::{GpsFix, Innovation, Ins, InsConfig, InsEstimate, idx};
pub use run::{
    ACCEL_SPIKE_MPS2, ALIGN_MIN_SPEED_MPS, CleanRow, GPS_VELOCITY, GYRO_SPIKE_RADPS, ImuSample,
    InsStep, InsStream, InsTrack, Lookahead, NedFrame, SensorColumns, SensorRow, needed_columns,
    run_ins,
};
pub use schedule::{
    ActiveModels, Interpolation, ModelSchedule, SCHEDULE_SMOOTHING_TAU_S, ScheduleCursor,
    ScheduleVariable,
};
pub use single::{SingleFilter, idx_single};
pub use tuning::{AirDataTuning, GaussMarkov, Turbulence};
