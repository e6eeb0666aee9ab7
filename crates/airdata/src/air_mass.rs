//! How rough the air is, found from the data while the estimator runs: a switching
//! multiple-model estimator (Magill 1965; Bar-Shalom, Li & Kirubarajan, *Estimation with
//! Applications to Tracking and Navigation*, 2001, Ch. 11) over Filter 2 tuned for calm,
//! light and moderate air (the [`Turbulence`] presets).
//!
//! Every mode's filter runs on the same data. At each update each predicts Filter 1's
//! velocity, attitude and specific force; the likelihood of what Filter 1 then reports,
//! `N(nu; 0, S)`, weighs the modes (Bayes), and a Markov chain with a mean time the air holds
//! one condition lets the air change between updates (it keeps an unlikely mode's
//! probability from vanishing). The air data and their 1-sigma are the modes' mixture: the
//! probability-weighted mean, and a covariance that adds the modes' spread to their own.
//!
//! The roughest mode's intensities are not fixed: its vertical-wind and gust 1-sigma follow
//! its own vertical and horizontal velocity innovations, the gust's never below the vertical
//! wind's, from its preset's up to [`ROUGHEST_INTENSITY_MAX`] times them
//! ([`AirMassModes::update`]), so that air rougher than the preset is reached; in air no
//! rougher they stay at the preset. Nor is the air's turning of the aircraft: the roughest
//! mode also estimates, axis by body axis from its attitude innovations, a white
//! angular-acceleration noise on its rates (the rotational gusts, which no preset carries),
//! from none.
//!
//! Why modes, not one adapted process noise: the three conditions differ in structure, not
//! only in intensity (a gust state, reverting model biases), which no scale on one Q reaches.
//! Covariance matching (Mehra 1972) needs tens of seconds of 2.5 Hz updates for one estimate
//! of the 6x6 innovation covariance and maps it onto the 24 states' Q only under a chosen
//! structure; the variational-Bayes filter of Sarkka & Nummenmaa (2009) adapts R, not Q.
//!
//! Three choices were measured (the crate README has the figures):
//! - The modes' states are not mixed as an IMM (Blom & Bar-Shalom 1988) mixes them. The
//!   modes disagree most in what the velocity measurements see slowly (how the ground
//!   velocity splits into air-relative velocity and wind), and mixing carried the calm
//!   mode's error there into the turbulent modes whenever the calm one was likely for a
//!   while. A mode whose covariance breaks down restarts from the most likely healthy one.
//! - The hand-down goes the other way: while a rougher mode leads, every calmer one is
//!   restarted from it after each update. A calm mode that has run through gusts has
//!   taken them for wind and model bias (degrees of alpha off), yet it wins the updates of a
//!   quiet stretch, where its tighter prediction fits best; restarted from the leader it
//!   starts that stretch from the best estimate there is. A rougher mode's estimate is
//!   consistent in calmer air (only less precise), so the calm mode loses nothing by it;
//!   in calm air the calm mode leads and nothing is handed down.
//! - Every mode takes its preset's measurements (the calm one also the specific force), and
//!   the modes are weighed by the likelihood of the velocity and attitude alone: a mode that
//!   updates on the specific force predicts the next one well over 0.4 s whatever the air,
//!   and would be judged likely in gusts it did not describe.

use crate::Innovation;
use crate::airdata_filter::{AirDataEstimate, AirDataFilter, AirState, NavMeasurement};
use crate::dynamics::{Inputs, ModelDynamics};
use crate::tuning::{AirDataTuning, GaussMarkov, Turbulence};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// The modes of the air, in the order every per-mode array here takes.
pub const AIR_MASS_MODES: [Turbulence; 3] =
    [Turbulence::None, Turbulence::Light, Turbulence::Moderate];

/// Number of modes.
pub const N_MODES: usize = AIR_MASS_MODES.len();

/// The modes' names, as the output gives them ([`AIR_MASS_MODES`] order).
pub const AIR_MASS_MODE_NAMES: [&str; N_MODES] = ["calm", "light", "moderate"];

/// Mean time the air holds one condition, the default \[s\]: turbulence changes with height,
/// terrain and cloud over minutes, not within the seconds of a gust. It sets the floor under
/// an unlikely mode's probability (half the update period over this time, for either of two
/// others: 0.3% at 2.5 Hz),
/// and so how fast the estimate can turn when the air does: from that floor, a few updates
/// whose innovations one mode explains and another does not.
pub const MEAN_SOJOURN_S: f64 = 60.0;

/// The most the roughest mode's air-mass intensity may grow over its preset's (the roughest
/// of the default modes is the moderate one): twice its gusts, MIL-F-8785C's severe
/// turbulence at altitude over its moderate (at low altitude severe is 1.5 times moderate).
pub const ROUGHEST_INTENSITY_MAX: f64 = 2.0;

/// Time constant of the estimate of that intensity \[s\]: as long as the consistency test's
/// default window (`ConsistencyConfig::window_s`), tens of updates.
pub const INTENSITY_TIME_CONSTANT_S: f64 = 10.0;

/// Cap on one update's NIS over its dimension in that estimate: a rejected update's NIS of
/// hundreds is one piece of evidence, not a hundred.
const INTENSITY_NIS_RATIO_CAP: f64 = 5.0;

/// Ceiling on the roughest mode's rotational disturbance over its unit (`mu` in
/// [`AirMassModes::update`]), the default: a bound for the arithmetic only (the innovations
/// hold it far below: an angular-acceleration noise of 10^4 times a moment bias's is the
/// rates known from the attitude updates alone).
pub const RATE_DISTURBANCE_MAX_OVER_UNIT: f64 = 1.0e4;

/// The multiple-model estimator's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct AirMassConfig {
    /// Filter 2's tuning in each mode ([`AIR_MASS_MODES`] order).
    pub tunings: [AirDataTuning; N_MODES],
    /// Each mode's probability when Filter 2 starts (normalised; each above 0).
    pub prior: [f64; N_MODES],
    /// Mean time the air holds one condition \[s\] ([`MEAN_SOJOURN_S`]).
    pub mean_sojourn_s: f64,
    /// The most the roughest mode's air-mass intensity may grow over its preset's
    /// ([`ROUGHEST_INTENSITY_MAX`]; 1 holds it at the preset).
    pub roughest_intensity_max: f64,
    /// The most the roughest mode's rotational disturbance may grow, over its unit
    /// ([`RATE_DISTURBANCE_MAX_OVER_UNIT`]; 1 holds it at none).
    pub rate_disturbance_max_over_unit: f64,
}

impl Default for AirMassConfig {
    /// The presets of [`AirDataTuning::for_turbulence`], equally likely at the start.
    fn default() -> Self {
        Self {
            tunings: AIR_MASS_MODES.map(AirDataTuning::for_turbulence),
            prior: [1.0 / N_MODES as f64; N_MODES],
            mean_sojourn_s: MEAN_SOJOURN_S,
            roughest_intensity_max: ROUGHEST_INTENSITY_MAX,
            rate_disturbance_max_over_unit: RATE_DISTURBANCE_MAX_OVER_UNIT,
        }
    }
}

impl AirMassConfig {
    /// Checks each mode's tuning, the prior and the sojourn time.
    ///
    /// # Errors
    /// What is wrong, naming the mode.
    pub fn check(&self) -> Result<(), String> {
        for (t, name) in self.tunings.iter().zip(AIR_MASS_MODE_NAMES) {
            t.check().map_err(|e| format!("the {name} mode: {e}"))?;
        }
        if !self.prior.iter().all(|p| p.is_finite() && *p > 0.0) {
            return Err(format!(
                "air-mass prior {:?}: each mode's probability must be above 0",
                self.prior
            ));
        }
        if !(self.roughest_intensity_max.is_finite() && self.roughest_intensity_max >= 1.0) {
            return Err(format!(
                "roughest_intensity_max = {}: expected 1 or more",
                self.roughest_intensity_max
            ));
        }
        if !(self.rate_disturbance_max_over_unit.is_finite()
            && self.rate_disturbance_max_over_unit >= 1.0)
        {
            return Err(format!(
                "rate_disturbance_max_over_unit = {}: expected 1 or more",
                self.rate_disturbance_max_over_unit
            ));
        }
        if !(self.mean_sojourn_s.is_finite() && self.mean_sojourn_s > 0.0) {
            return Err(format!(
                "mean_sojourn_s = {}: expected a positive time",
                self.mean_sojourn_s
            ));
        }
        Ok(())
    }
}

/// How Filter 2 takes the air. (One is made per run, so the variants' sizes do not matter.)
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum AirMass {
    /// One filter with this tuning: the user says how rough the air is (`--turbulence`, or
    /// a tuning file).
    Fixed(AirDataTuning),
    /// The air found from the data ([`AirMassModes`]).
    Estimated(AirMassConfig),
}

impl Default for AirMass {
    /// The air found from the data, over the three presets (as `--turbulence auto`): when
    /// the estimator is needed nobody can say how rough the air is.
    fn default() -> Self {
        Self::Estimated(AirMassConfig::default())
    }
}

impl AirMass {
    /// The tuning of what the run shares whatever the air (the update period, the start
    /// conditions): the fixed one, or the calm mode's (the presets share them).
    pub fn run_tuning(&self) -> &AirDataTuning {
        match self {
            Self::Fixed(t) => t,
            Self::Estimated(c) => &c.tunings[0],
        }
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// The first bad one.
    pub fn check(&self) -> Result<(), String> {
        match self {
            Self::Fixed(t) => t.check(),
            Self::Estimated(c) => c.check(),
        }
    }
}

/// What the roughest mode has concluded about the air beyond its preset (see
/// [`AirMassModes::update`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RoughestMode {
    /// Its horizontal gust's intensity over its preset's (1 to `roughest_intensity_max`).
    pub intensity: f64,
    /// Its vertical wind's intensity over its preset's.
    pub vertical_intensity: f64,
    /// Its rotational disturbance, white angular-acceleration noise on its roll, pitch and
    /// yaw rate rows \[rad^2/s^3\] (0 where its attitude innovations show none).
    pub rate_disturbance_psd: [f64; 3],
    /// The disturbance's unit, its preset's roll-moment bias's driving noise \[rad^2/s^3\]:
    /// a disturbance as large is as much again as the preset carries.
    pub rate_disturbance_unit_psd: f64,
}

/// What one update of the modes did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModesUpdate {
    /// The velocity-and-attitude update of the mixture: the NIS of the modes' mixed
    /// prediction (the consistency test of the estimator as a whole); accepted and inflated
    /// as the mode that leads after the update had it.
    pub nav: Innovation,
    /// The leading mode's specific-force update, where its tuning makes one.
    pub force: Option<Innovation>,
}

/// Filter 2 as a bank of modes (one mode, where the air is fixed: a plain [`AirDataFilter`],
/// with nothing weighed).
#[derive(Clone, Debug)]
pub struct AirMassModes {
    filters: Vec<AirDataFilter>,
    /// Each mode's probability now (after the last update, the chain's prediction).
    probability: [f64; N_MODES],
    mean_sojourn_s: f64,
    /// Time of the last update \[s\].
    last_update_s: f64,
    /// The roughest mode's gust and vertical-wind settings as its preset gives them, and
    /// the intensity the innovations have found over them (1 to [`ROUGHEST_INTENSITY_MAX`]).
    roughest_preset: (GaussMarkov, GaussMarkov),
    roughest_intensity: f64,
    roughest_vertical_intensity: f64,
    roughest_intensity_max: f64,
    /// The unit of the roughest mode's rotational disturbance: its preset's roll-moment
    /// bias's driving noise \[rad^2/s^3\].
    rate_disturbance_unit_psd: f64,
    /// Per body axis `[p, q, r]`, `ln(mu)` of that disturbance, `psd = unit (mu - 1)`: 0
    /// (none) until the attitude innovations about that axis run above their covariance.
    rate_disturbance_log: [f64; 3],
    /// The most `mu` may reach.
    rate_disturbance_max_over_unit: f64,
}

impl AirMassModes {
    /// Starts Filter 2 (4.28), (4.29) in each mode of `air` at time `time_s`.
    pub fn new(
        air: &AirMass,
        model: &ModelDynamics,
        nav: &NavMeasurement,
        omega_body_radps: &Vector3<f64>,
        time_s: f64,
    ) -> Self {
        let start = |t: &AirDataTuning| AirDataFilter::new(t.clone(), model, nav, omega_body_radps);
        let (filters, probability, mean_sojourn_s, maxima) = match air {
            AirMass::Fixed(t) => {
                let mut p = [0.0; N_MODES];
                p[0] = 1.0;
                (vec![start(t)], p, f64::INFINITY, (1.0, 1.0))
            }
            AirMass::Estimated(c) => {
                let sum: f64 = c.prior.iter().sum();
                (
                    c.tunings.iter().map(start).collect(),
                    c.prior.map(|p| p / sum),
                    c.mean_sojourn_s,
                    (c.roughest_intensity_max, c.rate_disturbance_max_over_unit),
                )
            }
        };
        let (roughest_intensity_max, rate_disturbance_max_over_unit) = maxima;
        let roughest = filters[filters.len() - 1].tuning();
        let roughest_preset = (roughest.wind_gust_ne, roughest.wind_d);
        let rate_disturbance_unit_psd = roughest.aero_moment_bias.psd();
        Self {
            rate_disturbance_unit_psd,
            rate_disturbance_log: [0.0; 3],
            rate_disturbance_max_over_unit,
            filters,
            probability,
            mean_sojourn_s,
            last_update_s: time_s,
            roughest_preset,
            roughest_intensity: 1.0,
            roughest_vertical_intensity: 1.0,
            roughest_intensity_max,
        }
    }

    /// Where the air is estimated, the roughest mode's horizontal-gust intensity over its
    /// preset's (1: as the preset says; see [`AirMassModes::update`]).
    pub fn roughest_intensity(&self) -> Option<f64> {
        self.is_estimated().then_some(self.roughest_intensity)
    }

    /// Where the air is estimated, the roughest mode's vertical-wind intensity over its
    /// preset's.
    pub fn roughest_vertical_intensity(&self) -> Option<f64> {
        self.is_estimated()
            .then_some(self.roughest_vertical_intensity)
    }

    /// Where the air is estimated, what the roughest mode has concluded about the air.
    pub fn roughest(&self) -> Option<RoughestMode> {
        self.is_estimated().then(|| {
            let q = self.filters[N_MODES - 1].rate_disturbance_psd();
            RoughestMode {
                intensity: self.roughest_intensity,
                vertical_intensity: self.roughest_vertical_intensity,
                rate_disturbance_psd: [q.x, q.y, q.z],
                rate_disturbance_unit_psd: self.rate_disturbance_unit_psd,
            }
        })
    }

    /// Whether the air is estimated (several modes), not fixed.
    pub fn is_estimated(&self) -> bool {
        self.filters.len() > 1
    }

    /// Each mode's probability ([`AIR_MASS_MODES`] order), where the air is estimated.
    pub fn probabilities(&self) -> Option<[f64; N_MODES]> {
        self.is_estimated().then_some(self.probability)
    }

    /// Applies `f` to every mode's filter.
    pub fn for_each(&mut self, f: impl FnMut(&mut AirDataFilter)) {
        self.filters.iter_mut().for_each(f);
    }

    /// Covariance steps the first (calm) mode's filter took.
    pub fn covariance_steps(&self) -> u64 {
        self.filters[0].covariance_steps()
    }

    /// Time update of every mode ([`AirDataFilter::predict`]).
    pub fn predict(&mut self, model: &ModelDynamics, u: &Inputs, dt_s: f64) {
        for f in &mut self.filters {
            f.predict(model, u, dt_s);
        }
    }

    /// Measurement update of every mode on Filter 1's solution at `time_s`, then the modes'
    /// probabilities from its likelihood under each and the chain's prediction to the next.
    pub fn update(
        &mut self,
        model: &ModelDynamics,
        nav: &NavMeasurement,
        u: &Inputs,
        time_s: f64,
    ) -> ModesUpdate {
        if !self.is_estimated() {
            let (nav, force) = update_mode(&mut self.filters[0], model, nav, u);
            return ModesUpdate { nav, force };
        }
        // The velocity and attitude Filter 1 reports, as each mode predicts them before any
        // update on them: their likelihood weighs the modes, and the consistency test's NIS
        // is of them, as a fixed filter's.
        self.for_each(AirDataFilter::settle_covariance);
        let nav_only: [(SVector<f64, 6>, SMatrix<f64, 6, 6>); N_MODES] =
            std::array::from_fn(|j| self.filters[j].nav_prediction(nav));
        let log_likelihood = nav_only.map(|(nu, s)| gaussian_log_likelihood(&nu, &s));
        let mixture_nis = mixture_nis(&nav_only, &self.probability);
        let (nu_rough, s_rough) = &nav_only[N_MODES - 1];
        let velocity_ratios = velocity_nis_ratios(nu_rough, s_rough);
        let attitude_ratios =
            body_attitude_nis(nu_rough, s_rough, &self.filters[N_MODES - 1].c_body_ned());
        let filters = &mut self.filters;
        let records: [(Innovation, Option<Innovation>); N_MODES] =
            std::array::from_fn(|j| update_mode(&mut filters[j], model, nav, u));
        self.probability = posterior(&self.probability, &log_likelihood);
        let lead = argmax(&self.probability);
        self.hand_down(lead);
        let dt_s = time_s - self.last_update_s;
        self.last_update_s = time_s;
        self.predict_probabilities(dt_s);
        // (An innovation covariance that is not positive definite says nothing of the air.)
        if let (Some(horizontal), Some(vertical)) = velocity_ratios {
            self.follow_roughest_intensities(horizontal, vertical, dt_s);
        }
        self.follow_roughest_rate_disturbance(&attitude_ratios, dt_s);
        let (nav_record, force) = records[lead];
        ModesUpdate {
            nav: Innovation {
                nis: mixture_nis,
                ..nav_record
            },
            force,
        }
    }

    /// The chain's prediction over `dt_s`: the air leaves its condition at the rate
    /// `1 / mean_sojourn_s`, for either other one alike, `c_j = sum_i pi_ij mu_i`. The
    /// modes' states are not mixed (see the module docs): each filter runs on the data
    /// alone, so it is ready, whatever the others concluded, when the air turns to it.
    fn predict_probabilities(&mut self, dt_s: f64) {
        let leave = 1.0 - (-dt_s.max(0.0) / self.mean_sojourn_s).exp();
        let mu = self.probability;
        let stay = 1.0 - leave;
        let arrive = leave / (N_MODES - 1) as f64;
        self.probability = std::array::from_fn(|j| {
            (0..N_MODES)
                .map(|i| if i == j { stay } else { arrive } * mu[i])
                .sum()
        });
    }

    /// The roughest mode's intensities from its own innovations (covariance matching, Mehra
    /// 1972, one scalar for each): where the innovations run above their covariance the
    /// intensity `lambda` grows until they match, `d ln(lambda) / dt = (min(r, cap) - 1) /
    /// (2 tau)` ([`matched_log_step`]), held between 1 and `roughest_intensity_max`
    /// ([`ROUGHEST_INTENSITY_MAX`]); the mode's gust and vertical-wind 1-sigma are its
    /// preset's times theirs. The vertical wind's follows `r` of the vertical velocity
    /// innovation (`vertical`): a vertical gust shows in the climb rate within a second, through
    /// the lift. The horizontal gust's follows that of the north and east ones (`horizontal`,
    /// the NIS of that block over 2), and is never below the vertical wind's: the horizontal
    /// gust moves the aircraft only through its drag and lift, so its innovations show it far
    /// less than its size (in air rougher than the preset they stay near their covariance),
    /// and MIL-F-8785C's turbulence is isotropic above 2000 ft and stronger horizontally below
    /// (`sigma_u >= sigma_w`). In air no rougher than the preset both stay at 1 and change
    /// nothing. Any excess of the innovations is taken for the air: a model error beyond what
    /// the modes carry raises them too, and widens the roughest mode's bounds with them.
    fn follow_roughest_intensities(&mut self, horizontal: f64, vertical: f64, dt_s: f64) {
        let follow = |lambda: f64, ratio: f64| {
            (lambda.ln() + matched_log_step(ratio, dt_s))
                .exp()
                .clamp(1.0, self.roughest_intensity_max)
        };
        let vertical_intensity = follow(self.roughest_vertical_intensity, vertical);
        let intensity = follow(self.roughest_intensity, horizontal).max(vertical_intensity);
        if intensity.to_bits() == self.roughest_intensity.to_bits()
            && vertical_intensity.to_bits() == self.roughest_vertical_intensity.to_bits()
        {
            return;
        }
        self.roughest_intensity = intensity;
        self.roughest_vertical_intensity = vertical_intensity;
        let (gust, vertical_wind) = self.roughest_preset;
        self.filters[N_MODES - 1]
            .set_air_mass_std(gust.std * intensity, vertical_wind.std * vertical_intensity);
    }

    /// The roughest mode's rotational disturbance from its attitude innovations, axis by
    /// body axis, as its intensity follows its NIS: `d ln(mu_k) / dt = (min(r_k, cap) - 1)
    /// / (2 tau)` from `r_k`, the squared attitude innovation about body axis `k` over its
    /// variance, with `mu_k >= 1` and the white angular-acceleration noise on that rate row
    /// `unit (mu_k - 1)`. Turbulence turns the aircraft as well as carrying it: the gusts'
    /// gradients over the span and the tail (Dryden's `p_g`, `q_g`, `r_g`, MIL-F-8785C) are
    /// moments of the air-relative rates, which the model, driven by the inertial rates, does
    /// not see. Over a span they are fast (`4 b / (pi V)`, a fraction of a second), so they are
    /// white at the updates' rate. In air without them each `r_k` averages 1 or less and the
    /// disturbance stays 0, changing nothing.
    fn follow_roughest_rate_disturbance(&mut self, ratios: &[f64; 3], dt_s: f64) {
        let mut changed = false;
        for (log_mu, ratio) in self.rate_disturbance_log.iter_mut().zip(ratios) {
            let next = (*log_mu + matched_log_step(*ratio, dt_s))
                .clamp(0.0, self.rate_disturbance_max_over_unit.ln());
            changed |= next.to_bits() != log_mu.to_bits();
            *log_mu = next;
        }
        if changed {
            let unit = self.rate_disturbance_unit_psd;
            let psd = Vector3::from(self.rate_disturbance_log.map(|l| unit * l.exp_m1()));
            self.filters[N_MODES - 1].set_rate_disturbance(psd);
        }
    }

    /// Restarts every mode calmer than the leading one from it (see the module docs).
    fn hand_down(&mut self, lead: usize) {
        if lead == 0 {
            return;
        }
        let (calmer, rest) = self.filters.split_at_mut(lead);
        for f in calmer {
            f.restart_from(&rest[0]);
        }
    }

    /// Restarts a mode whose covariance has broken down from the most likely healthy one
    /// (its state and covariance, in the broken mode's own tuning): a mode the data have
    /// ruled out must not end the run. False where no mode is healthy.
    pub fn restart_broken_modes(&mut self) -> bool {
        if !self.is_estimated() {
            return self.filters[0].is_healthy();
        }
        let healthy: [bool; N_MODES] = std::array::from_fn(|j| self.filters[j].is_healthy());
        if healthy.iter().all(|h| *h) {
            return true;
        }
        if !healthy.contains(&true) {
            return false;
        }
        let mut donor = healthy.iter().position(|h| *h).unwrap_or(0);
        for j in (0..N_MODES).filter(|&j| healthy[j]) {
            if self.probability[j] > self.probability[donor] {
                donor = j;
            }
        }
        for j in (0..N_MODES).filter(|&j| !healthy[j]) {
            let (left, right) = self.filters.split_at_mut(j.max(donor));
            let (broken, from) = if j < donor {
                (&mut left[j], &right[0])
            } else {
                (&mut right[0], &left[donor])
            };
            broken.restart_from(from);
        }
        true
    }

    /// The air data of the modes' mixture: the probability-weighted air-relative velocity
    /// and air-mass velocity, with covariances that add the modes' spread
    /// (`sum_j mu_j (P_j + (x_j - x)(x_j - x)')`), and V, alpha, beta from them; the attitude
    /// of the most likely mode.
    pub fn estimate(&self) -> AirDataEstimate {
        if !self.is_estimated() {
            return self.filters[0].estimate();
        }
        let states: [AirState; N_MODES] = std::array::from_fn(|j| self.filters[j].air_state());
        let mu = &self.probability;
        let weighted = |get: fn(&AirState) -> Vector3<f64>| -> Vector3<f64> {
            states.iter().zip(mu).map(|(s, m)| get(s) * *m).sum()
        };
        let spread = |mean: &Vector3<f64>,
                      get: fn(&AirState) -> Vector3<f64>,
                      cov: fn(&AirState) -> Matrix3<f64>| {
            states
                .iter()
                .zip(mu)
                .map(|(s, m)| {
                    let d = get(s) - mean;
                    (cov(s) + d * d.transpose()) * *m
                })
                .sum::<Matrix3<f64>>()
        };
        let v_body_mps = weighted(|s| s.v_body_mps);
        let air_mass_ned_mps = weighted(|s| s.air_mass_ned_mps);
        let lead = states[argmax(mu)];
        AirState {
            v_body_mps,
            p_vv: spread(&v_body_mps, |s| s.v_body_mps, |s| s.p_vv),
            air_mass_ned_mps,
            air_mass_cov: spread(
                &air_mass_ned_mps,
                |s| s.air_mass_ned_mps,
                |s| s.air_mass_cov,
            ),
            omega_body_radps: weighted(|s| s.omega_body_radps),
            aero_bias: states.iter().zip(mu).map(|(s, m)| s.aero_bias * *m).sum(),
            ..lead
        }
        .estimate()
    }
}

/// One mode's measurement update as its tuning makes it: the specific force first where the
/// tuning takes it, then the velocity and attitude (the records of both).
fn update_mode(
    f: &mut AirDataFilter,
    model: &ModelDynamics,
    nav: &NavMeasurement,
    u: &Inputs,
) -> (Innovation, Option<Innovation>) {
    let force = f
        .tuning()
        .specific_force_measurement
        .then(|| f.update_specific_force(model, nav, u));
    (f.update_nav(nav), force)
}

/// `ln N(nu; 0, S)` up to the constant every mode shares, `-(nu' S^-1 nu + ln det S) / 2`;
/// minus infinity where S is not positive definite.
fn gaussian_log_likelihood<const M: usize>(nu: &SVector<f64, M>, s: &SMatrix<f64, M, M>) -> f64 {
    match s.cholesky() {
        Some(c) => {
            let log_det: f64 = c.l_dirty().diagonal().iter().map(|d| 2.0 * d.ln()).sum();
            -0.5 * (nu.dot(&c.solve(nu)) + log_det)
        }
        None => f64::NEG_INFINITY,
    }
}

/// The NIS of the modes' mixed prediction: `nu' S^-1 nu` with `nu = sum mu_j nu_j` and
/// `S = sum mu_j (S_j + (nu_j - nu)(nu_j - nu)')`.
fn mixture_nis(
    predictions: &[(SVector<f64, 6>, SMatrix<f64, 6, 6>); N_MODES],
    mu: &[f64; N_MODES],
) -> f64 {
    let nu: SVector<f64, 6> = predictions.iter().zip(mu).map(|((n, _), m)| n * *m).sum();
    let s: SMatrix<f64, 6, 6> = predictions
        .iter()
        .zip(mu)
        .map(|((n, s), m)| (s + (n - nu) * (n - nu).transpose()) * *m)
        .sum();
    s.cholesky()
        .map_or(f64::INFINITY, |c| nu.dot(&c.solve(&nu)))
}

/// Bayes: `mu_j <- mu_j L_j / sum`, in logarithms (the likelihoods of 6-dof innovations
/// under tunings a factor of ten apart differ by far more than a double spans). Where no
/// mode explains the measurement at all, the probabilities stay as they were.
fn posterior(prior: &[f64; N_MODES], log_likelihood: &[f64; N_MODES]) -> [f64; N_MODES] {
    let log_post: [f64; N_MODES] = std::array::from_fn(|j| prior[j].ln() + log_likelihood[j]);
    let top = log_post.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !top.is_finite() {
        return *prior;
    }
    let w = log_post.map(|l| (l - top).exp());
    let sum: f64 = w.iter().sum();
    w.map(|x| x / sum)
}

/// The index of the largest entry (the first of equals).
pub(crate) fn argmax(x: &[f64; N_MODES]) -> usize {
    (1..N_MODES).fold(0, |best, j| if x[j] > x[best] { j } else { best })
}

/// One step of the covariance matching the roughest mode's intensities and rotational
/// disturbance follow: the change of the logarithm of a noise scale over `dt_s` from an
/// innovation's `ratio` of its squared size to its variance (its NIS over its dimension),
/// `dt (min(ratio, cap) - 1) / (2 tau)`, [`INTENSITY_NIS_RATIO_CAP`] and
/// [`INTENSITY_TIME_CONSTANT_S`]. A ratio of 1, innovations the size the filter expects,
/// changes nothing.
fn matched_log_step(ratio: f64, dt_s: f64) -> f64 {
    dt_s.max(0.0) / (2.0 * INTENSITY_TIME_CONSTANT_S) * (ratio.min(INTENSITY_NIS_RATIO_CAP) - 1.0)
}

/// The NIS over its dimension of the horizontal (north, east) and of the vertical velocity
/// innovation of a velocity-and-attitude innovation `(nu, S)`; `None` where that block of `S`
/// is not positive definite.
fn velocity_nis_ratios(nu: &SVector<f64, 6>, s: &SMatrix<f64, 6, 6>) -> (Option<f64>, Option<f64>) {
    let nu_ne = nu.fixed_rows::<2>(0).into_owned();
    let horizontal = s
        .fixed_view::<2, 2>(0, 0)
        .into_owned()
        .cholesky()
        .map(|c| nu_ne.dot(&c.solve(&nu_ne)) / 2.0);
    let vertical = (s[(2, 2)] > 0.0).then(|| nu[2] * nu[2] / s[(2, 2)]);
    (horizontal, vertical)
}

/// Per body axis, the squared attitude innovation over its variance: the attitude block of
/// a velocity-and-attitude prediction `(nu, S)` (NED small angles) turned into body axes,
/// `nu_B = C nu_att`, `S_B = C S_att C'`. A non-positive variance gives 1 (no evidence).
fn body_attitude_nis(
    nu: &SVector<f64, 6>,
    s: &SMatrix<f64, 6, 6>,
    c_body_ned: &Matrix3<f64>,
) -> [f64; 3] {
    let nu_b = c_body_ned * nu.fixed_rows::<3>(3);
    let s_b = c_body_ned * s.fixed_view::<3, 3>(3, 3) * c_body_ned.transpose();
    std::array::from_fn(|k| {
        if s_b[(k, k)] > 0.0 {
            nu_b[k] * nu_b[k] / s_b[(k, k)]
        } else {
            1.0
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerofit_flightsim::{TrimSpec, airframes, linear_model, trim};
    use nalgebra::UnitQuaternion;

    /// The Ultra Stick's linearisation at 19 m/s, and Filter 1 reporting level flight there.
    fn level_flight() -> (ModelDynamics, NavMeasurement) {
        let af = airframes::ultrastick120();
        let m = linear_model(
            &af,
            &trim(&af, &TrimSpec::straight_and_level(19.0, 300.0)).expect("trims"),
        );
        let model = ModelDynamics::from_model(&m, "us120").expect("model").0;
        let nav = NavMeasurement {
            v_ned_mps: Vector3::new(19.0, 0.0, 0.0),
            quat_ned_body: UnitQuaternion::identity(),
            omega_body_radps: Vector3::zeros(),
            f_body_mps2: Vector3::new(0.0, 0.0, -9.81),
            cov: SMatrix::<f64, 9, 9>::identity() * 1e-4,
        };
        (model, nav)
    }

    /// A mode that breaks down (here a NaN time step) is restarted from the most likely
    /// healthy one, and the run goes on; with the air fixed, a broken filter ends it.
    #[test]
    fn a_broken_mode_restarts_from_the_most_likely_healthy_one() {
        let (model, nav) = level_flight();
        let u = Inputs::zeros();
        let air = AirMass::Estimated(AirMassConfig::default());
        let mut modes = AirMassModes::new(&air, &model, &nav, &Vector3::zeros(), 0.0);
        modes.probability = [0.2, 0.7, 0.1];
        modes.predict(&model, &u, 0.02);
        modes.filters[0].predict(&model, &u, f64::NAN);
        assert!(!modes.filters[0].is_healthy());
        assert!(modes.restart_broken_modes());
        assert!(modes.filters.iter().all(AirDataFilter::is_healthy));
        let (restarted, donor) = (modes.filters[0].estimate(), modes.filters[1].estimate());
        assert_eq!(
            restarted.airspeed_mps.to_bits(),
            donor.airspeed_mps.to_bits()
        );
        let fixed = AirMass::Fixed(AirDataTuning::default());
        let mut one = AirMassModes::new(&fixed, &model, &nav, &Vector3::zeros(), 0.0);
        one.predict(&model, &u, f64::NAN);
        assert!(!one.restart_broken_modes());
    }

    /// The roughest mode's intensities follow its velocity innovations: a ratio of 1 (the
    /// innovations the preset expects) leaves them where they are; a larger horizontal one
    /// raises the gust's alone, at the law's rate; a larger vertical one raises the vertical
    /// wind's, and the gust's with it (never below it); smaller ones bring them back, never
    /// below 1; a long stretch of large ones stops at the maximum. The other modes keep
    /// their presets.
    #[test]
    fn the_roughest_modes_intensities_follow_its_innovations() {
        let (model, nav) = level_flight();
        let air = AirMass::Estimated(AirMassConfig::default());
        let fresh = || AirMassModes::new(&air, &model, &nav, &Vector3::zeros(), 0.0);
        let preset = AirDataTuning::for_turbulence(Turbulence::Moderate);
        let mut modes = fresh();
        modes.follow_roughest_intensities(1.0, 1.0, 0.4);
        assert_eq!(modes.roughest_intensity(), Some(1.0));
        modes.follow_roughest_intensities(2.0, 1.0, 0.4);
        let expected = (0.4f64 / (2.0 * INTENSITY_TIME_CONSTANT_S)).exp();
        let lambda = modes.roughest_intensity().expect("estimated air");
        assert!(
            (lambda - expected).abs() < 1e-12,
            "{lambda} against {expected}"
        );
        assert_eq!(modes.roughest_vertical_intensity(), Some(1.0));
        let rough = modes.filters[N_MODES - 1].tuning();
        assert!((rough.wind_gust_ne.std - preset.wind_gust_ne.std * expected).abs() < 1e-12);
        assert_eq!(rough.wind_d.std.to_bits(), preset.wind_d.std.to_bits());
        assert_eq!(
            rough.wind_gust_ne.tau_s.to_bits(),
            preset.wind_gust_ne.tau_s.to_bits()
        );
        let light = AirDataTuning::for_turbulence(Turbulence::Light);
        assert_eq!(modes.filters[1].tuning().wind_gust_ne, light.wind_gust_ne);
        modes.follow_roughest_intensities(1.0, 1.0, 0.4);
        assert_eq!(modes.roughest_intensity(), Some(lambda));
        for _ in 0..10 {
            modes.follow_roughest_intensities(0.0, 0.0, 0.4);
        }
        assert_eq!(modes.roughest_intensity(), Some(1.0));
        assert_eq!(
            modes.filters[N_MODES - 1].tuning().wind_gust_ne,
            preset.wind_gust_ne
        );
        let mut modes = fresh();
        modes.follow_roughest_intensities(1.0, 2.0, 0.4);
        assert_eq!(modes.roughest_vertical_intensity(), Some(expected));
        assert_eq!(modes.roughest_intensity(), Some(expected));
        let rough = modes.filters[N_MODES - 1].tuning();
        assert!((rough.wind_d.std - preset.wind_d.std * expected).abs() < 1e-12);
        for _ in 0..100 {
            modes.follow_roughest_intensities(1e6, 1e6, 0.4);
        }
        assert_eq!(modes.roughest_intensity(), Some(ROUGHEST_INTENSITY_MAX));
        assert_eq!(
            modes.roughest_vertical_intensity(),
            Some(ROUGHEST_INTENSITY_MAX)
        );
    }

    /// The roughest mode's rotational disturbance grows on the axis whose attitude
    /// innovations run above their variance, at the rate the law gives, as `unit (mu - 1)`;
    /// it stays 0 where they do not, falls back to 0, and leaves the other modes alone.
    #[test]
    fn the_roughest_modes_rate_disturbance_follows_its_attitude_innovations() {
        let (model, nav) = level_flight();
        let air = AirMass::Estimated(AirMassConfig::default());
        let mut modes = AirMassModes::new(&air, &model, &nav, &Vector3::zeros(), 0.0);
        let unit = AirDataTuning::for_turbulence(Turbulence::Moderate)
            .aero_moment_bias
            .psd();
        modes.follow_roughest_rate_disturbance(&[1.0, 0.5, 0.0], 0.4);
        assert_eq!(
            modes.roughest().map(|m| m.rate_disturbance_psd),
            Some([0.0; 3])
        );
        modes.follow_roughest_rate_disturbance(&[3.0, 1.0, 0.2], 0.4);
        let mu = (0.4f64 / (2.0 * INTENSITY_TIME_CONSTANT_S) * 2.0).exp();
        let q = modes
            .roughest()
            .expect("estimated air")
            .rate_disturbance_psd;
        assert!(
            (q[0] - unit * (mu - 1.0)).abs() < 1e-15,
            "{q:?} against {mu}"
        );
        assert_eq!([q[1].to_bits(), q[2].to_bits()], [0, 0]);
        for f in &modes.filters[..N_MODES - 1] {
            assert_eq!(f.rate_disturbance_psd(), Vector3::zeros());
        }
        for _ in 0..10 {
            modes.follow_roughest_rate_disturbance(&[0.0; 3], 0.4);
        }
        assert_eq!(
            modes.roughest().map(|m| m.rate_disturbance_psd),
            Some([0.0; 3])
        );
    }

    /// The attitude innovation about each body axis over its variance: an innovation about
    /// NED north, seen from a body yawed 90 deg to the east, is about the body's -y axis.
    #[test]
    fn attitude_innovations_are_normalised_about_body_axes() {
        let mut nu = SVector::<f64, 6>::zeros();
        nu[3] = 0.02;
        let mut s = SMatrix::<f64, 6, 6>::identity();
        s[(3, 3)] = 1e-4;
        s[(4, 4)] = 4e-4;
        s[(5, 5)] = 9e-4;
        let c_body_ned =
            nalgebra::Rotation3::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2)
                .inverse()
                .into_inner();
        let r = body_attitude_nis(&nu, &s, &c_body_ned);
        assert!(r[0].abs() < 1e-12 && r[2].abs() < 1e-12, "{r:?}");
        assert!((r[1] - 0.02f64.powi(2) / 1e-4).abs() < 1e-9, "{r:?}");
    }

    /// Each mode's airspeed estimate.
    fn airspeeds(modes: &AirMassModes) -> Vec<f64> {
        modes
            .filters
            .iter()
            .map(|f| f.estimate().airspeed_mps)
            .collect()
    }

    /// While a rougher mode leads, every calmer one takes its state and covariance; the
    /// rougher ones keep their own, and nothing moves while the calm mode leads.
    #[test]
    fn calmer_modes_are_handed_the_leading_modes_estimate() {
        let (model, nav) = level_flight();
        let air = AirMass::Estimated(AirMassConfig::default());
        let mut modes = AirMassModes::new(&air, &model, &nav, &Vector3::zeros(), 0.0);
        // Each mode takes a different ground velocity, so that their estimates differ.
        for (k, f) in modes.filters.iter_mut().enumerate() {
            f.predict(&model, &Inputs::zeros(), 0.02);
            f.update_nav(&NavMeasurement {
                v_ned_mps: Vector3::new(19.0 + k as f64, 0.0, 0.0),
                ..nav
            });
        }
        let before = airspeeds(&modes);
        assert!(
            (before[0] - before[1]).abs() > 0.01 && (before[1] - before[2]).abs() > 0.01,
            "{before:?}"
        );
        modes.hand_down(0);
        let unchanged = airspeeds(&modes);
        assert_eq!(unchanged, before);
        modes.hand_down(1);
        let after = airspeeds(&modes);
        assert_eq!(after[0].to_bits(), before[1].to_bits());
        assert_eq!(after[1..], before[1..]);
    }

    /// Bayes over three modes against the closed form, and a measurement that no mode
    /// explains leaves the probabilities as they were.
    #[test]
    fn posterior_is_bayes_rule_in_logarithms() {
        let prior = [0.5, 0.3, 0.2];
        let ll = [-1000.0, -1001.0, -1003.0];
        let post = posterior(&prior, &ll);
        let w = [0.5, 0.3 * (-1.0f64).exp(), 0.2 * (-3.0f64).exp()];
        let sum: f64 = w.iter().sum();
        for (p, w) in post.iter().zip(w) {
            assert!((p - w / sum).abs() < 1e-12, "{post:?}");
        }
        let unexplained = posterior(&prior, &[f64::NEG_INFINITY; 3]);
        assert!(
            unexplained
                .iter()
                .zip(prior)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{unexplained:?}"
        );
    }

    /// The log-likelihood is the Gaussian's: for S = s I (6x6), `-(|nu|^2 / s + 6 ln s) / 2`.
    #[test]
    fn log_likelihood_of_an_isotropic_innovation() {
        let nu = SVector::<f64, 6>::from_element(0.5);
        let s = SMatrix::<f64, 6, 6>::identity() * 2.0;
        let want = -0.5 * (6.0 * 0.25 / 2.0 + 6.0 * 2.0f64.ln());
        assert!((gaussian_log_likelihood(&nu, &s) - want).abs() < 1e-12);
        let singular = SMatrix::<f64, 6, 6>::zeros();
        let ll = gaussian_log_likelihood(&nu, &singular);
        assert!(ll.is_infinite() && ll < 0.0, "{ll}");
    }

    /// With every mode predicting the same innovation, the mixture's NIS is that NIS; with
    /// modes that disagree, the spread of their predictions widens S.
    #[test]
    fn mixture_nis_adds_the_spread_of_the_predictions() {
        let s = SMatrix::<f64, 6, 6>::identity();
        let nu = SVector::<f64, 6>::from_element(1.0);
        let same = [(nu, s), (nu, s), (nu, s)];
        assert!((mixture_nis(&same, &[0.2, 0.3, 0.5]) - 6.0).abs() < 1e-12);
        // Two modes at +-nu with equal weight: the mean innovation is zero.
        let apart = [(nu, s), (-nu, s), (nu, s)];
        assert!(mixture_nis(&apart, &[0.5, 0.5, 0.0]).abs() < 1e-12);
    }
}
