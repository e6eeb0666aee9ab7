//! Airframe data (mass, inertia, geometry, propeller, actuators) and the force model seam.
#![allow(non_snake_case)]

use aerofit_core::Atmosphere;
use nalgebra::{Matrix3, Vector3};

/// Mass properties about the centre of gravity, body axes.
#[derive(Clone, Debug, PartialEq)]
pub struct MassProperties {
    /// Mass m [kg].
    pub mass_kg: f64,
    /// Roll inertia Ix [kg m^2].
    pub ixx_kgm2: f64,
    /// Pitch inertia Iy [kg m^2].
    pub iyy_kgm2: f64,
    /// Yaw inertia Iz [kg m^2].
    pub izz_kgm2: f64,
    /// Product of inertia Ixz [kg m^2] (Ixy = Iyz = 0 by symmetry, thesis Sec. 3.2.1).
    pub ixz_kgm2: f64,
}

impl MassProperties {
    /// The inertia tensor I [kg m^2], with the sign convention of thesis (3.10) (-Ixz off-diagonal).
    pub fn inertia(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.ixx_kgm2,
            0.0,
            -self.ixz_kgm2,
            0.0,
            self.iyy_kgm2,
            0.0,
            -self.ixz_kgm2,
            0.0,
            self.izz_kgm2,
        )
    }
}

/// Reference geometry of the aerodynamic coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// Wing area S [m^2].
    pub wing_area_m2: f64,
    /// Wing span b [m].
    pub span_m: f64,
    /// Mean aerodynamic chord c-bar [m].
    pub chord_m: f64,
}

/// Fixed-pitch propeller at a commanded rpm (the speed controller of thesis Sec. 5.1 holds it).
#[derive(Clone, Debug, PartialEq)]
pub struct Propeller {
    /// Diameter d [m].
    pub diameter_m: f64,
    /// Thrust coefficient polynomial CT(J) = sum ct[k] J^k [thesis (3.11), (3.12)].
    pub ct_poly: Vec<f64>,
    /// Power coefficient polynomial CP(J) = sum cp[k] J^k.
    pub cp_poly: Vec<f64>,
    /// Point where the thrust acts, relative to the CG, body axes [m] (thrust along +x body).
    pub r_thrust_body_m: Vector3<f64>,
    /// Lowest rpm the motor holds [rev/min].
    pub rpm_min: f64,
    /// Highest rpm the motor reaches [rev/min].
    pub rpm_max: f64,
    /// First-order time constant of the rpm response to its command [s].
    pub rpm_tau_s: f64,
}

fn polyval(coeffs: &[f64], x: f64) -> f64 {
    coeffs.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

impl Propeller {
    /// Thrust T [N] and shaft torque Q [N m] at true airspeed `v_mps` [thesis (3.11), (3.12)].
    ///
    /// $$ J = \frac{V}{f d},\quad T = \rho f^2 d^4 C_T(J),\quad Q = \frac{\rho f^2 d^5 C_P(J)}{2\pi} $$
    ///
    /// with f = rpm/60 [rev/s]. Below 1 rev/s the propeller makes neither.
    pub fn thrust_torque(&self, density_kgpm3: f64, v_mps: f64, rpm: f64) -> (f64, f64) {
        let f_hz = rpm / 60.0;
        if f_hz < 1.0 {
            return (0.0, 0.0);
        }
        let d = self.diameter_m;
        let j = v_mps / (f_hz * d); // (3.12)
        let thrust_n = density_kgpm3 * f_hz * f_hz * d.powi(4) * polyval(&self.ct_poly, j); // (3.11)
        let torque_nm = density_kgpm3 * f_hz * f_hz * d.powi(5) * polyval(&self.cp_poly, j)
            / (2.0 * std::f64::consts::PI); // (3.11)
        (thrust_n, torque_nm)
    }
}

/// Control-surface servo model: first-order lag, rate limit and deflection limit.
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorLimits {
    /// Deflection limit, each surface [rad] (+-25 deg).
    pub deflection_max_rad: f64,
    /// Rate limit [rad/s].
    pub rate_max_radps: f64,
    /// Servo first-order time constant [s].
    pub tau_s: f64,
}

/// Control positions: the three surfaces [rad] and the propeller speed [rev/min].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Controls {
    /// Elevator, positive trailing edge down [rad].
    pub elevator_rad: f64,
    /// Aileron, positive for a right-wing-down rolling moment [rad].
    pub aileron_rad: f64,
    /// Rudder, positive trailing edge left [rad].
    pub rudder_rad: f64,
    /// Propeller speed [rev/min].
    pub rpm: f64,
}

/// The flight condition an aerodynamic model sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AeroState {
    /// True airspeed V [m/s].
    pub airspeed_mps: f64,
    /// Angle of attack alpha [rad].
    pub alpha_rad: f64,
    /// Sideslip beta [rad].
    pub beta_rad: f64,
    /// Body rates [p, q, r] [rad/s].
    pub omega_body_radps: Vector3<f64>,
    /// Control positions.
    pub controls: Controls,
}

/// Non-dimensional aerodynamic coefficients: CD, CY, CL in stability axes (drag along the
/// relative wind, lift normal to it in the body x-z plane, side force along body y), and the
/// body-axis moment coefficients Cl, Cm, Cn about the CG.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AeroCoefficients {
    /// Drag coefficient CD.
    pub cd: f64,
    /// Side-force coefficient CY.
    pub cy: f64,
    /// Lift coefficient CL.
    pub cl: f64,
    /// Rolling-moment coefficient Cl.
    pub c_roll: f64,
    /// Pitching-moment coefficient Cm.
    pub c_pitch: f64,
    /// Yawing-moment coefficient Cn.
    pub c_yaw: f64,
}

/// An aerodynamic coefficient model (one per airframe).
pub trait AeroModel: Send + Sync + std::fmt::Debug {
    /// The coefficients at a flight condition.
    fn coefficients(&self, state: &AeroState, geometry: &Geometry) -> AeroCoefficients;

    /// Largest angle of attack the model is valid to (the stall) [rad].
    fn alpha_stall_rad(&self) -> f64;
}

/// Total external force (without gravity) and moment about the CG, body axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceMoment {
    /// Aerodynamic plus propulsive force [N], body axes.
    pub force_body_n: Vector3<f64>,
    /// Moment about the CG [N m], body axes.
    pub moment_body_nm: Vector3<f64>,
}

/// Force and moment in body axes from a flight condition: the seam between the equations of
/// motion and whatever makes the forces.
pub trait ForceModel {
    /// Aerodynamic and propulsive force and moment at the CG, body axes (gravity excluded).
    fn force_moment(&self, state: &AeroState, atmosphere: &Atmosphere) -> ForceMoment;
}

/// One aircraft: everything the simulator needs of it.
#[derive(Debug)]
pub struct Airframe {
    /// Short name used in files and on the command line (`ultrastick120`, `c172`).
    pub name: &'static str,
    /// Mass and inertia.
    pub mass: MassProperties,
    /// Reference geometry.
    pub geometry: Geometry,
    /// Propeller.
    pub propeller: Propeller,
    /// Servo model.
    pub actuators: ActuatorLimits,
    /// Aerodynamic coefficient model.
    pub aero: Box<dyn AeroModel>,
    /// Doublet amplitudes [rad] per surface (elevator, aileron, rudder) sized to stay linear.
    pub input_amplitude_rad: [f64; 3],
    /// Doublet pulse width per axis [s] (elevator, aileron, rudder), near 2.3 / mode frequency.
    pub pulse_width_s: [f64; 3],
    /// Free-response time after an input [s].
    pub free_response_s: f64,
    /// rpm step used for the throttle input [rev/min].
    pub rpm_step: f64,
    /// Default flight altitude [m above sea level].
    pub default_altitude_m: f64,
    /// Default slowest airspeed of a speed sweep [m/s].
    pub sweep_min_airspeed_mps: f64,
}

impl ForceModel for Airframe {
    /// Force and moment [thesis (3.9)-(3.14)].
    ///
    /// $$ \begin{bmatrix}X\\Y\\Z\end{bmatrix} = \bar q S \begin{bmatrix}-C_D\cos\alpha + C_L\sin\alpha\\ C_Y\\ -C_D\sin\alpha - C_L\cos\alpha\end{bmatrix} + \begin{bmatrix}T\\0\\0\end{bmatrix} $$
    ///
    /// $$ \begin{bmatrix}L\\M\\N\end{bmatrix} = \bar q S\begin{bmatrix}b C_l\\ \bar c C_m\\ b C_n\end{bmatrix} + r_T \times \begin{bmatrix}T\\0\\0\end{bmatrix} + \begin{bmatrix}-Q\\0\\0\end{bmatrix} $$
    ///
    /// Deviation from (3.13): the thesis writes X = -qbar S CD, Z = -qbar S CL, its small-angle
    /// form; the simulator rotates drag and lift from stability to body axes exactly, since it
    /// is the truth the linear models are judged against. The propeller turns clockwise seen
    /// from behind, so its reaction torque rolls the airframe left (-Q about x), the sign the
    /// extracted (3.10) lost; the thrust moment is the cross product r_T x T, i.e. (0, rz T,
    /// -ry T), the P-factor offsets of thesis Fig. 3.3.
    fn force_moment(&self, state: &AeroState, atmosphere: &Atmosphere) -> ForceMoment {
        let c = self.aero.coefficients(state, &self.geometry);
        let g = &self.geometry;
        let qbar_s = atmosphere.qbar_pa(state.airspeed_mps) * g.wing_area_m2;
        let (sa, ca) = state.alpha_rad.sin_cos();
        let (thrust_n, torque_nm) = self.propeller.thrust_torque(
            atmosphere.density_kgpm3,
            state.airspeed_mps,
            state.controls.rpm,
        );
        let thrust_body = Vector3::new(thrust_n, 0.0, 0.0);
        let force_body_n = qbar_s
            * Vector3::new(-c.cd * ca + c.cl * sa, c.cy, -c.cd * sa - c.cl * ca)
            + thrust_body;
        let moment_body_nm = qbar_s
            * Vector3::new(
                g.span_m * c.c_roll,
                g.chord_m * c.c_pitch,
                g.span_m * c.c_yaw,
            )
            + self.propeller.r_thrust_body_m.cross(&thrust_body)
            + Vector3::new(-torque_nm, 0.0, 0.0);
        ForceMoment {
            force_body_n,
            moment_body_nm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polyval_evaluates_in_ascending_powers() {
        let v = polyval(&[1.0, 2.0, 3.0], 2.0);
        assert!((v - 17.0).abs() < 1e-12);
    }
}
