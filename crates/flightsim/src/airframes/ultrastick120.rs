//! The Ultra Stick 120 of thesis Appendix D, with a nonlinear coefficient model.
//!
//! # How each coefficient was derived
//!
//! Table D.1 gives mass, inertia and geometry; Table D.2 the *dimensional* stability
//! derivatives a linear model identified from flight data at the D.3 trim (V = 19.2 m/s); D.2
//! the propeller. A simulator needs non-dimensional coefficients that hold away from that trim
//! too, so the model is built in two layers:
//!
//! 1. **A physical core** from the geometry, which supplies the nonlinearity the thesis's
//!    Sec. 5.3 ran into: a lift curve whose slope at zero lift is the lifting-line value
//!    a = 2 pi AR / (AR + 2) (AR = b^2/S = 4.78) and that bends over to CLmax = 1.5 at the
//!    stall (a cubic, `CL = a x - c x^3` in x = alpha - alpha_L0, with zero slope at CLmax);
//!    a parabolic drag polar `CD = CD0 + K (CL - CL_md)^2` with CD0 = 0.035, K = 1/(pi e AR),
//!    e = 0.8, CL_md = 0.1 (typical of a high-wing sport model); all forces scale with dynamic
//!    pressure. The zero-lift angle alpha_L0 and Cm0 are solved so that the aircraft trims at the
//!    D.3 angle of attack 4.47 deg and elevator -4.37 deg, in a 1.0 deg climb (D.3 lists
//!    theta = 5.47 deg at alpha = 4.47 deg).
//! 2. **Increments that reproduce Table D.2 at the D.3 trim.** Each coefficient gets terms
//!    linear in (alpha - alpha_ref), q-hat, (de - de_ref), beta, p-hat, r-hat, da, dr and a
//!    speed term in s(u-hat) = 0.15 tanh(u-hat / 0.15), u-hat = V/V_ref - 1 (Roskam's C_Du,
//!    C_Lu, C_mu, bounded so that they cannot dominate far from trim). The longitudinal ones
//!    vanish at the trim, so they change no trim value; the lateral ones are linear in beta,
//!    da, dr, which are small but not zero in the trim (propeller torque), so a few passes of
//!    trim-then-solve converge on them. The dimensional derivatives are linear in all of
//!    them: the 12 longitudinal and 15 lateral ones are solved, in [`calibrated`], from the
//!    simulator's own numerical linearisation so that it reproduces the Table D.2 entries
//!    (the test `ultrastick_linearisation_reproduces_table_d2` checks it to 1e-4). The X row of Table D.2 (Xu, Xw, Xq, Xde) is larger than a drag polar and the
//!    D.2 propeller explain; the increments carry that too, as the identified aircraft did.
//!    The lateral coefficients Cl_r and Cn_p scale with CL/CL_ref (strip theory: Cl_r ~ CL/4,
//!    Cn_p ~ -CL/8), so roll-yaw coupling also changes with speed.
//!
//! # Sign readings of Table D.2 (the extraction lost most minus signs)
//!
//! Printed minus signs are kept. Entries printed without a sign are read as:
//! - Zde = -1.077 (more trailing-edge-down elevator lifts the tail: Z force negative);
//! - Xde = +13.444, Xq = +6.777 as printed (no physical argument decides them);
//! - the thesis's aileron is positive for a left roll (its La = -68.917); flight-log-v1
//!   makes aileron positive for a right roll, so Ya = +2.082, La = +68.917, Na = -0.620
//!   (adverse yaw);
//! - its rudder already follows flight-log-v1 (Yr = +2.238 > 0, Nr = -12.988 < 0), Lr = -1.922
//!   as printed;
//! - Xtheta = -g cos(theta), Ztheta = -g sin(theta) and Yphi = g cos(theta) are gravity, not
//!   aerodynamics: the simulator produces them from the trim attitude.
//!
//! D.2's propeller: CT = 0.1364 - 0.0696 J (thrust falls with advance ratio; the extraction
//! lost the minus sign) and CP = 0.0861 + 0.0441 J (read with a plus: with a minus the
//! efficiency J CT / CP would exceed 1 above J = 0.63). At the 1974 rpm of D.3 it makes only
//! 2.7 N, which would need L/D = 65 in D.3's 1 deg climb; with the drag polar above the
//! trim rpm comes out near 2900 rpm instead.
//!
//! Consequences worth knowing: the X-row increments that reproduce Xq = +6.777 and
//! Xde = +13.444 are CD_q = -36 and CD_de = -0.66 /rad, so the total drag coefficient falls
//! below zero at pitch rates above about 0.3 rad/s or 5 deg of elevator from trim. The
//! identification maneuvers stay near that (q within 0.25 rad/s). Lr = -1.922 is also
//! physically odd for a fin above the roll axis, but the minus sign is printed.

use super::hat_rates;
use crate::airframe::{
    ActuatorLimits, AeroCoefficients, AeroModel, AeroState, Airframe, Geometry, MassProperties,
    Propeller,
};
use crate::linearise::{idx, linearise};
use crate::trim::{TrimSpec, trim};
use nalgebra::{DMatrix, DVector, Vector3};
use std::sync::OnceLock;

/// Table D.2 stability derivatives in flight-log-v1 sign conventions (see the module docs).
///
/// Units: per second for velocity and rate derivatives, (m/s^2)/rad and (rad/s^2)/rad for
/// the control derivatives.
#[derive(Clone, Debug, PartialEq)]
pub struct TableD2 {
    /// [Xu, Xw, Xq, Xde].
    pub x: [f64; 4],
    /// [Zu, Zw, Zq, Zde].
    pub z: [f64; 4],
    /// [Mu, Mw, Mq, Mde].
    pub m: [f64; 4],
    /// [Yv, Yp, Yr, Yda, Ydr].
    pub y: [f64; 5],
    /// [Lv, Lp, Lr, Lda, Ldr].
    pub l: [f64; 5],
    /// [Nv, Np, Nr, Nda, Ndr].
    pub n: [f64; 5],
}

impl TableD2 {
    /// The table as read (module docs give each sign reading).
    pub fn thesis() -> Self {
        Self {
            x: [-0.437, -0.621, 6.777, 13.444],
            z: [-0.605, -4.236, 18.149, -1.077],
            m: [-0.112, -2.008, -3.535, -37.329],
            y: [-0.644, 1.660, -19.180, 2.082, 2.238],
            l: [-1.221, -7.730, 0.190, 68.917, -1.922],
            n: [0.375, -0.370, -1.660, -0.620, -12.988],
        }
    }

    /// The Table D.2 model's longitudinal A (u, w, q, theta) with the gravity terms of a trim
    /// at pitch `theta_rad` (D.3: 5.47 deg, giving Table D.2's Xtheta = -9.765, Ztheta = -0.940).
    pub fn a_longitudinal(&self, theta_rad: f64) -> DMatrix<f64> {
        let g = aerofit_core::G0_MPS2;
        DMatrix::from_row_slice(
            4,
            4,
            &[
                self.x[0],
                self.x[1],
                self.x[2],
                -g * theta_rad.cos(),
                self.z[0],
                self.z[1],
                self.z[2],
                -g * theta_rad.sin(),
                self.m[0],
                self.m[1],
                self.m[2],
                0.0,
                0.0,
                0.0,
                1.0,
                0.0,
            ],
        )
    }

    /// The Table D.2 model's lateral A (v, p, r, phi) at pitch `theta_rad`, wings level.
    pub fn a_lateral(&self, theta_rad: f64) -> DMatrix<f64> {
        let g = aerofit_core::G0_MPS2;
        DMatrix::from_row_slice(
            4,
            4,
            &[
                self.y[0],
                self.y[1],
                self.y[2],
                g * theta_rad.cos(),
                self.l[0],
                self.l[1],
                self.l[2],
                0.0,
                self.n[0],
                self.n[1],
                self.n[2],
                0.0,
                0.0,
                1.0,
                theta_rad.tan(),
                0.0,
            ],
        )
    }
}

/// D.3 trim: V = 19.2 m/s, alpha = 4.47 deg, theta = 5.47 deg (a 1.0 deg climb), elevator
/// -4.37 deg (the sign the model-file-v1 example gives). Height: 300 m.
pub fn d3_trim_spec() -> TrimSpec {
    TrimSpec {
        airspeed_mps: 19.2,
        bank_rad: 0.0,
        gamma_rad: 1.0f64.to_radians(),
        altitude_m: 300.0,
    }
}
const ALPHA_REF_RAD: f64 = 4.47 * std::f64::consts::PI / 180.0;
const ELEVATOR_REF_RAD: f64 = -4.37 * std::f64::consts::PI / 180.0;
const SPEED_SCALE: f64 = 0.15;

/// The Ultra Stick 120 coefficient model (module docs explain every term).
#[derive(Clone, Debug, PartialEq)]
pub struct UltraStickAero {
    /// Lift slope at zero lift a [1/rad].
    pub lift_slope_per_rad: f64,
    /// Zero-lift angle of attack [rad].
    pub alpha_zero_lift_rad: f64,
    /// Maximum lift coefficient.
    pub cl_max: f64,
    /// Zero-lift drag CD0.
    pub cd0: f64,
    /// Induced-drag factor K.
    pub k_induced: f64,
    /// Lift coefficient of minimum drag.
    pub cl_min_drag: f64,
    /// Reference airspeed of the speed terms [m/s].
    pub v_ref_mps: f64,
    /// Reference angle of attack of the increments [rad].
    pub alpha_ref_rad: f64,
    /// Reference elevator of the increments [rad].
    pub elevator_ref_rad: f64,
    /// CL at the reference (scales Cl_r and Cn_p).
    pub cl_ref: f64,
    /// Lift increments [CL_u, CL_alpha, CL_q, CL_de].
    pub d_cl: [f64; 4],
    /// Drag increments [CD_u, CD_alpha, CD_q, CD_de].
    pub d_cd: [f64; 4],
    /// Pitching moment at the reference, Cm0.
    pub cm0: f64,
    /// Pitching-moment terms [Cm_u, Cm_alpha, Cm_q, Cm_de].
    pub d_cm: [f64; 4],
    /// Side force [CY_beta, CY_p, CY_r, CY_da, CY_dr].
    pub cy: [f64; 5],
    /// Rolling moment [Cl_beta, Cl_p, Cl_r, Cl_da, Cl_dr].
    pub c_roll: [f64; 5],
    /// Yawing moment [Cn_beta, Cn_p, Cn_r, Cn_da, Cn_dr].
    pub c_yaw: [f64; 5],
}

impl UltraStickAero {
    fn core(geometry: &Geometry) -> Self {
        let aspect_ratio = geometry.span_m * geometry.span_m / geometry.wing_area_m2;
        Self {
            lift_slope_per_rad: 2.0 * std::f64::consts::PI * aspect_ratio / (aspect_ratio + 2.0),
            alpha_zero_lift_rad: -2f64.to_radians(),
            cl_max: 1.5,
            cd0: 0.035,
            k_induced: 1.0 / (std::f64::consts::PI * 0.8 * aspect_ratio),
            cl_min_drag: 0.1,
            v_ref_mps: d3_trim_spec().airspeed_mps,
            alpha_ref_rad: ALPHA_REF_RAD,
            elevator_ref_rad: ELEVATOR_REF_RAD,
            cl_ref: 0.5,
            // Starting values only (typical small-UAV derivatives, so that the first trim
            // exists); `calibrated` replaces every one of them.
            d_cl: [0.0; 4],
            d_cd: [0.0; 4],
            cm0: 0.0,
            d_cm: [0.0, -0.5, -10.0, -1.0],
            cy: [-0.3, 0.0, 0.0, 0.0, 0.15],
            c_roll: [-0.05, -0.4, 0.1, 0.2, 0.005],
            c_yaw: [0.06, -0.05, -0.1, -0.01, -0.05],
        }
    }

    /// Offset x_p of the lift peak from the zero-lift angle [rad]: with CL = a x - c x^3 and
    /// zero slope at the peak, CLmax = (2/3) a x_p.
    fn x_peak(&self) -> f64 {
        1.5 * self.cl_max / self.lift_slope_per_rad
    }

    /// The core lift curve CL(alpha): cubic to the stall, then falling quadratically.
    pub fn cl_core(&self, alpha_rad: f64) -> f64 {
        let a = self.lift_slope_per_rad;
        let xp = self.x_peak();
        let c3 = a / (3.0 * xp * xp);
        let x = alpha_rad - self.alpha_zero_lift_rad;
        let xc = x.clamp(-xp, xp);
        let beyond = x.abs() - xp;
        let post_stall = if beyond > 0.0 {
            a * beyond * beyond * x.signum()
        } else {
            0.0
        };
        a * xc - c3 * xc * xc * xc - post_stall
    }

    fn speed_term(&self, airspeed_mps: f64) -> f64 {
        let u_hat = airspeed_mps / self.v_ref_mps - 1.0;
        SPEED_SCALE * (u_hat / SPEED_SCALE).tanh()
    }
}

impl AeroModel for UltraStickAero {
    /// Coefficients of the two-layer model (module docs).
    ///
    /// $$ C_L = C_L^{core}(\alpha) + \Delta C_L,\quad C_D = C_{D_0} + K (C_L^{core} - C_{L_{md}})^2 + \Delta C_D,
    ///    \quad \Delta C_{(\cdot)} = C_{(\cdot)_u} s(\hat u) + C_{(\cdot)_\alpha}(\alpha-\alpha_{ref})
    ///    + C_{(\cdot)_q}\hat q + C_{(\cdot)_{\delta_e}}(\delta_e - \delta_{e,ref}) $$
    fn coefficients(&self, s: &AeroState, geometry: &Geometry) -> AeroCoefficients {
        let (ph, qh, rh) = hat_rates(s, geometry);
        let u = &s.controls;
        let cl_core = self.cl_core(s.alpha_rad);
        let lon = [
            self.speed_term(s.airspeed_mps),
            s.alpha_rad - self.alpha_ref_rad,
            qh,
            u.elevator_rad - self.elevator_ref_rad,
        ];
        let dot4 = |c: &[f64; 4]| c.iter().zip(&lon).map(|(a, b)| a * b).sum::<f64>();
        let lift_scale = cl_core / self.cl_ref;
        let lat = [s.beta_rad, ph, rh, u.aileron_rad, u.rudder_rad];
        let dot5 = |c: &[f64; 5], scale: [f64; 5]| {
            c.iter()
                .zip(&lat)
                .zip(scale)
                .map(|((a, b), k)| a * b * k)
                .sum::<f64>()
        };
        let cd_polar = self.cd0 + self.k_induced * (cl_core - self.cl_min_drag).powi(2);
        AeroCoefficients {
            cl: cl_core + dot4(&self.d_cl),
            cd: cd_polar + dot4(&self.d_cd),
            c_pitch: self.cm0 + dot4(&self.d_cm),
            cy: dot5(&self.cy, [1.0; 5]),
            c_roll: dot5(&self.c_roll, [1.0, 1.0, lift_scale, 1.0, 1.0]),
            c_yaw: dot5(&self.c_yaw, [1.0, lift_scale, 1.0, 1.0, 1.0]),
        }
    }

    fn alpha_stall_rad(&self) -> f64 {
        self.alpha_zero_lift_rad + self.x_peak()
    }
}

fn airframe_with(aero: UltraStickAero) -> Airframe {
    Airframe {
        name: "ultrastick120",
        mass: MassProperties {
            mass_kg: 8.338,
            ixx_kgm2: 0.8568,
            iyy_kgm2: 1.0095,
            izz_kgm2: 1.7005,
            ixz_kgm2: 0.0,
        },
        geometry: geometry(),
        propeller: Propeller {
            diameter_m: 18.0 * 0.0254,      // APC 18x12 (D.2)
            ct_poly: vec![0.1364, -0.0696], // (D.1)
            cp_poly: vec![0.0861, 0.0441],  // (D.2)
            r_thrust_body_m: Vector3::zeros(),
            rpm_min: 500.0,
            rpm_max: 7000.0,
            rpm_tau_s: 0.15,
        },
        actuators: ActuatorLimits {
            deflection_max_rad: 25f64.to_radians(),
            rate_max_radps: 300f64.to_radians(),
            tau_s: 0.03,
        },
        aero: Box::new(aero),
        // Large enough that the 0.7 deg potentiometer noise is a small fraction of the input
        // (errors in the inputs bias output-error estimates towards zero), small enough that
        // alpha stays within 2 deg of trim.
        input_amplitude_rad: [4f64.to_radians(), 5f64.to_radians(), 5f64.to_radians()],
        pulse_width_s: [0.35, 0.4, 0.5],
        free_response_s: 3.0,
        rpm_step: 600.0,
        default_altitude_m: 300.0,
        // Thesis Flight 26 slowed to 13 m/s.
        sweep_min_airspeed_mps: 13.0,
    }
}

fn geometry() -> Geometry {
    Geometry {
        wing_area_m2: 0.7692,
        span_m: 1.9172,
        chord_m: 0.4336,
    }
}

/// Where each calibrated increment lives, in solve order: longitudinal then lateral.
fn increment_slot(aero: &mut UltraStickAero, k: usize) -> &mut f64 {
    match k {
        0..=3 => &mut aero.d_cl[k],
        4..=7 => &mut aero.d_cd[k - 4],
        8..=11 => &mut aero.d_cm[k - 8],
        12..=16 => &mut aero.cy[k - 12],
        17..=21 => &mut aero.c_roll[k - 17],
        _ => &mut aero.c_yaw[k - 22],
    }
}
const N_LON_INCREMENTS: usize = 12;
const N_INCREMENTS: usize = 27;

/// The linearisation entries Table D.2 gives, in the order of [`TableD2`]'s fields:
/// longitudinal (12) then lateral (15). Reduced-state rows/columns as in [`idx`].
fn table_entries(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DVector<f64> {
    use idx::*;
    let mut e = Vec::with_capacity(N_INCREMENTS);
    for row in [U, W, Q] {
        e.extend([a[(row, U)], a[(row, W)], a[(row, Q)], b[(row, 0)]]);
    }
    for row in [V, P, R] {
        e.extend([
            a[(row, V)],
            a[(row, P)],
            a[(row, R)],
            b[(row, 1)],
            b[(row, 2)],
        ]);
    }
    DVector::from_vec(e)
}

fn target_entries() -> DVector<f64> {
    let t = TableD2::thesis();
    DVector::from_iterator(
        N_INCREMENTS,
        t.x.into_iter()
            .chain(t.z)
            .chain(t.m)
            .chain(t.y)
            .chain(t.l)
            .chain(t.n),
    )
}

/// Solves alpha_L0 and Cm0 so that the model trims at the D.3 alpha and elevator.
fn solve_reference_trim(aero: &mut UltraStickAero) {
    let spec = d3_trim_spec();
    let miss = |a: &UltraStickAero| -> Option<[f64; 2]> {
        let t = trim(&airframe_with(a.clone()), &spec).ok()?;
        Some([
            t.alpha_rad - ALPHA_REF_RAD,
            t.controls.elevator_rad - ELEVATOR_REF_RAD,
        ])
    };
    for _ in 0..8 {
        let Some(m0) = miss(aero) else { return };
        if m0[0].abs().max(m0[1].abs()) < 1e-12 {
            return;
        }
        let h = 1e-6;
        let mut jac = nalgebra::Matrix2::zeros();
        for j in 0..2 {
            let mut bumped = aero.clone();
            if j == 0 {
                bumped.alpha_zero_lift_rad += h;
            } else {
                bumped.cm0 += h;
            }
            let Some(m1) = miss(&bumped) else { return };
            jac[(0, j)] = (m1[0] - m0[0]) / h;
            jac[(1, j)] = (m1[1] - m0[1]) / h;
        }
        let Some(step) = jac.lu().solve(&nalgebra::Vector2::new(-m0[0], -m0[1])) else {
            return;
        };
        aero.alpha_zero_lift_rad += step[0];
        aero.cm0 += step[1];
    }
}

/// The calibrated coefficient model (computed once, then cached).
///
/// The increments enter the Table D.2 entries linearly, so one solve of the 12x12
/// (longitudinal) and 15x15 (lateral) sensitivity systems fits them; three passes absorb the
/// small lateral trim shift (propeller torque trims with a little aileron and sideslip).
pub fn calibrated() -> &'static UltraStickAero {
    static CALIBRATED: OnceLock<UltraStickAero> = OnceLock::new();
    CALIBRATED.get_or_init(|| {
        let mut aero = UltraStickAero::core(&geometry());
        let targets = target_entries();
        for _pass in 0..3 {
            solve_reference_trim(&mut aero);
            aero.cl_ref = aero.cl_core(ALPHA_REF_RAD);
            let spec = d3_trim_spec();
            let Ok(t0) = trim(&airframe_with(aero.clone()), &spec) else {
                break;
            };
            let base = {
                let lin = linearise(&airframe_with(aero.clone()), &t0);
                table_entries(&lin.a, &lin.b)
            };
            let mut sens = DMatrix::zeros(N_INCREMENTS, N_INCREMENTS);
            for k in 0..N_INCREMENTS {
                let mut bumped = aero.clone();
                *increment_slot(&mut bumped, k) += 1.0;
                let lin = linearise(&airframe_with(bumped), &t0);
                sens.set_column(k, &(table_entries(&lin.a, &lin.b) - &base));
            }
            // The axes decouple at a wings-level trim: solve each block on its own.
            let (nl, nt) = (N_LON_INCREMENTS, N_INCREMENTS - N_LON_INCREMENTS);
            let miss = &targets - &base;
            let lon = sens
                .view((0, 0), (nl, nl))
                .into_owned()
                .lu()
                .solve(&miss.rows(0, nl).into_owned());
            let lat = sens
                .view((nl, nl), (nt, nt))
                .into_owned()
                .lu()
                .solve(&miss.rows(nl, nt).into_owned());
            let (Some(lon), Some(lat)) = (lon, lat) else {
                break;
            };
            for k in 0..nl {
                *increment_slot(&mut aero, k) += lon[k];
            }
            for k in 0..nt {
                *increment_slot(&mut aero, nl + k) += lat[k];
            }
        }
        aero
    })
}

/// The Ultra Stick 120: Table D.1 mass and geometry, the D.2 propeller, and the calibrated
/// nonlinear coefficient model.
pub fn ultrastick120() -> Airframe {
    airframe_with(calibrated().clone())
}

/// Table D.2 entries of the simulator's linearisation at `trim` (same order as
/// [`TableD2`]'s fields), for tests and reports.
pub fn table_d2_entries_of(airframe: &Airframe, trim: &crate::TrimPoint) -> Vec<f64> {
    let lin = linearise(airframe, trim);
    table_entries(&lin.a, &lin.b).iter().copied().collect()
}

/// Table D.2 as a flat list in the same order.
pub fn table_d2_targets() -> Vec<f64> {
    target_entries().iter().copied().collect()
}
