//! The identified linear model recast as the air data filter's dynamics (thesis (3.51), (3.52)).
//!
//! A model file holds two decoupled axes, `[u w q theta]` and `[v p r phi]`, as perturbations
//! from a trim. Filter 2 needs them as one 6-DoF system in the air-relative body velocity
//! `V_B = [u v w]` and the body rates `omega = [p q r]`, with the three changes of thesis
//! Sec. 3.2.2 that keep it usable far from trim:
//!
//! 1. attitude from the nonlinear kinematics (3.16), not `theta_dot = q`, `phi_dot = p`:
//!    the A rows of `theta` and `phi` are not used;
//! 2. gravity from the full attitude (3.43): the A entries `X_theta`, `Z_theta`, `Y_phi`,
//!    which are the small-angle gravity terms, are replaced by
//!    `g_B(phi, theta) - g_B(phi_trim, theta_trim)`;
//! 3. aerodynamic bias states `b_Aero` added to the six rows (3.44)-(3.49) (held by the filter).
//! 4. for a model identified with nonlinear kinematics (`kinematics: nonlinear` in its
//!    file), the rate-velocity product in full: `-(d_omega x dV)` beyond the linear terms
//!    that `A_VV` and `A_Vw` hold, as the identifier's forcing had it (the model is used
//!    as it was identified; a thesis-form model's A holds what the data put there).
//!
//! $$ \dot V_B = A_{VV}\,\delta V + A_{V\omega}\,\delta\omega + B_V\,\delta U + b_V
//!    + g_B(\phi,\theta) - g_B(\bar\phi,\bar\theta) \,[-\,\delta\omega\times\delta V]
//!    + b_{Aero,V} \qquad (3.51) $$
//!
//! $$ \dot\omega = A_{\omega V}\,\delta V + A_{\omega\omega}\,\delta\omega + B_\omega\,\delta U
//!    + b_\omega + b_{Aero,\omega} \qquad (3.52) $$
//!
//! with $g_B = g\,\[-\sin\theta,\ \cos\theta\sin\phi,\ \cos\theta\cos\phi\]$ \[m/s^2, body axes\],
//! `delta` meaning minus the trim, and `b_V`, `b_omega` the model file's constant bias rows.
//! The moment rows' attitude columns (`M_theta`, `L_phi`, `N_phi`) have no physics behind them
//! (the identifier's Appendix C structure holds them at zero) and are not used either.
//!
//! Inputs are packed in a fixed order, `[elevator, aileron, rudder, propulsion]` (the
//! propulsion input is rpm, thrust, N1 or throttle, whichever the model has); an input
//! the model does not have has a zero column.

use aerofit_core::G0_MPS2;
use aerofit_core::euler_from_quat_ned_body;
use aerofit_model::{Axis, LinearModel, ModelError};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// Number of packed inputs.
pub const N_INPUTS: usize = 4;

/// Packed input vector `[elevator_rad, aileron_rad, rudder_rad, rpm | thrust_n]`.
pub type Inputs = SVector<f64, N_INPUTS>;

/// The linear model as 6-DoF dynamics of `[V_B; omega]` (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelDynamics {
    /// d(V_B_dot)/d(V_B) \[1/s\]: `[[X_u 0 X_w] [0 Y_v 0] [Z_u 0 Z_w]]` (C.3).
    pub a_vv: Matrix3<f64>,
    /// d(V_B_dot)/d(omega) \[m/s/rad\]: `[[0 X_q 0] [Y_p 0 Y_r] [0 Z_q 0]]` (C.4).
    pub a_vw: Matrix3<f64>,
    /// d(omega_dot)/d(V_B) \[rad/s/m\]: `[[0 L_v 0] [M_u 0 M_w] [0 N_v 0]]` (C.6).
    pub a_wv: Matrix3<f64>,
    /// d(omega_dot)/d(omega) \[1/s\]: `[[L_p 0 L_r] [0 M_q 0] [N_p 0 N_r]]` (C.6).
    pub a_ww: Matrix3<f64>,
    /// d(\[V_B_dot; omega_dot\])/d(inputs) (C.9), columns in the packed input order.
    pub b: SMatrix<f64, 6, N_INPUTS>,
    /// Constant bias of `[V_B_dot; omega_dot]` from the model file.
    pub bias: SVector<f64, 6>,
    /// Standard errors of the entries of the 6x6 state matrix of `[V_B; omega]` (the
    /// model file's `a_std` in the layout of [`ModelDynamics::a6`]; zero where the file has
    /// none or the entry was held fixed) \[1/s, m/s/rad, rad/s/m\].
    pub a6_std: SMatrix<f64, 6, 6>,
    /// Standard errors of `b` (the model file's `b_std`, packed like `b`).
    pub b_std: SMatrix<f64, 6, N_INPUTS>,
    /// The constant term of the same dynamics written in full states,
    /// `x_dot = A x + B U + c + [g_B(phi, theta); 0]`:
    /// `c = bias - A x_trim - B U_trim - [g_B(phi_trim, theta_trim); 0]`. Blending models
    /// blends `A`, `B` and `c`, which is exactly blending their predictions: each model keeps
    /// measuring its perturbation from its own trim.
    pub offset: SVector<f64, 6>,
    /// Trim air-relative body velocity \[m/s\].
    pub v_trim_body_mps: Vector3<f64>,
    /// Trim body rates \[rad/s\] (zero for a straight-flight trim).
    pub omega_trim_radps: Vector3<f64>,
    /// Trim roll attitude \[rad\].
    pub phi_trim_rad: f64,
    /// Trim pitch attitude \[rad\].
    pub theta_trim_rad: f64,
    /// Trim inputs, packed.
    pub u_trim: Inputs,
    /// For a propulsion input without a tuning value of its own (N1, throttle): the noise
    /// per sample the identifier measured on it (0 where the model file records none), in
    /// its unit; `None` for rpm and thrust, whose noise the tuning gives.
    pub propulsion_noise_std: Option<f64>,
    /// Each packed input's pure delay \[s\] (the model file's `input_delay_s`; 0 for an input
    /// the model lacks): `u(t - delay)` drives the dynamics.
    pub input_delay_s: Inputs,
    /// Trim true airspeed \[m/s\] (the scheduling variable).
    pub airspeed_trim_mps: f64,
    /// Airspeed envelope of the identification data \[m/s\]; `None` when the model file has
    /// none (written by hand).
    pub envelope_airspeed_mps: Option<[f64; 2]>,
    /// How much of the rate-velocity product beyond its linear terms, `-(d_omega x dV)`, is
    /// carried: 1 for a model identified with that term as a known forcing (the model file's
    /// `kinematics: nonlinear`), 0 for a thesis-form model (which has whatever of it the data
    /// put into A), and between the two in a blend of one of each (the blend's derivative
    /// being the blend of the two models' derivatives).
    pub rate_velocity_product: f64,
    /// How far the identification maneuvers took each of `[u v w p q r]` from the trim (the
    /// model file's `fit.<axis>.excursions`) \[m/s, rad/s\]; infinite where the file does
    /// not say (a state the axis did not measure, a model written by hand).
    pub state_excursion: SVector<f64, 6>,
    /// Likewise each packed input's (`fit.<axis>.input_excursions`), in its unit.
    pub input_excursion: Inputs,
}

/// Which flight-log column each packed input slot reads (None: the model has no such input).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputColumns(pub [Option<String>; N_INPUTS]);

/// Specific gravity in body axes, thesis (3.43): `g [-sin(theta), cos(theta) sin(phi),
/// cos(theta) cos(phi)]` [m/s^2].
pub fn gravity_body_mps2(phi_rad: f64, theta_rad: f64) -> Vector3<f64> {
    let (sp, cp) = phi_rad.sin_cos();
    let (st, ct) = theta_rad.sin_cos();
    G0_MPS2 * Vector3::new(-st, ct * sp, ct * cp)
}

/// The model's error at a state and input, per row of `[V_B_dot; omega_dot]`
/// \[m^2/s^4, rad^2/s^4\] ([`ModelDynamics::model_error_variance`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelErrorVariance {
    /// What its parameters' standard errors give: the error of a linear model is
    /// `dA dx + dB du`, with `dx`, `du` the perturbations from the trim, so with independent
    /// entry errors
    ///
    /// $$ \sigma_i^2 = \sum_j (\sigma_{A,ij}^2 + (r a_{ij})^2)\,\delta x_j^2
    ///     + \sum_k (\sigma_{B,ik}^2 + (r b_{ik})^2)\,\delta U_k^2 . $$
    ///
    /// Zero at the trim, and growing with the square of the manoeuvre. `r` is the share by
    /// which the entries themselves may be off when the airspeed has left the identified
    /// envelope: dimensional derivatives go with the dynamic pressure, so beyond the envelope
    /// end `V_e` they have changed by `|(V / V_e)^2 - 1|`, taken times the extrapolation
    /// scale (0 inside the envelope, or with the scale at 0).
    pub parameter: SVector<f64, 6>,
    /// The share of each perturbation that lies beyond how far the identification maneuvers
    /// went ([`ModelDynamics::state_excursion`], [`ModelDynamics::input_excursion`]): there
    /// the linear terms are extrapolated, and their contribution is taken as uncertain by its
    /// own size, `sigma_i^2 = sum_j (a_ij e_j)^2 + sum_k (b_ik e_k)^2` with
    /// `e = max(|dx| - excursion, 0)` times the extrapolation scale. The trim kinematics'
    /// share of `a` is exact and left out, and `u` is left to the envelope's extrapolation
    /// (`r` above). Zero within the excursions.
    pub beyond_excursions: SVector<f64, 6>,
}

/// `sigma_i^2 = sum_j a_var_ij x_j^2 + sum_k b_var_ik u_k^2`: the variance of each row of
/// `A x + B U` whose entries have the variances `a_var`, `b_var` and are independent.
fn row_variance(
    a_var: &SMatrix<f64, 6, 6>,
    x: &SVector<f64, 6>,
    b_var: &SMatrix<f64, 6, N_INPUTS>,
    u: &Inputs,
) -> SVector<f64, 6> {
    a_var * x.component_mul(x) + b_var * u.component_mul(u)
}

/// The packed slot of an input name.
fn input_slot(name: &str) -> Option<usize> {
    match name {
        "elevator_rad" => Some(0),
        "aileron_rad" => Some(1),
        "rudder_rad" => Some(2),
        name if aerofit_model::PROPULSION_INPUTS.contains(&name) => Some(3),
        _ => None,
    }
}

impl ModelDynamics {
    /// Builds the dynamics from a model with both axes; `source_name` names it in errors.
    ///
    /// # Errors
    /// An axis is absent (the estimator needs both), or a trim value is missing.
    pub fn from_model(
        model: &LinearModel,
        source_name: &str,
    ) -> Result<(Self, InputColumns), ModelError> {
        model.check(source_name)?;
        let lon = model.require_axis(Axis::Longitudinal, source_name)?;
        let lat = model.require_axis(Axis::Lateral, source_name)?;
        let trim = |name: &str| {
            model
                .trim_value(name)
                .ok_or_else(|| ModelError::MissingTrim {
                    source_name: source_name.to_owned(),
                    names: vec![name.to_owned()],
                })
        };
        // Longitudinal states u=0 w=1 q=2 theta=3; lateral v=0 p=1 r=2 phi=3 (model-file-v1).
        let (la, ta) = (&lon.a, &lat.a);
        let a_vv = Matrix3::new(
            la[0][0], 0.0, la[0][1], //
            0.0, ta[0][0], 0.0, //
            la[1][0], 0.0, la[1][1],
        );
        let a_vw = Matrix3::new(
            0.0, la[0][2], 0.0, //
            ta[0][1], 0.0, ta[0][2], //
            0.0, la[1][2], 0.0,
        );
        let a_wv = Matrix3::new(
            0.0, ta[1][0], 0.0, //
            la[2][0], 0.0, la[2][1], //
            0.0, ta[2][0], 0.0,
        );
        let a_ww = Matrix3::new(
            ta[1][1], 0.0, ta[1][2], //
            0.0, la[2][2], 0.0, //
            ta[2][1], 0.0, ta[2][2],
        );
        // Rows of [u v w p q r] in each axis's state order.
        let lon_rows = [(0usize, 0usize), (2, 1), (4, 2)]; // (6-DoF row, axis row)
        let lat_rows = [(1usize, 0usize), (3, 1), (5, 2)];
        // The standard errors, in the same layout: each axis's [V, omega] states fill the
        // 6-DoF columns of its rows (the attitude columns are the gravity terms, replaced by
        // the nonlinear gravity, and held fixed by the identifier).
        let mut a6_std = SMatrix::<f64, 6, 6>::zeros();
        let mut b_std = SMatrix::<f64, 6, N_INPUTS>::zeros();
        for (axis, rows) in [(lon, lon_rows), (lat, lat_rows)] {
            if let Some(a_std) = &axis.a_std {
                for &(row6, row_axis) in &rows {
                    for &(col6, col_axis) in &rows {
                        a6_std[(row6, col6)] = a_std[row_axis][col_axis];
                    }
                }
            }
        }
        let mut b = SMatrix::<f64, 6, N_INPUTS>::zeros();
        let mut bias = SVector::<f64, 6>::zeros();
        let mut columns: [Option<String>; N_INPUTS] = Default::default();
        let mut u_trim = Inputs::zeros();
        let mut input_delay_s = Inputs::zeros();
        let propulsion_noise_std = lon
            .inputs
            .iter()
            .find(|name| matches!(name.as_str(), "engine_n1_pct" | "throttle"))
            .map(|name| {
                model
                    .identified_input_noise(Axis::Longitudinal, name)
                    .unwrap_or(0.0)
            });
        for (axis, rows) in [(lon, lon_rows), (lat, lat_rows)] {
            let delays = axis.input_delays_s();
            for (j, name) in axis.inputs.iter().enumerate() {
                let slot = input_slot(name).ok_or_else(|| ModelError::Parse {
                    source_name: source_name.to_owned(),
                    line: 0,
                    column: 0,
                    message: format!("input `{name}` is not one model-file-v1 allows"),
                })?;
                for &(row6, row_axis) in &rows {
                    b[(row6, slot)] = axis.b[row_axis][j];
                    if let Some(s) = &axis.b_std {
                        b_std[(row6, slot)] = s[row_axis][j];
                    }
                }
                u_trim[slot] = trim(name)?;
                input_delay_s[slot] = delays[j];
                columns[slot] = Some(name.clone());
            }
            for &(row6, row_axis) in &rows {
                bias[row6] = axis.bias[row_axis];
            }
        }
        let excursion =
            |axis: Axis, name: &str| model.fitted_excursion(axis, name).unwrap_or(f64::INFINITY);
        let state_excursion = SVector::<f64, 6>::from([
            excursion(Axis::Longitudinal, "u_mps"),
            excursion(Axis::Lateral, "v_mps"),
            excursion(Axis::Longitudinal, "w_mps"),
            excursion(Axis::Lateral, "p_radps"),
            excursion(Axis::Longitudinal, "q_radps"),
            excursion(Axis::Lateral, "r_radps"),
        ]);
        // An input of both axes keeps the smaller of its excursions.
        let mut input_excursion = Inputs::repeat(f64::INFINITY);
        for (axis, model_axis) in [(Axis::Longitudinal, lon), (Axis::Lateral, lat)] {
            for name in &model_axis.inputs {
                if let Some(slot) = input_slot(name) {
                    input_excursion[slot] = input_excursion[slot].min(excursion(axis, name));
                }
            }
        }
        let mut dynamics = Self {
            a_vv,
            a_vw,
            a_wv,
            a_ww,
            b,
            bias,
            a6_std,
            b_std,
            offset: SVector::zeros(),
            v_trim_body_mps: Vector3::new(trim("u_mps")?, trim("v_mps")?, trim("w_mps")?),
            omega_trim_radps: Vector3::new(trim("p_radps")?, trim("q_radps")?, trim("r_radps")?),
            phi_trim_rad: trim("phi_rad")?,
            theta_trim_rad: trim("theta_rad")?,
            u_trim,
            input_delay_s,
            propulsion_noise_std,
            airspeed_trim_mps: trim("airspeed_mps")?,
            envelope_airspeed_mps: model.envelope_airspeed_mps(),
            rate_velocity_product: if model.kinematics() == aerofit_model::Kinematics::Nonlinear {
                1.0
            } else {
                0.0
            },
            state_excursion,
            input_excursion,
        };
        dynamics.offset = dynamics.full_state_offset();
        Ok((dynamics, InputColumns(columns)))
    }

    /// `[V_B_dot; omega_dot]` at a quaternion attitude, with `extra` (the aero-bias states,
    /// or zero) added to the six rows.
    pub fn rates_at(
        &self,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
        quat_ned_body: &UnitQuaternion<f64>,
        u: &Inputs,
        extra: &SVector<f64, 6>,
    ) -> SVector<f64, 6> {
        let e = euler_from_quat_ned_body(quat_ned_body);
        self.derivative(v_body_mps, omega_radps, e.phi_rad, e.theta_rad, u) + extra
    }

    /// One step of the nominal state over `dt_s` by the midpoint rule: body velocity and
    /// rates by (3.51), (3.52), attitude by the kinematics (3.16) as a quaternion, the inputs
    /// held over the step. Returns the new `(V_B, omega, attitude)`.
    pub fn midpoint_step(
        &self,
        state: (&Vector3<f64>, &Vector3<f64>, &UnitQuaternion<f64>),
        u: &Inputs,
        extra: &SVector<f64, 6>,
        dt_s: f64,
    ) -> (Vector3<f64>, Vector3<f64>, UnitQuaternion<f64>) {
        let (v, w, q) = state;
        let k1 = self.rates_at(v, w, q, u, extra);
        let half = 0.5 * dt_s;
        let v_mid = v + k1.fixed_rows::<3>(0) * half;
        let w_mid = w + k1.fixed_rows::<3>(3) * half;
        let q_mid = q * UnitQuaternion::from_scaled_axis(w * half);
        let k2 = self.rates_at(&v_mid, &w_mid, &q_mid, u, extra);
        (
            v + k2.fixed_rows::<3>(0) * dt_s,
            w + k2.fixed_rows::<3>(3) * dt_s,
            q * UnitQuaternion::from_scaled_axis(w_mid * dt_s),
        )
    }

    /// The specific force the model predicts \[m/s^2, body\]: what an accelerometer at the
    /// centre of gravity reads, `f = V_B_dot - g_B + omega x V_B` (gravity is not felt).
    pub fn specific_force(
        &self,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
        quat_ned_body: &UnitQuaternion<f64>,
        u: &Inputs,
        extra: &SVector<f64, 6>,
    ) -> Vector3<f64> {
        let e = euler_from_quat_ned_body(quat_ned_body);
        let x_dot = self.derivative(v_body_mps, omega_radps, e.phi_rad, e.theta_rad, u) + extra;
        x_dot.fixed_rows::<3>(0) - gravity_body_mps2(e.phi_rad, e.theta_rad)
            + omega_radps.cross(v_body_mps)
    }

    /// d(specific force)/d(\[V_B, omega\]) (3x6): `[A_VV + [omega x], A_Vw - [V_B x]]`.
    /// With the rate-velocity product carried, the state-dependent parts cancel to the
    /// trim's: `[A_VV + [omega_trim x], A_Vw - [V_trim x]]`.
    pub fn specific_force_jacobian(
        &self,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
    ) -> (Matrix3<f64>, Matrix3<f64>) {
        let (d_vel, d_rate) = self.product_jacobian(v_body_mps, omega_radps);
        (
            self.a_vv + omega_radps.cross_matrix() + d_vel,
            self.a_vw - v_body_mps.cross_matrix() + d_rate,
        )
    }

    /// `dw x dV` (with `d` the perturbation from the trim) when the model carries the
    /// rate-velocity product ([`ModelDynamics::rate_velocity_product`]), else zero: the
    /// derivative subtracts it. -omega x V_B = -(omega_trim + dw) x (V_trim + dV); A_VV
    /// and A_Vw hold the linear part, and this is the rest.
    fn product_term(&self, v_body_mps: &Vector3<f64>, omega_radps: &Vector3<f64>) -> Vector3<f64> {
        if self.rate_velocity_product == 0.0 {
            return Vector3::zeros();
        }
        (omega_radps - self.omega_trim_radps).cross(&(v_body_mps - self.v_trim_body_mps))
            * self.rate_velocity_product
    }

    /// d(-(dw x dV))/dV = -[dw x] and d(-(dw x dV))/d omega = [dV x], or zeros.
    fn product_jacobian(
        &self,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
    ) -> (Matrix3<f64>, Matrix3<f64>) {
        if self.rate_velocity_product == 0.0 {
            return (Matrix3::zeros(), Matrix3::zeros());
        }
        let weight = self.rate_velocity_product;
        (
            -(omega_radps - self.omega_trim_radps).cross_matrix() * weight,
            (v_body_mps - self.v_trim_body_mps).cross_matrix() * weight,
        )
    }

    /// The dynamic block of the error-state Jacobian, `[dV_B, d_omega, eps]` (C.2)-(C.7):
    ///
    /// $$ F_{dd} = \begin{bmatrix} A_{VV} & A_{V\omega} & C_{BN}[g_N\times] \\
    ///    A_{\omega V} & A_{\omega\omega} & 0 \\ 0 & C_{NB} & 0 \end{bmatrix} $$
    ///
    /// Gravity in body axes is `g_B = C_body_ned g_N`, and with the NED attitude error
    /// `C_true = (I + [eps x]) C_hat`, `d(g_B)/d(eps) = C_body_ned [g_N x]` (C.5); the attitude
    /// error is driven by the body-rate error, `eps_dot = C_ned_body d_omega` (C.7). A
    /// carried rate-velocity product `-(d_omega x dV)` adds `-[d_omega x]` to the `V_B`
    /// column and `[dV x]` to the `omega` column, at the state (`v_body_mps`,
    /// `omega_radps`).
    pub fn dynamic_jacobian(
        &self,
        c_ned_body: &Matrix3<f64>,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
    ) -> SMatrix<f64, 9, 9> {
        let (d_vel, d_rate) = self.product_jacobian(v_body_mps, omega_radps);
        let mut f = SMatrix::<f64, 9, 9>::zeros();
        f.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(self.a_vv + d_vel));
        f.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(self.a_vw + d_rate));
        f.fixed_view_mut::<3, 3>(3, 0).copy_from(&self.a_wv);
        f.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.a_ww);
        let g_ned = Vector3::new(0.0, 0.0, G0_MPS2);
        f.fixed_view_mut::<3, 3>(0, 6)
            .copy_from(&(c_ned_body.transpose() * g_ned.cross_matrix()));
        f.fixed_view_mut::<3, 3>(6, 3).copy_from(c_ned_body);
        f
    }

    /// The 6x6 state matrix of `[V_B; omega]`.
    pub fn a6(&self) -> SMatrix<f64, 6, 6> {
        let mut a = SMatrix::<f64, 6, 6>::zeros();
        a.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.a_vv);
        a.fixed_view_mut::<3, 3>(0, 3).copy_from(&self.a_vw);
        a.fixed_view_mut::<3, 3>(3, 0).copy_from(&self.a_wv);
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.a_ww);
        a
    }

    /// The largest eigenvalue magnitude of [`ModelDynamics::a6`] \[rad/s\]: the rate of the
    /// model's fastest mode (the roll subsidence, or the short period), which sets how long
    /// a step the filter's covariance can take.
    pub fn fastest_mode_radps(&self) -> f64 {
        self.a6()
            .complex_eigenvalues()
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max)
    }

    /// `[V_B_dot; omega_dot]` of (3.51), (3.52) without the `b_Aero` states (the filter adds
    /// them): body velocity \[m/s\], body rates \[rad/s\], attitude \[rad\], packed inputs.
    pub fn derivative(
        &self,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
        phi_rad: f64,
        theta_rad: f64,
        u: &Inputs,
    ) -> SVector<f64, 6> {
        let mut x_dot = self.b * u + self.offset;
        let v_dot = self.a_vv * v_body_mps
            + self.a_vw * omega_radps
            + gravity_body_mps2(phi_rad, theta_rad)
            - self.product_term(v_body_mps, omega_radps);
        let w_dot = self.a_wv * v_body_mps + self.a_ww * omega_radps;
        for k in 0..3 {
            x_dot[k] += v_dot[k];
            x_dot[3 + k] += w_dot[k];
        }
        x_dot
    }

    /// The model's error variances at a state and input, per row of `[V_B_dot; omega_dot]`
    /// \[m^2/s^4, rad^2/s^4\] (see [`ModelErrorVariance`]; `extrapolation_scale` scales both
    /// of their extrapolations, 0 leaves them out).
    pub fn model_error_variance(
        &self,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
        u: &Inputs,
        extrapolation_scale: f64,
    ) -> ModelErrorVariance {
        let (dx, du) = self.perturbation(v_body_mps, omega_radps, u);
        let a6 = self.a6();
        let b_sq = self.b.component_mul(&self.b);
        let airspeed = v_body_mps.norm();
        // An unknown envelope gives no extrapolation error: nothing is known to lie beyond it.
        let r = extrapolation_scale
            * match self.envelope_airspeed_mps {
                Some([_, high]) if airspeed > high => (airspeed / high).powi(2) - 1.0,
                Some([low, _]) if airspeed < low => 1.0 - (airspeed / low).powi(2),
                _ => 0.0,
            };
        let parameter = row_variance(
            &(self.a6_std.component_mul(&self.a6_std) + a6.component_mul(&a6) * (r * r)),
            &dx,
            &(self.b_std.component_mul(&self.b_std) + b_sq * (r * r)),
            &du,
        );
        let beyond = |d: f64, excursion: f64| extrapolation_scale * (d.abs() - excursion).max(0.0);
        let mut e_x = dx.zip_map(&self.state_excursion, beyond);
        // Along the airspeed the model's change is known in form, with the dynamic pressure:
        // that extrapolation is the envelope's (`r`).
        e_x[0] = 0.0;
        let e_u = du.zip_map(&self.input_excursion, beyond);
        let a_aero = a6 - self.trim_kinematics();
        let beyond_excursions = row_variance(&a_aero.component_mul(&a_aero), &e_x, &b_sq, &e_u);
        ModelErrorVariance {
            parameter,
            beyond_excursions,
        }
    }

    /// Whether a state (other than `u`, whose range is the envelope's) or an input lies
    /// beyond how far the identification maneuvers took it: the model is extrapolated there,
    /// and [`ModelErrorVariance::beyond_excursions`] can be non-zero (it is zero for a
    /// column whose aerodynamic share is zero, or with the scale at 0).
    pub fn beyond_excursions(
        &self,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
        u: &Inputs,
    ) -> bool {
        let (dx, du) = self.perturbation(v_body_mps, omega_radps, u);
        (1..6).any(|j| dx[j].abs() > self.state_excursion[j])
            || (0..N_INPUTS).any(|k| du[k].abs() > self.input_excursion[k])
    }

    /// `[V_B; omega]` and the inputs as perturbations from the trim.
    fn perturbation(
        &self,
        v_body_mps: &Vector3<f64>,
        omega_radps: &Vector3<f64>,
        u: &Inputs,
    ) -> (SVector<f64, 6>, Inputs) {
        let mut dx = SVector::<f64, 6>::zeros();
        dx.fixed_rows_mut::<3>(0)
            .copy_from(&(v_body_mps - self.v_trim_body_mps));
        dx.fixed_rows_mut::<3>(3)
            .copy_from(&(omega_radps - self.omega_trim_radps));
        (dx, u - self.u_trim)
    }

    /// The kinematic share of [`ModelDynamics::a6`] within each axis: `-omega x V_B`
    /// linearised about the trim velocity and rate (`u_dot` has `-w0 q - q0 w`, `v_dot`
    /// `w0 p - u0 r`, `w_dot` `u0 q + q0 u`; the cross-axis terms fall where `A` is zero).
    /// The rest of each entry is aerodynamic. (The product of the perturbations, which a
    /// thesis-form model leaves out, is not in `A` and not covered here.)
    fn trim_kinematics(&self) -> SMatrix<f64, 6, 6> {
        let (u0, w0) = (self.v_trim_body_mps.x, self.v_trim_body_mps.z);
        let q0 = self.omega_trim_radps.y;
        let mut k = SMatrix::<f64, 6, 6>::zeros();
        k[(0, 2)] = -q0;
        k[(0, 4)] = -w0;
        k[(1, 3)] = w0;
        k[(1, 5)] = -u0;
        k[(2, 0)] = q0;
        k[(2, 4)] = u0;
        k
    }

    /// `c` of [`ModelDynamics::offset`] from the perturbation form.
    fn full_state_offset(&self) -> SVector<f64, 6> {
        let mut x_trim = SVector::<f64, 6>::zeros();
        x_trim
            .fixed_rows_mut::<3>(0)
            .copy_from(&self.v_trim_body_mps);
        x_trim
            .fixed_rows_mut::<3>(3)
            .copy_from(&self.omega_trim_radps);
        let g_trim = gravity_body_mps2(self.phi_trim_rad, self.theta_trim_rad);
        let mut c = self.bias - self.a6() * x_trim - self.b * self.u_trim;
        for k in 0..3 {
            c[k] -= g_trim[k];
        }
        c
    }

    /// The model at fraction `t` (0..1) of the way from `self` to `other` (used by scheduled
    /// sets): `A`, `B` and the full-state offset interpolated linearly, so that the blend's
    /// derivative is `(1 - t) f_self + t f_other`; the trim values (which describe the blend,
    /// for initialisation and reporting) likewise.
    pub fn lerp(&self, other: &Self, t: f64) -> Self {
        let mix = |a: f64, b: f64| a + t * (b - a);
        // At a model's own trim the blend is that model, excursion and all.
        let mix_known = |a: f64, b: f64| match t {
            t if t <= 0.0 => a,
            t if t >= 1.0 => b,
            _ if a.is_finite() && b.is_finite() => mix(a, b),
            _ => f64::INFINITY,
        };
        Self {
            a_vv: self.a_vv + (other.a_vv - self.a_vv) * t,
            a_vw: self.a_vw + (other.a_vw - self.a_vw) * t,
            a_wv: self.a_wv + (other.a_wv - self.a_wv) * t,
            a_ww: self.a_ww + (other.a_ww - self.a_ww) * t,
            b: self.b + (other.b - self.b) * t,
            bias: self.bias.lerp(&other.bias, t),
            a6_std: self.a6_std + (other.a6_std - self.a6_std) * t,
            b_std: self.b_std + (other.b_std - self.b_std) * t,
            offset: self.offset.lerp(&other.offset, t),
            v_trim_body_mps: self.v_trim_body_mps.lerp(&other.v_trim_body_mps, t),
            omega_trim_radps: self.omega_trim_radps.lerp(&other.omega_trim_radps, t),
            phi_trim_rad: mix(self.phi_trim_rad, other.phi_trim_rad),
            theta_trim_rad: mix(self.theta_trim_rad, other.theta_trim_rad),
            u_trim: self.u_trim.lerp(&other.u_trim, t),
            input_delay_s: self.input_delay_s.lerp(&other.input_delay_s, t),
            propulsion_noise_std: match (self.propulsion_noise_std, other.propulsion_noise_std) {
                (Some(a), Some(b)) => Some(mix(a, b)),
                (a, b) => a.or(b),
            },
            airspeed_trim_mps: mix(self.airspeed_trim_mps, other.airspeed_trim_mps),
            rate_velocity_product: mix(self.rate_velocity_product, other.rate_velocity_product),
            envelope_airspeed_mps: match (self.envelope_airspeed_mps, other.envelope_airspeed_mps) {
                (Some([l0, h0]), Some([l1, h1])) => Some([mix(l0, l1), mix(h0, h1)]),
                _ => None,
            },
            // An excursion one model does not know is unknown in the blend.
            state_excursion: self
                .state_excursion
                .zip_map(&other.state_excursion, mix_known),
            input_excursion: self
                .input_excursion
                .zip_map(&other.input_excursion, mix_known),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerofit_flightsim::{TrimSpec, airframes, linear_model, trim};
    use serde_json::json;

    fn us120_model() -> LinearModel {
        let af = airframes::ultrastick120();
        let spec = TrimSpec::straight_and_level(19.0, 300.0);
        linear_model(&af, &trim(&af, &spec).expect("19 m/s trims"))
    }

    #[test]
    fn gravity_in_level_flight_points_down_the_body_z_axis() {
        let g = gravity_body_mps2(0.0, 0.0);
        assert!((g - Vector3::new(0.0, 0.0, G0_MPS2)).norm() < 1e-12);
        // 90 deg bank: all of gravity along the right wing.
        let g = gravity_body_mps2(std::f64::consts::FRAC_PI_2, 0.0);
        assert!((g - Vector3::new(0.0, G0_MPS2, 0.0)).norm() < 1e-12);
    }

    /// A model identified with nonlinear kinematics carries the rate-velocity product: far
    /// from trim, `V_B_dot` has `-(d_omega x dV)` beyond the thesis form, the dynamic
    /// Jacobian's velocity rows match central differences of the derivative in `V_B` and
    /// `omega`, and the specific-force Jacobian those of the specific force (whose
    /// state-dependent kinematic parts then cancel to the trim's).
    #[test]
    fn the_rate_velocity_product_and_its_jacobians_match_finite_differences() {
        let mut model = us120_model();
        model.kinematics = Some(aerofit_model::Kinematics::Nonlinear);
        let (d, _) = ModelDynamics::from_model(&model, "us120").unwrap();
        assert!((d.rate_velocity_product - 1.0).abs() < f64::EPSILON);
        let (mut thesis_form, _) = ModelDynamics::from_model(&us120_model(), "us120").unwrap();
        assert!(thesis_form.rate_velocity_product.abs() < f64::EPSILON);
        let v = d.v_trim_body_mps + Vector3::new(-2.0, 1.5, 0.8);
        let w = d.omega_trim_radps + Vector3::new(0.3, -0.2, 0.4);
        let (phi, theta) = (0.4, 0.1);
        let u = Inputs::zeros();
        let product = (w - d.omega_trim_radps).cross(&(v - d.v_trim_body_mps));
        let diff =
            thesis_form.derivative(&v, &w, phi, theta, &u) - d.derivative(&v, &w, phi, theta, &u);
        assert!((diff.fixed_rows::<3>(0) - product).norm() < 1e-12, "{diff}");
        assert!(diff.fixed_rows::<3>(3).norm() < 1e-12);
        // Half way between the two, half the product.
        let half = thesis_form.lerp(&d, 0.5);
        let diff_half = thesis_form.derivative(&v, &w, phi, theta, &u)
            - half.derivative(&v, &w, phi, theta, &u);
        assert!(
            (diff_half.fixed_rows::<3>(0) - 0.5 * product).norm() < 1e-12,
            "{diff_half}"
        );
        thesis_form.rate_velocity_product = 1.0;
        assert_eq!(
            thesis_form.derivative(&v, &w, phi, theta, &u),
            d.derivative(&v, &w, phi, theta, &u)
        );

        let q = UnitQuaternion::from_euler_angles(phi, theta, 0.2);
        let c = q.to_rotation_matrix().into_inner();
        let f = d.dynamic_jacobian(&c, &v, &w);
        let (h_vel, h_rate) = d.specific_force_jacobian(&v, &w);
        let eps = 1e-6;
        for j in 0..6 {
            let mut dx = SVector::<f64, 6>::zeros();
            dx[j] = eps;
            let (dv, dw) = (
                dx.fixed_rows::<3>(0).into_owned(),
                dx.fixed_rows::<3>(3).into_owned(),
            );
            let num = (d.derivative(&(v + dv), &(w + dw), phi, theta, &u)
                - d.derivative(&(v - dv), &(w - dw), phi, theta, &u))
                / (2.0 * eps);
            let zero = SVector::<f64, 6>::zeros();
            let num_f = (d.specific_force(&(v + dv), &(w + dw), &q, &u, &zero)
                - d.specific_force(&(v - dv), &(w - dw), &q, &u, &zero))
                / (2.0 * eps);
            for i in 0..6 {
                assert!(
                    (num[i] - f[(i, j)]).abs() < 1e-6,
                    "F[{i},{j}]: {} vs {}",
                    num[i],
                    f[(i, j)]
                );
            }
            let h = if j < 3 {
                h_vel.column(j)
            } else {
                h_rate.column(j - 3)
            };
            for i in 0..3 {
                assert!(
                    (num_f[i] - h[i]).abs() < 1e-6,
                    "H[{i},{j}]: {} vs {}",
                    num_f[i],
                    h[i]
                );
            }
        }
    }

    /// Near trim the 6-DoF form with nonlinear gravity is the model file's two axes: its
    /// derivative with respect to every state and input, by central differences, equals the
    /// model's A and B entries, including the small-angle gravity columns X_theta, Z_theta and
    /// Y_phi that (3.43) replaces. Central differences of a function that is linear except
    /// for sin and cos of the angles are exact to O(eps^2) = 1e-10.
    #[test]
    fn linearisation_at_trim_reproduces_the_model_file() {
        let model = us120_model();
        let (d, _) = ModelDynamics::from_model(&model, "us120").unwrap();
        let lon = model.longitudinal.as_ref().unwrap();
        let lat = model.lateral.as_ref().unwrap();
        let eps = 1e-5;
        // Full state [u v w p q r phi theta] and packed inputs, at trim.
        let x0 = [
            d.v_trim_body_mps.x,
            d.v_trim_body_mps.y,
            d.v_trim_body_mps.z,
            0.0,
            0.0,
            0.0,
            d.phi_trim_rad,
            d.theta_trim_rad,
        ];
        let eval = |x: &[f64; 8], u: &Inputs| {
            d.derivative(
                &Vector3::new(x[0], x[1], x[2]),
                &Vector3::new(x[3], x[4], x[5]),
                x[6],
                x[7],
                u,
            )
        };
        let column = |j: usize| {
            let (mut xp, mut xm) = (x0, x0);
            xp[j] += eps;
            xm[j] -= eps;
            (eval(&xp, &d.u_trim) - eval(&xm, &d.u_trim)) / (2.0 * eps)
        };
        // (6-DoF row, lon or lat, axis row) and (full-state column, axis column).
        let lon_rows = [(0, 0), (2, 1), (4, 2)];
        let lat_rows = [(1, 0), (3, 1), (5, 2)];
        let lon_cols = [(0, 0), (2, 1), (4, 2), (7, 3)];
        let lat_cols = [(1, 0), (3, 1), (5, 2), (6, 3)];
        for (rows, cols, axis) in [(lon_rows, lon_cols, lon), (lat_rows, lat_cols, lat)] {
            for &(col, axis_col) in &cols {
                let dx = column(col);
                for &(row, axis_row) in &rows {
                    let expected = axis.a[axis_row][axis_col];
                    assert!(
                        (dx[row] - expected).abs() < 1e-6 * (1.0 + expected.abs()),
                        "{} A[{axis_row}][{axis_col}]: {} vs {expected}",
                        axis.states[axis_row],
                        dx[row]
                    );
                }
            }
        }
        // At trim the derivative is the model's bias.
        let at_trim = eval(&x0, &d.u_trim);
        assert!((at_trim - d.bias).norm() < 1e-12);
    }

    #[test]
    fn an_axis_missing_from_the_model_is_refused_by_name() {
        let mut model = us120_model();
        model.lateral = None;
        let e = ModelDynamics::from_model(&model, "lon-only.json").unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("lon-only.json") && text.contains("lateral"),
            "{text}"
        );
    }

    /// The model file's standard errors land where their entries do, and the error they give
    /// at a perturbation is `sum_j (sigma_A,ij dx_j)^2 + sum_k (sigma_B,ik du_k)^2`: zero at
    /// the trim, and entry by entry away from it.
    #[test]
    fn parameter_standard_errors_give_the_model_error_at_a_perturbation() {
        let mut model = us120_model();
        let numbered = |rows: usize, cols: usize, base: f64| -> Vec<Vec<f64>> {
            (0..rows)
                .map(|i| (0..cols).map(|j| base + (10 * i + j) as f64).collect())
                .collect()
        };
        let lon = model.longitudinal.as_mut().unwrap();
        lon.a_std = Some(numbered(4, 4, 100.0));
        lon.b_std = Some(numbered(4, 2, 200.0));
        let lat = model.lateral.as_mut().unwrap();
        lat.a_std = Some(numbered(4, 4, 300.0));
        lat.b_std = Some(numbered(4, 2, 400.0));
        let (m, _) = ModelDynamics::from_model(&model, "us120").unwrap();
        // Z_q (lon row w, column q), N_v (lat row r, column v), L_da (lat row p, aileron),
        // X_rpm (lon row u, rpm).
        assert!((m.a6_std[(2, 4)] - 112.0).abs() < 1e-12);
        assert!((m.a6_std[(5, 1)] - 320.0).abs() < 1e-12);
        assert!((m.b_std[(3, 1)] - 410.0).abs() < 1e-12);
        assert!((m.b_std[(0, 3)] - 201.0).abs() < 1e-12);
        // No cross-axis entries, and the attitude columns (gravity) are not carried.
        assert!((m.a6_std[(0, 1)] - 0.0).abs() < 1e-12);
        assert!((m.a6_std[(1, 0)] - 0.0).abs() < 1e-12);
        let (v0, w0, u0) = (m.v_trim_body_mps, m.omega_trim_radps, m.u_trim);
        assert_eq!(
            m.model_error_variance(&v0, &w0, &u0, 1.0).parameter,
            SVector::<f64, 6>::zeros()
        );
        // A perturbation in q alone: sigma_A,iq^2 dq^2 in the longitudinal rows only.
        let dq = 0.1;
        let var = m
            .model_error_variance(&v0, &(w0 + Vector3::new(0.0, dq, 0.0)), &u0, 1.0)
            .parameter;
        let expected = [102.0, 0.0, 112.0, 0.0, 122.0, 0.0].map(|s: f64| (s * dq).powi(2));
        for i in 0..6 {
            assert!((var[i] - expected[i]).abs() < 1e-9, "row {i}: {}", var[i]);
        }
        // Aileron and rpm together add their squares.
        let (da, drpm) = (0.02, 50.0);
        let var = m
            .model_error_variance(&v0, &w0, &(u0 + Inputs::new(0.0, da, 0.0, drpm)), 1.0)
            .parameter;
        assert!((var[0] - (201.0 * drpm).powi(2)).abs() < 1e-6);
        assert!((var[3] - (410.0 * da).powi(2)).abs() < 1e-9);
    }

    /// Beyond how far the identification maneuvers took a rate or an input, the model's term
    /// in it is taken as uncertain by its own size beyond that point: a pitch rate 0.1 rad/s
    /// past its excursion gives the q column's aerodynamic share times 0.1 in each row (the
    /// `u0 q` of the w row is kinematics, exact, and left out), an rpm 500 past its own the
    /// rpm column times 500; within the excursions, or along `u` (the envelope's), nothing.
    #[test]
    fn beyond_the_maneuvers_excursions_a_term_is_uncertain_by_its_own_size() {
        let mut model = us120_model();
        let excursions = json!({
            "longitudinal": {
                "excursions": {"u_mps": 1.0, "w_mps": 1.0, "q_radps": 0.3, "theta_rad": 0.1},
                "input_excursions": {"elevator_rad": 0.05, "rpm": 400.0},
            },
            "lateral": {"excursions": {"p_radps": 0.5}},
        });
        model.fit = Some(excursions);
        let (m, _) = ModelDynamics::from_model(&model, "us120").unwrap();
        assert_eq!(m.state_excursion[4].to_bits(), 0.3f64.to_bits());
        assert_eq!(m.input_excursion[3].to_bits(), 400f64.to_bits());
        assert!(
            m.state_excursion[5].is_infinite(),
            "r unknown: never beyond"
        );
        let (v0, w0, u0) = (m.v_trim_body_mps, m.omega_trim_radps, m.u_trim);
        let within = w0 + Vector3::new(0.0, 0.29, 0.0);
        assert_eq!(
            m.model_error_variance(&v0, &within, &u0, 1.0)
                .beyond_excursions,
            SVector::<f64, 6>::zeros()
        );
        assert!(!m.beyond_excursions(&v0, &within, &u0));
        let far_along_u = v0 + Vector3::new(5.0, 0.0, 0.0);
        assert_eq!(
            m.model_error_variance(&far_along_u, &w0, &u0, 1.0)
                .beyond_excursions,
            SVector::<f64, 6>::zeros()
        );
        let omega = w0 + Vector3::new(0.0, 0.4, 5.0);
        let mut u = u0;
        u[3] += 900.0;
        let var = m
            .model_error_variance(&v0, &omega, &u, 1.0)
            .beyond_excursions;
        let a6 = m.a6();
        for i in 0..6 {
            let kinematic = match i {
                0 => -v0.z,
                2 => v0.x,
                _ => 0.0,
            };
            let a_iq = a6[(i, 4)] - kinematic;
            let expected = (a_iq * 0.1).powi(2) + (m.b[(i, 3)] * 500.0).powi(2);
            assert!(
                (var[i] - expected).abs() <= 1e-9 * (1.0 + expected),
                "row {i}: {} against {expected}",
                var[i]
            );
        }
        assert!(var[0] > 0.0 && var[2] > 0.0 && var[4] > 0.0);
        assert!(m.beyond_excursions(&v0, &omega, &u));
        let doubled = m
            .model_error_variance(&v0, &omega, &u, 2.0)
            .beyond_excursions;
        assert!((doubled[4] - 4.0 * var[4]).abs() <= 1e-9 * var[4]);
    }

    /// Beyond the envelope the entries themselves are taken as off by `r = (V / V_e)^2 - 1`
    /// (times the scale): a model without standard errors, pushed along `u` past the end of
    /// its envelope, has the row variances `(r a_i,u du)^2`; inside the envelope none.
    #[test]
    fn beyond_the_envelope_the_entries_are_off_with_the_dynamic_pressure() {
        let (m, _) = ModelDynamics::from_model(&us120_model(), "us120").unwrap();
        assert_eq!(
            m.a6_std,
            SMatrix::<f64, 6, 6>::zeros(),
            "no standard errors"
        );
        let (w0, u0) = (m.omega_trim_radps, m.u_trim);
        let [_, high] = m
            .envelope_airspeed_mps
            .expect("the identified model has an envelope");
        let inside = m.v_trim_body_mps + Vector3::new(0.5 * (high - m.airspeed_trim_mps), 0.0, 0.0);
        assert_eq!(
            m.model_error_variance(&inside, &w0, &u0, 1.0).parameter,
            SVector::<f64, 6>::zeros()
        );
        let du = 1.25 * high - m.v_trim_body_mps.norm();
        let v = m.v_trim_body_mps + Vector3::new(du, 0.0, 0.0);
        let r = (v.norm() / high).powi(2) - 1.0;
        let a6 = m.a6();
        let var = m.model_error_variance(&v, &w0, &u0, 1.0).parameter;
        let doubled = m.model_error_variance(&v, &w0, &u0, 2.0).parameter;
        for i in 0..6 {
            let expected = (r * a6[(i, 0)] * du).powi(2);
            assert!(
                (var[i] - expected).abs() <= 1e-12 * (1.0 + expected),
                "row {i}"
            );
            assert!(
                (doubled[i] - 4.0 * expected).abs() <= 1e-12 * (1.0 + expected),
                "row {i}"
            );
        }
        assert!(var[0] > 0.0 && var[2] > 0.0, "X_u and Z_u rows see it");
        assert_eq!(
            m.model_error_variance(&v, &w0, &u0, 0.0).parameter,
            SVector::<f64, 6>::zeros()
        );
    }

    #[test]
    fn interpolation_between_two_models_is_linear_in_every_entry() {
        let (a, _) = ModelDynamics::from_model(&us120_model(), "a").unwrap();
        let mut b = a;
        b.a_vv *= 2.0;
        b.u_trim[3] += 100.0;
        b.v_trim_body_mps.x += 4.0;
        b.airspeed_trim_mps += 4.0;
        b.offset = b.full_state_offset();
        let m = a.lerp(&b, 0.25);
        assert!((m.a_vv - a.a_vv * 1.25).norm() < 1e-12);
        // The blend predicts the weighted mean of the two models' predictions.
        let (v, w, u) = (
            Vector3::new(20.0, 0.5, 1.2),
            Vector3::new(0.1, -0.2, 0.05),
            a.u_trim + Inputs::new(0.01, 0.0, -0.01, 50.0),
        );
        let blend = m.derivative(&v, &w, 0.2, 0.1, &u);
        let mean =
            a.derivative(&v, &w, 0.2, 0.1, &u) * 0.75 + b.derivative(&v, &w, 0.2, 0.1, &u) * 0.25;
        assert!((blend - mean).norm() < 1e-9, "{blend} vs {mean}");
        assert!((m.u_trim[3] - (a.u_trim[3] + 25.0)).abs() < 1e-9);
        assert!((m.airspeed_trim_mps - (a.airspeed_trim_mps + 1.0)).abs() < 1e-12);
    }
}
