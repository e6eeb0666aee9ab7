//! Filter 2: the model-aided air data EKF (thesis Sec. 4.2, eqs. (4.15)-(4.29), App. C).
//!
//! Nominal state (4.15) with (3.50): air-relative body velocity `V_B` \[m/s, body\], body rates
//! `omega` \[rad/s, body\], attitude `C_ned_body`, pseudo-wind `W_N` \[m/s, NED\], the correlated
//! attitude error of Filter 1 `b_att` \[rad, NED small angles\] and the aerodynamic biases
//! `b_Aero = [X_b Y_b Z_b | L_b M_b N_b]` \[m/s^2 | rad/s^2\], the horizontal gust `G_NE`
//! \[m/s\] (not in the thesis, see below) and the pitch moment's constant mean `M_mean`
//! \[rad/s^2\] (3.46), which adds to `M_b` where the model is driven.
//!
//! Error state (24): `[dV_B, d_omega, eps, dW_N, d_b_att, d_b_Aero, dG_NE, dM_mean]`, with the
//! attitude error a small rotation in NED, `C_true = (I + [eps x]) C_hat`, the same convention
//! as Filter 1.
//!
//! - Time update: [`ModelDynamics`] (3.51), (3.52) driven by the measured inputs, attitude by
//!   the nonlinear kinematics (3.16) (integrated as a quaternion, which is the same ODE without
//!   the Euler-angle singularity), gravity nonlinear (3.43). The pseudo-wind, `b_Aero` and
//!   `M_mean` are propagated as constants (thesis Sec. 3.2.2: their variation is zero-mean;
//!   `b_Aero` decays instead with `aero_bias_reverts`), `b_att` decays with its correlation
//!   time. Covariance:
//!   `Phi = exp(F dt)` (C.1) with F from (C.2)-(C.7), and the noise of the measured inputs
//!   through the input matrix (C.9), in steps of whole rows that the run sets from the
//!   models' fastest mode (the state steps every row; the 1-sigma of the rows between are
//!   carried forward to each row). Not in the thesis: where it is set (the roughest air
//!   mode's estimate, [`crate::AirMassModes`]), a white angular-acceleration noise on the
//!   body-rate rows, the moments of the turbulence's rotational gusts.
//! - Measurement update (4.16)-(4.27) on Filter 1's NED velocity and attitude with R its
//!   covariance block (4.18); chi-square gate, Joseph form, error reset (4.27).
//!
//! Reading of the Gauss-Markov states. The thesis writes the horizontal wind and the aero
//! biases as an unknown constant mean plus a Gauss-Markov variation (3.46), (3.54), and
//! propagates the estimate as a constant. A single state cannot carry both; decaying its
//! covariance with `exp(-dt/tau)` while holding its estimate would make the filter claim, after
//! a few `tau`, to know the mean wind to `sigma`, whatever the data said. So the covariance of
//! those states is propagated consistently with the estimate: held, plus the Gauss-Markov
//! driving noise `2 sigma^2 / tau` (a random walk that follows the variation over the filter's
//! horizon). `b_att`, a zero-mean correlated error, and the vertical wind, which has no lasting
//! mean, are true Gauss-Markov states (they decay in both).
//!
//! The aero biases can also be read as zero-mean (`aero_bias_reverts`, on in the turbulence
//! presets): true Gauss-Markov states, decaying in estimate and covariance, whose variance is
//! bounded (`std^2` from their own driving noise, plus the parameter-error noise's share while
//! a manoeuvre lasts). A random walk has unbounded low-frequency freedom: in turbulence, where
//! the wind may move too, the biases then trade with it, and with the angle of attack and the
//! airspeed through the lift balance (`Z_u du + Z_w dw`, which a 0.1 m/s error in `w` balances
//! with 0.67 m/s in `u` for the Ultra Stick), so that the vertical gust made most of the
//! airspeed error (RMS 0.85 m/s on one doublets flight, 0.56 m/s with its vertical gust
//! switched off; the crate README). With the biases bounded, the drag and pitch balances
//! pin that trade. The price is a constant model offset (an elevator reading off by 0.2 deg
//! from the identification flight's is a pitch moment of 0.12 rad/s^2 on the Ultra Stick),
//! which a reverting state cannot hold for long.
//!
//! The pitch moment's constant mean. So the turbulence presets also carry the thesis's mean
//! for the pitch moment, `b_Aero = b_mean + b_GM` (3.46) with `M_b` the Gauss-Markov part:
//! the model's pitch bias is `M_mean + M_b`, `M_mean` one held state with no driving noise
//! (`aero_pitch_moment_mean_std_radps2`, its prior 1-sigma; 0, the calm-air default, leaves
//! its row and column of P at zero). A constant state beside a bounded one can be told apart
//! from it, and the force balances say which of an angle-of-attack offset and a pitch
//! offset the data hold: on the bundled turbulent flight the estimated pitch bias averages
//! -0.11 rad/s^2, where the model's pitch residual against the truth states has a mean of
//! -0.13 (mostly the elevator offset), and RMS V falls from 0.59 to 0.43 m/s (0.41 with the
//! preset's retuned gust, the crate README).
//! In calm air the held `M_b` already follows a constant, and the mean would only split it.
//!
//! The gust. In turbulence the air mass's horizontal velocity is a steady mean plus a gust
//! that reverts to it within seconds (Dryden). One random-walk state cannot be both: loose
//! enough to follow the gust, it also lets the mean wander, and the estimate then moves more
//! than the true wind does. So the air mass's velocity is `W_N + [G_N, G_E, 0]`: the
//! pseudo-wind as the mean, and a zero-mean Gauss-Markov gust `G_NE` (`wind_gust_ne`,
//! decaying in estimate and covariance) that the light and moderate turbulence presets turn
//! on. With its `std` at 0 (the calm-air default) the gust states stay at zero with zero
//! variance and take no part.
//!
//! The air mass moving under the aircraft does not move the aircraft: a change of the wind or
//! gust changes `V_B` by the opposite amount (`gust_coupling`). That holds for the states'
//! driving noise and for their reversion to the mean: as the vertical wind and the gust decay
//! in the estimate, `V_B` takes up the difference, and F couples them (see
//! `AirDataFilter::air_mass_coupling`). Without the second part an estimated gust, decaying,
//! pulled the predicted ground velocity with it, against the next measurement. On the six
//! light-turbulence tuning flights it took mean RMS V from 0.70 to 0.67 m/s, alpha from 0.68
//! to 0.67 deg and beta from 0.88 to 0.84 deg.
#![allow(non_snake_case)]

use crate::dynamics::{Inputs, ModelDynamics, N_INPUTS};
use crate::input_noise::InputNoise;
use crate::kalman::{consistent_scale, joseph_update};
use crate::tuning::AirDataTuning;
use crate::{Innovation, idx as idx1};
use aerofit_core::{Euler, euler_from_quat_ned_body};
use nalgebra::{Matrix3, RowVector3, SMatrix, SVector, UnitQuaternion, Vector2, Vector3};

/// Error-state layout of Filter 2.
pub mod idx2 {
    /// Body velocity error \[m/s\] (3).
    pub const VEL: usize = 0;
    /// Body rate error \[rad/s\] (3).
    pub const RATE: usize = 3;
    /// Attitude error, small rotation in NED \[rad\] (3).
    pub const ATT: usize = 6;
    /// Pseudo-wind error, NED \[m/s\] (3).
    pub const WIND: usize = 9;
    /// Correlated attitude error of Filter 1 \[rad\] (3).
    pub const ATT_CORR: usize = 12;
    /// Aerodynamic force bias \[m/s^2\] (3).
    pub const AERO_FORCE: usize = 15;
    /// Aerodynamic moment bias \[rad/s^2\] (3).
    pub const AERO_MOMENT: usize = 18;
    /// Horizontal gust, north and east \[m/s\] (2).
    pub const GUST: usize = 21;
    /// Constant mean of the pitch-moment bias \[rad/s^2\] (1).
    pub const PITCH_MEAN: usize = 23;
    /// Number of error states.
    pub const N: usize = 24;
}
use idx2 as ix;

type ErrorVector = SVector<f64, { ix::N }>;
type ErrorCovariance = SMatrix<f64, { ix::N }, { ix::N }>;

/// What Filter 2 measures: Filter 1's velocity and attitude (4.14) and its bias-corrected
/// specific force, with their joint covariance (4.18); and the bias-corrected body rates
/// Filter 2 starts from (4.28).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavMeasurement {
    /// Ground velocity, NED \[m/s\].
    pub v_ned_mps: Vector3<f64>,
    /// Attitude.
    pub quat_ned_body: UnitQuaternion<f64>,
    /// Body rates, gyro minus Filter 1's bias estimate \[rad/s\].
    pub omega_body_radps: Vector3<f64>,
    /// Specific force, accelerometer minus Filter 1's bias estimate \[m/s^2, body\].
    pub f_body_mps2: Vector3<f64>,
    /// Covariance of [velocity error (NED); attitude error (NED small angles); specific-force
    /// error] (9x9). The first 6x6 block is thesis (4.18), P1 rows and columns 4-9.
    pub cov: SMatrix<f64, 9, 9>,
}

impl NavMeasurement {
    /// Filter 1's solution as Filter 2's measurement. The specific-force error is the
    /// accelerometer's white noise minus Filter 1's bias error, so its covariance and its
    /// correlation with the velocity and attitude errors come from P1 as well:
    /// `cov = J P1 J' + diag(0, 0, sigma_accel^2)` with `J` picking velocity, attitude and
    /// minus the accelerometer bias.
    pub fn from_ins(ins: &crate::Ins) -> Self {
        let p = ins.covariance();
        let mut j = SMatrix::<f64, 9, { idx1::N }>::zeros();
        j.fixed_view_mut::<3, 3>(0, idx1::VEL).fill_with_identity();
        j.fixed_view_mut::<3, 3>(3, idx1::ATT).fill_with_identity();
        j.fixed_view_mut::<3, 3>(6, idx1::ACC_BIAS)
            .copy_from(&(-Matrix3::identity()));
        let mut cov = j * p * j.transpose();
        let accel_var = ins.config().accel_noise_std_mps2.powi(2);
        for k in 6..9 {
            cov[(k, k)] += accel_var;
        }
        Self {
            v_ned_mps: ins.v_ned_mps(),
            quat_ned_body: ins.quat_ned_body(),
            omega_body_radps: ins.omega_body_radps(),
            f_body_mps2: ins.f_body_mps2(),
            cov,
        }
    }
}

/// The air data solution at one instant, with 1-sigma from the filter's own covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirDataEstimate {
    /// True airspeed \[m/s\].
    pub airspeed_mps: f64,
    /// Angle of attack \[rad\].
    pub alpha_rad: f64,
    /// Sideslip \[rad\].
    pub beta_rad: f64,
    /// 1-sigma of the airspeed \[m/s\].
    pub airspeed_sigma_mps: f64,
    /// 1-sigma of alpha \[rad\].
    pub alpha_sigma_rad: f64,
    /// 1-sigma of beta \[rad\].
    pub beta_sigma_rad: f64,
    /// Pseudo-wind (air-mass velocity), NED \[m/s\].
    pub wind_ned_mps: Vector3<f64>,
    /// 1-sigma of the pseudo-wind \[m/s\].
    pub wind_sigma_mps: Vector3<f64>,
    /// Air-relative body velocity \[m/s\].
    pub v_body_mps: Vector3<f64>,
    /// Body rates \[rad/s\].
    pub omega_body_radps: Vector3<f64>,
    /// Attitude.
    pub euler: Euler,
    /// Aerodynamic biases `[X_b Y_b Z_b L_b M_b N_b]` \[m/s^2, rad/s^2\], `M_b` with its
    /// constant mean where that is a state: what the model is driven with.
    pub aero_bias: SVector<f64, 6>,
}

/// The model-aided air data EKF (Filter 2).
#[derive(Clone, Debug)]
pub struct AirDataFilter {
    tuning: AirDataTuning,
    v_body_mps: Vector3<f64>,
    omega_radps: Vector3<f64>,
    quat_ned_body: UnitQuaternion<f64>,
    wind_ned_mps: Vector3<f64>,
    att_corr_rad: Vector3<f64>,
    aero_bias: SVector<f64, 6>,
    /// Horizontal gust, north and east \[m/s\].
    gust_ne_mps: Vector2<f64>,
    /// Constant mean of the pitch-moment bias (3.46) \[rad/s^2\], beside the Gauss-Markov
    /// `M_b` in `aero_bias`.
    pitch_moment_mean_radps2: f64,
    p: ErrorCovariance,
    /// Per-sample input noise (raised for frozen inputs).
    input_noise: InputNoise,
    /// Velocity-and-attitude updates rejected since the last accepted one.
    nav_rejections_in_a_row: u32,
    /// Filter 1's latest attitude covariance \[rad^2, NED small angles\].
    f1_att_cov: Matrix3<f64>,
    /// Filter 1's attitude variance about each NED axis when `b_att` was last brought
    /// within it \[rad^2\].
    f1_att_var_at_cap: Vector3<f64>,
    /// The covariance step in progress.
    covariance_step: Option<CovarianceStep>,
    /// Longest covariance step \[s\]: whole rows, as many as fit, one at least.
    covariance_step_s: f64,
    /// White angular-acceleration noise on the body-rate rows `[p, q, r]` \[rad^2/s^3\]:
    /// the moments of the air's rotation (the rotational gusts) that the model, which sees
    /// the aircraft's inertial rates, does not. 0 unless set ([`AirDataFilter::set_rate_disturbance`]).
    rate_disturbance_psd: Vector3<f64>,
    /// Covariance steps taken.
    covariance_steps: u64,
}

/// `exp(M)` by a Taylor series to fourth order (the tests' reference for [`Transition`]). For
/// the tests' one-row `F dt` (largest eigenvalue magnitude of order `|L_p| dt` = 8 x 0.02 =
/// 0.16) the first omitted term is of order 0.16^5 / 120 = 9e-7 of the identity: far under
/// the covariance's own accuracy.
#[cfg(test)]
fn expm_taylor4(m: &ErrorCovariance) -> ErrorCovariance {
    let m2 = m * m;
    let m3 = m2 * m;
    let m4 = m3 * m;
    ErrorCovariance::identity() + m + m2 * 0.5 + m3 * (1.0 / 6.0) + m4 * (1.0 / 24.0)
}

type Dyn9 = SMatrix<f64, 9, 9>;

/// The error-state indices of the air-mass states that revert to a mean: the vertical wind
/// and the two gust components `[W_D, G_N, G_E]` (the tests' full F and Phi; `Transition`
/// holds the gust's columns with the aero biases' and the vertical wind's apart).
#[cfg(test)]
const AIR_MASS: [usize; 3] = [ix::WIND + 2, ix::GUST, ix::GUST + 1];

// `Transition` takes the aero-bias, gust and pitch-mean columns as one adjacent block, the
// last `BIAS_BLOCK` states.
const _: () = assert!(
    ix::GUST == ix::AERO_FORCE + 6 && ix::PITCH_MEAN == ix::GUST + 2 && ix::N == ix::PITCH_MEAN + 1
);

/// Width of that block: `[b_Aero (6), G_NE (2), M_mean (1)]`.
const BIAS_BLOCK: usize = ix::N - ix::AERO_FORCE;

/// Index of `M_b` within `b_Aero` (the slot the pitch moment's mean adds to).
const M_B_SLOT: usize = ix::AERO_MOMENT + 1 - ix::AERO_FORCE;

/// `Phi = exp(F dt)` of Filter 2, by blocks. F couples the dynamic states
/// `d = [dV_B, d_omega, eps]` (9) among themselves, to the aero biases (through
/// `E = [I 0; 0 I; 0 0]`) and, with the gust coupling, to the vertical wind and the gust
/// (below); the wind, correlated-attitude and aero-bias states are scalar Gauss-Markov or
/// constant. So, with held aero biases,
///
/// $$ \Phi_{dd} = e^{F_{dd}\Delta t},\quad
///    \Phi_{d,aero} = \int_0^{\Delta t} e^{F_{dd}s}\,ds\;E,\quad
///    \Phi_{wind} = \mathrm{diag}(1, 1, e^{-\Delta t/\tau_D}),\quad
///    \Phi_{att} = e^{-\Delta t/\tau} I,\quad \Phi_{aero} = I,\quad
///    \Phi_{gust} = e^{-\Delta t/\tau_G} I,\quad \Phi_{mean} = 1 $$
///
/// with both series to fourth order (the first omitted term is of order (|lambda| dt)^5 / 120
/// for the fastest mode: 9e-7 over one 20 ms row at |L_p| = 8, 2.6e-4 at the longest default
/// step, |lambda| dt = 1/2), and `Phi P Phi'` costs a 9x24 and a 9x9 product instead of
/// two 24x24x24 ones (see [`Transition::apply`]). With reverting aero biases
/// (`aero_bias_reverts`), `Phi_aero = diag(e^{-dt / tau_k})` and `Phi_{d,aero}` is the series
/// below with `E` for `K` and `Lambda = diag(1 / tau_k)`. The pitch moment's mean is held and
/// drives the `q` row as a held `M_b` does: its column is `Phi_{d,aero}`'s held `M_b` column.
///
/// With the gust coupling on, the decaying air-mass states `a = [W_D, G_N, G_E]` also drive
/// the air-relative velocity (`K`, see [`AirDataFilter::air_mass_coupling`]): for the block
/// `[[F_dd, K], [0, -Lambda]]` the fourth-order series gives
/// `Phi_{d,a} = sum_{k=1}^{4} dt^k / k! sum_{i+j=k-1} F_dd^i K (-Lambda)^j`.
struct Transition {
    f_dd: Dyn9,
    phi_dd: Dyn9,
    /// Columns of the aero biases, the gust and the pitch-moment mean,
    /// `[b_Aero, G_NE, M_mean]` (adjacent in the state), in the dynamic rows.
    phi_da: SMatrix<f64, 9, BIAS_BLOCK>,
    /// Column of the vertical wind in the dynamic rows.
    phi_dw: SVector<f64, 9>,
    /// The gust is on (`wind_gust_ne.std > 0`); off, its rows and columns of P stay zero and
    /// `apply` leaves them out of the products.
    gust_active: bool,
    /// The pitch-moment mean is a state (`aero_pitch_moment_mean_std_radps2 > 0`); off, its
    /// row and column of P stay zero and `apply` leaves them out.
    pitch_mean_active: bool,
    decay: Decay,
}

/// How far the Gauss-Markov states decay over a step, in the estimate and in the covariance.
#[derive(Clone, Copy, Debug)]
struct Decay {
    wind_d: f64,
    att_corr: f64,
    gust: f64,
    /// The six `b_Aero` states (1 unless `aero_bias_reverts`).
    aero: [f64; 6],
}

impl Decay {
    fn over(tuning: &AirDataTuning, dt_s: f64) -> Self {
        Self {
            wind_d: (-dt_s / tuning.wind_d.tau_s).exp(),
            att_corr: (-dt_s / tuning.attitude_correlated.tau_s).exp(),
            gust: (-dt_s / tuning.wind_gust_ne.tau_s).exp(),
            aero: tuning.aero_bias_decay(dt_s),
        }
    }
}

/// A covariance step in progress (see [`AirDataFilter::settle_covariance`]): the rows and
/// time it has covered, and what it is taken with, each row's as it stood at the row's
/// start, summed with the row's interval as its weight. The step takes their time mean (the
/// Jacobian's is the first term of the Magnus series of the time-varying transition, `exp of
/// the integral of F`): each held at the step's first row would err in proportion to the
/// step, not to a row (the attitude's rows turn with the aircraft, the model's parameter
/// error changes with the perturbation).
#[derive(Clone, Debug)]
struct CovarianceStep {
    /// `F_dd` with the air mass's coupling to the attitude.
    f_dd: Dyn9,
    /// The air mass's coupling to the air-relative velocity.
    k_air: Matrix3<f64>,
    c_ned_body: Matrix3<f64>,
    /// The model's parameter error variance (with `model_parameter_error_scale > 0`).
    parameter_error_var: Option<SVector<f64, 6>>,
    /// The model's error beyond the identification maneuvers' excursions
    /// (`ModelErrorVariance::beyond_excursions`) \[m^2/s^4, rad^2/s^4\].
    beyond_excursion_var: SVector<f64, 6>,
    /// The model's input matrix (V and omega rows).
    b: SMatrix<f64, 6, N_INPUTS>,
    /// The measured inputs' covariance at the first row (per sample).
    input_cov: SMatrix<f64, N_INPUTS, N_INPUTS>,
    /// The per-sample input noise of `[V_B; omega]` summed over the rows,
    /// `sum_k (b dt_k) Q_k (b dt_k)'` (each row with its own input covariance).
    input_noise_sum: SMatrix<f64, 6, 6>,
    /// Sum of the rows' weights, their intervals over the first's.
    weight: f64,
    /// The first row's interval \[s\].
    first_dt_s: f64,
    dt_s: f64,
    rows: u32,
}

impl CovarianceStep {
    /// Adds a row's, weighted by its interval over the first row's.
    fn add(&mut self, row: &Self) {
        let w = row.dt_s / self.first_dt_s;
        self.f_dd += row.f_dd * w;
        self.k_air += row.k_air * w;
        self.c_ned_body += row.c_ned_body * w;
        match (&mut self.parameter_error_var, &row.parameter_error_var) {
            (Some(sum), Some(var)) => *sum += var * w,
            // (A mode restarted mid-step from one without the parameter error.)
            (None, Some(var)) => self.parameter_error_var = Some(var * w),
            _ => {}
        }
        self.beyond_excursion_var += row.beyond_excursion_var * w;
        self.b += row.b * w;
        self.input_noise_sum += row.input_noise_sum;
        self.weight += w;
        self.dt_s += row.dt_s;
        self.rows += row.rows;
    }

    /// The time mean over the rows (the sums of time, rows and input noise kept whole);
    /// one row's is its own.
    fn mean(&self) -> Self {
        if self.rows == 1 {
            return self.clone();
        }
        let n = self.weight;
        Self {
            f_dd: self.f_dd / n,
            k_air: self.k_air / n,
            c_ned_body: self.c_ned_body / n,
            parameter_error_var: self.parameter_error_var.map(|v| v / n),
            beyond_excursion_var: self.beyond_excursion_var / n,
            b: self.b / n,
            weight: 1.0,
            ..self.clone()
        }
    }
}

/// The continuous driving noise of Filter 2's error state over a covariance step: `Q`, a
/// diagonal with two blocks where the gust coupling and Filter 1's correlated attitude error
/// make them.
struct DrivingNoise {
    /// The diagonal \[unit^2 / s\].
    diagonal: ErrorVector,
    /// The correlated attitude error's block.
    att_corr: Matrix3<f64>,
    /// With the gust coupling: the `V_B` block, and `V_B`'s with the wind and the gust.
    coupling: Option<(Matrix3<f64>, Matrix3<f64>, SMatrix<f64, 3, 2>)>,
}

impl DrivingNoise {
    fn new(
        t: &AirDataTuning,
        step: &CovarianceStep,
        f1_att_cov: &Matrix3<f64>,
        rate_disturbance_psd: &Vector3<f64>,
    ) -> Self {
        let mut diagonal = ErrorVector::zeros();
        for k in 0..3 {
            diagonal[ix::RATE + k] = rate_disturbance_psd[k];
        }
        let (_, q_air) = air_mass_rates_and_psd(t);
        for (k, q) in AIR_MASS_STATES.into_iter().zip(q_air) {
            diagonal[k] = q;
        }
        let q_wind = Vector3::new(q_air[0], q_air[1], q_air[2]);
        for k in 0..3 {
            diagonal[ix::ATT_CORR + k] = t.attitude_correlated.psd();
        }
        for (k, q) in t.aero_bias_psd().into_iter().enumerate() {
            diagonal[ix::AERO_FORCE + k] = q;
        }
        // The model's parameter error at this perturbation from the trim, `dA dx + dB du`
        // (see `ModelErrorVariance::parameter`), is a model error that comes with
        // the manoeuvre: it drives b_Aero as a Gauss-Markov process of that variance and the
        // correlation time `model_parameter_error_tau_s`, so the bias states are free to
        // take it up while it lasts. (Reverting biases decay at their own tau, so the variance
        // this adds to them in a lasting manoeuvre is var s^2 tau_bias / tau_parameter_error.)
        if let Some(var) = step.parameter_error_var {
            let gain = 2.0 * t.model_parameter_error_scale.powi(2) / t.model_parameter_error_tau_s;
            for k in 0..6 {
                diagonal[ix::AERO_FORCE + k] += gain * var[k];
            }
        }
        // Beyond the maneuvers' excursions the model is extrapolated: an error of the model,
        // not of the air, so every mode takes it alike (unscaled), over the same time.
        for k in 0..6 {
            diagonal[ix::AERO_FORCE + k] +=
                2.0 * step.beyond_excursion_var[k] / t.model_parameter_error_tau_s;
        }
        let coupling = t.gust_coupling.then(|| {
            // A change of the air mass's velocity changes the air-relative velocity by the
            // opposite amount, not the ground velocity (the aircraft's inertia): the wind's
            // driving noise n_w enters as dW_dot = n_w, dV_B_dot = -C_body_ned n_w, and the
            // gust's n_g as dG_dot = n_g, dV_B_dot = -C_body_ned [n_g; 0].
            let c_bn = step.c_ned_body.transpose();
            (
                gust_coupling_velocity_noise(t, &step.c_ned_body),
                -c_bn * Matrix3::from_diagonal(&q_wind),
                -c_bn.fixed_columns::<2>(0) * t.wind_gust_ne.psd(),
            )
        });
        // The correlated share of Filter 1's attitude error: a Gauss-Markov process whose
        // steady covariance is that share of Filter 1's attitude covariance.
        let att_corr =
            f1_att_cov * (2.0 * t.filter1_attitude_correlated_share / t.attitude_correlated.tau_s);
        Self {
            diagonal,
            att_corr,
            coupling,
        }
    }

    /// `P += Q h`.
    fn add_to(&self, p: &mut ErrorCovariance, h: f64) {
        for k in 0..ix::N {
            p[(k, k)] += h * self.diagonal[k];
        }
        let mut b = p.fixed_view_mut::<3, 3>(ix::ATT_CORR, ix::ATT_CORR);
        b += self.att_corr * h;
        if let Some((vv, vw, vg)) = &self.coupling {
            let mut b = p.fixed_view_mut::<3, 3>(ix::VEL, ix::VEL);
            b += vv * h;
            let mut b = p.fixed_view_mut::<3, 3>(ix::VEL, ix::WIND);
            b += vw * h;
            let mut b = p.fixed_view_mut::<3, 3>(ix::WIND, ix::VEL);
            b += vw.transpose() * h;
            let mut b = p.fixed_view_mut::<3, 2>(ix::VEL, ix::GUST);
            b += vg * h;
            let mut b = p.fixed_view_mut::<2, 3>(ix::GUST, ix::VEL);
            b += vg.transpose() * h;
        }
    }
}

/// `c_0..c_3` of the series for a column driven by a state decaying as `exp(l)` over the
/// step, `l = -dt / tau` (see [`Transition`]): `c_0 = 1 + l/2 + l^2/6 + l^3/24`,
/// `c_1 = 1/2 + l/6 + l^2/24`, `c_2 = 1/6 + l/24`, `c_3 = 1/24`; `l = 0` gives the integral's.
fn decay_series_coefficients(l: f64) -> [f64; 4] {
    [
        1.0 + l * (0.5 + l * (1.0 / 6.0 + l / 24.0)),
        0.5 + l * (1.0 / 6.0 + l / 24.0),
        1.0 / 6.0 + l / 24.0,
        1.0 / 24.0,
    ]
}

/// `a b` for the 9x9 dynamic block, leaving out the terms of `b`'s exact zeros. `F_dd` has
/// 27 of them (the rates do not depend on the attitude, and the attitude only on the rates),
/// its square 9. Each entry is summed in the order of the general product, so the result is
/// that of `a * b` to the bit (but for the sign of an exact zero).
fn mul_past_zeros(a: &Dyn9, b: &Dyn9) -> Dyn9 {
    let mut out = Dyn9::zeros();
    for j in 0..9 {
        let mut column = SVector::<f64, 9>::zeros();
        for k in 0..9 {
            let b_kj = b[(k, j)];
            if b_kj != 0.0 {
                column += a.column(k) * b_kj;
            }
        }
        out.set_column(j, &column);
    }
    out
}

/// The error-state indices of the air mass's states, `[W_N, W_E, W_D, G_N, G_E]`.
const AIR_MASS_STATES: [usize; 5] = [ix::WIND, ix::WIND + 1, ix::WIND + 2, ix::GUST, ix::GUST + 1];

/// The air mass's block of P, over [`AIR_MASS_STATES`].
fn air_mass_block(p: &ErrorCovariance) -> SMatrix<f64, 5, 5> {
    SMatrix::from_fn(|i, j| p[(AIR_MASS_STATES[i], AIR_MASS_STATES[j])])
}

/// Covariance of the air mass's velocity (the pseudo-wind plus the gust) from its block
/// [`air_mass_block`]: `J P J'` with `J = [I_3 | E]`, `E = [I_2; 0]`.
fn air_mass_velocity_cov(p_air: &SMatrix<f64, 5, 5>) -> Matrix3<f64> {
    let wg = p_air.fixed_view::<3, 2>(0, 3);
    let mut cov = p_air.fixed_view::<3, 3>(0, 0).into_owned();
    let mut ne = cov.fixed_view_mut::<3, 2>(0, 0);
    ne += wg;
    let mut en = cov.fixed_view_mut::<2, 3>(0, 0);
    en += wg.transpose();
    let mut gg = cov.fixed_view_mut::<2, 2>(0, 0);
    gg += p_air.fixed_view::<2, 2>(3, 3);
    cov
}

/// The air mass's states `[W_N, W_E, W_D, G_N, G_E]`: each one's reversion rate `1 / tau`
/// (0 for the random-walk horizontal wind) and its driving noise's PSD.
fn air_mass_rates_and_psd(t: &AirDataTuning) -> ([f64; 5], [f64; 5]) {
    let gust_rate = 1.0 / t.wind_gust_ne.tau_s;
    (
        [0.0, 0.0, 1.0 / t.wind_d.tau_s, gust_rate, gust_rate],
        [
            t.wind_ne.psd(),
            t.wind_ne.psd(),
            t.wind_d.psd(),
            t.wind_gust_ne.psd(),
            t.wind_gust_ne.psd(),
        ],
    )
}

/// With the gust coupling, the driving noise of `V_B`'s own block: the air mass's noise seen
/// from the body, `C_body_ned (Q_W + E q_G E') C_ned_body`.
fn gust_coupling_velocity_noise(t: &AirDataTuning, c_ned_body: &Matrix3<f64>) -> Matrix3<f64> {
    let (_, q) = air_mass_rates_and_psd(t);
    let c_bn = c_ned_body.transpose();
    let q_w = Matrix3::from_diagonal(&Vector3::new(q[0], q[1], q[2]));
    let c_bn_ne = c_bn.fixed_columns::<2>(0);
    c_bn * q_w * c_ned_body + c_bn_ne * c_bn_ne.transpose() * q[3]
}

impl Transition {
    fn new(f_dd: Dyn9, k_air: &Matrix3<f64>, dt_s: f64, tuning: &AirDataTuning) -> Self {
        let m = f_dd * dt_s;
        let m2 = mul_past_zeros(&m, &m);
        let m3 = mul_past_zeros(&m2, &m);
        let m4 = mul_past_zeros(&m2, &m2);
        let phi_dd = Dyn9::identity() + m + m2 * 0.5 + m3 * (1.0 / 6.0) + m4 * (1.0 / 24.0);
        let integral = (Dyn9::identity() + m * 0.5 + m2 * (1.0 / 6.0) + m3 * (1.0 / 24.0)) * dt_s;
        // Phi_{d,a}, grouped by powers of m = F_dd dt: with l = -lambda dt per column and
        // k = K dt (non-zero in the V_B rows only), sum_i m^i k c_i(l)
        // (`decay_series_coefficients`).
        let k1 = k_air * dt_s;
        let mut phi_d_air = SMatrix::<f64, 9, 3>::zeros();
        phi_d_air.fixed_rows_mut::<3>(ix::VEL).copy_from(&k1);
        let mut powers = [
            phi_d_air,
            SMatrix::zeros(),
            SMatrix::zeros(),
            SMatrix::zeros(),
        ];
        for (power, mi) in powers[1..].iter_mut().zip([&m, &m2, &m3]) {
            *power = mi.fixed_columns::<3>(ix::VEL) * k1;
        }
        let taus = [
            tuning.wind_d.tau_s,
            tuning.wind_gust_ne.tau_s,
            tuning.wind_gust_ne.tau_s,
        ];
        for (col, tau) in taus.into_iter().enumerate() {
            let c = decay_series_coefficients(-dt_s / tau);
            let column = powers
                .iter()
                .zip(c)
                .fold(SVector::<f64, 9>::zeros(), |acc, (x, ci)| {
                    acc + x.column(col) * ci
                });
            phi_d_air.set_column(col, &column);
        }
        let decay = Decay::over(tuning, dt_s);
        let mut phi_da = SMatrix::<f64, 9, BIAS_BLOCK>::zeros();
        if tuning.aero_bias_reverts {
            // The same series with E for K: column j of dt (c_0 + c_1 m + c_2 m^2 + c_3 m^3),
            // l = ln(decay) = -dt / tau_j.
            for (j, decay) in decay.aero.iter().enumerate() {
                let c = decay_series_coefficients(decay.ln());
                let mut column = m.column(j) * c[1] + m2.column(j) * c[2] + m3.column(j) * c[3];
                column[j] += c[0];
                phi_da.set_column(j, &(column * dt_s));
            }
        } else {
            phi_da
                .fixed_columns_mut::<6>(0)
                .copy_from(&integral.fixed_columns::<6>(0));
        }
        phi_da
            .fixed_columns_mut::<2>(ix::GUST - ix::AERO_FORCE)
            .copy_from(&phi_d_air.fixed_columns::<2>(1));
        // The pitch-moment mean (3.46) is held: it drives the q row as M_b does when held.
        phi_da.set_column(
            ix::PITCH_MEAN - ix::AERO_FORCE,
            &integral.column(ix::RATE + 1),
        );
        Self {
            f_dd,
            phi_dd,
            phi_da,
            phi_dw: phi_d_air.column(0).into_owned(),
            gust_active: tuning.wind_gust_ne.std > 0.0,
            pitch_mean_active: tuning.aero_pitch_moment_mean_std_radps2 > 0.0,
            decay,
        }
    }

    /// Scales rows (`left`) or columns of the scalar-state blocks.
    fn diagonal(&self) -> [f64; ix::N - 9] {
        let mut d = [1.0; ix::N - 9];
        d[ix::WIND + 2 - 9] = self.decay.wind_d;
        d[ix::ATT_CORR - 9..ix::ATT_CORR - 9 + 3].fill(self.decay.att_corr);
        d[ix::GUST - 9..ix::GUST - 9 + 2].fill(self.decay.gust);
        d[ix::AERO_FORCE - 9..ix::AERO_FORCE - 9 + 6].copy_from_slice(&self.decay.aero);
        d
    }

    /// `P <- Phi P Phi'`, in place, for a symmetric `P`. With `Phi = [[Phi_d], [0 D]]` (the
    /// dynamic rows `Phi_d`, and the diagonal `D` of the scalar states): the rows first,
    /// `A = Phi P`, whose dynamic rows `A_d = Phi_d P` are the one full product; then
    /// `A Phi'` needs a full product only for the dynamic block, `A_d Phi_d'`. The rest is
    /// `A_d D` (the dynamic rows of the other columns), its transpose, and `D P D`.
    fn apply(&self, p: &mut ErrorCovariance) {
        // The bias block's columns that can be non-zero: the gust's and the pitch mean's only
        // where they are on (the mean is the last, so with it on the gust's columns come too).
        match (self.pitch_mean_active, self.gust_active) {
            (true, _) => self.apply_over::<BIAS_BLOCK>(p),
            (false, true) => self.apply_over::<{ BIAS_BLOCK - 1 }>(p),
            (false, false) => self.apply_over::<6>(p),
        }
    }

    /// [`Transition::apply`] with the first `K` columns of the bias block in the products.
    fn apply_over<const K: usize>(&self, p: &mut ErrorCovariance) {
        let diag = self.diagonal();
        let phi_da = self.phi_da.fixed_columns::<K>(0);
        let rows_d = self.phi_dd * p.fixed_view::<9, { ix::N }>(0, 0)
            + self.phi_dw * p.row(ix::WIND + 2)
            + phi_da * p.fixed_view::<K, { ix::N }>(ix::AERO_FORCE, 0);
        // A_d Phi_d', the dynamic block.
        let dd = rows_d.fixed_columns::<9>(0) * self.phi_dd.transpose()
            + rows_d.column(ix::WIND + 2) * self.phi_dw.transpose()
            + rows_d.fixed_columns::<K>(ix::AERO_FORCE) * phi_da.transpose();
        p.fixed_view_mut::<9, { ix::N }>(0, 0).copy_from(&rows_d);
        for (k, s) in diag.iter().enumerate() {
            p.row_mut(9 + k).scale_mut(*s);
            p.column_mut(9 + k).scale_mut(*s);
        }
        p.fixed_view_mut::<9, 9>(0, 0).copy_from(&dd);
        let d_rest = p.fixed_view::<9, { ix::N - 9 }>(0, 9).transpose();
        p.fixed_view_mut::<{ ix::N - 9 }, 9>(9, 0)
            .copy_from(&d_rest);
    }

    /// The full Phi (for tests).
    #[cfg(test)]
    fn matrix(&self) -> ErrorCovariance {
        let mut phi = ErrorCovariance::identity();
        phi.fixed_view_mut::<9, 9>(0, 0).copy_from(&self.phi_dd);
        phi.fixed_view_mut::<9, BIAS_BLOCK>(0, ix::AERO_FORCE)
            .copy_from(&self.phi_da);
        phi.fixed_view_mut::<9, 1>(0, ix::WIND + 2)
            .copy_from(&self.phi_dw);
        for (k, s) in self.diagonal().iter().enumerate() {
            phi[(9 + k, 9 + k)] = *s;
        }
        phi
    }
}

impl AirDataFilter {
    /// Initialises from Filter 1 (4.28), (4.29), (5.1): attitude and its covariance from
    /// Filter 1, body rates from the bias-corrected gyro, wind and correlated errors zero. The
    /// body velocity is the ground speed along the model's trim angles of attack and sideslip
    /// (the thesis puts it all on `u`; the trim angles are known and cost nothing).
    pub fn new(
        tuning: AirDataTuning,
        model: &ModelDynamics,
        nav: &NavMeasurement,
        omega_body_radps: &Vector3<f64>,
    ) -> Self {
        let speed = nav.v_ned_mps.norm();
        let v_trim = model.v_trim_body_mps;
        let v_body_mps = v_trim * (speed / v_trim.norm().max(1e-9));
        let mut p = ErrorCovariance::zeros();
        let t = &tuning;
        for k in 0..3 {
            p[(ix::VEL + k, ix::VEL + k)] = t.init_velocity_std_mps[k].powi(2);
            p[(ix::RATE + k, ix::RATE + k)] = t.init_rate_std_radps.powi(2);
            p[(ix::ATT + k, ix::ATT + k)] = nav.cov[(3 + k, 3 + k)];
            p[(ix::WIND + k, ix::WIND + k)] = t.init_wind_std_mps[k].powi(2);
            p[(ix::ATT_CORR + k, ix::ATT_CORR + k)] = t.init_attitude_correlated_std_rad.powi(2);
            p[(ix::AERO_FORCE + k, ix::AERO_FORCE + k)] = t.init_aero_force_bias_std_mps2.powi(2);
            p[(ix::AERO_MOMENT + k, ix::AERO_MOMENT + k)] =
                t.init_aero_moment_bias_std_radps2.powi(2);
        }
        // The gust starts in its steady state (zero mean, its Gauss-Markov variance).
        for k in 0..2 {
            p[(ix::GUST + k, ix::GUST + k)] = t.wind_gust_ne.std.powi(2);
        }
        p[(ix::PITCH_MEAN, ix::PITCH_MEAN)] = t.aero_pitch_moment_mean_std_radps2.powi(2);
        let f1_att_cov = nav.cov.fixed_view::<3, 3>(3, 3).into_owned();
        let mut b = p.fixed_view_mut::<3, 3>(ix::ATT_CORR, ix::ATT_CORR);
        b += f1_att_cov * t.filter1_attitude_correlated_share;
        let input_noise = InputNoise::new(t);
        Self {
            f1_att_var_at_cap: f1_att_cov.diagonal(),
            f1_att_cov,
            v_body_mps,
            omega_radps: *omega_body_radps,
            quat_ned_body: nav.quat_ned_body,
            wind_ned_mps: Vector3::zeros(),
            att_corr_rad: Vector3::zeros(),
            aero_bias: SVector::zeros(),
            gust_ne_mps: Vector2::zeros(),
            pitch_moment_mean_radps2: 0.0,
            p,
            input_noise,
            nav_rejections_in_a_row: 0,
            tuning,
            covariance_step: None,
            covariance_step_s: 0.0,
            covariance_steps: 0,
            rate_disturbance_psd: Vector3::zeros(),
        }
    }

    /// Uses the thrust noise instead of the rpm noise for the fourth input.
    pub fn use_thrust_input(&mut self) {
        self.input_noise.use_thrust(&self.tuning);
    }

    /// Uses `std` (the input's unit) as the fourth input's noise: for N1 or a throttle
    /// command, whose noise the model file records from the identification data.
    pub fn use_propulsion_noise_std(&mut self, std: f64) {
        self.input_noise.set_propulsion_std(std);
    }

    /// Marks a surface input (packed slot 0-2) as frozen or live: a frozen reading says
    /// nothing of where the surface is, so its noise becomes
    /// [`FROZEN_INPUT_STD_RAD`](crate::estimator::FROZEN_INPUT_STD_RAD).
    pub fn set_input_frozen(&mut self, slot: usize, frozen: bool) {
        self.input_noise.set_frozen(slot, frozen);
    }

    /// Steps the covariance over whole rows up to `seconds` (0, the default: every row);
    /// see [`AirDataFilter::predict`].
    pub fn set_covariance_step_s(&mut self, seconds: f64) {
        self.covariance_step_s = seconds;
    }

    /// Covariance steps taken so far.
    pub fn covariance_steps(&self) -> u64 {
        self.covariance_steps
    }

    /// Time update over the row's `dt_s` with the measured inputs `u` (held over the row).
    ///
    /// State, every row: second-order Runge-Kutta (midpoint) of (3.51), (3.52) with the
    /// attitude integrated alongside. Covariance: in steps of whole rows, up to
    /// [`AirDataFilter::set_covariance_step_s`] (see [`AirDataFilter::settle_covariance`]).
    /// Navigation filters commonly step their
    /// covariance more slowly than their state: its own dynamics are those of the model's
    /// modes, and the series of the transition stays accurate while the fastest mode moves
    /// little over the step. The 1-sigma of the rows within a step are carried forward from
    /// its start (see [`AirDataFilter::estimate`]).
    pub fn predict(&mut self, model: &ModelDynamics, u: &Inputs, dt_s: f64) {
        // A row that would take the step in progress past the longest settles it first.
        if self.step_would_pass_longest(dt_s) {
            self.settle_covariance();
        }
        // This row's Jacobian, model parameter error and input noise, at its start: the
        // covariance step takes their mean over its rows (see `CovarianceStep`).
        let c = self.quat_ned_body.to_rotation_matrix().into_inner();
        let input_cov = self.input_noise.covariance();
        let mut f_dd = model.dynamic_jacobian(&c, &self.v_body_mps, &self.omega_radps);
        let (k_air, f_vel_att) = self.air_mass_coupling(&c);
        let mut b = f_dd.fixed_view_mut::<3, 3>(ix::VEL, ix::ATT);
        b += f_vel_att;
        let model_error = model.model_error_variance(
            &self.v_body_mps,
            &self.omega_radps,
            u,
            self.tuning.model_extrapolation_error_scale,
        );
        let row = CovarianceStep {
            f_dd,
            k_air,
            c_ned_body: c,
            parameter_error_var: (self.tuning.model_parameter_error_scale > 0.0)
                .then_some(model_error.parameter),
            beyond_excursion_var: model_error.beyond_excursions,
            b: model.b,
            input_cov,
            input_noise_sum: {
                let b_dt = model.b * dt_s;
                b_dt * input_cov * b_dt.transpose()
            },
            weight: 1.0,
            first_dt_s: dt_s,
            dt_s,
            rows: 1,
        };
        match &mut self.covariance_step {
            None => self.covariance_step = Some(row),
            Some(step) => step.add(&row),
        }
        // Nominal state, midpoint rule.
        (self.v_body_mps, self.omega_radps, self.quat_ned_body) = model.midpoint_step(
            (&self.v_body_mps, &self.omega_radps, &self.quat_ned_body),
            u,
            &self.aero_bias_total(),
            dt_s,
        );
        // The Gauss-Markov states decay in the estimate by the same factors as in the
        // covariance (the transition's). The vertical wind has no sustained mean (no lasting
        // up- or downdraught at the scale of a test flight), and the gust reverts to the mean
        // wind.
        let decay = Decay::over(&self.tuning, dt_s);
        self.att_corr_rad *= decay.att_corr;
        let air_before = self.air_mass_velocity_ned_mps();
        self.wind_ned_mps.z *= decay.wind_d;
        self.gust_ne_mps *= decay.gust;
        // (Like the gust's, the biases' decay is applied after the step, which held them; Phi's
        // dynamic columns integrate the decay within it, a gain difference of dt / (2 tau),
        // 0.5% at 2 s.)
        for (b, decay) in self.aero_bias.iter_mut().zip(decay.aero) {
            *b *= decay;
        }
        if self.tuning.gust_coupling {
            // The air mass's reversion moves the air-relative velocity, not the aircraft.
            self.v_body_mps -= c.transpose() * (self.air_mass_velocity_ned_mps() - air_before);
        }
        // Settled now if another row of this interval would not fit.
        if self.step_would_pass_longest(dt_s) {
            self.settle_covariance();
        }
    }

    /// Whether a row of `dt_s` would take the covariance step in progress past the longest.
    fn step_would_pass_longest(&self, dt_s: f64) -> bool {
        self.covariance_step
            .as_ref()
            .is_some_and(|step| step.dt_s + dt_s > self.covariance_step_s + 1e-9)
    }

    /// Brings the covariance up to the state: the covariance step in progress is taken now
    /// (nothing where none is). Every update, and every reading of the covariance that must
    /// be of this instant, comes after it.
    ///
    /// `P = Phi P Phi' + Q_d`, `Phi = exp(F T)` (C.1) over the step's time `T` with the time
    /// mean of its rows' Jacobians (see [`CovarianceStep`]), input noise as per-sample white
    /// noise through `Gamma = (I + F dt / 2) G dt` (C.9) for each row, Gauss-Markov driving
    /// noise by the trapezoid rule.
    pub fn settle_covariance(&mut self) {
        let Some(step) = self.covariance_step.take().map(|sum| sum.mean()) else {
            return;
        };
        self.covariance_steps += 1;
        let dt_s = step.dt_s;
        let t = &self.tuning;
        let transition = Transition::new(step.f_dd, &step.k_air, dt_s, t);
        let noise = DrivingNoise::new(t, &step, &self.f1_att_cov, &self.rate_disturbance_psd);
        // Trapezoid rule for the driving noise, Q_d = (Phi Q Phi' + Q) dt / 2, folded into
        // one transition: P = Phi (P + Q dt / 2) Phi' + Q dt / 2.
        let add_half_q = |p: &mut ErrorCovariance| noise.add_to(p, 0.5 * dt_s);
        add_half_q(&mut self.p);
        transition.apply(&mut self.p);
        add_half_q(&mut self.p);
        // The measured inputs' noise, per sample, through Gamma = (I + F dt / 2) G dt (C.9);
        // G has rows in the dynamic block only. Over several rows, the noise of row k is
        // carried on through the rows after it: to first order in `F` the step's sum is
        // `M (sum_k G_k Q_k G_k' dt_k^2) M'` with `M = I + F T / 2`, the propagation to the
        // step's middle on average over its rows.
        let m = (Dyn9::identity() + transition.f_dd * (0.5 * dt_s))
            .fixed_columns::<6>(0)
            .into_owned();
        let input_noise = if step.rows == 1 {
            let gamma = m * step.b * dt_s;
            gamma * step.input_cov * gamma.transpose()
        } else {
            m * step.input_noise_sum * m.transpose()
        };
        let mut dd = self.p.fixed_view_mut::<9, 9>(0, 0);
        dd += input_noise;
        crate::kalman::symmetrize(&mut self.p);
    }

    /// How the air mass's reversion to its mean drives the air-relative velocity (with
    /// `gust_coupling`; zeros without). The vertical wind and the gust revert as
    /// `W_D_dot = -W_D / tau_D`, `G_dot = -G / tau_G`; the air mass moving under the aircraft
    /// changes the air-relative velocity by the opposite amount,
    /// `V_B_dot += C_body_ned x` with `x = [G_N / tau_G, G_E / tau_G, W_D / tau_D]`. So
    /// `F[V_B, [W_D, G_N, G_E]] = C_body_ned [e_D / tau_D, e_N / tau_G, e_E / tau_G]` (`K`,
    /// the first return: the only non-zero rows) and, with the NED attitude error as in (C.5),
    /// `F[V_B, eps] += C_body_ned [x x]` (the second).
    fn air_mass_coupling(&self, c_ned_body: &Matrix3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
        let t = &self.tuning;
        if !t.gust_coupling {
            return (Matrix3::zeros(), Matrix3::zeros());
        }
        let c_bn = c_ned_body.transpose();
        let (inv_d, inv_g) = (1.0 / t.wind_d.tau_s, 1.0 / t.wind_gust_ne.tau_s);
        let k = Matrix3::from_columns(&[
            c_bn.column(2) * inv_d,
            c_bn.column(0) * inv_g,
            c_bn.column(1) * inv_g,
        ]);
        let x = Vector3::new(
            self.gust_ne_mps.x * inv_g,
            self.gust_ne_mps.y * inv_g,
            self.wind_ned_mps.z * inv_d,
        );
        (k, c_bn * x.cross_matrix())
    }

    /// The continuous error-state Jacobian F (C.2)-(C.7), extended with the pseudo-wind,
    /// correlated attitude error, `b_Aero`, gust and pitch-mean columns, and the air mass's
    /// coupling into
    /// `V_B` ([`AirDataFilter::air_mass_coupling`]) (the tests' reference; the filter uses its
    /// blocks, see [`Transition`]).
    #[cfg(test)]
    fn jacobian(&self, model: &ModelDynamics, c_ned_body: &Matrix3<f64>) -> ErrorCovariance {
        let mut f = ErrorCovariance::zeros();
        f.fixed_view_mut::<9, 9>(0, 0)
            .copy_from(&model.dynamic_jacobian(c_ned_body, &self.v_body_mps, &self.omega_radps));
        let (k_air, f_vel_att) = self.air_mass_coupling(c_ned_body);
        let mut b = f.fixed_view_mut::<3, 3>(ix::VEL, ix::ATT);
        b += f_vel_att;
        for (j, &col) in AIR_MASS.iter().enumerate() {
            for i in 0..3 {
                f[(ix::VEL + i, col)] = k_air[(i, j)];
            }
        }
        for k in 0..3 {
            f[(ix::ATT_CORR + k, ix::ATT_CORR + k)] = -1.0 / self.tuning.attitude_correlated.tau_s;
            f[(ix::VEL + k, ix::AERO_FORCE + k)] = 1.0;
            f[(ix::RATE + k, ix::AERO_MOMENT + k)] = 1.0;
        }
        // The pitch moment's mean adds to M_b (3.46).
        f[(ix::RATE + 1, ix::PITCH_MEAN)] = 1.0;
        f[(ix::WIND + 2, ix::WIND + 2)] = -1.0 / self.tuning.wind_d.tau_s;
        for k in 0..2 {
            f[(ix::GUST + k, ix::GUST + k)] = -1.0 / self.tuning.wind_gust_ne.tau_s;
        }
        if self.tuning.aero_bias_reverts {
            for (k, g) in self.tuning.aero_bias_settings().iter().enumerate() {
                f[(ix::AERO_FORCE + k, ix::AERO_FORCE + k)] = -1.0 / g.tau_s;
            }
        }
        f
    }

    /// Measurement update on Filter 1's velocity and attitude (4.16)-(4.27).
    ///
    /// $$ \delta y_{GS} = V_N|_{F1} - (\hat C_{NB}\hat V_B + \hat W_N + \hat G),\quad
    ///    \delta y_{att} = \log(C_{NB}|_{F1}\,\hat C_{NB}^\top) - \hat b_{att} $$
    /// $$ H = \begin{bmatrix} \hat C_{NB} & 0 & -[(\hat C_{NB}\hat V_B)\times] & I & 0 & 0 & E & 0\\
    ///                        0 & 0 & I & 0 & I & 0 & 0 & 0 \end{bmatrix} \quad (4.23) $$
    ///
    /// with `E = [I_2; 0]` placing the horizontal gust (the gust column is ours; the last,
    /// the pitch moment's mean, is zero).
    ///
    /// (4.23) prints `+[(C V) x]` for the thesis's opposite attitude-error sign.
    ///
    /// Gated at `gate_chi2`. A filter whose model has drifted (a manoeuvre it does not
    /// describe) would otherwise reject every later update and never come back; so after
    /// `recover_after_rejections` rejections in a row the covariance is scaled up until the
    /// innovation is as likely as its degrees of freedom say, `nu' (l H P H' + R)^-1 nu = 6`,
    /// and the update is applied ([`Innovation::inflated`] says so).
    pub fn update_nav(&mut self, nav: &NavMeasurement) -> Innovation {
        self.settle_covariance();
        let (nu, H, R) = self.nav_innovation(nav);
        self.f1_att_cov = nav.cov.fixed_view::<3, 3>(3, 3).into_owned();
        let share = self.tuning.filter1_attitude_correlated_share;
        if share > 0.0 {
            self.cap_correlated_attitude(share);
        }
        let mut innovation = self.apply_update(&nu, &H, &R, self.tuning.gate_chi2, false);
        if innovation.accepted {
            self.nav_rejections_in_a_row = 0;
        } else {
            self.nav_rejections_in_a_row += 1;
            if self.nav_rejections_in_a_row >= self.tuning.recover_after_rejections {
                let hph = H * self.p * H.transpose();
                if let Some(scale) = consistent_scale(&nu, &hph, &R) {
                    self.p *= scale;
                    let tested = innovation.nis;
                    innovation = self.apply_update(&nu, &H, &R, f64::INFINITY, true);
                    // The NIS the gate rejected, not the one the inflation made consistent:
                    // the evidence the consistency test needs.
                    innovation.nis = tested;
                    self.nav_rejections_in_a_row = 0;
                }
            }
        }
        innovation
    }

    /// The velocity-and-attitude innovation `nu`, its Jacobian `H` (4.23) and its noise `R`
    /// (4.18), as [`AirDataFilter::update_nav`] takes them.
    fn nav_innovation(
        &self,
        nav: &NavMeasurement,
    ) -> (
        SVector<f64, 6>,
        SMatrix<f64, 6, { ix::N }>,
        SMatrix<f64, 6, 6>,
    ) {
        let c = self.quat_ned_body.to_rotation_matrix().into_inner();
        let v_ned_air = c * self.v_body_mps;
        let mut nu = SVector::<f64, 6>::zeros();
        nu.fixed_rows_mut::<3>(0)
            .copy_from(&(nav.v_ned_mps - (v_ned_air + self.air_mass_velocity_ned_mps())));
        let rot = (nav.quat_ned_body * self.quat_ned_body.inverse()).scaled_axis();
        nu.fixed_rows_mut::<3>(3)
            .copy_from(&(rot - self.att_corr_rad));
        let mut H = SMatrix::<f64, 6, { ix::N }>::zeros();
        H.fixed_view_mut::<3, 3>(0, ix::VEL).copy_from(&c);
        H.fixed_view_mut::<3, 3>(0, ix::ATT)
            .copy_from(&(-v_ned_air.cross_matrix()));
        H.fixed_view_mut::<3, 3>(0, ix::WIND).fill_with_identity();
        H.fixed_view_mut::<2, 2>(0, ix::GUST).fill_with_identity();
        H.fixed_view_mut::<3, 3>(3, ix::ATT).fill_with_identity();
        H.fixed_view_mut::<3, 3>(3, ix::ATT_CORR)
            .fill_with_identity();
        let cov = nav.cov.fixed_view::<6, 6>(0, 0);
        // With a correlated share s of Filter 1's attitude error carried by b_att, the white
        // part is R = (1 - s) R_F1 + s [R_vv 0; 0 0]: the velocity error whole, the attitude
        // error and its correlation with the velocity error scaled by 1 - s (positive
        // definite as a sum of a positive definite and a semidefinite matrix).
        let share = self.tuning.filter1_attitude_correlated_share;
        let mut R = 0.5 * (cov + cov.transpose()) * (1.0 - share);
        let mut vv = R.fixed_view_mut::<3, 3>(0, 0);
        vv += cov.fixed_view::<3, 3>(0, 0) * share;
        (nu, H, R)
    }

    /// What this filter predicts of Filter 1's next velocity and attitude, before any update
    /// on them: the innovation `nu` and its covariance `S = H P H' + R` (their likelihood
    /// under this filter's tuning, for [`crate::AirMassModes`]).
    pub fn nav_prediction(&self, nav: &NavMeasurement) -> (SVector<f64, 6>, SMatrix<f64, 6, 6>) {
        debug_assert!(
            self.covariance_step.is_none(),
            "the covariance is settled before a prediction of Filter 1's solution"
        );
        let (nu, H, R) = self.nav_innovation(nav);
        (nu, H * self.p * H.transpose() + R)
    }

    /// When Filter 1's attitude variance about an NED axis has fallen to a quarter of what it
    /// was (its heading converging in the first turn, from the 15 deg the alignment leaves),
    /// its error is now within that sigma, whatever it was before: a pseudo-measurement
    /// `b_att = 0` with variance `p t / (p - t)` brings the `b_att` variance `p` down to
    /// `t = share x P1` on that axis. Without it the prior set when Filter 2 started would
    /// shrink only with the correlation time, and the model's error would move the heading
    /// within it meanwhile. Only on such falls: a pseudo-measurement at every update would
    /// count Filter 1's information over and over.
    fn cap_correlated_attitude(&mut self, share: f64) {
        for k in 0..3 {
            let var_f1 = self.f1_att_cov[(k, k)];
            let fell = var_f1 < 0.25 * self.f1_att_var_at_cap[k];
            if !fell {
                continue;
            }
            self.f1_att_var_at_cap[k] = var_f1;
            let i = ix::ATT_CORR + k;
            let p = self.p[(i, i)];
            let t = share * var_f1;
            if !(p > t && t > 0.0) {
                continue;
            }
            let mut H = SMatrix::<f64, 1, { ix::N }>::zeros();
            H[(0, i)] = 1.0;
            let nu = SVector::<f64, 1>::new(-self.att_corr_rad[k]);
            let R = SMatrix::<f64, 1, 1>::new(p * t / (p - t));
            self.apply_update(&nu, &H, &R, f64::INFINITY, false);
        }
    }

    /// Update on Filter 1's bias-corrected specific force against the model's force rows
    /// (an extension of the thesis's measurement (4.14)). The model predicts
    ///
    /// $$ f_B = \dot V_B - g_B + \omega\times V_B
    ///      = A_{VV}\delta V + A_{V\omega}\delta\omega + B_V\delta U + b_V - \bar g_B
    ///        + \omega\times V_B + b_{Aero,V} $$
    ///
    /// (the attitude cancels: gravity is not felt by an accelerometer), so
    /// `H = [A_VV + [omega x], A_Vw - [V_B x], 0, 0, 0, I, 0, 0]` (the moments, and so the
    /// pitch moment's mean, do not enter the force rows). The measured inputs' noise
    /// enters the prediction: `R = R_F1 + B_V Q_U B_V'`. Filter 1's accelerometer-bias error
    /// is constant over minutes, like model error, and is taken up by `b_Aero`.
    pub fn update_specific_force(
        &mut self,
        model: &ModelDynamics,
        nav: &NavMeasurement,
        u: &Inputs,
    ) -> Innovation {
        self.settle_covariance();
        let (nu, H, R) = self.force_innovation(model, nav, u);
        self.apply_update(&nu, &H, &R, self.tuning.gate_chi2_force, false)
    }

    /// The specific-force innovation, its Jacobian and its noise, as
    /// [`AirDataFilter::update_specific_force`] takes them.
    fn force_innovation(
        &self,
        model: &ModelDynamics,
        nav: &NavMeasurement,
        u: &Inputs,
    ) -> (Vector3<f64>, SMatrix<f64, 3, { ix::N }>, Matrix3<f64>) {
        let f_pred = model.specific_force(
            &self.v_body_mps,
            &self.omega_radps,
            &self.quat_ned_body,
            u,
            &self.aero_bias_total(),
        );
        let nu = nav.f_body_mps2 - f_pred;
        let (d_vel, d_rate) = model.specific_force_jacobian(&self.v_body_mps, &self.omega_radps);
        let mut H = SMatrix::<f64, 3, { ix::N }>::zeros();
        H.fixed_view_mut::<3, 3>(0, ix::VEL).copy_from(&d_vel);
        H.fixed_view_mut::<3, 3>(0, ix::RATE).copy_from(&d_rate);
        H.fixed_view_mut::<3, 3>(0, ix::AERO_FORCE)
            .fill_with_identity();
        let b_v = model.b.fixed_rows::<3>(0);
        let cov = nav.cov.fixed_view::<3, 3>(6, 6);
        let R = 0.5 * (cov + cov.transpose())
            + b_v * self.input_noise.covariance() * b_v.transpose()
            + Matrix3::from_diagonal(
                &Vector3::from(self.tuning.specific_force_model_std_mps2).map(|s| s * s),
            );
        (nu, H, R)
    }

    /// Gated Joseph-form update with innovation `nu`, Jacobian `H`, noise `R`, then the
    /// error reset.
    fn apply_update<const M: usize>(
        &mut self,
        nu: &SVector<f64, M>,
        H: &SMatrix<f64, M, { ix::N }>,
        R: &SMatrix<f64, M, M>,
        gate_chi2: f64,
        inflated: bool,
    ) -> Innovation {
        let (dx, mut innovation) = joseph_update(&mut self.p, nu, H, R, gate_chi2);
        if let Some(dx) = dx {
            self.inject(&dx);
            innovation.inflated = inflated;
        }
        innovation
    }

    /// Error reset (4.27).
    fn inject(&mut self, dx: &ErrorVector) {
        self.v_body_mps += dx.fixed_rows::<3>(ix::VEL);
        self.omega_radps += dx.fixed_rows::<3>(ix::RATE);
        let eps: Vector3<f64> = dx.fixed_rows::<3>(ix::ATT).into_owned();
        self.quat_ned_body = UnitQuaternion::from_scaled_axis(eps) * self.quat_ned_body;
        self.wind_ned_mps += dx.fixed_rows::<3>(ix::WIND);
        self.att_corr_rad += dx.fixed_rows::<3>(ix::ATT_CORR);
        self.aero_bias += dx.fixed_rows::<6>(ix::AERO_FORCE);
        self.gust_ne_mps += dx.fixed_rows::<2>(ix::GUST);
        self.pitch_moment_mean_radps2 += dx[ix::PITCH_MEAN];
    }

    /// The aero biases the model is driven with: `b_Aero` with the pitch moment's constant
    /// mean added to `M_b` (3.46).
    fn aero_bias_total(&self) -> SVector<f64, 6> {
        let mut b = self.aero_bias;
        b[M_B_SLOT] += self.pitch_moment_mean_radps2;
        b
    }

    /// The air mass's velocity, NED \[m/s\]: the pseudo-wind plus the horizontal gust.
    fn air_mass_velocity_ned_mps(&self) -> Vector3<f64> {
        self.wind_ned_mps + Vector3::new(self.gust_ne_mps.x, self.gust_ne_mps.y, 0.0)
    }

    /// The covariances the air data are made of, `V_B`'s and the air mass's, carried from the
    /// last covariance step to this row by the covariance's differential equation to first
    /// order, `P(tau) = P + tau (F P + P F' + Q)` over the blocks they need, with the step's
    /// `F`, and the per-row input noise of the rows since (see
    /// [`AirDataFilter::settle_covariance`]). Without it the 1-sigma of the rows between two
    /// steps would be the last step's, short of the growth since.
    fn carried_forward(&self, step: &CovarianceStep) -> (Matrix3<f64>, Matrix3<f64>) {
        let tau = step.dt_s;
        let p = &self.p;
        let t = &self.tuning;
        // F's V_B rows: F_dd's, the air mass's coupling K over [W_D, G_N, G_E], and the
        // force biases' identity.
        let p_v = p.fixed_columns::<3>(ix::VEL);
        let mut p_air_v = Matrix3::zeros();
        for (r, k) in [ix::WIND + 2, ix::GUST, ix::GUST + 1]
            .into_iter()
            .enumerate()
        {
            p_air_v.set_row(r, &p_v.row(k));
        }
        let f_p = step.f_dd.fixed_rows::<3>(ix::VEL) * p_v.fixed_rows::<9>(0)
            + step.k_air * p_air_v
            + p_v.fixed_rows::<3>(ix::AERO_FORCE);
        let mut p_vv = p_v.fixed_rows::<3>(ix::VEL) + (f_p + f_p.transpose()) * tau;
        if t.gust_coupling {
            p_vv += gust_coupling_velocity_noise(t, &step.c_ned_body) * tau;
        }
        // The input noise of the rows since, each `(B dt) Q (B dt)'` to first order.
        p_vv += step.input_noise_sum.fixed_view::<3, 3>(0, 0);
        // The air mass's states revert on their own (F = -diag(lambda), no other state drives
        // them): their block grows as P_ij + tau (Q_ij - (lambda_i + lambda_j) P_ij).
        let (rate, q) = air_mass_rates_and_psd(t);
        let mut p_air = air_mass_block(p);
        for i in 0..5 {
            for j in 0..5 {
                p_air[(i, j)] *= 1.0 - tau * (rate[i] + rate[j]);
            }
            p_air[(i, i)] += tau * q[i];
        }
        (p_vv, air_mass_velocity_cov(&p_air))
    }

    /// Error covariance P (24x24, layout [`idx2`]) as of the last covariance step: within a
    /// step, [`AirDataFilter::settle_covariance`] brings it to this row.
    pub fn covariance(&self) -> &SMatrix<f64, { ix::N }, { ix::N }> {
        &self.p
    }

    /// Restarts from `donor`'s state and covariance, keeping this filter's tuning: where a
    /// mode of [`crate::AirMassModes`] has broken down. The states this tuning leaves out
    /// take no part: the donor's gust is folded into the pseudo-wind (the air mass's
    /// velocity, which is what is measured, is kept) and its pitch-moment mean into `M_b`,
    /// with `P <- T P T'` for that change of variables and the left-out rows and columns
    /// zeroed.
    pub(crate) fn restart_from(&mut self, donor: &Self) {
        self.v_body_mps = donor.v_body_mps;
        self.omega_radps = donor.omega_radps;
        self.quat_ned_body = donor.quat_ned_body;
        self.wind_ned_mps = donor.wind_ned_mps;
        self.att_corr_rad = donor.att_corr_rad;
        self.aero_bias = donor.aero_bias;
        self.gust_ne_mps = donor.gust_ne_mps;
        self.pitch_moment_mean_radps2 = donor.pitch_moment_mean_radps2;
        self.p = donor.p;
        self.covariance_step.clone_from(&donor.covariance_step);
        self.nav_rejections_in_a_row = 0;
        let mut fold = ErrorCovariance::identity();
        let mut left_out = [false; ix::N];
        if self.tuning.wind_gust_ne.std == 0.0 {
            for k in 0..2 {
                fold[(ix::WIND + k, ix::GUST + k)] = 1.0;
                left_out[ix::GUST + k] = true;
            }
            self.wind_ned_mps.x += self.gust_ne_mps.x;
            self.wind_ned_mps.y += self.gust_ne_mps.y;
            self.gust_ne_mps = Vector2::zeros();
        }
        if self.tuning.aero_pitch_moment_mean_std_radps2 == 0.0 {
            fold[(ix::AERO_MOMENT + 1, ix::PITCH_MEAN)] = 1.0;
            left_out[ix::PITCH_MEAN] = true;
            self.aero_bias[M_B_SLOT] += self.pitch_moment_mean_radps2;
            self.pitch_moment_mean_radps2 = 0.0;
        }
        if left_out.contains(&true) {
            self.p = fold * self.p * fold.transpose();
            for i in (0..ix::N).filter(|&i| left_out[i]) {
                self.p.row_mut(i).fill(0.0);
                self.p.column_mut(i).fill(0.0);
            }
        }
    }

    /// Sets the 1-sigma of the air mass's gust and vertical wind \[m/s\] (their correlation
    /// times and the rest of the tuning kept), from the next covariance step on: the settled
    /// step was taken with the old ones.
    pub fn set_air_mass_std(&mut self, gust_ne_std_mps: f64, vertical_std_mps: f64) {
        self.settle_covariance();
        self.tuning.wind_gust_ne.std = gust_ne_std_mps;
        self.tuning.wind_d.std = vertical_std_mps;
    }

    /// Sets the white angular-acceleration noise on the body-rate rows (`[p, q, r]`,
    /// rad^2/s^3; see [`crate::AirMassModes`]), from the next covariance step on.
    pub fn set_rate_disturbance(&mut self, psd_rad2ps3: Vector3<f64>) {
        self.settle_covariance();
        self.rate_disturbance_psd = psd_rad2ps3;
    }

    /// The white angular-acceleration noise on the body-rate rows \[rad^2/s^3\].
    pub fn rate_disturbance_psd(&self) -> Vector3<f64> {
        self.rate_disturbance_psd
    }

    /// Direction cosines from NED to body axes at the current attitude.
    pub(crate) fn c_body_ned(&self) -> Matrix3<f64> {
        self.quat_ned_body
            .inverse()
            .to_rotation_matrix()
            .into_inner()
    }

    /// The tuning this filter runs with.
    pub fn tuning(&self) -> &AirDataTuning {
        &self.tuning
    }

    /// Whether every variance is finite and non-negative.
    pub fn is_healthy(&self) -> bool {
        self.p.diagonal().iter().all(|v| v.is_finite() && *v >= 0.0)
            && self.v_body_mps.iter().all(|v| v.is_finite())
    }

    /// V, alpha, beta and wind with their 1-sigma. Within a covariance step, the covariances
    /// they come from are carried forward from its start to this row to first order
    /// (`P + tau (F P + P F' + Q)` over their blocks).
    pub fn estimate(&self) -> AirDataEstimate {
        self.air_state().estimate()
    }

    /// The states the air data solution is made of, with their covariances.
    pub(crate) fn air_state(&self) -> AirState {
        let (p_vv, air_mass_cov) = match &self.covariance_step {
            None => (
                self.p.fixed_view::<3, 3>(ix::VEL, ix::VEL).into_owned(),
                air_mass_velocity_cov(&air_mass_block(&self.p)),
            ),
            Some(sum) => self.carried_forward(&sum.mean()),
        };
        AirState {
            v_body_mps: self.v_body_mps,
            p_vv,
            air_mass_ned_mps: self.air_mass_velocity_ned_mps(),
            air_mass_cov,
            omega_body_radps: self.omega_radps,
            quat_ned_body: self.quat_ned_body,
            aero_bias: self.aero_bias_total(),
        }
    }
}

/// What [`AirDataEstimate`] is computed from: the air-relative body velocity and the air
/// mass's velocity with their covariances, and the rest as they stand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AirState {
    /// Air-relative body velocity \[m/s, body\].
    pub v_body_mps: Vector3<f64>,
    /// Its covariance \[m^2/s^2\].
    pub p_vv: Matrix3<f64>,
    /// The air mass's velocity (pseudo-wind plus gust), NED \[m/s\].
    pub air_mass_ned_mps: Vector3<f64>,
    /// Its covariance \[m^2/s^2\].
    pub air_mass_cov: Matrix3<f64>,
    /// Body rates \[rad/s\].
    pub omega_body_radps: Vector3<f64>,
    /// Attitude.
    pub quat_ned_body: UnitQuaternion<f64>,
    /// Aerodynamic biases the model is driven with \[m/s^2, rad/s^2\].
    pub aero_bias: SVector<f64, 6>,
}

impl AirState {
    /// V, alpha, beta and the wind with their 1-sigma.
    pub fn estimate(&self) -> AirDataEstimate {
        AirDataEstimate::from_state(
            &self.v_body_mps,
            &self.p_vv,
            &self.air_mass_ned_mps,
            &self.air_mass_cov,
            &self.omega_body_radps,
            &self.quat_ned_body,
            &self.aero_bias,
        )
    }
}

impl AirDataEstimate {
    /// V, alpha, beta with their 1-sigma by first-order propagation of the body-velocity
    /// covariance `p_vv`, and the wind with its 1-sigma from `wind_cov`.
    ///
    /// $$ \frac{\partial V}{\partial V_B} = \frac{V_B^\top}{V},\quad
    ///    \frac{\partial\alpha}{\partial(u,w)} = \frac{(-w,\ u)}{u^2+w^2},\quad
    ///    \frac{\partial\beta}{\partial V_B} = \frac{e_y^\top - (v/V^2) V_B^\top}{V\cos\beta} $$
    pub fn from_state(
        v_body_mps: &Vector3<f64>,
        p_vv: &Matrix3<f64>,
        wind_ned_mps: &Vector3<f64>,
        wind_cov: &Matrix3<f64>,
        omega_body_radps: &Vector3<f64>,
        quat_ned_body: &UnitQuaternion<f64>,
        aero_bias: &SVector<f64, 6>,
    ) -> Self {
        let vb = *v_body_mps;
        let (u, v, w) = (vb.x, vb.y, vb.z);
        let speed = vb.norm().max(1e-6);
        let uw2 = (u * u + w * w).max(1e-12);
        let beta = (v / speed).clamp(-1.0, 1.0).asin();
        let j_v = vb.transpose() / speed;
        let j_a = RowVector3::new(-w / uw2, 0.0, u / uw2);
        let j_b = (RowVector3::new(0.0, 1.0, 0.0) - vb.transpose() * (v / (speed * speed)))
            / (speed * beta.cos().max(1e-6));
        let sigma = |j: &RowVector3<f64>| (j * p_vv * j.transpose())[(0, 0)].max(0.0).sqrt();
        Self {
            airspeed_mps: speed,
            alpha_rad: w.atan2(u),
            beta_rad: beta,
            airspeed_sigma_mps: sigma(&j_v),
            alpha_sigma_rad: sigma(&j_a),
            beta_sigma_rad: sigma(&j_b),
            wind_ned_mps: *wind_ned_mps,
            wind_sigma_mps: wind_cov.diagonal().map(|x| x.max(0.0).sqrt()),
            v_body_mps: vb,
            omega_body_radps: *omega_body_radps,
            euler: euler_from_quat_ned_body(quat_ned_body),
            aero_bias: *aero_bias,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gravity_body_mps2;
    use aerofit_flightsim::{TrimSpec, airframes, linear_model, trim};

    fn model() -> ModelDynamics {
        let af = airframes::ultrastick120();
        let spec = TrimSpec::straight_and_level(19.0, 300.0);
        let m = linear_model(&af, &trim(&af, &spec).expect("19 m/s trims"));
        ModelDynamics::from_model(&m, "us120").unwrap().0
    }

    /// A filter away from trim: 30 deg bank, rolling and yawing, with wind and biases set.
    fn filter(model: &ModelDynamics) -> AirDataFilter {
        let nav = NavMeasurement {
            v_ned_mps: Vector3::new(15.0, 9.0, -1.0),
            quat_ned_body: UnitQuaternion::from_euler_angles(0.5, 0.1, 0.8),
            omega_body_radps: Vector3::new(0.2, 0.1, 0.3),
            f_body_mps2: Vector3::zeros(),
            cov: SMatrix::<f64, 9, 9>::identity() * 1e-4,
        };
        let mut f =
            AirDataFilter::new(AirDataTuning::default(), model, &nav, &nav.omega_body_radps);
        f.v_body_mps = Vector3::new(18.0, 1.0, 2.0);
        f.wind_ned_mps = Vector3::new(2.0, -1.0, 0.3);
        f.att_corr_rad = Vector3::new(1e-3, -2e-3, 3e-3);
        f.aero_bias = SVector::<f64, 6>::from_column_slice(&[0.1, -0.2, 0.3, 0.01, -0.02, 0.03]);
        f.gust_ne_mps = Vector2::new(0.4, -0.3);
        f.tuning.wind_gust_ne = crate::tuning::GaussMarkov {
            std: 0.7,
            tau_s: 5.0,
        };
        f
    }

    /// Column `j` of the time update's transition by central differences: the filter moved
    /// by `+-eps` along error direction `j`, each predicted one step of `dt`.
    fn time_update_column(
        base: &AirDataFilter,
        m: &ModelDynamics,
        u: &Inputs,
        dt: f64,
        j: usize,
        eps: f64,
    ) -> ErrorVector {
        let mut dx = ErrorVector::zeros();
        dx[j] = eps;
        let (mut plus, mut minus) = (base.clone(), base.clone());
        plus.inject(&dx);
        minus.inject(&(-dx));
        plus.predict(m, u, dt);
        minus.predict(m, u, dt);
        error_between(&plus, &minus) / (2.0 * eps)
    }

    fn error_between(a: &AirDataFilter, b: &AirDataFilter) -> ErrorVector {
        let mut e = ErrorVector::zeros();
        e.fixed_rows_mut::<3>(ix::VEL)
            .copy_from(&(a.v_body_mps - b.v_body_mps));
        e.fixed_rows_mut::<3>(ix::RATE)
            .copy_from(&(a.omega_radps - b.omega_radps));
        e.fixed_rows_mut::<3>(ix::ATT)
            .copy_from(&(a.quat_ned_body * b.quat_ned_body.inverse()).scaled_axis());
        e.fixed_rows_mut::<3>(ix::WIND)
            .copy_from(&(a.wind_ned_mps - b.wind_ned_mps));
        e.fixed_rows_mut::<3>(ix::ATT_CORR)
            .copy_from(&(a.att_corr_rad - b.att_corr_rad));
        e.fixed_rows_mut::<6>(ix::AERO_FORCE)
            .copy_from(&(a.aero_bias - b.aero_bias));
        e.fixed_rows_mut::<2>(ix::GUST)
            .copy_from(&(a.gust_ne_mps - b.gust_ne_mps));
        e[ix::PITCH_MEAN] = a.pitch_moment_mean_radps2 - b.pitch_moment_mean_radps2;
        e
    }

    /// [`filter`] without input noise: the per-sample noise of the measured inputs depends
    /// on the row rate by design, so without it every stepping solves the same equation.
    fn filter_without_input_noise(model: &ModelDynamics) -> AirDataFilter {
        let mut f = filter(model);
        let mut quiet = f.tuning.clone();
        quiet.surface_noise_std_rad = 0.0;
        quiet.rpm_noise_std = 0.0;
        f.input_noise = InputNoise::new(&quiet);
        f
    }

    /// `rows` time updates of `dt`, the covariance stepped over up to `step_s`.
    fn stepped(
        base: &AirDataFilter,
        m: &ModelDynamics,
        step_s: f64,
        dt: f64,
        rows: usize,
    ) -> AirDataFilter {
        let mut f = base.clone();
        f.set_covariance_step_s(step_s);
        for _ in 0..rows {
            f.predict(m, &m.u_trim, dt);
        }
        f
    }

    /// Largest relative difference of the dynamic states' variances.
    fn dynamic_variance_error(f: &AirDataFilter, reference: &AirDataFilter) -> f64 {
        (0..9)
            .map(|k| ((f.p[(k, k)] - reference.p[(k, k)]) / reference.p[(k, k)]).abs())
            .fold(0.0, f64::max)
    }

    /// Over an update interval (0.4 s) away from trim (banked, rolling and yawing), steps of
    /// three 20 ms rows follow the covariance's equation `P_dot = F P + P F' + Q`, solved
    /// here by steps of 2 ms (a hundredth of the rows' discretisation error), as closely as
    /// steps of one row: within 0.25% on every dynamic state's variance. (With the Jacobian
    /// and the model's parameter error held at the step's first row instead of their mean
    /// over its rows, the attitude's variance was three times as far off.)
    #[test]
    fn covariance_steps_of_several_rows_follow_the_covariance_equation() {
        let m = model();
        let base = filter_without_input_noise(&m);
        let dt = 0.02;
        let mut fine = stepped(&base, &m, 0.0, dt / 10.0, 200);
        let mut per_row = stepped(&base, &m, 0.0, dt, 20);
        let mut three = stepped(&base, &m, 3.0 * dt, dt, 20);
        for f in [&mut fine, &mut per_row, &mut three] {
            f.settle_covariance();
        }
        // Six steps of three rows and one of the two left.
        assert_eq!(three.covariance_steps(), 7);
        let (e1, e3) = (
            dynamic_variance_error(&per_row, &fine),
            dynamic_variance_error(&three, &fine),
        );
        eprintln!("largest relative variance error: per row {e1:.2e}, three rows {e3:.2e}");
        assert!(e3 <= 1.5 * e1, "three-row steps: {e3:.2e} against {e1:.2e}");
    }

    /// Rows of uneven intervals: a row that would take the step past the longest settles it
    /// first (0.02 + 0.02, then the 0.1 s row alone, then three 0.02 s rows), each row's
    /// Jacobian weighs by its interval, and the input noise is each row's own: the variances
    /// stay within 0.5% of stepping every row.
    #[test]
    fn uneven_rows_end_a_step_before_it_would_pass_the_longest() {
        let m = model();
        let base = filter(&m);
        let intervals = [0.02, 0.02, 0.1, 0.02, 0.02, 0.02];
        let run = |step_s: f64| {
            let mut f = base.clone();
            f.set_covariance_step_s(step_s);
            for dt in intervals {
                f.predict(&m, &m.u_trim, dt);
            }
            f.settle_covariance();
            f
        };
        let (per_row, stepped) = (run(0.0), run(0.063));
        assert_eq!(stepped.covariance_steps(), 3);
        let error = dynamic_variance_error(&stepped, &per_row);
        eprintln!("uneven rows: {error:.2e}");
        // (A step that took the 0.1 s row in after two of 0.02 s, at equal weights and with
        // the input noise of even rows, was 3.4% off.)
        assert!(error < 5e-3, "{error:.2e}");
    }

    /// A surface frozen on the third row of a three-row step raises the input noise of that
    /// row only, as stepping every row does.
    #[test]
    fn a_surface_frozen_within_a_step_raises_the_noise_of_its_rows_only() {
        let m = model();
        let base = filter(&m);
        let run = |step_s: f64| {
            let mut f = base.clone();
            f.set_covariance_step_s(step_s);
            for row in 0..3 {
                f.set_input_frozen(0, row == 2);
                f.predict(&m, &m.u_trim, 0.02);
            }
            f.settle_covariance();
            f
        };
        let (per_row, stepped) = (run(0.0), run(0.06));
        assert_eq!(stepped.covariance_steps(), 1);
        let q = ix::RATE + 1;
        let error = (stepped.p[(q, q)] / per_row.p[(q, q)] - 1.0).abs();
        let all = dynamic_variance_error(&stepped, &per_row);
        eprintln!("frozen within a step: q {error:.2e}, all {all:.2e}");
        // (With the settle's input noise for every row of the step, q's was 5.1% high.)
        assert!(error < 5e-3 && all < 1e-2, "{error:.2e}, {all:.2e}");
    }

    /// Within a covariance step, the 1-sigma of V, alpha, beta and the wind are carried from
    /// its start to the row, to first order: against a filter stepping every row they err by
    /// a fraction of what the step's start would (a quarter at most, from the large initial
    /// covariance, which grows fastest), and the error is of second order, four times as
    /// large two rows in as one (a wrong first-order term would leave it growing as the row).
    #[test]
    fn the_sigma_within_a_covariance_step_is_carried_to_the_row() {
        let m = model();
        let base = filter(&m);
        let dt = 0.02;
        let sigmas = |e: &AirDataEstimate| {
            [
                e.airspeed_sigma_mps,
                e.alpha_sigma_rad,
                e.beta_sigma_rad,
                e.wind_sigma_mps[0],
                e.wind_sigma_mps[2],
            ]
        };
        let errors = |rows_in: usize| {
            let per_row = sigmas(&stepped(&base, &m, 0.0, dt, 3 + rows_in).estimate());
            let mut within = stepped(&base, &m, 3.0 * dt, dt, 3 + rows_in);
            assert!(
                within.covariance_step.is_some(),
                "{rows_in} rows into a step"
            );
            let carried = sigmas(&within.estimate());
            within.covariance_step = None;
            let held = sigmas(&within.estimate());
            std::array::from_fn::<_, 5, _>(|k| {
                (
                    (carried[k] / per_row[k] - 1.0).abs(),
                    (held[k] / per_row[k] - 1.0).abs(),
                )
            })
        };
        let (one, two) = (errors(1), errors(2));
        for (k, name) in ["V", "alpha", "beta", "wind N", "wind D"]
            .iter()
            .enumerate()
        {
            eprintln!(
                "{name}: carried {:.2e} / {:.2e}, held {:.2e} / {:.2e} (one / two rows in)",
                one[k].0, two[k].0, one[k].1, two[k].1
            );
            for (rows_in, (carried, held)) in [(1, one[k]), (2, two[k])] {
                assert!(
                    carried < 0.25 * held,
                    "{name}, {rows_in} rows in: {carried:.2e} against {held:.2e}"
                );
            }
            let order = two[k].0 / one[k].0;
            assert!(
                (3.0..6.0).contains(&order),
                "{name}: the error grows {order:.2}x from one row to two"
            );
        }
    }

    fn nav_with_attitude_sigma(sigma_rad: [f64; 3]) -> NavMeasurement {
        let mut cov = SMatrix::<f64, 9, 9>::identity() * 1e-4;
        for k in 0..3 {
            cov[(3 + k, 3 + k)] = sigma_rad[k].powi(2);
        }
        NavMeasurement {
            v_ned_mps: Vector3::new(19.0, 0.0, 0.0),
            quat_ned_body: UnitQuaternion::from_euler_angles(0.0, 0.08, 0.0),
            omega_body_radps: Vector3::zeros(),
            f_body_mps2: Vector3::zeros(),
            cov,
        }
    }

    /// The model's parameter error drives `b_Aero` by `2 s^2 / tau` times its variance at the
    /// state (`ModelErrorVariance::parameter`): over one step, the bias variances
    /// grow by that times `dt` more than without it (the bias block of `Phi` is the identity),
    /// and at the trim by nothing.
    #[test]
    fn the_models_parameter_error_drives_the_aero_bias_states() {
        let mut m = model();
        m.a6_std[(1, 3)] = 0.5; // Y_p
        m.a6_std[(4, 2)] = 0.05; // M_w
        m.b_std[(5, 2)] = 2.0; // N_dr
        let (scale, tau_s, dt_s) = (3.0, 2.0, 0.02);
        let run = |scale: f64, at_trim: bool| {
            let mut f = filter(&m);
            f.tuning.model_parameter_error_scale = scale;
            f.tuning.model_parameter_error_tau_s = tau_s;
            if at_trim {
                f.v_body_mps = m.v_trim_body_mps;
                f.omega_radps = m.omega_trim_radps;
            }
            let u = if at_trim {
                m.u_trim
            } else {
                m.u_trim + Inputs::new(0.0, 0.0, 0.03, 0.0)
            };
            let var = m
                .model_error_variance(
                    &f.v_body_mps,
                    &f.omega_radps,
                    &u,
                    f.tuning.model_extrapolation_error_scale,
                )
                .parameter;
            f.predict(&m, &u, dt_s);
            (f.p, var)
        };
        let (p_off, var) = run(0.0, false);
        let (p_on, _) = run(scale, false);
        assert!(var[1] > 0.0 && var[4] > 0.0 && var[5] > 0.0, "{var}");
        for k in 0..6 {
            let i = ix::AERO_FORCE + k;
            let grew = p_on[(i, i)] - p_off[(i, i)];
            let expected = 2.0 * scale * scale / tau_s * var[k] * dt_s;
            assert!(
                (grew - expected).abs() <= 1e-12 + 1e-9 * expected,
                "{k}: {grew} vs {expected}"
            );
        }
        let (p_off, _) = run(0.0, true);
        let (p_on, _) = run(scale, true);
        assert!((p_on - p_off).norm() < 1e-15);
    }

    /// With `wind_gust_ne.std` and `aero_pitch_moment_mean_std_radps2` at 0 (calm air) the
    /// gust and pitch-mean states stay at zero with zero variance through predictions and
    /// updates (`Transition::apply` leaves them out on that ground); with a gust, the wind
    /// the filter reports is the pseudo-wind plus the gust, and its variance
    /// `P_WW + P_GG + 2 P_WG` per axis.
    #[test]
    fn the_gust_states_are_inert_in_calm_air_and_add_to_the_wind_in_turbulence() {
        let m = model();
        let nav = nav_with_attitude_sigma([0.01, 0.01, 0.02]);
        let mut calm = AirDataFilter::new(AirDataTuning::default(), &m, &nav, &Vector3::zeros());
        for _ in 0..20 {
            calm.predict(&m, &m.u_trim, 0.02);
        }
        calm.update_nav(&nav);
        assert_eq!(calm.gust_ne_mps, Vector2::zeros());
        assert_eq!(calm.pitch_moment_mean_radps2.to_bits(), 0f64.to_bits());
        for i in 0..ix::N {
            for k in [ix::GUST, ix::GUST + 1, ix::PITCH_MEAN] {
                assert_eq!(calm.p[(k, i)].to_bits(), 0f64.to_bits());
            }
        }
        let rough = AirDataTuning::for_turbulence(crate::Turbulence::Light);
        let mut f = AirDataFilter::new(rough, &m, &nav, &Vector3::zeros());
        for _ in 0..20 {
            f.predict(&m, &m.u_trim, 0.02);
        }
        f.update_nav(&nav);
        f.gust_ne_mps = Vector2::new(0.5, -0.25);
        let e = f.estimate();
        assert!((e.wind_ned_mps - (f.wind_ned_mps + Vector3::new(0.5, -0.25, 0.0))).norm() < 1e-15);
        for k in 0..3 {
            let (w, g) = (ix::WIND + k, ix::GUST + k);
            let var = if k < 2 {
                f.p[(w, w)] + f.p[(g, g)] + 2.0 * f.p[(w, g)]
            } else {
                f.p[(w, w)]
            };
            assert!((e.wind_sigma_mps[k] - var.sqrt()).abs() < 1e-12, "axis {k}");
        }
        // The update correlates the mean and the gust (one velocity sees their sum).
        assert!(f.p[(ix::WIND, ix::GUST)] < 0.0);
    }

    /// The product past zeros is the general product to the bit, on the filter's own dynamic
    /// Jacobian (with its zero blocks) and on its square.
    #[test]
    fn the_product_past_zeros_is_the_general_product() {
        let m = model();
        let c = UnitQuaternion::from_euler_angles(0.3, -0.1, 1.2)
            .to_rotation_matrix()
            .into_inner();
        let f_dd = m.dynamic_jacobian(&c, &m.v_trim_body_mps, &Vector3::new(0.1, -0.05, 0.2));
        let f2 = f_dd * f_dd;
        assert!(f_dd.iter().filter(|x| **x == 0.0).count() >= 27);
        for (a, b) in [(f_dd, f_dd), (f2, f_dd), (f2, f2)] {
            let (fast, general) = (mul_past_zeros(&a, &b), a * b);
            assert!(
                fast.iter()
                    .zip(general.iter())
                    .all(|(x, y)| x.to_bits() == y.to_bits() || (*x == 0.0 && *y == 0.0))
            );
        }
    }

    /// `Transition::apply` equals `Phi P Phi'` with the gust and the pitch mean each on or off,
    /// held or reverting biases, for a `P` whose rows and columns of the states that are off
    /// are zero (as the filter keeps them; the test above).
    #[test]
    fn transition_apply_is_phi_p_phi_transpose_with_each_optional_block_on_or_off() {
        let m = model();
        for (gust_std, mean_std, reverts) in (0..8).map(|k| (k & 1, k & 2, k & 4)) {
            let mut f = filter(&m);
            f.tuning.wind_gust_ne.std = if gust_std > 0 { 0.7 } else { 0.0 };
            f.tuning.aero_pitch_moment_mean_std_radps2 = if mean_std > 0 { 0.1 } else { 0.0 };
            f.tuning.aero_bias_reverts = reverts > 0;
            let c = f.quat_ned_body.to_rotation_matrix().into_inner();
            let big_f = f.jacobian(&m, &c);
            let k_air = Matrix3::from_fn(|i, j| big_f[(ix::VEL + i, AIR_MASS[j])]);
            let dd = big_f.fixed_view::<9, 9>(0, 0).into_owned();
            let transition = Transition::new(dd, &k_air, 0.02, &f.tuning);
            let phi = transition.matrix();
            let mut p = ErrorCovariance::from_fn(|i, j| 1e-3 * ((i * 7 + j * 3) % 11) as f64);
            p = 0.5 * (p + p.transpose()) + ErrorCovariance::identity();
            let mut off = vec![];
            if gust_std == 0 {
                off.extend([ix::GUST, ix::GUST + 1]);
            }
            if mean_std == 0 {
                off.push(ix::PITCH_MEAN);
            }
            for k in off {
                p.row_mut(k).fill(0.0);
                p.column_mut(k).fill(0.0);
            }
            let mut applied = p;
            transition.apply(&mut applied);
            let err = (applied - phi * p * phi.transpose()).abs().max();
            assert!(
                err < 1e-12,
                "gust {gust_std}, mean {mean_std}, reverts {reverts}: {err}"
            );
        }
    }

    /// The model is driven with the pitch moment's mean added to `M_b` (3.46), and the
    /// estimate reports that sum.
    #[test]
    fn the_pitch_moment_mean_adds_to_m_b() {
        let m = model();
        let mut f = filter(&m);
        f.tuning.aero_pitch_moment_mean_std_radps2 = 0.1;
        f.pitch_moment_mean_radps2 = 0.05;
        let mut g = f.clone();
        g.pitch_moment_mean_radps2 = 0.0;
        g.aero_bias[M_B_SLOT] += 0.05;
        assert!((f.estimate().aero_bias - g.estimate().aero_bias).norm() < 1e-15);
        let u = m.u_trim + Inputs::new(0.02, -0.01, 0.01, 100.0);
        f.predict(&m, &u, 0.02);
        g.predict(&m, &u, 0.02);
        assert!((f.omega_radps - g.omega_radps).norm() < 1e-15);
        assert!((f.v_body_mps - g.v_body_mps).norm() < 1e-15);
        // The mean is held; the Gauss-Markov part is held too here (calm default).
        assert_eq!(f.pitch_moment_mean_radps2.to_bits(), 0.05f64.to_bits());
    }

    /// With a correlated share s, `b_att` starts with s times Filter 1's attitude covariance;
    /// and when Filter 1's heading variance falls below a quarter of what it was (its first
    /// turn), the `b_att` heading variance is brought to s times the new one, on that axis
    /// only: the pseudo-measurement's posterior `1 / (1/p + 1/R)` with `R = p t / (p - t)`
    /// is exactly `t`.
    #[test]
    fn the_correlated_share_of_filter1s_attitude_follows_its_covariance() {
        let m = model();
        let share = 0.9;
        let tuning = AirDataTuning {
            filter1_attitude_correlated_share: share,
            ..AirDataTuning::default()
        };
        let (tilt, heading) = (0.5f64.to_radians(), 15f64.to_radians());
        let start = nav_with_attitude_sigma([tilt, tilt, heading]);
        let mut f = AirDataFilter::new(tuning, &m, &start, &Vector3::zeros());
        let var = |f: &AirDataFilter, k: usize| f.p[(ix::ATT_CORR + k, ix::ATT_CORR + k)];
        let base = AirDataTuning::default()
            .init_attitude_correlated_std_rad
            .powi(2);
        assert!((var(&f, 2) - (base + share * heading * heading)).abs() < 1e-15);
        assert!((var(&f, 0) - (base + share * tilt * tilt)).abs() < 1e-15);
        // Heading converged to 1.5 deg, tilt unchanged: only the heading axis is capped.
        let converged = nav_with_attitude_sigma([tilt, tilt, 1.5f64.to_radians()]);
        let tilt_before = var(&f, 0);
        f.f1_att_cov = converged.cov.fixed_view::<3, 3>(3, 3).into_owned();
        f.cap_correlated_attitude(share);
        let target = share * 1.5f64.to_radians().powi(2);
        assert!(
            (var(&f, 2) / target - 1.0).abs() < 1e-9,
            "heading variance {} for {target}",
            var(&f, 2)
        );
        assert!((var(&f, 0) - tilt_before).abs() < 1e-18, "tilt untouched");
        // A second call with the same covariance does nothing (no information counted twice).
        let p_before = f.p;
        f.cap_correlated_attitude(share);
        assert_eq!(f.p, p_before);
    }

    /// With the share at 0 Filter 2 is the thesis's: white R and the thesis's small `b_att`
    /// prior, whatever Filter 1's attitude covariance.
    #[test]
    fn without_a_correlated_share_b_att_keeps_the_thesis_prior() {
        let m = model();
        let start = nav_with_attitude_sigma([0.01, 0.01, 0.3]);
        let tuning = AirDataTuning {
            filter1_attitude_correlated_share: 0.0,
            ..AirDataTuning::default()
        };
        let base = tuning.init_attitude_correlated_std_rad.powi(2);
        let f = AirDataFilter::new(tuning, &m, &start, &Vector3::zeros());
        for k in 0..3 {
            assert!((f.p[(ix::ATT_CORR + k, ix::ATT_CORR + k)] - base).abs() < 1e-18);
        }
    }

    /// The transition matrix `exp(F dt)` of (C.1)-(C.7) matches a central difference of the
    /// nominal time update: inject +-eps along each error direction, propagate one step,
    /// difference. The nominal update is the midpoint rule while F is taken at the start of
    /// the step, so they agree to O(dt^2 |dF/dx|): the attitude moves by |omega| dt = 0.008
    /// rad in a step and rotates the gravity column g |omega| dt = 0.08 m/s^2 per rad, times
    /// dt: 2e-3. Central differences at eps = 1e-6 are good to 1e-8.
    #[test]
    fn transition_matrix_matches_finite_differences_of_the_time_update() {
        for reverts in [false, true] {
            transition_matches_finite_differences(reverts);
        }
    }

    /// With `aero_bias_reverts`, the bias time constants are short (2.2-2.6 s), so that
    /// their decay over a step (0.8-0.9%) is well above the finite differences' tolerance,
    /// and long enough that the exact decay and the fourth-order series of `expm_taylor4`
    /// agree to 1e-12 ((dt / tau)^5 / 120 = 5e-13 at 2.2 s).
    fn transition_matches_finite_differences(reverts: bool) {
        const EPS: f64 = 1e-6;
        const TOL: f64 = 2e-3;
        let m = model();
        let mut base = filter(&m);
        if reverts {
            let gm = |tau_s| crate::tuning::GaussMarkov { std: 0.2, tau_s };
            base.tuning.aero_bias_reverts = true;
            base.tuning.aero_force_bias = gm(2.3);
            base.tuning.aero_side_force_bias = gm(2.4);
            base.tuning.aero_moment_bias = gm(2.5);
            base.tuning.aero_pitch_moment_bias = Some(gm(2.2));
            base.tuning.aero_yaw_moment_bias = gm(2.6);
            // The turbulence presets' reading: the pitch moment's constant mean as a state.
            base.tuning.aero_pitch_moment_mean_std_radps2 = 0.1;
        }
        let u = m.u_trim + Inputs::new(0.02, -0.01, 0.01, 100.0);
        let dt = 0.02;
        let c = base.quat_ned_body.to_rotation_matrix().into_inner();
        let big_f = base.jacobian(&m, &c);
        let phi = expm_taylor4(&(big_f * dt));
        // The block-wise transition is the same matrix, and applies as Phi P Phi'.
        let k_air = Matrix3::from_fn(|i, j| big_f[(ix::VEL + i, AIR_MASS[j])]);
        let transition = Transition::new(
            big_f.fixed_view::<9, 9>(0, 0).into_owned(),
            &k_air,
            dt,
            &base.tuning,
        );
        assert!((transition.matrix() - phi).abs().max() < 1e-12);
        if reverts {
            // The pitch-moment bias decays by exp(-dt / 2.2 s) over the step.
            let (k, decay) = (ix::AERO_MOMENT + 1, (-dt / 2.2f64).exp());
            assert!(
                (phi[(k, k)] - decay).abs() < 1e-9,
                "{} vs {decay}",
                phi[(k, k)]
            );
        }
        let mut p = base.p + ErrorCovariance::from_fn(|i, j| 1e-3 * ((i * 7 + j * 3) % 11) as f64);
        p = 0.5 * (p + p.transpose());
        if !reverts {
            // Without the pitch mean its row and column of P are zero, and `apply` leaves
            // them out.
            p.row_mut(ix::PITCH_MEAN).fill(0.0);
            p.column_mut(ix::PITCH_MEAN).fill(0.0);
        }
        let mut applied = p;
        transition.apply(&mut applied);
        assert!((applied - phi * p * phi.transpose()).abs().max() < 1e-12);
        for j in 0..ix::N {
            let column = time_update_column(&base, &m, &u, dt, j, EPS);
            for i in 0..ix::N {
                assert!(
                    (column[i] - phi[(i, j)]).abs() < TOL,
                    "Phi[{i},{j}]: finite difference {} vs {}",
                    column[i],
                    phi[(i, j)]
                );
            }
        }
    }

    /// The air mass's reversion to its mean moves the air-relative velocity and not the
    /// aircraft: against the same step without the coupling, `V_B` differs by exactly
    /// `-C_body_ned` times the change of the air mass's velocity. With a strong, fast gust the
    /// coupling's share of Phi's attitude and air-mass columns is large (above 0.05 per rad
    /// and 0.01 per m/s), and finite differences of the time update must still match them.
    #[test]
    fn the_air_mass_reverting_leaves_the_ground_velocity_continuous() {
        let m = model();
        let mut base = filter(&m);
        base.gust_ne_mps = Vector2::new(3.0, -2.0);
        base.wind_ned_mps.z = 0.5;
        base.tuning.wind_gust_ne.tau_s = 1.0;
        base.tuning.wind_d.tau_s = 2.0;
        let u = m.u_trim;
        let dt = 0.02;
        let (mut on, mut off) = (base.clone(), base.clone());
        off.tuning.gust_coupling = false;
        on.predict(&m, &u, dt);
        off.predict(&m, &u, dt);
        let c_bn = base
            .quat_ned_body
            .to_rotation_matrix()
            .into_inner()
            .transpose();
        let moved = on.air_mass_velocity_ned_mps() - base.air_mass_velocity_ned_mps();
        assert!(moved.norm() > 0.05, "{moved}");
        assert!(((on.v_body_mps - off.v_body_mps) + c_bn * moved).norm() < 1e-12);
        // Phi against finite differences, on the columns the coupling fills.
        let c = base.quat_ned_body.to_rotation_matrix().into_inner();
        let phi = expm_taylor4(&(base.jacobian(&m, &c) * dt));
        const EPS: f64 = 1e-6;
        for j in [ix::ATT, ix::ATT + 1, ix::ATT + 2]
            .into_iter()
            .chain(AIR_MASS)
        {
            let column = time_update_column(&base, &m, &u, dt, j, EPS);
            for i in ix::VEL..ix::VEL + 3 {
                assert!(
                    (column[i] - phi[(i, j)]).abs() < 2e-3,
                    "Phi[{i},{j}]: finite difference {} vs {}",
                    column[i],
                    phi[(i, j)]
                );
            }
        }
        // The coupling's share of those columns is far above the tolerance: leaving it out, or
        // its sign wrong, fails the comparison.
        let (k_air, f_vel_att) = base.air_mass_coupling(&c);
        assert!((f_vel_att * dt).abs().max() > 0.05, "{f_vel_att}");
        assert!((k_air * dt).abs().max() > 0.01, "{k_air}");
    }

    /// The innovation of the velocity-and-attitude update falls by exactly `H dx` when the
    /// filter's state is moved by `dx` (4.19)-(4.23): checked column by column with central
    /// differences. The same for the specific-force update.
    #[test]
    fn measurement_jacobians_match_finite_differences() {
        const EPS: f64 = 1e-6;
        let m = model();
        let base = filter(&m);
        let u = m.u_trim + Inputs::new(0.02, -0.01, 0.01, 100.0);
        let nav = NavMeasurement {
            v_ned_mps: Vector3::new(14.0, 10.0, -1.5),
            quat_ned_body: UnitQuaternion::from_euler_angles(0.51, 0.11, 0.79),
            omega_body_radps: Vector3::zeros(),
            f_body_mps2: Vector3::new(0.5, 0.3, -11.0),
            cov: SMatrix::<f64, 9, 9>::identity(),
        };
        let nav_innovation = |f: &AirDataFilter| -> SVector<f64, 6> {
            let c = f.quat_ned_body.to_rotation_matrix().into_inner();
            let mut nu = SVector::<f64, 6>::zeros();
            nu.fixed_rows_mut::<3>(0)
                .copy_from(&(nav.v_ned_mps - (c * f.v_body_mps + f.air_mass_velocity_ned_mps())));
            let rot = (nav.quat_ned_body * f.quat_ned_body.inverse()).scaled_axis();
            nu.fixed_rows_mut::<3>(3).copy_from(&(rot - f.att_corr_rad));
            nu
        };
        let force_innovation = |f: &AirDataFilter| -> Vector3<f64> {
            let e = euler_from_quat_ned_body(&f.quat_ned_body);
            let x_dot = m.rates_at(
                &f.v_body_mps,
                &f.omega_radps,
                &f.quat_ned_body,
                &u,
                &f.aero_bias_total(),
            );
            nav.f_body_mps2
                - (x_dot.fixed_rows::<3>(0) - gravity_body_mps2(e.phi_rad, e.theta_rad)
                    + f.omega_radps.cross(&f.v_body_mps))
        };
        // H as the updates build it.
        let c = base.quat_ned_body.to_rotation_matrix().into_inner();
        let v_ned_air = c * base.v_body_mps;
        let mut h_nav = SMatrix::<f64, 6, { ix::N }>::zeros();
        h_nav.fixed_view_mut::<3, 3>(0, ix::VEL).copy_from(&c);
        h_nav
            .fixed_view_mut::<3, 3>(0, ix::ATT)
            .copy_from(&(-v_ned_air.cross_matrix()));
        h_nav
            .fixed_view_mut::<3, 3>(0, ix::WIND)
            .fill_with_identity();
        h_nav
            .fixed_view_mut::<2, 2>(0, ix::GUST)
            .fill_with_identity();
        h_nav
            .fixed_view_mut::<3, 3>(3, ix::ATT)
            .fill_with_identity();
        h_nav
            .fixed_view_mut::<3, 3>(3, ix::ATT_CORR)
            .fill_with_identity();
        // The model's specific-force Jacobian, checked here against the finite difference.
        let (d_vel, d_rate) = m.specific_force_jacobian(&base.v_body_mps, &base.omega_radps);
        let mut h_force = SMatrix::<f64, 3, { ix::N }>::zeros();
        h_force.fixed_view_mut::<3, 3>(0, ix::VEL).copy_from(&d_vel);
        h_force
            .fixed_view_mut::<3, 3>(0, ix::RATE)
            .copy_from(&d_rate);
        h_force
            .fixed_view_mut::<3, 3>(0, ix::AERO_FORCE)
            .fill_with_identity();
        for j in 0..ix::N {
            let mut dx = ErrorVector::zeros();
            dx[j] = EPS;
            let (mut plus, mut minus) = (base.clone(), base.clone());
            plus.inject(&dx);
            minus.inject(&(-dx));
            // nu(x + dx) = nu(x) - H dx
            let d_nav = -(nav_innovation(&plus) - nav_innovation(&minus)) / (2.0 * EPS);
            let d_force = -(force_innovation(&plus) - force_innovation(&minus)) / (2.0 * EPS);
            for i in 0..6 {
                // The attitude rows: log of a product of rotations is additive to first order
                // only; at the 0.02 rad separation of this case the second-order term is 1e-2.
                let tol = if i >= 3 { 2e-2 } else { 1e-6 };
                assert!(
                    (d_nav[i] - h_nav[(i, j)]).abs() < tol,
                    "H_nav[{i},{j}]: {} vs {}",
                    d_nav[i],
                    h_nav[(i, j)]
                );
            }
            for i in 0..3 {
                assert!(
                    (d_force[i] - h_force[(i, j)]).abs() < 1e-5,
                    "H_force[{i},{j}]: {} vs {}",
                    d_force[i],
                    h_force[(i, j)]
                );
            }
        }
    }
}
