//! Tuning of the air data filter (Filter 2): process noise, initial uncertainty, update rate.
//!
//! A tuning file is JSON with any subset of these keys over the defaults (or over a
//! [`Turbulence`] preset); unknown keys are refused, so a typo cannot silently leave a
//! default in place.
//!
//! The defaults are the thesis's flight-test values (4.29), (5.1), (5.2) in SI units, except
//! where measurement showed them unable to hold the error inside its 3 sigma; each field says
//! its meaning, unit and default. The measurements behind every departure are in the crate's
//! `README.md`, and `crates/airdata/tuning/` remakes the tuning flights and the table.

use serde::{Deserialize, Serialize};

/// A first-order Gauss-Markov process (thesis (3.47)-(3.49), (3.55)-(3.57)): steady-state
/// 1-sigma and correlation time. Its white driving noise has spectral density
/// `q = 2 sigma^2 / tau`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussMarkov {
    /// Steady-state 1-sigma, in the state's unit.
    pub std: f64,
    /// Correlation time \[s\].
    pub tau_s: f64,
}

impl GaussMarkov {
    /// Spectral density of the driving white noise, `2 sigma^2 / tau` \[unit^2/s\].
    pub fn psd(&self) -> f64 {
        2.0 * self.std * self.std / self.tau_s
    }
}

/// Filter 2 tuning. Every field has the thesis default or the departure the crate README
/// gives the measurements for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AirDataTuning {
    /// Noise of the measured surface positions, per sample \[rad\] (5.2): sigma_e, a, r = 0.8 deg.
    pub surface_noise_std_rad: f64,
    /// Noise of the measured rpm, per sample \[rev/min\] (5.2): 400 rpm.
    pub rpm_noise_std: f64,
    /// Noise of a measured thrust, per sample \[N\] (used when the model's input is thrust).
    pub thrust_noise_std_n: f64,
    /// Pseudo-wind, north and east \[m/s\] (5.2): 0.05 m/s, 50 s.
    pub wind_ne: GaussMarkov,
    /// Pseudo-wind, down \[m/s\] (5.2): 0.02 m/s, 100 s.
    pub wind_d: GaussMarkov,
    /// Horizontal gust about the pseudo-wind, north and east \[m/s\] (not in the thesis; `std`
    /// 0, the calm-air default, leaves it out; see `airdata_filter`'s module docs).
    pub wind_gust_ne: GaussMarkov,
    /// Correlated attitude error of Filter 1 \[rad\] ((5.2): 0.01 deg, 100 s; default 0.005 deg).
    pub attitude_correlated: GaussMarkov,
    /// Aerodynamic force bias X_b, Y_b, Z_b \[m/s^2\] ((5.2): 0.05 m/s^2, 50 s; default 0.5,
    /// 10 s, see the crate README).
    pub aero_force_bias: GaussMarkov,
    /// Aerodynamic side-force bias Y_b \[m/s^2\] (the thesis has one setting for all three
    /// forces; the side force's model error is the smallest, and holding it tighter lets the
    /// lateral specific force tell sideslip from a Filter 1 heading error).
    pub aero_side_force_bias: GaussMarkov,
    /// Aerodynamic moment bias L_b, M_b \[rad/s^2\] (M_b unless `aero_pitch_moment_bias` is
    /// set; (5.2): 0.05 deg/s^2, 50 s; default 0.2 rad/s^2, 10 s).
    pub aero_moment_bias: GaussMarkov,
    /// Aerodynamic yaw-moment bias N_b \[rad/s^2\] (the thesis has one setting for all three
    /// moments; default as `aero_moment_bias`). The yaw balance `N_v v + N_r r + N_dr dr`
    /// is what holds the sideslip in straight flight: a loose `N_b` lets beta wander with it
    /// (a yaw-moment error `dN` is a sideslip error `dN / (N_v V)`).
    pub aero_yaw_moment_bias: GaussMarkov,
    /// Aerodynamic pitch-moment bias M_b \[rad/s^2\], where it differs from
    /// `aero_moment_bias` (`null`, the default: as the roll moment). The pitch balance
    /// `M_u u + M_w w + M_q q + M_de de` is what tells an angle-of-attack error from an
    /// airspeed error in the lift balance (`Z_w / Z_u` = 6.7 for the Ultra Stick: a 0.1 m/s
    /// error in `w` trades for 0.67 m/s in `u`), so in gusts it is held tighter than roll.
    pub aero_pitch_moment_bias: Option<GaussMarkov>,
    /// Prior 1-sigma of the pitch-moment bias's constant mean \[rad/s^2\]: the thesis's
    /// `b_Aero = b_mean + b_GM` (3.46) for `M_b`, a 24th state, held (no driving noise), beside
    /// the Gauss-Markov `M_b`. 0, the default, leaves it out (in calm air the held `M_b`
    /// follows a constant already). It holds a constant pitch offset that a reverting `M_b`
    /// cannot: an elevator reading whose zero is off from the identification flight's by
    /// 0.2 deg is 0.12 rad/s^2 on the Ultra Stick; a moved centre of gravity is another.
    /// The light and moderate presets set 0.1 (see [`AirDataTuning::for_turbulence`]).
    pub aero_pitch_moment_mean_std_radps2: f64,
    /// The `b_Aero` states revert to zero: true first-order Gauss-Markov processes, their
    /// estimate and covariance decaying with each setting's `tau_s` (thesis (3.46)-(3.49)
    /// read as zero-mean). `false` (the default) holds the estimate and drives the
    /// covariance with `2 std^2 / tau` as a random walk, which also follows a constant model
    /// offset; see `airdata_filter`'s module docs for the trade.
    pub aero_bias_reverts: bool,
    /// Share of Filter 1's attitude covariance taken as a time-correlated error (the
    /// `b_att` states, correlation time `attitude_correlated.tau_s`) rather than white noise
    /// (see `AirDataFilter::update_nav`); 0 takes it all as white, as the thesis does.
    pub filter1_attitude_correlated_share: f64,
    /// Scale on the model's parameter standard errors (its `a_std`, `b_std`) whose effect at
    /// the current perturbation from the trim drives the `b_Aero` states (see
    /// `AirDataFilter::predict`); 0 leaves them out.
    pub model_parameter_error_scale: f64,
    /// Correlation time of that parameter-driven model error \[s\]: how long the error a
    /// manoeuvre makes lasts before the `b_Aero` states must be free to follow a new one.
    pub model_parameter_error_tau_s: f64,
    /// Scale on the further model error taken beyond the model's identified airspeed
    /// envelope, where its derivatives have changed with the dynamic pressure (see
    /// `ModelErrorVariance::parameter`): 1 (the default) takes the whole change of
    /// the dynamic pressure, 0 leaves it out. Acts through the parameter-error noise, so only
    /// with `model_parameter_error_scale` > 0. The same scale applies to the error taken
    /// beyond the identification maneuvers' excursions (see
    /// `ModelErrorVariance::beyond_excursions`): at 1 each term's contribution past its
    /// excursion is the 1-sigma of a Gauss-Markov driving noise of correlation time
    /// `model_parameter_error_tau_s` on the aero-bias states, whatever
    /// `model_parameter_error_scale` is and in every mode alike (where the biases are
    /// random walks, the calm preset, their variance grows with it while it lasts).
    pub model_extrapolation_error_scale: f64,
    /// Initial 1-sigma of the body velocity u, v, w \[m/s\] (4.29): 5, 2, 2.
    pub init_velocity_std_mps: [f64; 3],
    /// Initial 1-sigma of the body rates \[rad/s\] (4.29: the gyro noise), 0.1 deg/s.
    pub init_rate_std_radps: f64,
    /// Initial 1-sigma of the pseudo-wind N, E, D \[m/s\] (4.29): 5, 5, 3.
    pub init_wind_std_mps: [f64; 3],
    /// Initial 1-sigma of the correlated attitude error \[rad\] (4.29): 0.1 deg.
    pub init_attitude_correlated_std_rad: f64,
    /// Initial 1-sigma of the force biases \[m/s^2\] (5.1): 0.1.
    pub init_aero_force_bias_std_mps2: f64,
    /// Initial 1-sigma of the moment biases \[rad/s^2\] (5.1): 0.2 deg/s^2.
    pub init_aero_moment_bias_std_radps2: f64,
    /// Shortest time between measurement updates \[s\]: an update is made at the first Filter 1
    /// GPS update at least this long after the previous one (the thesis updates at 2.5 Hz).
    pub update_period_s: f64,
    /// Innovation gate: chi-square of the 6-dof innovation above which an update is rejected
    /// (99.99% point of chi-square with 6 dof).
    pub gate_chi2: f64,
    /// Innovation gate of the specific-force update (99.99% point of chi-square, 3 dof).
    pub gate_chi2_force: f64,
    /// Velocity-and-attitude updates rejected in a row after which the covariance is scaled
    /// up to fit the innovation and the update applied (see `AirDataFilter::update_nav`).
    pub recover_after_rejections: u32,
    /// Also update, with each velocity-and-attitude update, on Filter 1's bias-corrected
    /// specific force against the model's force rows (an extension of (4.14); see
    /// `AirDataFilter::update_specific_force`).
    pub specific_force_measurement: bool,
    /// 1-sigma of the model's force prediction error in the specific-force update \[m/s^2\]
    /// (what `b_Aero` does not follow: the linear model's error from sample to sample).
    pub specific_force_model_std_mps2: [f64; 3],
    /// Let a change of the air mass move the air-relative velocity the opposite way, so that
    /// it leaves the ground velocity continuous: the wind's and gust's driving noise, and the
    /// vertical wind's and gust's reversion to their means (see `AirDataFilter::predict`).
    pub gust_coupling: bool,
    /// Filter 2 starts once the aircraft is airborne: ground speed above this fraction of the
    /// model's lowest trim airspeed (thesis Sec. 4.3 uses 1.2 x stall speed; a trim speed is at
    /// least 1.3 x stall, so 0.9 x trim is at or above 1.2 x stall), or a climb rate above
    /// `start_climb_rate_mps`.
    pub start_speed_fraction_of_trim: f64,
    /// Climb rate that also counts as airborne \[m/s\] (thesis Sec. 4.3).
    pub start_climb_rate_mps: f64,
}

impl Default for AirDataTuning {
    fn default() -> Self {
        Self {
            surface_noise_std_rad: 0.8f64.to_radians(),
            rpm_noise_std: 400.0,
            thrust_noise_std_n: 2.0,
            wind_ne: GaussMarkov {
                std: 0.05,
                tau_s: 50.0,
            },
            wind_d: GaussMarkov {
                std: 0.02,
                tau_s: 100.0,
            },
            wind_gust_ne: GaussMarkov {
                std: 0.0,
                tau_s: 5.0,
            },
            attitude_correlated: GaussMarkov {
                std: 0.005f64.to_radians(),
                tau_s: 20.0,
            },
            aero_force_bias: GaussMarkov {
                std: 0.5,
                tau_s: 10.0,
            },
            aero_side_force_bias: GaussMarkov {
                std: 0.5,
                tau_s: 10.0,
            },
            aero_moment_bias: GaussMarkov {
                std: 0.2,
                tau_s: 10.0,
            },
            aero_yaw_moment_bias: GaussMarkov {
                std: 0.2,
                tau_s: 10.0,
            },
            aero_pitch_moment_bias: None,
            aero_pitch_moment_mean_std_radps2: 0.0,
            aero_bias_reverts: false,
            filter1_attitude_correlated_share: 0.9,
            model_parameter_error_scale: 3.0,
            model_parameter_error_tau_s: 2.0,
            model_extrapolation_error_scale: 1.0,
            init_velocity_std_mps: [5.0, 2.0, 2.0],
            init_rate_std_radps: 0.1f64.to_radians(),
            init_wind_std_mps: [5.0, 5.0, 3.0],
            init_attitude_correlated_std_rad: 0.1f64.to_radians(),
            init_aero_force_bias_std_mps2: 0.1,
            init_aero_moment_bias_std_radps2: 0.2f64.to_radians(),
            update_period_s: 0.4,
            gate_chi2: 27.86,
            gate_chi2_force: 21.11,
            recover_after_rejections: 5,
            specific_force_measurement: true,
            specific_force_model_std_mps2: [0.3, 0.3, 0.3],
            gust_coupling: true,
            start_speed_fraction_of_trim: 0.9,
            start_climb_rate_mps: 1.0,
        }
    }
}

/// How rough the air was, as the pilot reports it (MIL-F-8785C levels). It sets how fast the
/// pseudo-wind may change: in turbulence the wind is not a slowly wandering constant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Turbulence {
    /// Calm air: the thesis's slowly wandering wind (5.2).
    #[default]
    None,
    /// Light turbulence (W20 = 15 kt).
    Light,
    /// Moderate turbulence (W20 = 30 kt): the light settings with twice the gust intensity.
    Moderate,
}

impl Turbulence {
    /// Parses `none`, `light` or `moderate`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "none" => Some(Self::None),
            "light" => Some(Self::Light),
            "moderate" => Some(Self::Moderate),
            _ => None,
        }
    }
}

impl AirDataTuning {
    /// The defaults with the wind and model-error settings for `turbulence`.
    ///
    /// Light: gusts of about 1 m/s changing within seconds (the Dryden intensities at a few
    /// hundred metres are 0.5-1 m/s with scale lengths that the aircraft crosses in 10-20 s):
    /// a slowly wandering mean wind (`wind_ne`, 0.1 m/s over 50 s) plus a gust that reverts to
    /// it (`wind_gust_ne`, 1 m/s over 5 s); aero biases that revert (`aero_bias_reverts`), X
    /// and Z 0.2 m/s^2 over 2 s and the pitch moment 0.06 rad/s^2 over 2 s (the linear model's
    /// force and pitch error against the truth states of calm flights, in its 1 s mean), with
    /// a held pitch-moment mean of prior 0.1 rad/s^2 (thesis (3.46): two independent 0.1 deg
    /// elevator-sensor biases through the Ultra Stick's `M_de`); the thesis's yaw-moment bias
    /// (5.2), so that the yaw balance holds the sideslip in gusts; the parameter-error noise at
    /// scale 1.5; no specific-force update and no correlated share of Filter 1's attitude (the
    /// gusts move the force faster than the states follow). Moderate: the light settings with
    /// twice the gust and vertical-wind intensity. The measurements behind each setting are in
    /// the crate README ("How the turbulence presets were set").
    pub fn for_turbulence(turbulence: Turbulence) -> Self {
        let light = Self {
            wind_ne: GaussMarkov {
                std: 0.1,
                tau_s: 50.0,
            },
            wind_gust_ne: GaussMarkov {
                std: 1.0,
                tau_s: 5.0,
            },
            wind_d: GaussMarkov {
                std: 1.1,
                tau_s: 22.6,
            },
            aero_force_bias: GaussMarkov {
                std: 0.2,
                tau_s: 2.0,
            },
            aero_moment_bias: GaussMarkov {
                std: 0.19,
                tau_s: 33.0,
            },
            aero_pitch_moment_bias: Some(GaussMarkov {
                std: 0.06,
                tau_s: 2.0,
            }),
            aero_pitch_moment_mean_std_radps2: 0.1,
            aero_bias_reverts: true,
            aero_yaw_moment_bias: GaussMarkov {
                std: 0.05f64.to_radians(),
                tau_s: 50.0,
            },
            attitude_correlated: GaussMarkov {
                std: 0.02f64.to_radians(),
                tau_s: 100.0,
            },
            specific_force_measurement: false,
            model_parameter_error_scale: 1.5,
            filter1_attitude_correlated_share: 0.0,
            ..Self::default()
        };
        match turbulence {
            Turbulence::None => Self::default(),
            Turbulence::Light => light,
            Turbulence::Moderate => Self {
                wind_gust_ne: GaussMarkov {
                    std: 2.0 * light.wind_gust_ne.std,
                    ..light.wind_gust_ne
                },
                wind_d: GaussMarkov {
                    std: 2.0 * light.wind_d.std,
                    ..light.wind_d
                },
                ..light
            },
        }
    }

    /// Parses a tuning file's text over `base` (any subset of the fields; the rest keep the
    /// values of `base`).
    ///
    /// # Errors
    /// Not JSON, an unknown key, or a value that is not a positive finite number.
    pub fn from_json_str_over(text: &str, base: &Self) -> Result<Self, String> {
        let mut value = serde_json::to_value(base).map_err(|e| e.to_string())?;
        let patch: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let serde_json::Value::Object(patch) = patch else {
            return Err("a tuning file is a JSON object".to_owned());
        };
        for (key, v) in patch {
            value[&key] = v;
        }
        let t: Self = serde_json::from_value(value).map_err(|e| e.to_string())?;
        t.check()?;
        Ok(t)
    }

    /// Parses a tuning file's text (any subset of the fields; the rest keep their defaults).
    ///
    /// # Errors
    /// Not JSON, an unknown key, or a value that is not a positive finite number.
    pub fn from_json_str(text: &str) -> Result<Self, String> {
        Self::from_json_str_over(text, &Self::default())
    }

    /// The settings of the six aero-bias states, in the state order `[X_b Y_b Z_b L_b M_b
    /// N_b]`: forces X, Z `aero_force_bias`, Y `aero_side_force_bias`, L `aero_moment_bias`,
    /// M [`AirDataTuning::pitch_moment_bias`], N `aero_yaw_moment_bias`.
    pub fn aero_bias_settings(&self) -> [GaussMarkov; 6] {
        [
            self.aero_force_bias,
            self.aero_side_force_bias,
            self.aero_force_bias,
            self.aero_moment_bias,
            self.pitch_moment_bias(),
            self.aero_yaw_moment_bias,
        ]
    }

    /// Spectral densities of the driving noise of the six aero-bias states
    /// `[X_b Y_b Z_b L_b M_b N_b]` \[m^2/s^5, rad^2/s^5\].
    pub fn aero_bias_psd(&self) -> [f64; 6] {
        self.aero_bias_settings().map(|g| g.psd())
    }

    /// The pitch-moment bias setting: `aero_pitch_moment_bias`, or `aero_moment_bias`.
    pub fn pitch_moment_bias(&self) -> GaussMarkov {
        self.aero_pitch_moment_bias.unwrap_or(self.aero_moment_bias)
    }

    /// Factor by which each `b_Aero` state's estimate and variance decay over `dt_s`, in
    /// the state order `[X, Y, Z, L, M, N]`: `exp(-dt / tau)` with `aero_bias_reverts`,
    /// else 1 (held).
    pub fn aero_bias_decay(&self, dt_s: f64) -> [f64; 6] {
        if !self.aero_bias_reverts {
            return [1.0; 6];
        }
        self.aero_bias_settings().map(|g| (-dt_s / g.tau_s).exp())
    }

    /// Checks every value is finite and positive (the gate and periods too; the settings
    /// that 0 turns off may be 0).
    ///
    /// # Errors
    /// The name of the first bad field.
    pub fn check(&self) -> Result<(), String> {
        let gm = [
            ("wind_ne", self.wind_ne),
            ("wind_d", self.wind_d),
            ("attitude_correlated", self.attitude_correlated),
            ("aero_force_bias", self.aero_force_bias),
            ("aero_side_force_bias", self.aero_side_force_bias),
            ("aero_moment_bias", self.aero_moment_bias),
            ("aero_yaw_moment_bias", self.aero_yaw_moment_bias),
        ];
        let pitch = self
            .aero_pitch_moment_bias
            .map(|g| ("aero_pitch_moment_bias", g));
        let mut values: Vec<(String, f64)> = vec![
            ("surface_noise_std_rad".into(), self.surface_noise_std_rad),
            ("rpm_noise_std".into(), self.rpm_noise_std),
            ("thrust_noise_std_n".into(), self.thrust_noise_std_n),
            ("init_rate_std_radps".into(), self.init_rate_std_radps),
            (
                "init_attitude_correlated_std_rad".into(),
                self.init_attitude_correlated_std_rad,
            ),
            (
                "init_aero_force_bias_std_mps2".into(),
                self.init_aero_force_bias_std_mps2,
            ),
            (
                "init_aero_moment_bias_std_radps2".into(),
                self.init_aero_moment_bias_std_radps2,
            ),
            ("update_period_s".into(), self.update_period_s),
            ("gate_chi2".into(), self.gate_chi2),
            ("gate_chi2_force".into(), self.gate_chi2_force),
            (
                "recover_after_rejections".into(),
                f64::from(self.recover_after_rejections),
            ),
            (
                "start_speed_fraction_of_trim".into(),
                self.start_speed_fraction_of_trim,
            ),
            ("start_climb_rate_mps".into(), self.start_climb_rate_mps),
        ];
        let share = self.filter1_attitude_correlated_share;
        if !(0.0..1.0).contains(&share) {
            return Err(format!(
                "filter1_attitude_correlated_share = {share}: expected 0 <= share < 1"
            ));
        }
        // Settings that may be 0 (turned off), never negative.
        let may_be_zero = [
            (
                "model_parameter_error_scale",
                self.model_parameter_error_scale,
            ),
            (
                "model_extrapolation_error_scale",
                self.model_extrapolation_error_scale,
            ),
            ("wind_gust_ne.std", self.wind_gust_ne.std),
            (
                "aero_pitch_moment_mean_std_radps2",
                self.aero_pitch_moment_mean_std_radps2,
            ),
        ];
        if let Some((name, v)) = may_be_zero
            .iter()
            .find(|(_, v)| !(v.is_finite() && *v >= 0.0))
        {
            return Err(format!("`{name}` is {v}; it must be 0 or more"));
        }
        values.push((
            "model_parameter_error_tau_s".into(),
            self.model_parameter_error_tau_s,
        ));
        values.push(("wind_gust_ne.tau_s".into(), self.wind_gust_ne.tau_s));
        for (name, g) in gm.into_iter().chain(pitch) {
            values.push((format!("{name}.std"), g.std));
            values.push((format!("{name}.tau_s"), g.tau_s));
        }
        for (k, v) in self.init_velocity_std_mps.iter().enumerate() {
            values.push((format!("init_velocity_std_mps[{k}]"), *v));
        }
        for (k, v) in self.specific_force_model_std_mps2.iter().enumerate() {
            values.push((format!("specific_force_model_std_mps2[{k}]"), *v));
        }
        for (k, v) in self.init_wind_std_mps.iter().enumerate() {
            values.push((format!("init_wind_std_mps[{k}]"), *v));
        }
        match values.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            Some((name, v)) => Err(format!("`{name}` is {v}; it must be a positive number")),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_file_keeps_the_other_defaults_and_typos_are_refused() {
        let t = AirDataTuning::from_json_str(r#"{"gate_chi2": 40.0}"#).unwrap();
        assert_eq!(
            t,
            AirDataTuning {
                gate_chi2: 40.0,
                ..AirDataTuning::default()
            }
        );
        let e = AirDataTuning::from_json_str(r#"{"gate_chi": 40.0}"#).unwrap_err();
        assert!(e.contains("gate_chi"), "{e}");
        let e =
            AirDataTuning::from_json_str(r#"{"wind_ne": {"std": -1, "tau_s": 5}}"#).unwrap_err();
        assert!(e.contains("wind_ne.std"), "{e}");
        // Settings that 0 turns off take 0, never less.
        assert!(AirDataTuning::from_json_str(r#"{"model_parameter_error_scale": 0}"#).is_ok());
        for (text, key) in [
            (
                r#"{"model_parameter_error_scale": -1}"#,
                "model_parameter_error_scale",
            ),
            (
                r#"{"wind_gust_ne": {"std": -0.5, "tau_s": 5}}"#,
                "wind_gust_ne.std",
            ),
            (
                r#"{"wind_gust_ne": {"std": 1, "tau_s": 0}}"#,
                "wind_gust_ne.tau_s",
            ),
            (
                r#"{"aero_yaw_moment_bias": {"std": -1, "tau_s": 50}}"#,
                "aero_yaw_moment_bias.std",
            ),
            (
                r#"{"aero_pitch_moment_bias": {"std": 0.1, "tau_s": -2}}"#,
                "aero_pitch_moment_bias.tau_s",
            ),
            (
                r#"{"aero_pitch_moment_mean_std_radps2": -0.1}"#,
                "aero_pitch_moment_mean_std_radps2",
            ),
        ] {
            let e = AirDataTuning::from_json_str(text).unwrap_err();
            assert!(e.contains(key), "{e}");
        }
    }

    /// Each aero-bias state is driven by its own setting: forces X, Z by `aero_force_bias`,
    /// Y by `aero_side_force_bias`, moments L, M by `aero_moment_bias` (M by
    /// `aero_pitch_moment_bias` where set), N by `aero_yaw_moment_bias`.
    #[test]
    fn each_aero_bias_state_takes_its_own_setting() {
        let gm = |std: f64| GaussMarkov { std, tau_s: 2.0 };
        let t = AirDataTuning {
            aero_force_bias: gm(1.0),
            aero_side_force_bias: gm(2.0),
            aero_moment_bias: gm(3.0),
            aero_yaw_moment_bias: gm(4.0),
            ..AirDataTuning::default()
        };
        // psd = 2 std^2 / tau = std^2 here.
        let psd = t.aero_bias_psd();
        for (got, want) in psd.iter().zip([1.0, 4.0, 1.0, 9.0, 9.0, 16.0]) {
            assert!((got - want).abs() < 1e-12, "{psd:?}");
        }
        // The light-turbulence preset holds the yaw moment at the thesis's (5.2) value.
        let yaw = AirDataTuning::for_turbulence(Turbulence::Light).aero_yaw_moment_bias;
        assert!((yaw.std - 0.05f64.to_radians()).abs() < 1e-15, "{yaw:?}");
        assert!((yaw.tau_s - 50.0).abs() < 1e-12, "{yaw:?}");
        // A pitch setting of its own replaces the roll's for M only; the biases are held
        // (decay 1) unless they revert, and then each decays with its own tau.
        let t = AirDataTuning {
            aero_pitch_moment_bias: Some(GaussMarkov {
                std: 5.0,
                tau_s: 4.0,
            }),
            ..t
        };
        let psd = t.aero_bias_psd();
        for (got, want) in psd.iter().zip([1.0, 4.0, 1.0, 9.0, 12.5, 16.0]) {
            assert!((got - want).abs() < 1e-12, "{psd:?}");
        }
        // Held: the decay is exactly 1 (not computed from a tau).
        assert!(
            t.aero_bias_decay(0.1)
                .iter()
                .all(|d| d.to_bits() == 1f64.to_bits())
        );
        let t = AirDataTuning {
            aero_bias_reverts: true,
            ..t
        };
        let decay = t.aero_bias_decay(0.1);
        for (got, tau) in decay.iter().zip([2.0f64, 2.0, 2.0, 2.0, 4.0, 2.0]) {
            assert!((got - (-0.1 / tau).exp()).abs() < 1e-15, "{decay:?}");
        }
    }

    #[test]
    fn gauss_markov_driving_noise_keeps_the_steady_state_variance() {
        // d(P)/dt = -2 P / tau + q = 0 at P = sigma^2.
        let g = GaussMarkov {
            std: 0.3,
            tau_s: 20.0,
        };
        assert!((-2.0 * g.std * g.std / g.tau_s + g.psd()).abs() < 1e-15);
    }
}
