//! Air data from GPS and attitude alone, for identification where a flight has none (issue
//! 18): flight-path reconstruction in calm air or a steady wind.
//!
//! The body air velocity is the GPS velocity, less the wind, rotated into body axes:
//! v_air_body = C_body_ned (v_gps_ned - w_ned). The horizontal wind w_ned = [w_n, w_e, 0] is
//! taken constant over the flight and found by least squares from the sideslip balance:
//! over the whole flight the sideslip averages zero, so [C_body_ned (v_gps - w)]_y = 0 at
//! every sample, a linear equation in (w_n, w_e) whose coefficients turn with the heading.
//! Turns (heading changes) determine the wind; a straight flight does not, and is then taken
//! in calm air. From the air velocity come V, alpha = atan2(w, u) and beta = asin(v / V), and
//! identification goes on as with air data. The trim's own sideslip (V0 beta0 along body y)
//! is taken for wind, so the sideslip trim comes out 0, as without a vane. Where the wind is
//! not steady, the sideslip balance's residual shows a trend, which is reported.

use aerofit_core::{Euler, c_body_ned};
use aerofit_flightlog::{FlightLog, FlightLogError, Resample, columns as col};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// The columns the reconstruction needs.
pub const NEEDED: &[&str] = &[
    col::GPS_VN,
    col::GPS_VE,
    col::GPS_VD,
    col::PHI,
    col::THETA,
    col::PSI,
];

/// A wind standard error above this [m/s] is not a determination: the flight is taken in
/// calm air instead (it needs turns to see the wind).
const MAX_WIND_STD_MPS: f64 = 1.0;

/// What the reconstruction found.
#[derive(Clone, Debug, PartialEq)]
pub struct GpsAirData {
    /// The steady horizontal wind [m/s, north, east] (zero where calm air was taken).
    pub wind_ne_mps: [f64; 2],
    /// Its standard error [m/s] (from the residual sideslip velocity's scatter).
    pub wind_std_mps: [f64; 2],
    /// Whether the flight's heading changes determined the wind (false: calm air taken).
    pub wind_determined: bool,
    /// RMS of the residual body sideslip velocity [m/s].
    pub residual_rms_mps: f64,
    /// The residual's mean in the record's first and last thirds [m/s]: apart by more
    /// than its scatter, the wind was not steady.
    pub residual_thirds_mps: [f64; 2],
}

impl std::fmt::Display for GpsAirData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.wind_determined {
            write!(
                f,
                "air data from GPS velocity and attitude, less a steady wind of {:+.2} m/s north, {:+.2} m/s east (from the sideslip balance over the flight's heading changes; standard errors {:.2}, {:.2} m/s from the residual's scatter, a lower bound; the trim's own sideslip velocity is taken as wind)",
                self.wind_ne_mps[0],
                self.wind_ne_mps[1],
                self.wind_std_mps[0],
                self.wind_std_mps[1]
            )?;
        } else {
            write!(
                f,
                "air data from GPS velocity and attitude in calm air (the flight turns too little to determine a wind: its standard error would be {:.1} m/s)",
                self.wind_std_mps[0].max(self.wind_std_mps[1])
            )?;
        }
        if self.unsteady() {
            write!(
                f,
                "; the wind was not steady: the residual sideslip velocity moves from {:+.2} to {:+.2} m/s between the record's first and last thirds (RMS {:.2})",
                self.residual_thirds_mps[0], self.residual_thirds_mps[1], self.residual_rms_mps
            )?;
        }
        Ok(())
    }
}

impl GpsAirData {
    /// Whether the residual trend says the wind was not steady (the thirds' means apart by
    /// more than half the residual's RMS).
    pub fn unsteady(&self) -> bool {
        (self.residual_thirds_mps[0] - self.residual_thirds_mps[1]).abs()
            > 0.5 * self.residual_rms_mps.max(0.1)
    }
}

/// Each sample's C_body_ned and GPS velocity [m/s, NED].
pub(crate) type BodyFrames = (Vec<Matrix3<f64>>, Vec<Vector3<f64>>);

/// Every sample's C_body_ned (from the attitude) and GPS velocity [m/s, NED] (linearly
/// between its fixes); `None` where the log lacks one of the [`NEEDED`] columns.
///
/// # Errors
/// A GPS velocity that cannot be resampled.
pub(crate) fn attitude_and_gps_velocity(
    log: &FlightLog,
) -> Result<Option<BodyFrames>, FlightLogError> {
    if !NEEDED.iter().all(|c| log.has(c)) {
        return Ok(None);
    }
    let v_ned: Vec<Vec<f64>> = [col::GPS_VN, col::GPS_VE, col::GPS_VD]
        .iter()
        .map(|c| log.resample(c, Resample::Linear))
        .collect::<Result<_, _>>()?;
    let attitude = |name| log.column(name).unwrap_or_default();
    let (phi, theta, psi) = (attitude(col::PHI), attitude(col::THETA), attitude(col::PSI));
    let c = (0..log.len())
        .map(|k| {
            c_body_ned(&Euler {
                phi_rad: phi[k],
                theta_rad: theta[k],
                psi_rad: psi[k],
            })
        })
        .collect();
    let v = (0..log.len())
        .map(|k| Vector3::new(v_ned[0][k], v_ned[1][k], v_ned[2][k]))
        .collect();
    Ok(Some((c, v)))
}

/// `log` with `airspeed_mps`, `alpha_rad` and `beta_rad` reconstructed from its GPS velocity
/// and attitude, and what was found.
///
/// # Errors
/// A missing GPS velocity or attitude column (named all at once), a GPS column that cannot
/// be resampled.
pub fn with_air_data_from_gps(log: &FlightLog) -> Result<(FlightLog, GpsAirData), FlightLogError> {
    log.require(NEEDED)?;
    let (c, v_ned) = attitude_and_gps_velocity(log)?.unwrap_or_default();
    let n = log.len();
    let ground = |k: usize| v_ned[k];
    // Sideslip balance: [C (v - w)]_y = 0, i.e. C[1,0] w_n + C[1,1] w_e = [C v]_y.
    let (mut normal, mut rhs) = (Matrix2::zeros(), Vector2::zeros());
    for (k, c_k) in c.iter().enumerate() {
        let a = Vector2::new(c_k[(1, 0)], c_k[(1, 1)]);
        let y = (c_k * ground(k)).y;
        normal += a * a.transpose();
        rhs += a * y;
    }
    let solved = normal.try_inverse().map(|inv| (inv * rhs, inv));
    let residual_of = |w: Vector2<f64>| -> Vec<f64> {
        (0..n)
            .map(|k| (c[k] * (ground(k) - Vector3::new(w.x, w.y, 0.0))).y)
            .collect()
    };
    let rms = |r: &[f64]| (r.iter().map(|x| x * x).sum::<f64>() / r.len().max(1) as f64).sqrt();
    let (wind, wind_std, determined) = match solved {
        Some((w, inv)) => {
            let scatter = rms(&residual_of(w));
            let std = [inv[(0, 0)].sqrt() * scatter, inv[(1, 1)].sqrt() * scatter];
            // Samples are correlated over the maneuvers; the scatter-based error is a floor,
            // and the threshold guards against a flight with hardly any heading change.
            if std[0].max(std[1]) <= MAX_WIND_STD_MPS && std.iter().all(|s| s.is_finite()) {
                (w, std, true)
            } else {
                (Vector2::zeros(), std, false)
            }
        }
        None => (Vector2::zeros(), [f64::INFINITY; 2], false),
    };
    let residual = residual_of(wind);
    let third = (n / 3).max(1);
    let mean = |r: &[f64]| r.iter().sum::<f64>() / r.len().max(1) as f64;
    let found = GpsAirData {
        wind_ne_mps: [wind.x, wind.y],
        wind_std_mps: wind_std,
        wind_determined: determined,
        residual_rms_mps: rms(&residual),
        residual_thirds_mps: [
            mean(&residual[..third.min(n)]),
            mean(&residual[n.saturating_sub(third)..]),
        ],
    };
    let (mut v_mps, mut alpha_rad, mut beta_rad) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        let air = c[k] * (ground(k) - Vector3::new(wind.x, wind.y, 0.0));
        let speed = air.norm();
        v_mps[k] = speed;
        alpha_rad[k] = air.z.atan2(air.x);
        beta_rad[k] = (air.y / speed.max(f64::MIN_POSITIVE))
            .clamp(-1.0, 1.0)
            .asin();
    }
    let mut out = log.clone();
    for (name, values) in [
        (col::AIRSPEED, v_mps),
        (col::ALPHA, alpha_rad),
        (col::BETA, beta_rad),
    ] {
        if out.has(name) {
            out.replace_column(name, values)?;
        } else {
            out.push_column(name, values)?;
        }
    }
    Ok((out, found))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flight at 20 m/s through the air, wings level, turning a full circle in a wind of
    /// -5 m/s north, +2 m/s east: the wind and the air data come back exactly. Flown
    /// straight, the same wind cannot be told from the airspeed, and calm air is taken.
    fn flight(turn_radps: f64) -> FlightLog {
        let n = 3000;
        let time: Vec<f64> = (0..n).map(|k| 0.02 * k as f64).collect();
        let psi: Vec<f64> = time.iter().map(|t| turn_radps * t).collect();
        let wind = [-5.0, 2.0];
        let mut log = FlightLog::new(time).expect("time");
        let vn: Vec<f64> = psi.iter().map(|p| 20.0 * p.cos() + wind[0]).collect();
        let ve: Vec<f64> = psi.iter().map(|p| 20.0 * p.sin() + wind[1]).collect();
        for (name, values) in [
            (col::GPS_VN, vn),
            (col::GPS_VE, ve),
            (col::GPS_VD, vec![0.0; n]),
            (col::PHI, vec![0.0; n]),
            (col::THETA, vec![0.0; n]),
            (col::PSI, psi),
        ] {
            log.push_column(name, values).expect("column");
        }
        log
    }

    #[test]
    fn a_circle_in_a_steady_wind_gives_the_wind_and_the_air_data() {
        let (log, found) = with_air_data_from_gps(&flight(2.0 * std::f64::consts::PI / 60.0))
            .expect("reconstructed");
        assert!(found.wind_determined, "{found}");
        assert!(
            (found.wind_ne_mps[0] + 5.0).abs() < 1e-9 && (found.wind_ne_mps[1] - 2.0).abs() < 1e-9
        );
        assert!(!found.unsteady());
        for name in [col::AIRSPEED, col::ALPHA, col::BETA] {
            let want = if name == col::AIRSPEED { 20.0 } else { 0.0 };
            assert!(
                log.column(name)
                    .expect("column")
                    .iter()
                    .all(|x| (x - want).abs() < 1e-9),
                "{name}"
            );
        }
    }

    #[test]
    fn a_straight_flight_takes_calm_air_and_says_so() {
        let (log, found) = with_air_data_from_gps(&flight(0.0)).expect("reconstructed");
        assert!(!found.wind_determined);
        assert!(found.to_string().contains("calm air"), "{found}");
        // The ground speed then stands for the airspeed.
        let v = log.column(col::AIRSPEED).expect("airspeed")[0];
        assert!(
            (v - (15.0f64.powi(2) + 2.0f64.powi(2)).sqrt()).abs() < 1e-9,
            "{v}"
        );
    }
}
