//! Steady wind plus Dryden turbulence (MIL-F-8785C low-altitude model).
//!
//! The air-mass velocity the simulator sees is a constant wind in NED plus three Dryden gust
//! velocity components, each the output of a forming filter driven by its own white-noise stream.
//! The filters are discretised exactly for the simulation step (no Euler integration of white
//! noise), and start in their stationary distribution, so the first sample already has the
//! Dryden variance.
//!
//! Only the linear gust velocities `u_g, v_g, w_g` are modelled. The turbulence angular rates
//! `p_g, q_g, r_g` of MIL-F-8785C are not: the aircraft this tool is for are small compared with
//! the turbulence scale lengths, and the estimator's wind model is a velocity (thesis §3.3).
//!
//! The thesis's estimator models the wind as a constant plus a first-order Gauss-Markov
//! variation [thesis (3.54)] to [thesis (3.57)]; this module is the *truth* the simulator flies
//! through, and deliberately uses a different (Dryden) spectrum, so that the estimator's wind
//! model over-bounds the truth instead of copying it.
//!
//! # References
//! - MIL-F-8785C, *Flying Qualities of Piloted Airplanes*, 1980, §3.7 (Dryden forms, low-altitude
//!   scales and intensities).
//! - MIL-HDBK-1797, *Flying Qualities of Piloted Aircraft*, 1997, atmospheric disturbance
//!   models (Dryden forms, low-altitude intensities and scale lengths).
//! - C. F. Van Loan, "Computing integrals involving the matrix exponential", *IEEE Trans. Autom.
//!   Control* 23(3), 1978.
#![allow(non_snake_case)]

use nalgebra::{Matrix2, Matrix4, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Feet to metres (exact, international foot).
const FT_TO_M: f64 = 0.3048;
/// Knots to metres per second (exact: 1852 m per nautical mile).
const KT_TO_MPS: f64 = 1852.0 / 3600.0;
/// Wind speed at 20 ft, light turbulence \[kt\] (MIL-F-8785C, low-altitude model).
const W20_LIGHT_KT: f64 = 15.0;
/// Wind speed at 20 ft, moderate turbulence \[kt\] (MIL-F-8785C, low-altitude model).
const W20_MODERATE_KT: f64 = 30.0;
/// Lowest height \[ft\] at which the low-altitude scales are evaluated (MIL-HDBK-1797 uses 10 ft).
const H_MIN_FT: f64 = 10.0;
/// Upper limit \[ft\] of the low-altitude model (MIL-F-8785C: h < 1000 ft).
const H_MAX_FT: f64 = 1000.0;
/// Below this airspeed [m/s] the frozen-field time constants L/V are evaluated at this speed:
/// Taylor's hypothesis has no meaning in hover, and T = L/V would diverge.
const V_MIN_MPS: f64 = 1.0;
/// The discrete filters are recomputed when V moves by more than this fraction from the speed
/// they were computed for; a 0.1 % change of T changes the correlation by the same negligible
/// fraction.
const V_RECOMPUTE_REL: f64 = 1e-3;
/// ChaCha stream ids of the three gust components (`u`, `v`, `w` add 0, 1, 2). They are
/// disjoint from the sensor streams of `sensors/mod.rs`, so a turbulence seed equal to a sensor seed
/// still gives independent noise.
const STREAM_WIND_BASE: u64 = 0x5749_4e44_0000_0000; // "WIND"

/// Turbulence intensity category of MIL-F-8785C.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TurbulenceLevel {
    /// No turbulence: the air mass moves with the steady wind only.
    None,
    /// Light turbulence, W20 = 15 kt.
    Light,
    /// Moderate turbulence, W20 = 30 kt.
    Moderate,
}

impl TurbulenceLevel {
    /// Parses `"none"`, `"light"` or `"moderate"` (lower case, as written in configs and logs).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "none" => Some(Self::None),
            "light" => Some(Self::Light),
            "moderate" => Some(Self::Moderate),
            _ => None,
        }
    }

    /// Wind speed at 20 ft above ground, W20 [m/s], that defines the level.
    pub fn w20_mps(self) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Light => W20_LIGHT_KT * KT_TO_MPS,
            Self::Moderate => W20_MODERATE_KT * KT_TO_MPS,
        }
    }
}

/// Dryden turbulence intensities (1-sigma) and scale lengths.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DrydenParams {
    /// Longitudinal gust intensity sigma_u [m/s].
    pub sigma_u_mps: f64,
    /// Lateral gust intensity sigma_v [m/s].
    pub sigma_v_mps: f64,
    /// Vertical gust intensity sigma_w [m/s].
    pub sigma_w_mps: f64,
    /// Longitudinal scale length L_u \[m\].
    pub length_u_m: f64,
    /// Lateral scale length L_v \[m\].
    pub length_v_m: f64,
    /// Vertical scale length L_w \[m\].
    pub length_w_m: f64,
}

impl DrydenParams {
    /// MIL-F-8785C low-altitude intensities and scales for a turbulence level.
    ///
    /// Same as [`DrydenParams::from_w20`] with W20 = 15 kt (light) or 30 kt (moderate); `None`
    /// gives zero intensities.
    pub fn low_altitude(level: TurbulenceLevel, altitude_agl_m: f64) -> Self {
        Self::from_w20(level.w20_mps(), altitude_agl_m)
    }

    /// MIL-F-8785C low-altitude intensities and scales for a given wind speed at 20 ft.
    ///
    /// With h the height above ground in feet,
    ///
    /// $$ \sigma_w = 0.1\,W_{20},\qquad
    ///    \sigma_u = \sigma_v = \frac{\sigma_w}{(0.177 + 0.000823\,h)^{0.4}} $$
    /// $$ L_w = h,\qquad L_u = L_v = \frac{h}{(0.177 + 0.000823\,h)^{1.2}} \quad [\mathrm{ft}] $$
    ///
    /// converted to SI. The low-altitude model is defined for 10 ft ≤ h ≤ 1000 ft; h is clamped
    /// to that range. Above 1000 ft MIL-F-8785C switches to the medium/high-altitude model
    /// (L = 1750 ft, intensities from an exceedance-probability table), which this crate does not
    /// implement: at and above 1000 ft the values are the 1000 ft ones, where the formulas give
    /// sigma_u = sigma_v = sigma_w and L_u = L_v = L_w = 1000 ft (isotropic turbulence). That is
    /// a documented modelling limit, not input repair: the result is still a valid Dryden field.
    ///
    /// Arguments: `w20_mps` wind speed at 20 ft [m/s]; `altitude_agl_m` height above ground \[m\].
    ///
    /// # References
    /// MIL-F-8785C §3.7 (low-altitude model); MIL-HDBK-1797 (same formulas).
    pub fn from_w20(w20_mps: f64, altitude_agl_m: f64) -> Self {
        let h_ft = (altitude_agl_m / FT_TO_M).clamp(H_MIN_FT, H_MAX_FT);
        let shape = 0.177 + 0.000823 * h_ft;
        let sigma_w_mps = 0.1 * w20_mps;
        let sigma_uv_mps = sigma_w_mps / shape.powf(0.4);
        let length_uv_m = h_ft / shape.powf(1.2) * FT_TO_M;
        Self {
            sigma_u_mps: sigma_uv_mps,
            sigma_v_mps: sigma_uv_mps,
            sigma_w_mps,
            length_u_m: length_uv_m,
            length_v_m: length_uv_m,
            length_w_m: h_ft * FT_TO_M,
        }
    }
}

/// One white-noise stream: a ChaCha8 generator keyed by the seed, on its own stream id.
fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Standard normal draw.
fn draw(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// First-order Dryden filter for u_g, in the normalised state x = u_g / sigma_u.
///
/// $$ H_u(s) = \sigma_u\sqrt{\frac{2L_u}{\pi V}}\,\frac{1}{1 + T s},\qquad T = L_u/V $$
///
/// The output is a Gauss-Markov process with variance sigma_u^2 and autocorrelation
/// exp(-|tau|/T); its exact discrete recursion over a step dt is
///
/// $$ x_{k+1} = e^{-\Delta t/T} x_k + \sqrt{1 - e^{-2\Delta t/T}}\, n_k,\quad n_k \sim N(0,1) $$
#[derive(Debug, Clone)]
struct FirstOrderGust {
    /// Normalised state, stationary N(0, 1).
    x: f64,
    /// Scale length \[m\].
    length_m: f64,
    /// Airspeed [m/s] the coefficients were computed for (`None` before the first step).
    v_cached_mps: Option<f64>,
    /// e^{-dt/T}.
    a: f64,
    /// sqrt(1 - e^{-2 dt/T}).
    b: f64,
    rng: ChaCha8Rng,
}

impl FirstOrderGust {
    fn new(length_m: f64, mut rng: ChaCha8Rng) -> Self {
        let x = draw(&mut rng); // stationary start
        Self {
            x,
            length_m,
            v_cached_mps: None,
            a: 1.0,
            b: 0.0,
            rng,
        }
    }

    fn step(&mut self, v_mps: f64, dt_s: f64) -> f64 {
        if needs_recompute(self.v_cached_mps, v_mps) {
            let ratio = dt_s / (self.length_m / v_mps);
            self.a = (-ratio).exp();
            self.b = (-(-2.0 * ratio).exp_m1()).sqrt();
            self.v_cached_mps = Some(v_mps);
        }
        self.x = self.a * self.x + self.b * draw(&mut self.rng);
        self.x
    }
}

/// Second-order Dryden filter for v_g or w_g, in a normalised two-state realisation.
///
/// $$ H(s) = \sigma\sqrt{\frac{L}{\pi V}}\,\frac{1 + \sqrt{3}\,T s}{(1 + T s)^2},\qquad T = L/V $$
///
/// is realised as two cascaded lags of a unit-variance Gauss-Markov state:
///
/// $$ \dot x_2 = \frac{-x_2 + \sqrt{2T}\,\eta}{T},\quad \dot x_1 = \frac{x_2 - x_1}{T},\quad
///    y = \frac{\sigma}{\sqrt 2}\left[(1-\sqrt3)\,x_1 + \sqrt3\,x_2\right] $$
///
/// with eta unit-intensity white noise, so that y = H(s) (up to the noise scaling) and
/// Var y = sigma^2. In time normalised by T the system does not depend on T, so its stationary
/// covariance does not either:
///
/// $$ P_\infty = \begin{bmatrix} 1/2 & 1/2 \\ 1/2 & 1 \end{bmatrix} $$
///
/// A change of airspeed therefore changes only the correlation time, never the variance, of the
/// state carried over. The output autocorrelation is the Dryden one,
///
/// $$ R(\tau) = \sigma^2 \left(1 - \frac{|\tau|}{2T}\right) e^{-|\tau|/T} $$
///
/// The step is discretised exactly: Phi = e^{A dt}, and the discrete noise covariance Q_d by
/// Van Loan's method (1978) from the 4x4 matrix exponential
///
/// $$ \exp\left(\begin{bmatrix} -A & G Q_c G^T \\ 0 & A^T \end{bmatrix}\Delta t\right)
///    = \begin{bmatrix} \cdot & \Phi^{-1} Q_d \\ 0 & \Phi^T \end{bmatrix} $$
///
/// and the noise is drawn as L n with L L^T = Q_d.
#[derive(Debug, Clone)]
struct SecondOrderGust {
    /// Normalised state [x1, x2], stationary N(0, P_inf).
    x: Vector2<f64>,
    length_m: f64,
    v_cached_mps: Option<f64>,
    /// Discrete transition Phi.
    phi: Matrix2<f64>,
    /// Lower Cholesky factor of the discrete noise covariance Q_d.
    chol_qd: Matrix2<f64>,
    rng: ChaCha8Rng,
}

/// Output weights c with y = sigma * c . x of the normalised second-order realisation.
fn second_order_output() -> Vector2<f64> {
    let s3 = 3.0f64.sqrt();
    Vector2::new(1.0 - s3, s3) / std::f64::consts::SQRT_2
}

/// Phi and Q_d of the normalised second-order realisation for a step `dt_s` at time constant
/// `t_s`, by Van Loan's method.
fn second_order_discrete(t_s: f64, dt_s: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let A = Matrix2::new(-1.0, 1.0, 0.0, -1.0) / t_s;
    // G Q_c G^T: unit-intensity noise entering x2 with gain sqrt(2T)/T.
    let GQGt = Matrix2::new(0.0, 0.0, 0.0, 2.0 / t_s);
    let mut M = Matrix4::zeros();
    M.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-A * dt_s));
    M.fixed_view_mut::<2, 2>(0, 2).copy_from(&(GQGt * dt_s));
    M.fixed_view_mut::<2, 2>(2, 2)
        .copy_from(&(A.transpose() * dt_s));
    let E = M.exp();
    let Phi: Matrix2<f64> = E.fixed_view::<2, 2>(2, 2).transpose();
    let mut Qd = Phi * E.fixed_view::<2, 2>(0, 2);
    // Symmetrise: the two off-diagonal entries differ by round-off only.
    Qd = (Qd + Qd.transpose()) * 0.5;
    (Phi, Qd)
}

/// Lower Cholesky factor of a symmetric positive semi-definite 2x2 matrix.
///
/// For dt << T the noise covariance is nearly singular (x1 receives noise only through x2, so
/// Q_d(0,0) ~ (dt/T)^3); round-off can then make a pivot slightly negative, which is clamped to
/// zero here instead of failing as a strict Cholesky would.
fn cholesky_psd_2x2(q: &Matrix2<f64>) -> Matrix2<f64> {
    let l11 = q[(0, 0)].max(0.0).sqrt();
    let l21 = if l11 > 0.0 { q[(1, 0)] / l11 } else { 0.0 };
    let l22 = (q[(1, 1)] - l21 * l21).max(0.0).sqrt();
    Matrix2::new(l11, 0.0, l21, l22)
}

impl SecondOrderGust {
    fn new(length_m: f64, mut rng: ChaCha8Rng) -> Self {
        // Stationary start: x = chol(P_inf) n, chol(P_inf) = [[1, 0], [1, 1]] / sqrt(2).
        let n1 = draw(&mut rng);
        let n2 = draw(&mut rng);
        let x = Vector2::new(n1, n1 + n2) / std::f64::consts::SQRT_2;
        Self {
            x,
            length_m,
            v_cached_mps: None,
            phi: Matrix2::identity(),
            chol_qd: Matrix2::zeros(),
            rng,
        }
    }

    fn step(&mut self, v_mps: f64, dt_s: f64) -> f64 {
        if needs_recompute(self.v_cached_mps, v_mps) {
            let (phi, qd) = second_order_discrete(self.length_m / v_mps, dt_s);
            self.phi = phi;
            self.chol_qd = cholesky_psd_2x2(&qd);
            self.v_cached_mps = Some(v_mps);
        }
        let n = Vector2::new(draw(&mut self.rng), draw(&mut self.rng));
        self.x = self.phi * self.x + self.chol_qd * n;
        second_order_output().dot(&self.x)
    }
}

/// True when the filter coefficients must be (re)computed for airspeed `v_mps`.
fn needs_recompute(v_cached_mps: Option<f64>, v_mps: f64) -> bool {
    match v_cached_mps {
        None => true,
        Some(vc) => (v_mps - vc).abs() > V_RECOMPUTE_REL * vc,
    }
}

/// The three gust filters and their parameters.
#[derive(Debug, Clone)]
struct Turbulence {
    params: DrydenParams,
    u: FirstOrderGust,
    v: SecondOrderGust,
    w: SecondOrderGust,
}

/// Steady wind plus Dryden turbulence, stepped at a fixed interval.
///
/// The air-mass velocity ("where the air moves to") in NED is
///
/// $$ \mathbf W_{ned} = \mathbf W_{steady} + \begin{bmatrix} \cos\psi & -\sin\psi & 0 \\
///    \sin\psi & \cos\psi & 0 \\ 0 & 0 & 1 \end{bmatrix}
///    \begin{bmatrix} u_g \\ v_g \\ w_g \end{bmatrix} $$
///
/// where u_g is along the horizontal projection of the heading psi, v_g horizontal to the right
/// of it and w_g down, each from its own forming filter (frozen field: T = L / V).
///
/// # Example
/// ```
/// use aerofit_flightsim::wind::{TurbulenceLevel, WindModel};
/// let mut wind = WindModel::new(nalgebra::Vector3::new(-3.0, 0.0, 0.0),
///                               TurbulenceLevel::Light, 100.0, 0.02, 7);
/// let w_ned_mps = wind.step(19.0, 0.0);
/// assert!((w_ned_mps.x + 3.0).abs() < 3.0, "a light gust about the 3 m/s steady wind");
/// ```
#[derive(Debug, Clone)]
pub struct WindModel {
    wind_ned_mps: Vector3<f64>,
    dt_s: f64,
    turbulence: Option<Turbulence>,
}

impl WindModel {
    /// A steady wind `wind_ned_mps` [m/s, NED, the velocity of the air mass] with MIL-F-8785C
    /// low-altitude turbulence of `level` at height `altitude_agl_m` \[m\] above ground, stepped
    /// every `dt_s` \[s\], with noise from `seed`.
    ///
    /// `TurbulenceLevel::None` returns exactly the steady wind and draws no random numbers.
    ///
    /// `dt_s` is the simulator's fixed step and must be positive and finite; with `dt_s = 0`
    /// the turbulence stays at its initial sample. (This constructor is infallible, as the
    /// simulator's step is validated where it is configured.)
    pub fn new(
        wind_ned_mps: Vector3<f64>,
        level: TurbulenceLevel,
        altitude_agl_m: f64,
        dt_s: f64,
        seed: u64,
    ) -> Self {
        match level {
            TurbulenceLevel::None => Self {
                wind_ned_mps,
                dt_s,
                turbulence: None,
            },
            _ => Self::with_dryden(
                wind_ned_mps,
                DrydenParams::low_altitude(level, altitude_agl_m),
                dt_s,
                seed,
            ),
        }
    }

    /// A steady wind with turbulence of explicit Dryden parameters (for example
    /// [`DrydenParams::from_w20`] with a measured W20), otherwise as [`WindModel::new`].
    ///
    /// The scale lengths must be positive (T = L/V > 0); zero intensities give exactly the
    /// steady wind.
    pub fn with_dryden(
        wind_ned_mps: Vector3<f64>,
        params: DrydenParams,
        dt_s: f64,
        seed: u64,
    ) -> Self {
        let turbulence = Turbulence {
            params,
            u: FirstOrderGust::new(params.length_u_m, stream_rng(seed, STREAM_WIND_BASE)),
            v: SecondOrderGust::new(params.length_v_m, stream_rng(seed, STREAM_WIND_BASE + 1)),
            w: SecondOrderGust::new(params.length_w_m, stream_rng(seed, STREAM_WIND_BASE + 2)),
        };
        Self {
            wind_ned_mps,
            dt_s,
            turbulence: Some(turbulence),
        }
    }

    /// Advances one step of `dt_s` at true airspeed `airspeed_mps` [m/s] (frozen field: the
    /// filter time constants are L / V) with the aircraft heading `psi_rad` \[rad\]; returns the
    /// total air-mass velocity in NED [m/s]: steady wind plus the turbulence components u_g
    /// (along the heading, horizontal), v_g (horizontal, right of the heading) and w_g (down)
    /// rotated into NED.
    ///
    /// Airspeeds below 1 m/s (and non-finite ones) use the time constants of 1 m/s.
    pub fn step(&mut self, airspeed_mps: f64, psi_rad: f64) -> Vector3<f64> {
        let Some(turb) = self.turbulence.as_mut() else {
            return self.wind_ned_mps;
        };
        // f64::max returns the non-NaN operand, so a NaN airspeed also lands on V_MIN_MPS.
        let v_mps = airspeed_mps.max(V_MIN_MPS);
        let dt_s = self.dt_s;
        let u_g = turb.params.sigma_u_mps * turb.u.step(v_mps, dt_s);
        let v_g = turb.params.sigma_v_mps * turb.v.step(v_mps, dt_s);
        let w_g = turb.params.sigma_w_mps * turb.w.step(v_mps, dt_s);
        let (s, c) = psi_rad.sin_cos();
        self.wind_ned_mps + Vector3::new(c * u_g - s * v_g, s * u_g + c * v_g, w_g)
    }

    /// The steady part of the wind in NED [m/s].
    pub fn steady_ned_mps(&self) -> Vector3<f64> {
        self.wind_ned_mps
    }

    /// The Dryden parameters in use, `None` without turbulence.
    pub fn dryden(&self) -> Option<&DrydenParams> {
        self.turbulence.as_ref().map(|t| &t.params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::{assert_abs_diff_eq, assert_relative_eq};

    /// Exact formulas vs the same formulas by hand: a few ulps of the unit conversions.
    const EXACT_REL_TOL: f64 = 1e-12;
    /// Rotating the same gusts by 90 deg: sin/cos of pi/2 are exact to 6e-17, times |gust|.
    const ROTATION_TOL_MPS: f64 = 1e-12;
    /// Hand-computed reference values carry 5 significant figures.
    const HAND_VALUE_REL_TOL: f64 = 5e-5;
    /// Number of sampling standard deviations allowed in the statistical tests: a 4-sigma
    /// excursion of a Gaussian estimate has probability 6e-5, and the seeds are fixed.
    const K_SIGMA: f64 = 4.0;
    /// Closed-form vs Van Loan / matrix-exponential agreement: the Pade approximant of
    /// nalgebra's `exp` is accurate to a few ulps at these norms (||M|| < 1).
    const EXPM_TOL: f64 = 1e-12;
    /// Height \[m\] of the statistical runs: near 1000 ft the three scales are almost equal, so
    /// one step dt = T/10 resolves every filter.
    const H_TEST_M: f64 = 300.0;
    /// Airspeed [m/s] of the statistical runs.
    const V_TEST_MPS: f64 = 50.0;
    /// Samples per correlation time in the statistical runs.
    const STEPS_PER_T: f64 = 10.0;
    /// Length of the long statistical run [steps] (about 0.1 s in release).
    const N_LONG: usize = 1_000_000;

    /// A long run with heading north and no steady wind, so NED = (u_g, v_g, w_g).
    fn long_run(seed: u64) -> (DrydenParams, f64, Vec<Vector3<f64>>) {
        let params = DrydenParams::low_altitude(TurbulenceLevel::Moderate, H_TEST_M);
        let dt_s = params.length_u_m / V_TEST_MPS / STEPS_PER_T;
        let mut wind = WindModel::with_dryden(Vector3::zeros(), params, dt_s, seed);
        let samples = (0..N_LONG).map(|_| wind.step(V_TEST_MPS, 0.0)).collect();
        (params, dt_s, samples)
    }

    /// Effective number of independent samples of a process with correlation time `t_s` over
    /// `duration_s`: N_eff = D / (2T). For the variance of a Gauss-Markov process the exact
    /// figure is D / T (sum of rho^2 = T/dt), and D / (8T/5) for the Dryden second-order form,
    /// so D / (2T) is conservative for both.
    fn n_eff(duration_s: f64, t_s: f64) -> f64 {
        duration_s / (2.0 * t_s)
    }

    /// Mean of x_k^2 (the mean is known to be zero).
    fn variance(xs: &[f64]) -> f64 {
        xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64
    }

    /// Autocorrelation estimate at a lag of `m` samples (known zero mean).
    fn autocorr(xs: &[f64], m: usize) -> f64 {
        let num: f64 = xs.iter().zip(&xs[m..]).map(|(a, b)| a * b).sum();
        num / xs.iter().map(|x| x * x).sum::<f64>()
    }

    fn component(samples: &[Vector3<f64>], i: usize) -> Vec<f64> {
        samples.iter().map(|v| v[i]).collect()
    }

    #[test]
    fn low_altitude_parameters_match_mil_f_8785c() {
        // At 1000 ft the model is isotropic: sigma_u = sigma_v = sigma_w = 0.1 W20,
        // L = 1000 ft.
        let p = DrydenParams::low_altitude(TurbulenceLevel::Light, 1000.0 * FT_TO_M);
        let sigma_w = 0.1 * 15.0 * KT_TO_MPS;
        assert_relative_eq!(p.sigma_w_mps, sigma_w, max_relative = EXACT_REL_TOL);
        assert_relative_eq!(p.sigma_u_mps, sigma_w, max_relative = EXACT_REL_TOL);
        assert_relative_eq!(p.length_u_m, 304.8, max_relative = EXACT_REL_TOL);
        assert_relative_eq!(p.length_w_m, 304.8, max_relative = EXACT_REL_TOL);
        // At 100 ft, moderate: shape = 0.177 + 0.0823 = 0.2593; sigma_w = 3 kt = 1.5433 m/s,
        // sigma_u = 1.5433 / 0.2593^0.4 = 2.6481 m/s, L_u = 100 / 0.2593^1.2 ft = 505.17 ft
        // (hand values to 5 significant figures).
        let p = DrydenParams::low_altitude(TurbulenceLevel::Moderate, 100.0 * FT_TO_M);
        assert_relative_eq!(p.sigma_w_mps, 1.5433, max_relative = HAND_VALUE_REL_TOL);
        assert_relative_eq!(p.sigma_u_mps, 2.6481, max_relative = HAND_VALUE_REL_TOL);
        assert_relative_eq!(
            p.length_u_m,
            505.17 * FT_TO_M,
            max_relative = HAND_VALUE_REL_TOL
        );
        assert_relative_eq!(p.length_w_m, 30.48, max_relative = EXACT_REL_TOL);
        // Heights are clamped to the model's range [10, 1000] ft.
        let low = DrydenParams::low_altitude(TurbulenceLevel::Light, 0.0);
        assert_relative_eq!(low.length_w_m, 10.0 * FT_TO_M, max_relative = EXACT_REL_TOL);
        let high = DrydenParams::low_altitude(TurbulenceLevel::Light, 1500.0);
        assert_relative_eq!(high.length_u_m, 304.8, max_relative = EXACT_REL_TOL);
    }

    #[test]
    fn level_names_parse() {
        assert_eq!(
            TurbulenceLevel::from_name("none"),
            Some(TurbulenceLevel::None)
        );
        assert_eq!(
            TurbulenceLevel::from_name("light"),
            Some(TurbulenceLevel::Light)
        );
        assert_eq!(
            TurbulenceLevel::from_name("moderate"),
            Some(TurbulenceLevel::Moderate)
        );
        assert_eq!(TurbulenceLevel::from_name("severe"), None);
    }

    #[test]
    fn van_loan_matches_closed_form() {
        // Phi = e^{-r} [[1, r], [0, 1]], r = dt/T; stationary process: Q_d = P - Phi P Phi^T.
        let p_inf = Matrix2::new(0.5, 0.5, 0.5, 1.0);
        for &(t_s, dt_s) in &[(6.0, 0.6), (0.2, 0.02), (0.05, 0.02), (10.0, 0.005)] {
            let (phi, qd) = second_order_discrete(t_s, dt_s);
            let r: f64 = dt_s / t_s;
            let phi_exact = Matrix2::new(1.0, r, 0.0, 1.0) * (-r).exp();
            assert_abs_diff_eq!(phi, phi_exact, epsilon = EXPM_TOL);
            let qd_exact = p_inf - phi_exact * p_inf * phi_exact.transpose();
            assert_abs_diff_eq!(qd, qd_exact, epsilon = EXPM_TOL);
            // The factor reproduces Q_d.
            let l = cholesky_psd_2x2(&qd);
            assert_abs_diff_eq!(l * l.transpose(), qd, epsilon = EXPM_TOL);
        }
    }

    #[test]
    fn none_returns_exactly_the_steady_wind() {
        let steady = Vector3::new(-3.0, 1.5, 0.2);
        let mut wind = WindModel::new(steady, TurbulenceLevel::None, 100.0, 0.02, 7);
        assert!(wind.dryden().is_none());
        for k in 0..1000 {
            let w = wind.step(20.0, 0.01 * k as f64);
            for i in 0..3 {
                assert_eq!(w[i].to_bits(), steady[i].to_bits());
            }
        }
        assert_eq!(wind.steady_ned_mps(), steady);
    }

    #[test]
    fn same_seed_same_series_different_seed_different_series() {
        let run = |seed| {
            let mut w = WindModel::new(Vector3::zeros(), TurbulenceLevel::Light, 100.0, 0.02, seed);
            (0..500)
                .flat_map(|k| {
                    let v = w.step(20.0 + 0.01 * k as f64, 0.3);
                    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
                })
                .collect::<Vec<u64>>()
        };
        assert_eq!(run(7), run(7));
        let (a, b) = (run(7), run(8));
        assert!(a.iter().zip(&b).all(|(x, y)| x != y));
    }

    #[test]
    fn heading_rotates_gusts_into_ned() {
        // Same seed and airspeed: the gust triple is identical, only its rotation differs.
        let steady = Vector3::new(1.0, 2.0, 0.5);
        let make = || WindModel::new(steady, TurbulenceLevel::Moderate, 50.0, 0.02, 3);
        let (mut north, mut east) = (make(), make());
        for _ in 0..100 {
            let g0 = north.step(25.0, 0.0) - steady; // (u, v, w)
            let g90 = east.step(25.0, std::f64::consts::FRAC_PI_2) - steady; // (-v, u, w)
            assert_abs_diff_eq!(g90.x, -g0.y, epsilon = ROTATION_TOL_MPS);
            assert_abs_diff_eq!(g90.y, g0.x, epsilon = ROTATION_TOL_MPS);
            assert_abs_diff_eq!(g90.z, g0.z, epsilon = ROTATION_TOL_MPS);
        }
    }

    #[test]
    fn variance_of_each_component_matches_sigma() {
        let (p, dt_s, samples) = long_run(11);
        let duration_s = N_LONG as f64 * dt_s;
        let cases = [
            (0, p.sigma_u_mps, p.length_u_m),
            (1, p.sigma_v_mps, p.length_v_m),
            (2, p.sigma_w_mps, p.length_w_m),
        ];
        for (i, sigma, length) in cases {
            let var = variance(&component(&samples, i));
            // sd of the sample variance <= sigma^2 sqrt(1 / N_eff) (see n_eff).
            let tol = K_SIGMA * sigma * sigma / n_eff(duration_s, length / V_TEST_MPS).sqrt();
            assert_abs_diff_eq!(var, sigma * sigma, epsilon = tol);
        }
    }

    #[test]
    fn u_autocorrelation_at_lag_t_is_exp_minus_one() {
        let (p, dt_s, samples) = long_run(12);
        let t_u = p.length_u_m / V_TEST_MPS;
        let duration_s = N_LONG as f64 * dt_s;
        // dt = T_u / 10 exactly, so lag T_u is 10 samples.
        let rho = autocorr(&component(&samples, 0), STEPS_PER_T as usize);
        // Bartlett's formula bounds the sd of rho_hat by sqrt(2 / N_eff) (for the AR(1) at lag
        // T it is sqrt(0.30 / N_eff)).
        let tol = K_SIGMA * (2.0 / n_eff(duration_s, t_u)).sqrt();
        assert_abs_diff_eq!(rho, (-1.0f64).exp(), epsilon = tol);
    }

    #[test]
    fn v_and_w_autocorrelation_is_dryden() {
        let (p, dt_s, samples) = long_run(13);
        let duration_s = N_LONG as f64 * dt_s;
        for (i, length) in [(1, p.length_v_m), (2, p.length_w_m)] {
            let t_s = length / V_TEST_MPS;
            let xs = component(&samples, i);
            // Sd of rho_hat <= sqrt(2 / N_eff) by Bartlett's formula (<= sqrt(0.9 / N_eff) for
            // the Dryden form).
            let tol = K_SIGMA * (2.0 / n_eff(duration_s, t_s)).sqrt();
            // Lags near T (rho = e^-1 / 2, a first-order process would give e^-1) and near 2T
            // (the Dryden zero crossing, a first-order process would give e^-2).
            for lag_t in [1.0, 2.0] {
                let m = (lag_t * t_s / dt_s).round() as usize;
                let tau = m as f64 * dt_s;
                let expected = (1.0 - tau / (2.0 * t_s)) * (-tau / t_s).exp();
                assert_abs_diff_eq!(autocorr(&xs, m), expected, epsilon = tol);
            }
        }
    }

    #[test]
    fn filters_start_stationary() {
        // Across independent seeds, the very first sample has the Dryden variance.
        const N_SEEDS: usize = 20_000;
        let p = DrydenParams::low_altitude(TurbulenceLevel::Light, H_TEST_M);
        let dt_s = p.length_u_m / V_TEST_MPS / STEPS_PER_T;
        let first: Vec<Vector3<f64>> = (0..N_SEEDS as u64)
            .map(|seed| {
                WindModel::with_dryden(Vector3::zeros(), p, dt_s, seed).step(V_TEST_MPS, 0.0)
            })
            .collect();
        for (i, sigma) in [p.sigma_u_mps, p.sigma_v_mps, p.sigma_w_mps]
            .into_iter()
            .enumerate()
        {
            // Independent samples: sd of the sample variance = sigma^2 sqrt(2 / N).
            let tol = K_SIGMA * sigma * sigma * (2.0 / N_SEEDS as f64).sqrt();
            assert_abs_diff_eq!(
                variance(&component(&first, i)),
                sigma * sigma,
                epsilon = tol
            );
        }
    }

    #[test]
    fn coefficients_are_reused_for_small_airspeed_changes() {
        let mut gust = SecondOrderGust::new(100.0, stream_rng(1, 0));
        gust.step(20.0, 0.02);
        let phi_20 = gust.phi;
        gust.step(20.0 * (1.0 + 0.5 * V_RECOMPUTE_REL), 0.02);
        assert_eq!(gust.phi, phi_20);
        assert_eq!(gust.v_cached_mps, Some(20.0));
        gust.step(25.0, 0.02);
        assert_eq!(gust.v_cached_mps, Some(25.0));
        let (phi_25, _) = second_order_discrete(100.0 / 25.0, 0.02);
        assert_abs_diff_eq!(gust.phi, phi_25, epsilon = EXPM_TOL);
    }
}
