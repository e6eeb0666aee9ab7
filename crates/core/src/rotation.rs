//! Euler angles (3-2-1), direction cosine matrices and quaternions.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// 3-2-1 Euler angles of the body relative to NED [rad].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Euler {
    /// Roll phi [rad], positive right wing down.
    pub phi_rad: f64,
    /// Pitch theta [rad], positive nose up.
    pub theta_rad: f64,
    /// Yaw psi [rad], positive nose right (east of north).
    pub psi_rad: f64,
}

/// The direction cosine matrix that rotates NED vectors into body axes.
///
/// $$ C_{body,ned} = R_x(\phi) R_y(\theta) R_z(\psi) $$
///
/// so that `v_body = c_body_ned * v_ned`.
///
/// # References
/// Stevens & Lewis, *Aircraft Control and Simulation*, 3rd ed., eq. (1.3-20).
pub fn c_body_ned(att: &Euler) -> Matrix3<f64> {
    let (sf, cf) = att.phi_rad.sin_cos();
    let (st, ct) = att.theta_rad.sin_cos();
    let (sp, cp) = att.psi_rad.sin_cos();
    Matrix3::new(
        ct * cp,
        ct * sp,
        -st,
        sf * st * cp - cf * sp,
        sf * st * sp + cf * cp,
        sf * ct,
        cf * st * cp + sf * sp,
        cf * st * sp - sf * cp,
        cf * ct,
    )
}

/// Euler angles from `c_body_ned`; psi and phi in (-pi, pi], theta in [-pi/2, pi/2].
///
/// The pitch is taken from `asin` with its argument clamped to [-1, 1], which guards the
/// rounding that can push |C13| past 1 at +-90 deg pitch.
pub fn euler_from_c_body_ned(c: &Matrix3<f64>) -> Euler {
    Euler {
        phi_rad: c[(1, 2)].atan2(c[(2, 2)]),
        theta_rad: (-c[(0, 2)]).clamp(-1.0, 1.0).asin(),
        psi_rad: c[(0, 1)].atan2(c[(0, 0)]),
    }
}

/// The unit quaternion `quat_ned_body` (body to NED) of the given Euler angles.
pub fn quat_ned_body_from_euler(att: &Euler) -> UnitQuaternion<f64> {
    let (sf, cf) = (0.5 * att.phi_rad).sin_cos();
    let (st, ct) = (0.5 * att.theta_rad).sin_cos();
    let (sp, cp) = (0.5 * att.psi_rad).sin_cos();
    UnitQuaternion::from_quaternion(Quaternion::new(
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    ))
}

/// Euler angles of `quat_ned_body` (body to NED).
pub fn euler_from_quat_ned_body(quat_ned_body: &UnitQuaternion<f64>) -> Euler {
    let c_ned_body = quat_ned_body.to_rotation_matrix().into_inner();
    euler_from_c_body_ned(&c_ned_body.transpose())
}

/// Euler angle rates from body rates [thesis (3.16)].
///
/// $$ \begin{bmatrix}\dot\phi\\ \dot\theta\\ \dot\psi\end{bmatrix} =
/// \begin{bmatrix}1 & \sin\phi\tan\theta & \cos\phi\tan\theta\\ 0 & \cos\phi & -\sin\phi\\
/// 0 & \sin\phi\sec\theta & \cos\phi\sec\theta\end{bmatrix}
/// \begin{bmatrix}p\\ q\\ r\end{bmatrix} $$
///
/// The extracted thesis text lost the minus sign of the (2,3) entry; `-sin(phi)` is the
/// standard kinematics (with phi > 0, r has a component -r sin(phi) about the horizontal
/// pitch axis, lowering the nose), and the test below checks it against the DCM derivative.
///
/// `omega_body` = [p, q, r] [rad/s]; returns [phi_dot, theta_dot, psi_dot] [rad/s]. Singular at
/// theta = +-90 deg, where it returns non-finite values: callers that can reach it integrate a
/// quaternion instead.
pub fn euler_rates(att: &Euler, omega_body: &Vector3<f64>) -> Vector3<f64> {
    let (sf, cf) = att.phi_rad.sin_cos();
    let (st, ct) = att.theta_rad.sin_cos();
    let (p, q, r) = (omega_body.x, omega_body.y, omega_body.z);
    Vector3::new(
        p + (sf * q + cf * r) * st / ct, // (3.16) row 1
        cf * q - sf * r,                 // (3.16) row 2
        (sf * q + cf * r) / ct,          // (3.16) row 3
    )
}

/// Wraps an angle to [-pi, pi).
pub fn wrap_pi(angle_rad: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    (angle_rad + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use proptest::prelude::*;

    /// Round-trip error of a few ulps times the condition of the asin near the limits.
    const ROUND_TRIP_TOL: f64 = 1e-9;

    proptest! {
        #[test]
        fn dcm_is_orthonormal_with_det_one(phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -3.1f64..3.1) {
            let c = c_body_ned(&Euler { phi_rad: phi, theta_rad: theta, psi_rad: psi });
            let should_be_identity = c * c.transpose();
            prop_assert!((should_be_identity - Matrix3::identity()).norm() < 1e-12);
            prop_assert!((c.determinant() - 1.0).abs() < 1e-12);
        }

        #[test]
        fn euler_dcm_round_trip(phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -3.1f64..3.1) {
            let att = Euler { phi_rad: phi, theta_rad: theta, psi_rad: psi };
            let back = euler_from_c_body_ned(&c_body_ned(&att));
            prop_assert!((back.phi_rad - phi).abs() < ROUND_TRIP_TOL);
            prop_assert!((back.theta_rad - theta).abs() < ROUND_TRIP_TOL);
            prop_assert!((back.psi_rad - psi).abs() < ROUND_TRIP_TOL);
        }

        #[test]
        fn quaternion_agrees_with_dcm(phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -3.1f64..3.1) {
            let att = Euler { phi_rad: phi, theta_rad: theta, psi_rad: psi };
            let q = quat_ned_body_from_euler(&att);
            let c_ned_body = q.to_rotation_matrix().into_inner();
            prop_assert!((c_ned_body.transpose() - c_body_ned(&att)).norm() < 1e-12);
            let back = euler_from_quat_ned_body(&q);
            prop_assert!((back.theta_rad - theta).abs() < ROUND_TRIP_TOL);
        }

        #[test]
        fn euler_rates_match_dcm_derivative(phi in -1.4f64..1.4, theta in -1.2f64..1.2, psi in -3.0f64..3.0,
                                            p in -2.0f64..2.0, q in -2.0f64..2.0, r in -2.0f64..2.0) {
            // d/dt C_body_ned = -[omega x] C_body_ned; compare with the Euler rates by a central difference.
            let att = Euler { phi_rad: phi, theta_rad: theta, psi_rad: psi };
            let omega = Vector3::new(p, q, r);
            let rates = euler_rates(&att, &omega);
            let h = 1e-6;
            let step = |s: f64| Euler { phi_rad: phi + s * rates.x, theta_rad: theta + s * rates.y, psi_rad: psi + s * rates.z };
            let c_dot_fd = (c_body_ned(&step(h)) - c_body_ned(&step(-h))) / (2.0 * h);
            let c_dot = -omega.cross_matrix() * c_body_ned(&att);
            prop_assert!((c_dot_fd - c_dot).norm() < 1e-6);
        }
    }

    #[test]
    fn pitch_up_points_nose_above_horizon() {
        // A nose-up pitch tilts the body x axis above the horizon, so NED "down" seen in body
        // axes has a negative x component of sin(theta).
        let c = c_body_ned(&Euler {
            phi_rad: 0.0,
            theta_rad: 0.2,
            psi_rad: 0.0,
        });
        let down_body = c * Vector3::new(0.0, 0.0, 1.0);
        assert_abs_diff_eq!(down_body.x, -(0.2f64).sin(), epsilon = 1e-15);
    }

    #[test]
    fn wrap_pi_maps_into_half_open_interval() {
        assert_abs_diff_eq!(
            wrap_pi(3.0 * std::f64::consts::PI),
            -std::f64::consts::PI,
            epsilon = 1e-12
        );
        assert_abs_diff_eq!(wrap_pi(-0.5), -0.5, epsilon = 1e-15);
    }
}
