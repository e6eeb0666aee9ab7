//! From a flight log to identification data: the axis signals, the trim, and the maneuvers.

use aerofit_flightlog::{FlightLog, FlightLogError, Resample, columns as col};
use aerofit_model::Axis;

/// What an axis needs from a flight, and how its outputs are formed.
///
/// Longitudinal z = [u, w, q, theta] with u = V cos(alpha) cos(beta), w = V sin(alpha)
/// cos(beta) from the air data; lateral z = [v, p, r, phi], v = V sin(beta). A lateral axis
/// without a sideslip vane needs the lateral accelerometer instead: v is then not measured,
/// and a_y carries it ([`AxisSignals::unmeasured`]); a longitudinal axis without an alpha
/// vane needs a_x and a_z, and u, w are seen through them and the airspeed. One without air
/// data at all needs the GPS velocity and the attitude they are reconstructed from.
pub fn required_columns(axis: Axis, log: &FlightLog) -> Vec<&'static str> {
    // Without air data at all, they come from GPS velocity and attitude
    // ([`crate::gps_air_data`]): those columns stand in for the air data and the vanes.
    if !log.has(col::AIRSPEED) {
        let mut c: Vec<&'static str> = match axis {
            Axis::Longitudinal => vec![col::ELEVATOR, col::GYRO_Y],
            Axis::Lateral => vec![col::AILERON, col::RUDDER, col::GYRO_X, col::GYRO_Z],
        };
        c.extend(crate::gps_air_data::NEEDED);
        if axis == Axis::Longitudinal {
            c.extend(propulsion_input(log));
        }
        return c;
    }
    match axis {
        Axis::Longitudinal => {
            let mut c = vec![col::ELEVATOR, col::AIRSPEED, col::GYRO_Y, col::THETA];
            if log.has(col::ALPHA) {
                c.push(col::ALPHA);
            } else {
                c.extend([col::ACCEL_X, col::ACCEL_Z]);
            }
            if log.has(col::BETA) {
                c.push(col::BETA);
            }
            if let Some(p) = propulsion_input(log) {
                c.push(p);
            }
            c
        }
        Axis::Lateral => vec![
            col::AILERON,
            col::RUDDER,
            col::AIRSPEED,
            if log.has(col::BETA) {
                col::BETA
            } else {
                col::ACCEL_Y
            },
            col::GYRO_X,
            col::GYRO_Z,
            col::PHI,
        ]
        .into_iter()
        // Without an alpha vane the trim's w0 comes from the attitude (flight_path_alpha).
        .chain((!log.has(col::ALPHA)).then_some(col::THETA))
        .collect(),
    }
}

/// The propulsion input the flight has: the first of rpm, thrust, N1 and throttle it logs
/// ([`aerofit_model::PROPULSION_INPUTS`]), else none (a glide).
pub fn propulsion_input(log: &FlightLog) -> Option<&'static str> {
    aerofit_model::PROPULSION_INPUTS
        .into_iter()
        .find(|name| log.has(name))
}

/// One axis of one flight: full-valued signals on the flight's time base.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisSignals {
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Output (state) names, model-file order.
    pub states: Vec<&'static str>,
    /// Input names (flight-log columns).
    pub inputs: Vec<&'static str>,
    /// z, one Vec per state.
    pub z: Vec<Vec<f64>>,
    /// u, one Vec per input (sparse rpm interpolated linearly between its samples).
    pub u: Vec<Vec<f64>>,
    /// True airspeed [m/s] (for the envelope and the trim).
    pub airspeed_mps: Vec<f64>,
    /// Angle of attack [rad]; without an alpha vane, the flight-path one
    /// ([`flight_path_alpha`]).
    pub alpha_rad: Vec<f64>,
    /// Sideslip [rad] (zero when the flight has no beta).
    pub beta_rad: Vec<f64>,
    /// States this flight does not measure (the lateral v without a beta vane, the
    /// longitudinal u and w without an alpha vane). Their `z` columns are a reconstruction
    /// for the equation-error start only: zero for v, V cos(alpha), V sin(alpha) with the
    /// flight-path alpha for u, w.
    pub unmeasured: Vec<usize>,
}

/// Reads an axis's signals from a checked flight.
///
/// # Errors
/// Missing columns (all named at once), non-finite or out-of-range values, from
/// [`FlightLog::require`].
pub fn axis_signals(axis: Axis, log: &FlightLog) -> Result<AxisSignals, FlightLogError> {
    log.require(&required_columns(axis, log))?;
    let get =
        |name: &str| -> Vec<f64> { log.column(name).map(<[f64]>::to_vec).unwrap_or_default() };
    let v = get(col::AIRSPEED);
    let or_zero = |name: &str| {
        if log.has(name) {
            get(name)
        } else {
            vec![0.0; log.len()]
        }
    };
    // Without an alpha vane, the trim's w0 (and the longitudinal equation-error start) take
    // the flight-path alpha.
    let alpha = if log.has(col::ALPHA) {
        get(col::ALPHA)
    } else {
        flight_path_alpha(log, &v)?
    };
    let beta = or_zero(col::BETA);
    let unmeasured = match axis {
        Axis::Lateral if !log.has(col::BETA) => vec![0],
        Axis::Longitudinal if !log.has(col::ALPHA) => vec![0, 1],
        _ => Vec::new(),
    };
    let (states, z, inputs): (Vec<&'static str>, Vec<Vec<f64>>, Vec<&'static str>) = match axis {
        Axis::Longitudinal => {
            let u_body: Vec<f64> = (0..v.len())
                .map(|k| v[k] * alpha[k].cos() * beta[k].cos())
                .collect();
            let w_body: Vec<f64> = (0..v.len())
                .map(|k| v[k] * alpha[k].sin() * beta[k].cos())
                .collect();
            let mut inputs = vec![col::ELEVATOR];
            inputs.extend(propulsion_input(log));
            (
                Axis::Longitudinal.states().to_vec(),
                vec![u_body, w_body, get(col::GYRO_Y), get(col::THETA)],
                inputs,
            )
        }
        Axis::Lateral => {
            let v_body: Vec<f64> = (0..v.len()).map(|k| v[k] * beta[k].sin()).collect();
            (
                Axis::Lateral.states().to_vec(),
                vec![v_body, get(col::GYRO_X), get(col::GYRO_Z), get(col::PHI)],
                vec![col::AILERON, col::RUDDER],
            )
        }
    };
    let u = inputs
        .iter()
        .map(|name| {
            if aerofit_flightlog::columns::is_sparse(name) {
                log.resample(name, Resample::Linear)
            } else {
                Ok(get(name))
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(AxisSignals {
        time_s: log.time_s().to_vec(),
        states,
        inputs,
        z,
        u,
        airspeed_mps: v,
        alpha_rad: alpha,
        beta_rad: beta,
        unmeasured,
    })
}

/// The angle of attack of still air from the inertial velocity, what an aircraft without an
/// alpha vane trims about (the fit does not measure alpha with it): the GPS velocity
/// (linearly between its fixes) rotated into body axes by the attitude,
/// alpha = atan2(w_body, u_body), which holds in any bank; without GPS north and east
/// velocity, alpha = theta - gamma of wings-level flight, gamma = asin(-v_down / V); without
/// any GPS velocity, theta (level flight). In wind the first carries the wind's body-axis
/// components, the second its vertical one.
///
/// # Errors
/// A GPS velocity that cannot be resampled.
pub fn flight_path_alpha(
    log: &FlightLog,
    airspeed_mps: &[f64],
) -> Result<Vec<f64>, FlightLogError> {
    if let Some((c, v_ned)) = crate::gps_air_data::attitude_and_gps_velocity(log)? {
        return Ok(c
            .iter()
            .zip(&v_ned)
            .map(|(c_body_ned, v)| {
                let v_body = c_body_ned * v;
                v_body.z.atan2(v_body.x)
            })
            .collect());
    }
    let theta = log.column(col::THETA).unwrap_or_default();
    let v_down = if log.has(col::GPS_VD) {
        log.resample(col::GPS_VD, Resample::Linear)?
    } else {
        vec![0.0; log.len()]
    };
    Ok(theta
        .iter()
        .zip(&v_down)
        .zip(airspeed_mps)
        .map(|((th, vd), v)| th - (-vd / v.max(1.0)).clamp(-1.0, 1.0).asin())
        .collect())
}

/// Robust noise standard deviation of a signal from its sample-to-sample differences
/// (1.4826 MAD / sqrt 2), insensitive to the steps of a doublet.
pub fn noise_std(x: &[f64]) -> f64 {
    let mut d: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    median_of(&mut d).map_or(0.0, |median| 1.4826 * median / std::f64::consts::SQRT_2)
}

/// The median of `x` (the upper one of an even count), reordering it; `None` when empty.
pub(crate) fn median_of(x: &mut [f64]) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    let mid = x.len() / 2;
    Some(*x.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// Smallest input step that counts as a maneuver: 0.5 deg for surfaces, 30 rpm, 5 N.
fn min_step(name: &str) -> f64 {
    match name {
        col::RPM => 30.0,
        col::THRUST_N => 5.0,
        _ => 0.5f64.to_radians(),
    }
}

/// Half-width of the moving average used to find input steps [samples].
const STEP_SMOOTH_HALF: usize = 2;
/// A step must exceed this many noise standard deviations of the smoothed difference.
const STEP_SIGMAS: f64 = 8.0;

/// Sample indices where an input jumps (an edge of a doublet, 3-2-1-1 or step).
pub fn input_edges(u: &[f64], name: &str) -> Vec<usize> {
    let h = STEP_SMOOTH_HALF;
    let n = u.len();
    if n < 4 * h + 2 {
        return Vec::new();
    }
    let width = (2 * h + 1) as f64;
    let smooth: Vec<f64> = (0..n)
        .map(|k| {
            let lo = k.saturating_sub(h);
            let hi = (k + h).min(n - 1);
            u[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64
        })
        .collect();
    // The difference of two averages of 2h+1 noisy samples has std sigma sqrt(2 / (2h+1)).
    let sigma = noise_std(u) * (2.0 / width).sqrt();
    let threshold = (STEP_SIGMAS * sigma).max(min_step(name));
    let span = 2 * h + 1;
    (span..n)
        .filter(|&k| (smooth[k] - smooth[k - span]).abs() > threshold)
        .collect()
}

/// A time window [start, end) in sample indices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
}

/// How maneuvers are cut out of a flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentConfig {
    /// Time kept before the first input edge [s].
    pub lead_s: f64,
    /// Free response kept after the last edge [s].
    pub free_response_s: f64,
    /// Edges closer than this belong to one maneuver [s].
    pub merge_gap_s: f64,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        Self {
            lead_s: 1.0,
            free_response_s: 5.0,
            merge_gap_s: 3.0,
        }
    }
}

/// Splits a flight into maneuvers by input activity: edges on any of the axis's inputs,
/// merged when closer than `merge_gap_s`, each kept from `lead_s` before its first edge to
/// `free_response_s` after its last (cut at the next maneuver's lead-in).
pub fn split_maneuvers(signals: &AxisSignals, cfg: &SegmentConfig) -> Vec<Window> {
    let n = signals.time_s.len();
    let dt = median_dt(&signals.time_s);
    let mut edges: Vec<usize> = signals
        .u
        .iter()
        .zip(&signals.inputs)
        .flat_map(|(u, name)| input_edges(u, name))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let gap = (cfg.merge_gap_s / dt).round() as usize;
    let mut bursts: Vec<(usize, usize)> = Vec::new();
    for e in edges {
        match bursts.last_mut() {
            Some((_, last)) if e <= *last + gap => *last = e,
            _ => bursts.push((e, e)),
        }
    }
    let lead = (cfg.lead_s / dt).round() as usize;
    let free = (cfg.free_response_s / dt).round() as usize;
    let mut windows = Vec::new();
    for (k, &(first, last)) in bursts.iter().enumerate() {
        let start = first.saturating_sub(lead);
        let next_start = bursts
            .get(k + 1)
            .map_or(n, |&(f, _)| f.saturating_sub(lead));
        let end = (last + free).min(next_start).min(n);
        if end > start + 10 {
            windows.push(Window { start, end });
        }
    }
    windows
}

/// Median sample interval [s].
pub fn median_dt(time_s: &[f64]) -> f64 {
    let mut d: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    median_of(&mut d).unwrap_or(f64::NAN)
}

/// The shortest quiet lead-in taken as the trim [s].
pub const MIN_QUIET_S: f64 = 2.0;

/// The trim window: from the start of the flight to 1 s before the first input edge.
///
/// Returns `None` when that leaves under [`MIN_QUIET_S`].
pub fn auto_trim_window(signals: &AxisSignals) -> Option<Window> {
    let dt = median_dt(&signals.time_s);
    let first_edge = signals
        .u
        .iter()
        .zip(&signals.inputs)
        .filter_map(|(u, name)| input_edges(u, name).first().copied())
        .min()?;
    let end = first_edge.saturating_sub((1.0 / dt).round() as usize);
    (end as f64 * dt >= MIN_QUIET_S).then_some(Window { start: 0, end })
}

/// Window of samples with time in [t0, t1].
pub fn window_of_times(time_s: &[f64], t0: f64, t1: f64) -> Window {
    Window {
        start: time_s.partition_point(|&t| t < t0),
        end: time_s.partition_point(|&t| t <= t1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_of_a_noisy_doublet_are_found_and_noise_is_not() {
        // 2 deg doublet on 0.7 deg white noise (the thesis's surface sensor).
        let mut state = 12345u64;
        let mut noise = || {
            // Irwin-Hall approximation of a normal from a small LCG, deterministic.
            let mut s = 0.0;
            for _ in 0..12 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                s += (state >> 11) as f64 / (1u64 << 53) as f64;
            }
            s - 6.0
        };
        let n = 2000;
        let u: Vec<f64> = (0..n)
            .map(|k| {
                let doublet = match k {
                    1000..=1016 => 2.0,
                    1017..=1033 => -2.0,
                    _ => 0.0,
                };
                (doublet + 0.7 * noise()).to_radians()
            })
            .collect();
        let edges = input_edges(&u, col::ELEVATOR);
        assert!(!edges.is_empty(), "the doublet is found");
        assert!(
            edges.iter().all(|&k| (995..=1040).contains(&k)),
            "no false edges: {edges:?}"
        );
    }
}
