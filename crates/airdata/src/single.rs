//! The single-filter architecture (thesis Sec. 4.1, eq. (4.1), Fig. 4.1): one EKF that
//! propagates the aircraft model and takes GPS velocity, gyros and accelerometers as
//! measurements, estimating the inertial sensor biases alongside the air data.
//!
//! Kept so that users can see on their own data the trade-off of thesis Fig. 4.7: with a good
//! IMU (small biases) and a good model it works; with a consumer MEMS IMU the accelerometer
//! biases cannot be told apart from model error (4.12), the estimate goes biased, and its
//! covariance does not know it.
//!
//! State (4.1): `V_B` \[m/s\], `omega` \[rad/s\], attitude (NED small-angle error), wind
//! `W_N` \[m/s\], accelerometer bias `b_a` \[m/s^2\], gyro bias `b_g` \[rad/s\]: 18 error states.
//! - Time update: the same model dynamics as Filter 2 (3.51), (3.52), (3.43), (3.16), with the
//!   model's force and moment error as white process noise (the `aero_*_bias` settings'
//!   driving noise `2 std^2 / tau`; `aero_bias_reverts` and
//!   `aero_pitch_moment_mean_std_radps2` have no meaning here, as there are no bias states),
//!   wind as in Filter 2, sensor biases as random walks.
//! - Measurements: gyro (4.2) `omega_gyro = omega + b_g`, accelerometer (4.3)
//!   `f = V_B_dot - g_B + omega x V_B + b_a` (the model's force rows), at every IMU sample;
//!   GPS velocity (3.1) `V_N = C_NB V_B + W_N` at each fix.
#![allow(non_snake_case)]

use crate::airdata_filter::AirDataEstimate;
use crate::dynamics::{Inputs, ModelDynamics, N_INPUTS};
use crate::input_noise::InputNoise;
use crate::kalman::joseph_update;
use crate::{AirDataTuning, Innovation, InsConfig};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// Error-state layout of the single filter.
pub mod idx_single {
    /// Body velocity error \[m/s\] (3).
    pub const VEL: usize = 0;
    /// Body rate error \[rad/s\] (3).
    pub const RATE: usize = 3;
    /// Attitude error, small rotation in NED \[rad\] (3).
    pub const ATT: usize = 6;
    /// Wind error, NED \[m/s\] (3).
    pub const WIND: usize = 9;
    /// Accelerometer bias error \[m/s^2\] (3).
    pub const ACC_BIAS: usize = 12;
    /// Gyro bias error \[rad/s\] (3).
    pub const GYRO_BIAS: usize = 15;
    /// Number of error states.
    pub const N: usize = 18;
}
use idx_single as ix;

type Vec18 = SVector<f64, { ix::N }>;
type Mat18 = SMatrix<f64, { ix::N }, { ix::N }>;

/// The single-filter air data EKF.
#[derive(Clone, Debug)]
pub struct SingleFilter {
    tuning: AirDataTuning,
    ins: InsConfig,
    v_body_mps: Vector3<f64>,
    omega_radps: Vector3<f64>,
    quat_ned_body: UnitQuaternion<f64>,
    wind_ned_mps: Vector3<f64>,
    accel_bias_mps2: Vector3<f64>,
    gyro_bias_radps: Vector3<f64>,
    p: Mat18,
    /// Per-sample input noise (raised for frozen inputs).
    input_noise: InputNoise,
}

impl SingleFilter {
    /// Starts from an attitude (leveling and GPS course), the GPS velocity and the gyro, with
    /// the initial uncertainties of (4.29) and the IMU's bias uncertainty.
    pub fn new(
        tuning: AirDataTuning,
        ins: InsConfig,
        model: &ModelDynamics,
        quat_ned_body: UnitQuaternion<f64>,
        v_ned_mps: &Vector3<f64>,
        gyro_radps: &Vector3<f64>,
    ) -> Self {
        let speed = v_ned_mps.norm();
        let v_trim = model.v_trim_body_mps;
        let mut p = Mat18::zeros();
        let t = &tuning;
        for k in 0..3 {
            p[(ix::VEL + k, ix::VEL + k)] = t.init_velocity_std_mps[k].powi(2);
            p[(ix::RATE + k, ix::RATE + k)] = ins.init_gyro_bias_std_radps.powi(2);
            let att = if k < 2 {
                ins.init_tilt_std_rad
            } else {
                ins.init_heading_std_rad
            };
            p[(ix::ATT + k, ix::ATT + k)] = att.powi(2);
            p[(ix::WIND + k, ix::WIND + k)] = t.init_wind_std_mps[k].powi(2);
            p[(ix::ACC_BIAS + k, ix::ACC_BIAS + k)] = ins.init_accel_bias_std_mps2.powi(2);
            p[(ix::GYRO_BIAS + k, ix::GYRO_BIAS + k)] = ins.init_gyro_bias_std_radps.powi(2);
        }
        Self {
            v_body_mps: v_trim * (speed / v_trim.norm().max(1e-9)),
            omega_radps: *gyro_radps,
            quat_ned_body,
            wind_ned_mps: Vector3::zeros(),
            accel_bias_mps2: Vector3::zeros(),
            gyro_bias_radps: Vector3::zeros(),
            p,
            input_noise: InputNoise::new(t),
            tuning,
            ins,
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

    /// Marks a surface input (packed slot 0-2) as frozen or live, as
    /// [`AirDataFilter::set_input_frozen`](crate::AirDataFilter::set_input_frozen) does.
    pub fn set_input_frozen(&mut self, slot: usize, frozen: bool) {
        self.input_noise.set_frozen(slot, frozen);
    }

    /// The error-state covariance (order of [`idx_single`]).
    pub fn covariance(&self) -> &Mat18 {
        &self.p
    }

    /// Time update over `dt_s` (midpoint rule; `Phi = exp(F dt)` to fourth order).
    pub fn predict(&mut self, model: &ModelDynamics, u: &Inputs, dt_s: f64) {
        let c = self.quat_ned_body.to_rotation_matrix().into_inner();
        let mut f = Mat18::zeros();
        f.fixed_view_mut::<9, 9>(ix::VEL, ix::VEL)
            .copy_from(&model.dynamic_jacobian(&c, &self.v_body_mps, &self.omega_radps));
        f[(ix::WIND + 2, ix::WIND + 2)] = -1.0 / self.tuning.wind_d.tau_s;
        (self.v_body_mps, self.omega_radps, self.quat_ned_body) = model.midpoint_step(
            (&self.v_body_mps, &self.omega_radps, &self.quat_ned_body),
            u,
            &SVector::zeros(),
            dt_s,
        );
        self.wind_ned_mps.z *= (-dt_s / self.tuning.wind_d.tau_s).exp();
        let fdt = f * dt_s;
        let fdt2 = fdt * fdt;
        let phi = Mat18::identity()
            + fdt
            + fdt2 * 0.5
            + fdt2 * fdt * (1.0 / 6.0)
            + fdt2 * fdt2 * (1.0 / 24.0);
        let t = &self.tuning;
        let mut q = Vec18::zeros();
        let aero = t.aero_bias_psd();
        for k in 0..3 {
            q[ix::VEL + k] = aero[k];
            q[ix::RATE + k] = aero[3 + k];
            q[ix::WIND + k] = if k < 2 {
                t.wind_ne.psd()
            } else {
                t.wind_d.psd()
            };
            q[ix::ACC_BIAS + k] = self.ins.accel_bias_walk_mps2_rtsec.powi(2);
            q[ix::GYRO_BIAS + k] = self.ins.gyro_bias_walk_radps_rtsec.powi(2);
        }
        let gqg = Mat18::from_diagonal(&q);
        let mut g = SMatrix::<f64, { ix::N }, N_INPUTS>::zeros();
        g.fixed_view_mut::<6, N_INPUTS>(ix::VEL, 0)
            .copy_from(&model.b);
        let gamma = (Mat18::identity() + fdt * 0.5) * g * dt_s;
        let half_q = gqg * (0.5 * dt_s);
        self.p = phi * (self.p + half_q) * phi.transpose()
            + half_q
            + gamma * self.input_noise.covariance() * gamma.transpose();
        crate::kalman::symmetrize(&mut self.p);
    }

    /// Gyro (4.2) and accelerometer (4.3) update at one IMU sample.
    pub fn update_imu(
        &mut self,
        model: &ModelDynamics,
        gyro_radps: &Vector3<f64>,
        accel_mps2: &Vector3<f64>,
        u: &Inputs,
    ) -> Innovation {
        let f_pred = model.specific_force(
            &self.v_body_mps,
            &self.omega_radps,
            &self.quat_ned_body,
            u,
            &SVector::zeros(),
        );
        let mut nu = SVector::<f64, 6>::zeros();
        nu.fixed_rows_mut::<3>(0)
            .copy_from(&(gyro_radps - (self.omega_radps + self.gyro_bias_radps)));
        nu.fixed_rows_mut::<3>(3)
            .copy_from(&(accel_mps2 - (f_pred + self.accel_bias_mps2)));
        let mut H = SMatrix::<f64, 6, { ix::N }>::zeros();
        H.fixed_view_mut::<3, 3>(0, ix::RATE).fill_with_identity();
        H.fixed_view_mut::<3, 3>(0, ix::GYRO_BIAS)
            .fill_with_identity();
        let (d_vel, d_rate) = model.specific_force_jacobian(&self.v_body_mps, &self.omega_radps);
        H.fixed_view_mut::<3, 3>(3, ix::VEL).copy_from(&d_vel);
        H.fixed_view_mut::<3, 3>(3, ix::RATE).copy_from(&d_rate);
        H.fixed_view_mut::<3, 3>(3, ix::ACC_BIAS)
            .fill_with_identity();
        let b_v = model.b.fixed_rows::<3>(0);
        let mut R = SMatrix::<f64, 6, 6>::zeros();
        R.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.ins.gyro_noise_std_radps.powi(2)));
        let force_model = Vector3::from(self.tuning.specific_force_model_std_mps2).map(|s| s * s);
        R.fixed_view_mut::<3, 3>(3, 3).copy_from(
            &(Matrix3::identity() * self.ins.accel_noise_std_mps2.powi(2)
                + Matrix3::from_diagonal(&force_model)
                + b_v * self.input_noise.covariance() * b_v.transpose()),
        );
        self.apply(&nu, &H, &R, self.tuning.gate_chi2)
    }

    /// GPS velocity update (3.1).
    pub fn update_gps_velocity(&mut self, v_ned_mps: &Vector3<f64>) -> Innovation {
        let c = self.quat_ned_body.to_rotation_matrix().into_inner();
        let v_ned_air = c * self.v_body_mps;
        let nu = v_ned_mps - (v_ned_air + self.wind_ned_mps);
        let mut H = SMatrix::<f64, 3, { ix::N }>::zeros();
        H.fixed_view_mut::<3, 3>(0, ix::VEL).copy_from(&c);
        H.fixed_view_mut::<3, 3>(0, ix::ATT)
            .copy_from(&(-v_ned_air.cross_matrix()));
        H.fixed_view_mut::<3, 3>(0, ix::WIND).fill_with_identity();
        let R = Matrix3::from_diagonal(&Vector3::new(
            self.ins.gps_vel_std_ne_mps.powi(2),
            self.ins.gps_vel_std_ne_mps.powi(2),
            self.ins.gps_vel_std_d_mps.powi(2),
        ));
        self.apply(&nu, &H, &R, self.tuning.gate_chi2)
    }

    fn apply<const M: usize>(
        &mut self,
        nu: &SVector<f64, M>,
        H: &SMatrix<f64, M, { ix::N }>,
        R: &SMatrix<f64, M, M>,
        gate: f64,
    ) -> Innovation {
        let (dx, innovation) = joseph_update(&mut self.p, nu, H, R, gate);
        if let Some(dx) = dx {
            self.v_body_mps += dx.fixed_rows::<3>(ix::VEL);
            self.omega_radps += dx.fixed_rows::<3>(ix::RATE);
            let eps: Vector3<f64> = dx.fixed_rows::<3>(ix::ATT).into_owned();
            self.quat_ned_body = UnitQuaternion::from_scaled_axis(eps) * self.quat_ned_body;
            self.wind_ned_mps += dx.fixed_rows::<3>(ix::WIND);
            self.accel_bias_mps2 += dx.fixed_rows::<3>(ix::ACC_BIAS);
            self.gyro_bias_radps += dx.fixed_rows::<3>(ix::GYRO_BIAS);
        }
        innovation
    }

    /// Whether every variance is finite and non-negative.
    pub fn is_healthy(&self) -> bool {
        self.p.diagonal().iter().all(|v| v.is_finite() && *v >= 0.0)
            && self.v_body_mps.iter().all(|v| v.is_finite())
    }

    /// V, alpha, beta and wind with their 1-sigma; `aero_bias` is zero (this architecture
    /// has no aero-bias states).
    pub fn estimate(&self) -> AirDataEstimate {
        let mut wind_cov = Matrix3::zeros();
        wind_cov.copy_from(&self.p.fixed_view::<3, 3>(ix::WIND, ix::WIND));
        AirDataEstimate::from_state(
            &self.v_body_mps,
            &self.p.fixed_view::<3, 3>(ix::VEL, ix::VEL).into_owned(),
            &self.wind_ned_mps,
            &wind_cov,
            &self.omega_radps,
            &self.quat_ned_body,
            &SVector::zeros(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerofit_flightsim::{TrimSpec, airframes, linear_model, trim};

    /// A frozen elevator reading enters one time update as the wide frozen-input noise: the
    /// pitch-rate variance grows by (M_de dt)^2 (sigma_frozen^2 - sigma_live^2) more than with
    /// a live reading (to first order in dt; dt = 2 ms keeps the F dt / 2 term of Gamma
    /// below 1%).
    #[test]
    fn a_frozen_surface_widens_the_time_update_by_its_control_derivative() {
        let af = airframes::ultrastick120();
        let spec = TrimSpec::straight_and_level(19.0, 300.0);
        let linear = linear_model(&af, &trim(&af, &spec).expect("19 m/s trims"));
        let (model, columns) = ModelDynamics::from_model(&linear, "us120").expect("model");
        let slot = columns
            .0
            .iter()
            .position(|c| c.as_deref() == Some("elevator_rad"))
            .expect("an elevator input");
        let start = || {
            SingleFilter::new(
                AirDataTuning::default(),
                InsConfig::default(),
                &model,
                UnitQuaternion::identity(),
                &Vector3::new(19.0, 0.0, 0.0),
                &Vector3::zeros(),
            )
        };
        let (mut live, mut frozen) = (start(), start());
        frozen.set_input_frozen(slot, true);
        let dt_s = 0.002;
        let u = model.u_trim;
        live.predict(&model, &u, dt_s);
        frozen.predict(&model, &u, dt_s);
        let q = ix::RATE + 1;
        let grew = frozen.covariance()[(q, q)] - live.covariance()[(q, q)];
        let sigma_live = AirDataTuning::default().surface_noise_std_rad;
        let expected = (model.b[(4, slot)] * dt_s).powi(2)
            * (crate::estimator::FROZEN_INPUT_STD_RAD.powi(2) - sigma_live.powi(2));
        assert!(
            (grew - expected).abs() <= 0.02 * expected,
            "pitch-rate variance grew {grew:.4e} more, expected {expected:.4e}"
        );
        // And the other surfaces' slots are untouched.
        let r = ix::RATE;
        assert!(
            (frozen.covariance()[(r, r)] - live.covariance()[(r, r)]).abs()
                <= 1e-3 * live.covariance()[(r, r)]
        );
    }
}
