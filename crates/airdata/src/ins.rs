//! Filter 1: the 15-state INS/GPS error-state EKF (thesis Sec. 4.2, eq. (4.13)).
#![allow(non_snake_case)]

use crate::kalman::{consistent_scale, joseph_update};
use aerofit_core::{Euler, G0_MPS2, euler_from_quat_ned_body, quat_ned_body_from_euler};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// Error-state layout: named indices, never magic numbers.
pub mod idx {
    /// Position error, NED \[m\] (3).
    pub const POS: usize = 0;
    /// Velocity error, NED \[m/s\] (3).
    pub const VEL: usize = 3;
    /// Attitude error, small rotation in NED \[rad\] (3).
    pub const ATT: usize = 6;
    /// Accelerometer bias error, body \[m/s^2\] (3).
    pub const ACC_BIAS: usize = 9;
    /// Gyro bias error, body \[rad/s\] (3).
    pub const GYRO_BIAS: usize = 12;
    /// Number of error states.
    pub const N: usize = 15;
}

type Vec15 = SVector<f64, { idx::N }>;
type Mat15 = SMatrix<f64, { idx::N }, { idx::N }>;

/// Noise and initial-uncertainty settings of the INS (defaults: a consumer MEMS IMU of the
/// ADIS16405 class and a 5 Hz GPS, as the thesis flew).
#[derive(Clone, Debug, PartialEq)]
pub struct InsConfig {
    /// Accelerometer white noise per sample \[m/s^2\].
    pub accel_noise_std_mps2: f64,
    /// Gyro white noise per sample \[rad/s\].
    pub gyro_noise_std_radps: f64,
    /// Accelerometer bias random-walk rate \[m/s^2 / sqrt(s)\].
    pub accel_bias_walk_mps2_rtsec: f64,
    /// Gyro bias random-walk rate \[rad/s / sqrt(s)\].
    pub gyro_bias_walk_radps_rtsec: f64,
    /// GPS horizontal position 1-sigma \[m\] (covers its slowly wandering error).
    pub gps_pos_std_ne_m: f64,
    /// GPS vertical position 1-sigma \[m\].
    pub gps_pos_std_d_m: f64,
    /// GPS horizontal velocity 1-sigma \[m/s\].
    pub gps_vel_std_ne_mps: f64,
    /// GPS vertical velocity 1-sigma \[m/s\].
    pub gps_vel_std_d_mps: f64,
    /// Initial roll and pitch 1-sigma \[rad\] (accelerometer leveling in flight).
    pub init_tilt_std_rad: f64,
    /// Initial heading 1-sigma \[rad\] (GPS course; sideslip and crab unknown).
    pub init_heading_std_rad: f64,
    /// Initial accelerometer bias 1-sigma \[m/s^2\].
    pub init_accel_bias_std_mps2: f64,
    /// Initial gyro bias 1-sigma \[rad/s\].
    pub init_gyro_bias_std_radps: f64,
    /// Innovation gate: chi-square of the 6-dof GPS innovation above which the fix is
    /// rejected (99.99% for 6 dof is 27.86).
    pub gate_chi2: f64,
    /// GPS fixes rejected in a row after which the covariance is scaled up to fit the
    /// innovation and the fix taken (10 at 5 Hz: 2 s).
    pub recover_after_rejections: u32,
}

impl Default for InsConfig {
    fn default() -> Self {
        Self {
            accel_noise_std_mps2: 0.05,
            gyro_noise_std_radps: 0.1f64.to_radians(),
            accel_bias_walk_mps2_rtsec: 1e-3,
            // A Gauss-Markov drift of 0.02 deg/s with tau = 300 s (ADIS16405 class) wanders like a
            // random walk of sigma sqrt(2 / tau) = 0.0016 deg/s/sqrt(s) over the filter's horizon.
            gyro_bias_walk_radps_rtsec: 0.0016f64.to_radians(),
            gps_pos_std_ne_m: 2.0,
            gps_pos_std_d_m: 4.0,
            gps_vel_std_ne_mps: 0.15,
            gps_vel_std_d_mps: 0.25,
            init_tilt_std_rad: 3f64.to_radians(),
            init_heading_std_rad: 15f64.to_radians(),
            init_accel_bias_std_mps2: 0.1,
            init_gyro_bias_std_radps: 0.5f64.to_radians(),
            gate_chi2: DEFAULT_GATE_CHI2,
            recover_after_rejections: 10,
        }
    }
}

/// The default chi-square gate of a GPS update (6 degrees of freedom, tail 1e-4).
const DEFAULT_GATE_CHI2: f64 = 27.86;

/// A GPS fix in the local NED frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsFix {
    /// Position, NED \[m\].
    pub pos_ned_m: Vector3<f64>,
    /// Velocity, NED \[m/s\]: measured, or with `has_velocity` false, the mean velocity
    /// between this fix and the latest one [`DERIVED_VELOCITY_BASELINE_S`] or more earlier
    /// (so about half the baseline late; for the alignment's heading and the airborne test
    /// only, never a measurement).
    pub v_ned_mps: Vector3<f64>,
    /// Whether the receiver gave the velocity (false for a log of GPS position alone).
    pub has_velocity: bool,
}

/// The baseline \[s\] over which a velocity is derived from GPS positions where the log has
/// none: long enough that the positions' white error (0.5-2 m) leaves a velocity good to
/// about a metre per second, for a heading to align on at flying speed.
pub const DERIVED_VELOCITY_BASELINE_S: f64 = 2.0;

/// The chi-square gate of a position-only update (3 degrees of freedom) with the same tail
/// probability, 1e-4, as [`InsConfig::gate_chi2`]'s default of 27.86 for position and
/// velocity (6). A gate set otherwise is scaled by their ratio, which keeps its tail only
/// approximately (a 6-dof gate of 12.59, the 5% point, becomes 9.54 where 3 dof's 5% point
/// is 7.81).
const GATE_CHI2_POSITION_ONLY: f64 = 21.11;

/// The record of one measurement update (PX4's aid-source record).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Innovation {
    /// Normalised innovation squared nu' S^-1 nu (of Filter 2's inflated updates, the one
    /// before the inflation, which the gate rejected).
    pub nis: f64,
    /// Its degrees of freedom (the innovation's dimension): the NIS of a consistent
    /// filter is chi-square with `dof` degrees of freedom.
    pub dof: usize,
    /// Whether the update was applied (false: rejected by the gate).
    pub accepted: bool,
    /// The update was applied after the covariance was scaled up to make the innovation
    /// consistent (a recovery after repeated rejections).
    pub inflated: bool,
}

/// The INS solution at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InsEstimate {
    /// Position, NED \[m\].
    pub pos_ned_m: Vector3<f64>,
    /// Velocity, NED \[m/s\].
    pub v_ned_mps: Vector3<f64>,
    /// Attitude.
    pub euler: Euler,
    /// Accelerometer bias estimate \[m/s^2\].
    pub accel_bias_mps2: Vector3<f64>,
    /// Gyro bias estimate \[rad/s\].
    pub gyro_bias_radps: Vector3<f64>,
    /// Bias-corrected body rates \[rad/s\].
    pub omega_body_radps: Vector3<f64>,
    /// Bias-corrected specific force \[m/s^2\].
    pub f_body_mps2: Vector3<f64>,
    /// 1-sigma of velocity (NED) and attitude error (NED small angles).
    pub v_std_mps: Vector3<f64>,
    /// 1-sigma of the attitude error (NED small angles) \[rad\].
    pub att_std_rad: Vector3<f64>,
    /// Covariance of \[velocity error (NED); Euler angle errors (phi, theta, psi)\] (6x6),
    /// the measurement covariance Filter 2 takes \[thesis (4.18)\].
    pub v_att_cov: SMatrix<f64, 6, 6>,
}

/// The INS/GPS error-state EKF.
#[derive(Clone, Debug)]
pub struct Ins {
    cfg: InsConfig,
    pos_ned_m: Vector3<f64>,
    v_ned_mps: Vector3<f64>,
    quat_ned_body: UnitQuaternion<f64>,
    accel_bias_mps2: Vector3<f64>,
    gyro_bias_radps: Vector3<f64>,
    /// Error covariance P.
    p: Mat15,
    last_f_body: Vector3<f64>,
    last_omega_body: Vector3<f64>,
    /// GPS fixes rejected since the last accepted one.
    rejections_in_a_row: u32,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// The continuous error-state Jacobian F of (4.13), linearised about the mid-step attitude
/// `c_mid` (C_ned_body), which the mechanisation rotates the specific force `f` with and
/// about which a body-axis gyro error turns the attitude over the step.
#[cfg(test)]
fn error_jacobian(c_mid: &Matrix3<f64>, f: &Vector3<f64>) -> Mat15 {
    let mut big_f = Mat15::zeros();
    big_f
        .fixed_view_mut::<3, 3>(idx::POS, idx::VEL)
        .fill_with_identity();
    big_f
        .fixed_view_mut::<3, 3>(idx::VEL, idx::ATT)
        .copy_from(&(-skew(&(c_mid * f))));
    big_f
        .fixed_view_mut::<3, 3>(idx::VEL, idx::ACC_BIAS)
        .copy_from(&(-c_mid));
    big_f
        .fixed_view_mut::<3, 3>(idx::ATT, idx::GYRO_BIAS)
        .copy_from(&(-c_mid));
    big_f
}

/// `Phi = I + F dt + F^2 dt^2 / 2` of [`error_jacobian`], kept as its seven non-zero 3x3
/// blocks off the identity (F^2 adds position <- attitude, position <- accelerometer bias and
/// velocity <- gyro bias), so that `Phi P Phi'` costs 2 x 7 small products instead of two
/// 15x15x15 ones.
struct SparseTransition {
    /// (row block, column block, block) of `Phi - I`.
    blocks: [(usize, usize, Matrix3<f64>); 7],
}

impl SparseTransition {
    fn new(c_mid: &Matrix3<f64>, f: &Vector3<f64>, dt_s: f64) -> Self {
        let f_va = -skew(&(c_mid * f)); // velocity <- attitude
        let f_vb = -c_mid; // velocity <- accelerometer bias
        let f_ag = -c_mid; // attitude <- gyro bias
        let half_dt2 = 0.5 * dt_s * dt_s;
        Self {
            blocks: [
                (idx::POS, idx::VEL, Matrix3::identity() * dt_s),
                (idx::POS, idx::ATT, f_va * half_dt2),
                (idx::POS, idx::ACC_BIAS, f_vb * half_dt2),
                (idx::VEL, idx::ATT, f_va * dt_s),
                (idx::VEL, idx::ACC_BIAS, f_vb * dt_s),
                (idx::VEL, idx::GYRO_BIAS, f_va * f_ag * half_dt2),
                (idx::ATT, idx::GYRO_BIAS, f_ag * dt_s),
            ],
        }
    }

    /// `Phi P Phi'` with `Phi = I + N`: `A = P + N P`, then `A + A N'`.
    fn apply(&self, p: &Mat15) -> Mat15 {
        let mut a = *p;
        for (r, c, m) in &self.blocks {
            let rows = m * p.fixed_rows::<3>(*c);
            let mut target = a.fixed_rows_mut::<3>(*r);
            target += rows;
        }
        let mut out = a;
        for (r, c, m) in &self.blocks {
            let cols = a.fixed_columns::<3>(*c) * m.transpose();
            let mut target = out.fixed_columns_mut::<3>(*r);
            target += cols;
        }
        out
    }

    /// The full Phi (for tests).
    #[cfg(test)]
    fn matrix(&self) -> Mat15 {
        let mut phi = Mat15::identity();
        for (r, c, m) in &self.blocks {
            phi.fixed_view_mut::<3, 3>(*r, *c).copy_from(m);
        }
        phi
    }
}

/// What roll and pitch are levelled from: the specific force the accelerometer measured
/// (body axes) and the acceleration the GPS velocities show (NED), both means over one
/// interval, and the course over it.
///
/// The accelerometer reads `f_B = C_BN (a_N - g_N)`: in unaccelerated flight `a_N = 0` and the
/// specific force points against gravity (plain levelling); in a steady 45 deg turn it points
/// 45 deg from it, and levelling on it alone reads the bank as zero. With
/// `f_H = R_3(psi) (a_N - g_N)` (heading axes), `f_B = R_1(phi) R_2(theta) f_H` gives pitch
/// from the x row and roll from the y-z rows:
///
/// $$ f_{B,x} = f_{H,x}\cos\theta - f_{H,z}\sin\theta,\qquad
///    \phi = \operatorname{atan2}(g_z, g_y) - \operatorname{atan2}(f_{B,z}, f_{B,y}),\quad
///    g = R_2(\theta) f_H $$
///
/// (the pitch root nearer level). With `a_N = 0` these are [`Ins::align`]'s formulas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leveling {
    /// Mean specific force over the interval \[m/s^2, body\].
    pub f_body_mps2: Vector3<f64>,
    /// Mean acceleration over the interval \[m/s^2, NED\]: the change of the GPS velocity
    /// over it.
    pub a_ned_mps2: Vector3<f64>,
    /// Course over the interval \[rad\] (the heading the acceleration is resolved in).
    pub psi_rad: f64,
}

impl Leveling {
    /// Roll and pitch \[rad\]. The specific force's direction is what counts (its
    /// magnitude is scaled to the expected one's), as in plain levelling, whose formulas
    /// these are, exactly, without acceleration.
    pub fn roll_pitch_rad(&self) -> (f64, f64) {
        let f_b = &self.f_body_mps2;
        if self.a_ned_mps2 == Vector3::zeros() {
            return ((-f_b.y).atan2(-f_b.z), f_b.x.atan2(f_b.y.hypot(f_b.z)));
        }
        let f_ned = self.a_ned_mps2 - Vector3::new(0.0, 0.0, G0_MPS2);
        let (s, c) = self.psi_rad.sin_cos();
        // Into heading axes: x along the course, y to its right, z down.
        let f_h = Vector3::new(
            c * f_ned.x + s * f_ned.y,
            -s * f_ned.x + c * f_ned.y,
            f_ned.z,
        );
        let f_b = f_b * (f_h.norm() / f_b.norm().max(f64::MIN_POSITIVE));
        // f_B,x = R cos(theta + delta) with R = |(f_H,x, f_H,z)|, delta = atan2(f_H,z, f_H,x).
        let r = f_h.x.hypot(f_h.z).max(f64::MIN_POSITIVE);
        let delta = f_h.z.atan2(f_h.x);
        let base = (f_b.x / r).clamp(-1.0, 1.0).acos();
        let wrap = aerofit_core::wrap_pi;
        let theta_rad = [wrap(base - delta), wrap(-base - delta)]
            .into_iter()
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap_or(0.0);
        let (st, ct) = theta_rad.sin_cos();
        let (g_y, g_z) = (f_h.y, f_h.x * st + f_h.z * ct);
        let phi_rad = wrap(g_z.atan2(g_y) - f_b.z.atan2(f_b.y));
        (phi_rad, theta_rad)
    }
}

impl Ins {
    /// Aligns on a GPS fix and an accelerometer sample: position and velocity from GPS,
    /// roll and pitch from the specific force (leveling, assuming unaccelerated flight),
    /// heading from the GPS course \[thesis Sec. 4.3\].
    ///
    /// $$ \phi = \operatorname{atan2}(-f_y, -f_z),\quad \theta = \operatorname{atan2}(f_x, \sqrt{f_y^2+f_z^2}),\quad
    ///    \psi = \operatorname{atan2}(v_E, v_N) $$
    pub fn align(cfg: InsConfig, fix: &GpsFix, f_body_mps2: &Vector3<f64>) -> Self {
        let psi_rad = fix.v_ned_mps.y.atan2(fix.v_ned_mps.x);
        let level = Leveling {
            f_body_mps2: *f_body_mps2,
            a_ned_mps2: Vector3::zeros(),
            psi_rad,
        };
        Self::align_in_motion(cfg, fix, &level)
    }

    /// [`Ins::align`] in accelerated flight (a turn, a pull-up): roll and pitch from the
    /// specific force against the acceleration the GPS velocities show over the same
    /// interval, heading from the course at the fix (see [`Leveling`]).
    pub fn align_in_motion(cfg: InsConfig, fix: &GpsFix, level: &Leveling) -> Self {
        let (phi_rad, theta_rad) = level.roll_pitch_rad();
        let euler = Euler {
            phi_rad,
            theta_rad,
            psi_rad: fix.v_ned_mps.y.atan2(fix.v_ned_mps.x),
        };
        let mut p = Mat15::zeros();
        let set = |p: &mut Mat15, at: usize, v: [f64; 3]| {
            for (k, s) in v.iter().enumerate() {
                p[(at + k, at + k)] = s * s;
            }
        };
        set(
            &mut p,
            idx::POS,
            [
                cfg.gps_pos_std_ne_m,
                cfg.gps_pos_std_ne_m,
                cfg.gps_pos_std_d_m,
            ],
        );
        // A velocity derived from positions: the difference of two fixes' errors over the
        // baseline.
        let derived_std = std::f64::consts::SQRT_2 / DERIVED_VELOCITY_BASELINE_S;
        let vel_std = if fix.has_velocity {
            [
                cfg.gps_vel_std_ne_mps,
                cfg.gps_vel_std_ne_mps,
                cfg.gps_vel_std_d_mps,
            ]
        } else {
            [
                derived_std * cfg.gps_pos_std_ne_m,
                derived_std * cfg.gps_pos_std_ne_m,
                derived_std * cfg.gps_pos_std_d_m,
            ]
        };
        set(&mut p, idx::VEL, vel_std);
        set(
            &mut p,
            idx::ATT,
            [
                cfg.init_tilt_std_rad,
                cfg.init_tilt_std_rad,
                cfg.init_heading_std_rad,
            ],
        );
        set(&mut p, idx::ACC_BIAS, [cfg.init_accel_bias_std_mps2; 3]);
        set(&mut p, idx::GYRO_BIAS, [cfg.init_gyro_bias_std_radps; 3]);
        Self {
            pos_ned_m: fix.pos_ned_m,
            v_ned_mps: fix.v_ned_mps,
            quat_ned_body: quat_ned_body_from_euler(&euler),
            accel_bias_mps2: Vector3::zeros(),
            gyro_bias_radps: Vector3::zeros(),
            p,
            last_f_body: level.f_body_mps2,
            last_omega_body: Vector3::zeros(),
            rejections_in_a_row: 0,
            cfg,
        }
    }

    /// Mechanises one IMU sample over `dt_s` and propagates the covariance \[thesis (4.13)\].
    ///
    /// Nominal: $q \leftarrow q\otimes\exp(\tfrac12\omega\Delta t)$,
    /// $v \leftarrow v + (C_{ned,body} f + g)\Delta t$, $p \leftarrow p + v\Delta t$, with
    /// $\omega = \tilde\omega - b_g$, $f = \tilde f - b_a$. Error dynamics (global attitude
    /// error in NED, Sola 2017 §7.2):
    ///
    /// $$ \delta\dot p = \delta v,\quad \delta\dot v = -[C f]_\times\delta\psi - C\,\delta b_a - C n_a,\quad
    ///    \delta\dot\psi = -C\,\delta b_g - C n_g,\quad \delta\dot b = n_b $$
    ///
    /// discretised as $\Phi = I + F\Delta t + \tfrac12 F^2\Delta t^2$ and
    /// $Q_d = \tfrac12(\Phi G Q G^\top\Phi^\top + G Q G^\top)\Delta t$ (trapezoid), applied as
    /// $P \leftarrow \Phi(P + \tfrac12 GQG^\top\Delta t)\Phi^\top + \tfrac12 GQG^\top\Delta t$.
    pub fn predict(&mut self, gyro_radps: &Vector3<f64>, accel_mps2: &Vector3<f64>, dt_s: f64) {
        let omega = gyro_radps - self.gyro_bias_radps;
        let f = accel_mps2 - self.accel_bias_mps2;
        // The specific force is rotated with the mid-step attitude (second order in dt, as
        // the transition matrix below is).
        let c_mid = (self.quat_ned_body * UnitQuaternion::from_scaled_axis(0.5 * omega * dt_s))
            .to_rotation_matrix()
            .into_inner();
        let a_ned = c_mid * f + Vector3::new(0.0, 0.0, G0_MPS2);
        self.pos_ned_m += self.v_ned_mps * dt_s + 0.5 * a_ned * dt_s * dt_s;
        self.v_ned_mps += a_ned * dt_s;
        self.quat_ned_body *= UnitQuaternion::from_scaled_axis(omega * dt_s);
        self.last_f_body = f;
        self.last_omega_body = omega;
        let phi = SparseTransition::new(&c_mid, &f, dt_s);
        // Continuous noise spectral densities from per-sample white noise: q = sigma^2 dt.
        let qa = self.cfg.accel_noise_std_mps2.powi(2) * dt_s;
        let qg = self.cfg.gyro_noise_std_radps.powi(2) * dt_s;
        let qba = self.cfg.accel_bias_walk_mps2_rtsec.powi(2);
        let qbg = self.cfg.gyro_bias_walk_radps_rtsec.powi(2);
        // G Q G' is diagonal (C Q C' = q I for isotropic white noise).
        let mut half_q = [0.0; idx::N];
        for k in 0..3 {
            half_q[idx::VEL + k] = qa;
            half_q[idx::ATT + k] = qg;
            half_q[idx::ACC_BIAS + k] = qba;
            half_q[idx::GYRO_BIAS + k] = qbg;
        }
        // Trapezoid rule folded into one transition: P = Phi (P + Q dt/2) Phi' + Q dt/2.
        let add_half_q = |p: &mut Mat15| {
            for (k, q) in half_q.iter().enumerate() {
                p[(k, k)] += q * (0.5 * dt_s);
            }
        };
        add_half_q(&mut self.p);
        self.p = phi.apply(&self.p);
        add_half_q(&mut self.p);
        crate::kalman::symmetrize(&mut self.p);
    }

    /// GPS position and velocity update with chi-square gating, Joseph form and error reset
    /// \[thesis (4.16)-(4.27)\].
    ///
    /// $$ \nu = z - h(\hat x),\ S = HPH^\top + R,\ K = PH^\top S^{-1},\
    ///    P = (I-KH)P(I-KH)^\top + KRK^\top $$
    pub fn update_gps(&mut self, fix: &GpsFix) -> Innovation {
        if !fix.has_velocity {
            return self.update_gps_position(fix);
        }
        let mut nu = SVector::<f64, 6>::zeros();
        nu.fixed_rows_mut::<3>(0)
            .copy_from(&(fix.pos_ned_m - self.pos_ned_m));
        nu.fixed_rows_mut::<3>(3)
            .copy_from(&(fix.v_ned_mps - self.v_ned_mps));
        let mut H = SMatrix::<f64, 6, { idx::N }>::zeros();
        H.fixed_view_mut::<3, 3>(0, idx::POS).fill_with_identity();
        H.fixed_view_mut::<3, 3>(3, idx::VEL).fill_with_identity();
        let c = &self.cfg;
        let r_diag = SVector::<f64, 6>::from_column_slice(&[
            c.gps_pos_std_ne_m.powi(2),
            c.gps_pos_std_ne_m.powi(2),
            c.gps_pos_std_d_m.powi(2),
            c.gps_vel_std_ne_mps.powi(2),
            c.gps_vel_std_ne_mps.powi(2),
            c.gps_vel_std_d_mps.powi(2),
        ]);
        let R = SMatrix::<f64, 6, 6>::from_diagonal(&r_diag);
        self.gated_update(&nu, &H, &R, self.cfg.gate_chi2)
    }

    /// The gated Joseph update of innovation `nu`, and the recovery from a run of rejections.
    fn gated_update<const M: usize>(
        &mut self,
        nu: &SVector<f64, M>,
        H: &SMatrix<f64, M, { idx::N }>,
        R: &SMatrix<f64, M, M>,
        gate_chi2: f64,
    ) -> Innovation {
        let (mut dx, mut innovation) = joseph_update(&mut self.p, nu, H, R, gate_chi2);
        if dx.is_some() {
            self.rejections_in_a_row = 0;
        } else {
            // A filter knocked off by a glitch it let through (an IMU fault) would otherwise
            // reject every later fix: after `recover_after_rejections` in a row, grow P until
            // the innovation is as likely as its degrees of freedom say, and take the fix.
            self.rejections_in_a_row += 1;
            if self.rejections_in_a_row >= self.cfg.recover_after_rejections {
                let hph = H * self.p * H.transpose();
                if let Some(scale) = consistent_scale(nu, &hph, R) {
                    self.p *= scale;
                    (dx, innovation) = joseph_update(&mut self.p, nu, H, R, f64::INFINITY);
                    innovation.inflated = true;
                    self.rejections_in_a_row = 0;
                }
            }
        }
        if let Some(dx) = dx {
            self.inject(&dx);
        }
        innovation
    }

    /// [`Ins::update_gps`] for a fix without velocity: position alone (3 rows of H), gated
    /// at the same tail probability. The velocity is then observed only through the
    /// positions' change.
    fn update_gps_position(&mut self, fix: &GpsFix) -> Innovation {
        let nu: SVector<f64, 3> = fix.pos_ned_m - self.pos_ned_m;
        let mut H = SMatrix::<f64, 3, { idx::N }>::zeros();
        H.fixed_view_mut::<3, 3>(0, idx::POS).fill_with_identity();
        let c = &self.cfg;
        let R = SMatrix::<f64, 3, 3>::from_diagonal(&SVector::<f64, 3>::new(
            c.gps_pos_std_ne_m.powi(2),
            c.gps_pos_std_ne_m.powi(2),
            c.gps_pos_std_d_m.powi(2),
        ));
        let gate = c.gate_chi2 * GATE_CHI2_POSITION_ONLY / DEFAULT_GATE_CHI2;
        self.gated_update(&nu, &H, &R, gate)
    }

    /// Error reset \[thesis (4.27)\]: fold the error estimate into the nominal state. The
    /// covariance reset Jacobian is the identity to first order for a global attitude error.
    fn inject(&mut self, dx: &Vec15) {
        self.pos_ned_m += dx.fixed_rows::<3>(idx::POS);
        self.v_ned_mps += dx.fixed_rows::<3>(idx::VEL);
        let dpsi: Vector3<f64> = dx.fixed_rows::<3>(idx::ATT).into_owned();
        self.quat_ned_body = UnitQuaternion::from_scaled_axis(dpsi) * self.quat_ned_body;
        self.accel_bias_mps2 += dx.fixed_rows::<3>(idx::ACC_BIAS);
        self.gyro_bias_radps += dx.fixed_rows::<3>(idx::GYRO_BIAS);
    }

    /// The noise settings.
    pub fn config(&self) -> &InsConfig {
        &self.cfg
    }

    /// Velocity, NED \[m/s\].
    pub fn v_ned_mps(&self) -> Vector3<f64> {
        self.v_ned_mps
    }

    /// Attitude, body to NED.
    pub fn quat_ned_body(&self) -> UnitQuaternion<f64> {
        self.quat_ned_body
    }

    /// Bias-corrected body rates of the last IMU sample \[rad/s\].
    pub fn omega_body_radps(&self) -> Vector3<f64> {
        self.last_omega_body
    }

    /// Bias-corrected specific force of the last IMU sample \[m/s^2, body\].
    pub fn f_body_mps2(&self) -> Vector3<f64> {
        self.last_f_body
    }

    /// Error covariance P (15x15).
    pub fn covariance(&self) -> &SMatrix<f64, { idx::N }, { idx::N }> {
        &self.p
    }

    /// The current solution.
    pub fn estimate(&self) -> InsEstimate {
        let euler = euler_from_quat_ned_body(&self.quat_ned_body);
        // Euler-angle errors from the NED small-angle error: d(phi,theta,psi) = E dpsi_ned,
        // with E the inverse of the map from Euler rates to NED-frame rotation rates.
        let (st, ct) = euler.theta_rad.sin_cos();
        let (sp, cp) = euler.psi_rad.sin_cos();
        let ct = if ct.abs() < 1e-6 {
            1e-6f64.copysign(ct)
        } else {
            ct
        };
        // Rotation-rate in NED of Euler rates: w_ned = M [phi_dot, theta_dot, psi_dot].
        let m = Matrix3::new(ct * cp, -sp, 0.0, ct * sp, cp, 0.0, -st, 0.0, 1.0);
        let e = m.try_inverse().unwrap_or_else(Matrix3::identity);
        let mut j = SMatrix::<f64, 6, { idx::N }>::zeros();
        j.fixed_view_mut::<3, 3>(0, idx::VEL).fill_with_identity();
        j.fixed_view_mut::<3, 3>(3, idx::ATT).copy_from(&e);
        let v_att_cov = j * self.p * j.transpose();
        let diag = |at: usize| {
            Vector3::new(
                self.p[(at, at)],
                self.p[(at + 1, at + 1)],
                self.p[(at + 2, at + 2)],
            )
            .map(|v| v.max(0.0).sqrt())
        };
        InsEstimate {
            pos_ned_m: self.pos_ned_m,
            v_ned_mps: self.v_ned_mps,
            euler,
            accel_bias_mps2: self.accel_bias_mps2,
            gyro_bias_radps: self.gyro_bias_radps,
            omega_body_radps: self.last_omega_body,
            f_body_mps2: self.last_f_body,
            v_std_mps: diag(idx::VEL),
            att_std_rad: diag(idx::ATT),
            v_att_cov,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Levelling recovers roll and pitch exactly from a specific force made as the
    /// accelerometer reads it, `f_B = C_BN (a_N - g_N)`, in a 45 deg turn, a pull-up and a
    /// push-over, at any heading, and in unaccelerated flight (the plain formulas).
    #[test]
    fn leveling_in_motion_recovers_roll_and_pitch() {
        for (phi_deg, theta_deg, psi_deg, a_ned) in [
            (45.0, 2.0, 30.0, [-4.9, 8.5, 0.0]),
            (-30.0, 10.0, -120.0, [1.0, -3.0, -2.0]),
            (5.0, 40.0, 200.0, [-3.0, 0.5, -6.0]),
            (0.0, -15.0, 90.0, [0.0, 2.0, 3.0]),
            (20.0, 5.0, 10.0, [0.0, 0.0, 0.0]),
        ] {
            let att = Euler {
                phi_rad: f64::to_radians(phi_deg),
                theta_rad: f64::to_radians(theta_deg),
                psi_rad: f64::to_radians(psi_deg),
            };
            let a = Vector3::from(a_ned);
            let f = aerofit_core::c_body_ned(&att) * (a - Vector3::new(0.0, 0.0, G0_MPS2));
            // The direction is what counts: an accelerometer reading 3% high levels the same.
            for scale in [1.0, 1.03] {
                let level = Leveling {
                    f_body_mps2: f * scale,
                    a_ned_mps2: a,
                    psi_rad: att.psi_rad,
                };
                let (phi, theta) = level.roll_pitch_rad();
                assert!(
                    (phi - att.phi_rad).abs() < 1e-12,
                    "{phi_deg}: {}",
                    phi.to_degrees()
                );
                assert!(
                    (theta - att.theta_rad).abs() < 1e-12,
                    "{theta_deg}: {}",
                    theta.to_degrees()
                );
            }
        }
    }

    /// The error-state transition matrix Phi of `predict` matches a central difference of
    /// the nominal mechanisation: inject +-eps along each error direction, mechanise one step,
    /// and take the error between the two results. Central differences at eps = 1e-6 are
    /// good to ~1e-8; Phi is second order, and the largest third-order term it leaves out
    /// is position <- velocity <- attitude <- gyro bias, |C f| dt^3 / 6 = 11 * 0.02^3 / 6 =
    /// 1.5e-5, so the tolerance is twice that.
    #[test]
    fn transition_matrix_matches_finite_differences_of_the_mechanisation() {
        const EPS: f64 = 1e-6;
        const TOL: f64 = 3e-5;
        let fix = GpsFix {
            pos_ned_m: Vector3::new(10.0, -5.0, -300.0),
            v_ned_mps: Vector3::new(15.0, 8.0, -1.0),
            has_velocity: true,
        };
        let mut base = Ins::align(InsConfig::default(), &fix, &Vector3::new(0.5, 0.3, -9.7));
        base.accel_bias_mps2 = Vector3::new(0.02, -0.03, 0.01);
        base.gyro_bias_radps = Vector3::new(0.002, 0.001, -0.003);
        let (gyro, accel, dt) = (
            Vector3::new(0.3, -0.2, 0.5),
            Vector3::new(1.0, 0.8, -11.0),
            0.02,
        );
        let error_between = |a: &Ins, b: &Ins| -> Vec15 {
            let mut e = Vec15::zeros();
            e.fixed_rows_mut::<3>(idx::POS)
                .copy_from(&(a.pos_ned_m - b.pos_ned_m));
            e.fixed_rows_mut::<3>(idx::VEL)
                .copy_from(&(a.v_ned_mps - b.v_ned_mps));
            e.fixed_rows_mut::<3>(idx::ATT)
                .copy_from(&(a.quat_ned_body * b.quat_ned_body.inverse()).scaled_axis());
            e.fixed_rows_mut::<3>(idx::ACC_BIAS)
                .copy_from(&(a.accel_bias_mps2 - b.accel_bias_mps2));
            e.fixed_rows_mut::<3>(idx::GYRO_BIAS)
                .copy_from(&(a.gyro_bias_radps - b.gyro_bias_radps));
            e
        };
        // Phi as predict builds it, from the state before the step.
        let f = accel - base.accel_bias_mps2;
        let omega = gyro - base.gyro_bias_radps;
        let c_mid = (base.quat_ned_body * UnitQuaternion::from_scaled_axis(0.5 * omega * dt))
            .to_rotation_matrix()
            .into_inner();
        let big_f = error_jacobian(&c_mid, &f);
        let fdt = big_f * dt;
        let dense = Mat15::identity() + fdt + 0.5 * fdt * fdt;
        let transition = SparseTransition::new(&c_mid, &f, dt);
        let phi = transition.matrix();
        assert!(
            (phi - dense).abs().max() < 1e-15,
            "the sparse Phi is I + F dt + F^2 dt^2 / 2"
        );
        let p = base.p + Mat15::from_fn(|i, j| 1e-3 * ((i * 5 + j * 3) % 7) as f64);
        let p = 0.5 * (p + p.transpose());
        assert!(
            (transition.apply(&p) - phi * p * phi.transpose())
                .abs()
                .max()
                < 1e-12
        );
        for j in 0..idx::N {
            let mut plus = base.clone();
            let mut minus = base.clone();
            let mut dx = Vec15::zeros();
            dx[j] = EPS;
            plus.inject(&dx);
            minus.inject(&(-dx));
            plus.predict(&gyro, &accel, dt);
            minus.predict(&gyro, &accel, dt);
            let column = error_between(&plus, &minus) / (2.0 * EPS);
            for i in 0..idx::N {
                assert!(
                    (column[i] - phi[(i, j)]).abs() < TOL,
                    "Phi[{i},{j}]: finite difference {} vs {}",
                    column[i],
                    phi[(i, j)]
                );
            }
        }
    }
}
