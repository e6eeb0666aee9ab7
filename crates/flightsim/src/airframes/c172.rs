//! The simulated Cessna 172 of thesis Appendix A (Tables A.1 and A.2).
//!
//! Every coefficient is Table A.1 as printed; the extracted text kept its minus signs for
//! this table (all signs agree with the flight-log-v1 conventions: CL_de > 0, Cm_de < 0,
//! Cl_da > 0, Cn_da < 0 adverse yaw, CY_dr > 0, Cn_dr < 0). Two things Appendix A does not
//! give are taken from the JSBSim `c172p` model the thesis's simulation was built on, and are
//! marked as such: the propeller diameter (75 in) and the stall angle (clean CLmax 1.6 near
//! 16 deg, where Table A.1's linear lift curve stops being valid). Cm_alpha_dot is not in
//! Table A.1 and CL_alpha_dot is 0 there, so neither alpha-dot term is modelled.
//!
//! The propeller position of Table A.2 (rx = 0.9576 m, rz = -0.6756 m) is used as the thesis
//! states it, relative to the CG: the thrust line 0.68 m above the CG, a nose-down thrust
//! moment. (The same numbers are JSBSim c172p's thruster location in its structural frame,
//! 37.7 in and 26.6 in, where the thrust line sits below the CG; the thesis's simulation is
//! what aerofit reproduces.) Forces use stability axes (lift and drag rotated by alpha);
//! JSBSim uses wind axes, which adds about -CD sin(beta) to the side force.

use super::hat_rates;
use crate::airframe::{
    ActuatorLimits, AeroCoefficients, AeroModel, AeroState, Airframe, Geometry, MassProperties,
    Propeller,
};
use nalgebra::Vector3;

/// Table A.1 aerodynamic coefficients (per rad) of the simulated Cessna 172.
#[derive(Clone, Debug, PartialEq)]
pub struct C172Aero {
    /// CD0, CD_|beta|, CD_alpha, CD_alpha^2, CD_de.
    pub cd: [f64; 5],
    /// CY_beta, CY_p, CY_r, CY_dr.
    pub cy: [f64; 4],
    /// CL0, CL_alpha, CL_q, CL_alphadot, CL_de.
    pub cl: [f64; 5],
    /// Cl_beta, Cl_p, Cl_r, Cl_dr, Cl_da.
    pub c_roll: [f64; 5],
    /// Cm0, Cm_alpha, Cm_q, Cm_de.
    pub c_pitch: [f64; 4],
    /// Cn_beta, Cn_p, Cn_r, Cn_dr, Cn_da.
    pub c_yaw: [f64; 5],
    /// Stall angle [rad].
    pub alpha_stall_rad: f64,
}

impl C172Aero {
    /// Table A.1 as printed.
    // CY_beta = -0.3926 is Table A.1's value, not an approximation of pi/8.
    #[allow(clippy::approx_constant)]
    pub fn table_a1() -> Self {
        Self {
            cd: [0.0356, 0.1700, 0.2543, 1.7283, 0.0000],
            cy: [-0.3926, -0.1450, 0.2670, 0.1870],
            cl: [0.2685, 5.0411, 3.9000, 0.0000, 0.4300],
            c_roll: [-0.0923, -0.4840, 0.1869, 0.0147, 0.2290],
            c_pitch: [0.1000, -1.8000, -12.4000, -1.1220],
            c_yaw: [0.0587, -0.0278, -0.0937, -0.0430, -0.0053],
            alpha_stall_rad: 16f64.to_radians(),
        }
    }
}

impl AeroModel for C172Aero {
    /// The coefficient build-up of thesis Appendix A.1.
    ///
    /// $$ C_D = C_{D_0} + C_{D_{|\beta|}}|\beta| + C_{D_\alpha}\alpha + C_{D_{\alpha^2}}\alpha^2 + C_{D_{\delta_e}}\delta_e $$
    /// $$ C_Y = C_{Y_\beta}\beta + C_{Y_p}\hat p + C_{Y_r}\hat r + C_{Y_{\delta_r}}\delta_r,\quad
    ///    C_L = C_{L_0} + C_{L_\alpha}\alpha + C_{L_q}\hat q + C_{L_{\delta_e}}\delta_e $$
    /// $$ C_l = C_{l_\beta}\beta + C_{l_p}\hat p + C_{l_r}\hat r + C_{l_{\delta_r}}\delta_r + C_{l_{\delta_a}}\delta_a,\quad
    ///    C_m = C_{m_0} + C_{m_\alpha}\alpha + C_{m_q}\hat q + C_{m_{\delta_e}}\delta_e $$
    /// $$ C_n = C_{n_\beta}\beta + C_{n_p}\hat p + C_{n_r}\hat r + C_{n_{\delta_r}}\delta_r + C_{n_{\delta_a}}\delta_a $$
    ///
    /// with p-hat = p b / 2V, q-hat = q c / 2V, r-hat = r b / 2V.
    fn coefficients(&self, s: &AeroState, geometry: &Geometry) -> AeroCoefficients {
        let (ph, qh, rh) = hat_rates(s, geometry);
        let (a, b) = (s.alpha_rad, s.beta_rad);
        let u = &s.controls;
        AeroCoefficients {
            cd: self.cd[0]
                + self.cd[1] * b.abs()
                + self.cd[2] * a
                + self.cd[3] * a * a
                + self.cd[4] * u.elevator_rad,
            cy: self.cy[0] * b + self.cy[1] * ph + self.cy[2] * rh + self.cy[3] * u.rudder_rad,
            cl: self.cl[0] + self.cl[1] * a + self.cl[2] * qh + self.cl[4] * u.elevator_rad,
            c_roll: self.c_roll[0] * b
                + self.c_roll[1] * ph
                + self.c_roll[2] * rh
                + self.c_roll[3] * u.rudder_rad
                + self.c_roll[4] * u.aileron_rad,
            c_pitch: self.c_pitch[0]
                + self.c_pitch[1] * a
                + self.c_pitch[2] * qh
                + self.c_pitch[3] * u.elevator_rad,
            c_yaw: self.c_yaw[0] * b
                + self.c_yaw[1] * ph
                + self.c_yaw[2] * rh
                + self.c_yaw[3] * u.rudder_rad
                + self.c_yaw[4] * u.aileron_rad,
        }
    }

    fn alpha_stall_rad(&self) -> f64 {
        self.alpha_stall_rad
    }
}

/// The simulated Cessna 172: Table A.2 mass, geometry and propeller offset, Table A.1
/// coefficients and CT(J), CP(J) polynomials.
pub fn c172() -> Airframe {
    Airframe {
        name: "c172",
        mass: MassProperties {
            mass_kg: 881.4598,
            ixx_kgm2: 1285.3154,
            iyy_kgm2: 1824.9310,
            izz_kgm2: 2666.8939,
            ixz_kgm2: 0.0,
        },
        geometry: Geometry {
            wing_area_m2: 16.1651,
            span_m: 10.9118,
            chord_m: 1.4935,
        },
        propeller: Propeller {
            // 75 in, the JSBSim c172p propeller (Table A.2 does not list the diameter).
            diameter_m: 75.0 * 0.0254,
            ct_poly: vec![0.0677, 0.0048, -0.0204, -0.0342],
            cp_poly: vec![
                0.0571, 0.2080, -1.8704, 6.3336, -11.1477, 10.9467, -6.1841, 1.9859, -0.3339,
                0.0225,
            ],
            r_thrust_body_m: Vector3::new(0.9576, 0.0, -0.6756),
            rpm_min: 600.0,
            rpm_max: 2700.0,
            rpm_tau_s: 0.4,
        },
        actuators: ActuatorLimits {
            deflection_max_rad: 25f64.to_radians(),
            rate_max_radps: 60f64.to_radians(),
            tau_s: 0.05,
        },
        aero: Box::new(C172Aero::table_a1()),
        input_amplitude_rad: [4f64.to_radians(), 4f64.to_radians(), 4f64.to_radians()],
        pulse_width_s: [0.7, 1.0, 1.0],
        free_response_s: 8.0,
        rpm_step: 200.0,
        default_altitude_m: 1500.0,
        sweep_min_airspeed_mps: 32.0,
    }
}
