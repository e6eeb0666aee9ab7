//! How each measured input is taken between its samples, and whether it is smoothed: chosen
//! per input from the data, printed, and recorded in the model file.
//!
//! A flight computer's logged command is held between its samples (runs of repeated values); output error must then hold it too (zero-order hold), and
//! smoothing it would only smear exact steps. A sampled surface position is a continuous
//! signal with sensor noise: the interval mean of its two ends is exact to second order
//! (holding it would delay it by half a sample), and since output error takes inputs as
//! exact, its noise biases the control derivatives towards zero unless it is smoothed.

use crate::prepare::{AxisSignals, median_of, noise_std};

/// How an input is taken over a sample interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputHold {
    /// Held at the interval's first sample (a logged command).
    Zoh,
    /// The mean of the interval's two samples (a sampled continuous position).
    Linear,
}

impl std::fmt::Display for InputHold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Zoh => "zoh",
            Self::Linear => "linear",
        })
    }
}

/// `--input-hold`: detect per input, or one choice for all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoldChoice {
    /// Held where more than half of the sample-to-sample steps are exact repeats. (The
    /// share of large steps made in one sample is measured and printed too, but not yet
    /// acted on: the estimator takes inputs as interval means, and a model identified with
    /// held inputs must be used with them.)
    Auto,
    /// Every input held.
    Zoh,
    /// Every input interval-averaged.
    Linear,
}

/// `--input-smoothing`: chosen per input, none, or a cut-off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SmoothingChoice {
    /// None for a held command or a reading whose noise is under a tenth of its spread
    /// (errors-in-variables attenuation under 1%); otherwise the zero-phase triangular
    /// smoothing of [`AUTO_SMOOTHING_SAMPLES`].
    Auto,
    /// No smoothing.
    None,
    /// The width whose -3 dB point is at this frequency [Hz] at the flight's rate.
    CutoffHz(f64),
    /// This width [samples] (odd; 1 is none).
    Samples(usize),
}

/// Width of the automatic smoothing of a noisy sampled position [samples]: at 50 Hz its
/// -3 dB point is at 4.5 Hz, above the modes of the aircraft this tool is for, and it cuts
/// white noise by 2.7.
pub const AUTO_SMOOTHING_SAMPLES: usize = 5;

/// -3 dB frequency of the twice-applied moving average of width w, as a fraction of the
/// sample rate over w.
const CUTOFF_FRACTION: f64 = 0.45;

/// What was chosen for one input, and the evidence.
#[derive(Clone, Debug, PartialEq)]
pub struct InputTreatment {
    /// The input column.
    pub input: String,
    /// How it is taken between samples.
    pub hold: InputHold,
    /// Smoothing width [samples] (1: none).
    pub smoothing_samples: usize,
    /// Share of its sample-to-sample steps that are exact repeats.
    pub repeat_share: f64,
    /// Median share of a large step's three-sample change made between one pair of
    /// samples (near 1 for a held command).
    pub sharp_steps: f64,
    /// Noise standard deviation of the raw reading, from its differences (input unit).
    pub noise: f64,
}

impl std::fmt::Display for InputTreatment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let smoothing = if self.smoothing_samples <= 1 {
            "no smoothing".to_owned()
        } else {
            format!("{}-sample zero-phase smoothing", self.smoothing_samples)
        };
        write!(
            f,
            "{}: {} ({:.0}% of its steps repeat, its large steps {:.0}% in one sample; noise {:.3e}), {smoothing}",
            self.input,
            match self.hold {
                InputHold::Zoh => "held between samples",
                InputHold::Linear => "sampled continuously, interval mean",
            },
            100.0 * self.repeat_share,
            100.0 * self.sharp_steps,
            self.noise
        )
    }
}

/// The treatment of every input of `raw` (unsmoothed signals) under the choices.
pub fn treat_inputs(
    raw: &AxisSignals,
    hold: HoldChoice,
    smoothing: SmoothingChoice,
) -> Vec<InputTreatment> {
    let dt = crate::prepare::median_dt(&raw.time_s);
    raw.u
        .iter()
        .zip(&raw.inputs)
        .map(|(u, name)| {
            let steps: Vec<f64> = u
                .windows(2)
                .map(|w| w[1] - w[0])
                .filter(|d| d.is_finite())
                .collect();
            let repeats = steps.iter().filter(|d| **d == 0.0).count();
            let repeat_share = repeats as f64 / steps.len().max(1) as f64;
            let noise = noise_std(u);
            let sharp_steps = sharp_step_share(u, noise);
            let hold = match hold {
                HoldChoice::Auto if repeat_share > 0.5 => InputHold::Zoh,
                HoldChoice::Auto | HoldChoice::Linear => InputHold::Linear,
                HoldChoice::Zoh => InputHold::Zoh,
            };
            // Errors in variables attenuate the input's derivatives by n^2 / (s^2 + n^2):
            // below 1% smoothing has nothing to remove.
            let spread = spread_about_median(u);
            let negligible = noise <= 0.1 * spread;
            let smoothing_samples = match smoothing {
                SmoothingChoice::Auto if hold == InputHold::Zoh || negligible => 1,
                SmoothingChoice::Auto => AUTO_SMOOTHING_SAMPLES,
                SmoothingChoice::None => 1,
                SmoothingChoice::Samples(w) => w.max(1) | 1,
                SmoothingChoice::CutoffHz(hz) => {
                    let w = (CUTOFF_FRACTION / (hz * dt)).round().max(1.0) as usize;
                    w | 1
                }
            };
            InputTreatment {
                input: (*name).to_owned(),
                hold,
                smoothing_samples,
                repeat_share,
                sharp_steps,
                noise,
            }
        })
        .collect()
}

/// Of the input's steps well above its noise (8 sigma), the median share of the change over
/// three samples that happens between one pair: near 1 for a command held between samples
/// (it jumps from one sample to the next), well below for a position that moves over
/// several. 0 when there are fewer than three such steps.
fn sharp_step_share(u: &[f64], noise: f64) -> f64 {
    let n = u.len();
    if n < 4 {
        return 0.0;
    }
    let threshold = 8.0 * noise;
    let mut shares: Vec<f64> = (1..n - 2)
        .filter_map(|k| {
            let step = (u[k + 1] - u[k]).abs();
            let span = (u[k + 2] - u[k - 1]).abs();
            (step > threshold && step > 0.0 && span > 0.0).then(|| (step / span).min(1.0))
        })
        .collect();
    if shares.len() < 3 {
        return 0.0;
    }
    median_of(&mut shares).unwrap_or(0.0)
}

/// Root-mean-square spread of the finite samples about their median.
fn spread_about_median(u: &[f64]) -> f64 {
    let mut finite: Vec<f64> = u.iter().copied().filter(|x| x.is_finite()).collect();
    let Some(median) = median_of(&mut finite) else {
        return 0.0;
    };
    (finite.iter().map(|x| (x - median).powi(2)).sum::<f64>() / finite.len() as f64).sqrt()
}

/// The input over [t_k, t_k+1] under `hold`.
pub(crate) fn interval_value(u: &[f64], k: usize, hold: InputHold) -> f64 {
    match (hold, u.get(k + 1)) {
        (InputHold::Linear, Some(next)) => 0.5 * (u[k] + next),
        _ => u[k],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aerofit_model::Axis;

    fn signals(u: Vec<f64>) -> AxisSignals {
        let n = u.len();
        AxisSignals {
            time_s: (0..n).map(|k| k as f64 * 0.02).collect(),
            states: Axis::Longitudinal.states().to_vec(),
            inputs: vec!["elevator_rad"],
            z: Vec::new(),
            u: vec![u],
            airspeed_mps: vec![19.0; n],
            alpha_rad: vec![0.0; n],
            beta_rad: vec![0.0; n],
            unmeasured: Vec::new(),
        }
    }

    /// A command updated at 10 Hz and logged at 50 Hz (four repeats in five steps) is held
    /// and not smoothed; the same doublet read by a potentiometer with the thesis's 0.7 deg
    /// of noise is interval-averaged and smoothed, and with 0.007 deg only interval-averaged
    /// (its noise attenuates the derivatives by under 1%); a cut-off of 4.5 Hz at 50 Hz is
    /// the 5-sample width.
    #[test]
    fn held_commands_and_sampled_positions_are_told_apart() {
        let doublet = |k: usize| match k {
            100..=124 => 0.05,
            125..=149 => -0.05,
            _ => 0.0,
        };
        let held: Vec<f64> = (0..500)
            .map(|k| doublet(k / 5 * 5) + 0.001 * (k / 5) as f64)
            .collect();
        let read = |noise_std: f64| -> Vec<f64> {
            let mut state = 7u64;
            (0..500)
                .map(|k| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    // Uniform on +-sqrt(3) sigma.
                    let unit = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    doublet(k) + noise_std * 12f64.sqrt() * unit
                })
                .collect()
        };
        let t = treat_inputs(&signals(held), HoldChoice::Auto, SmoothingChoice::Auto);
        assert_eq!(
            (t[0].hold, t[0].smoothing_samples),
            (InputHold::Zoh, 1),
            "{}",
            t[0]
        );
        let noisy = read(0.7f64.to_radians());
        let t = treat_inputs(
            &signals(noisy.clone()),
            HoldChoice::Auto,
            SmoothingChoice::Auto,
        );
        assert_eq!(
            (t[0].hold, t[0].smoothing_samples),
            (InputHold::Linear, AUTO_SMOOTHING_SAMPLES),
            "{}",
            t[0]
        );
        let quiet = read(0.007f64.to_radians());
        let t = treat_inputs(&signals(quiet), HoldChoice::Auto, SmoothingChoice::Auto);
        assert_eq!(
            (t[0].hold, t[0].smoothing_samples),
            (InputHold::Linear, 1),
            "{}",
            t[0]
        );
        let t = treat_inputs(
            &signals(noisy),
            HoldChoice::Zoh,
            SmoothingChoice::CutoffHz(4.5),
        );
        assert_eq!((t[0].hold, t[0].smoothing_samples), (InputHold::Zoh, 5));
        assert!((interval_value(&[1.0, 3.0], 0, InputHold::Zoh) - 1.0).abs() < 1e-15);
        assert!((interval_value(&[1.0, 3.0], 0, InputHold::Linear) - 2.0).abs() < 1e-15);
    }
}
