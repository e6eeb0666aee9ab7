//! Where the sensors sit (the sidecar's `sensors` block), and the log as the centre of
//! gravity would have read it.
//!
//! Body axes relative to the CG, metres (x forward, y right, z down). A rigid body's point
//! at r moves with the CG's velocity plus omega x r, and feels the CG's specific force plus
//! omega_dot x r + omega x (omega x r). So, per row, with the gyros' omega [rad/s] and its
//! derivative:
//!
//! - air data measured at r_a (a nose boom, the pitot and vanes): the body air velocity there
//!   is V [cos(alpha) cos(beta), sin(beta), sin(alpha) cos(beta)]; at the CG it is that
//!   minus omega x r_a, from which V, alpha = atan2(w, u) and beta = asin(v / V) at the CG;
//! - specific force measured at r_f: at the CG it is a - omega_dot x r_f -
//!   omega x (omega x r_f).
//!
//! omega_dot is the five-point least-squares derivative of the gyros (Savitzky-Golay,
//! (-2 w[k-2] - w[k-1] + w[k+1] + 2 w[k+2]) / (10 dt)), which passes 0.32 / dt of their white
//! noise where a central difference passes 0.71 / dt.

use crate::columns as col;
use crate::{FlightLog, FlightLogError};
use serde::Deserialize;

/// Sensor positions from the CG [m, body axes]; `None` is at the CG.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
pub struct SensorPositions {
    /// Where `airspeed_mps`, `alpha_rad` and `beta_rad` are measured.
    #[serde(default)]
    pub air_data_position_m: Option<[f64; 3]>,
    /// Where the accelerometer is.
    #[serde(default)]
    pub accel_position_m: Option<[f64; 3]>,
}

/// A sensor farther than this from the CG [m] is refused: the wrong unit, most likely (an
/// airliner's nose boom is 13 m ahead).
const MAX_OFFSET_M: f64 = 100.0;

impl SensorPositions {
    /// The positions in a `sensors` JSON block (the sidecar's, or a file's for
    /// `--sensor-positions`: either the block or an object holding it under `sensors`).
    ///
    /// Other keys of the block (descriptions of the sensors) are ignored, as readers
    /// tolerate unknown keys; but an unknown `*_position_m` key is refused, since a misspelt
    /// position must not silently mean the CG.
    ///
    /// # Errors
    /// An unknown position key, a position that is not three finite numbers, or one farther
    /// than 100 m from the CG.
    pub fn from_json(value: &serde_json::Value) -> Result<Self, String> {
        const KNOWN: [&str; 2] = ["air_data_position_m", "accel_position_m"];
        let block = value.get("sensors").unwrap_or(value);
        if let Some(key) = block.as_object().and_then(|o| {
            o.keys()
                .find(|k| k.ends_with("_position_m") && !KNOWN.contains(&k.as_str()))
        }) {
            return Err(format!(
                "sensors: unknown position {key:?} (the positions are {})",
                KNOWN.join(" and ")
            ));
        }
        let p: Self = serde_json::from_value(block.clone()).map_err(|e| {
            format!(
                "sensors: {e} (expected air_data_position_m and accel_position_m, each [x, y, z] in metres from the CG)"
            )
        })?;
        for (name, r) in [
            ("air_data_position_m", p.air_data_position_m),
            ("accel_position_m", p.accel_position_m),
        ] {
            if let Some(r) = r
                && (r.iter().any(|x| !x.is_finite())
                    || r.iter().map(|x| x * x).sum::<f64>().sqrt() > MAX_OFFSET_M)
            {
                return Err(format!(
                    "sensors: {name} {r:?} is not a position within {MAX_OFFSET_M} m of the CG (metres, body axes)"
                ));
            }
        }
        Ok(p)
    }

    /// Whether every sensor is at the CG.
    pub fn all_at_cg(&self) -> bool {
        self.air_data_position_m.is_none_or(at_cg) && self.accel_position_m.is_none_or(at_cg)
    }

    /// `log` with its air data and accelerometers as the CG would have read them (columns it
    /// lacks stay absent; without alpha or beta the air velocity's direction takes them as
    /// 0, and only the columns there are change).
    ///
    /// # Errors
    /// A correction that needs the gyros of a log without them.
    pub fn corrected_to_cg(&self, log: &FlightLog) -> Result<FlightLog, FlightLogError> {
        let mut out = log.clone();
        if self.all_at_cg() {
            return Ok(out);
        }
        log.require(&[col::GYRO_X, col::GYRO_Y, col::GYRO_Z])?;
        let gyro = |name| log.column(name).unwrap_or_default();
        let omega = [gyro(col::GYRO_X), gyro(col::GYRO_Y), gyro(col::GYRO_Z)];
        let n = log.len();
        let w = |k: usize| [omega[0][k], omega[1][k], omega[2][k]];
        if let Some(r) = self.air_data_position_m.filter(|r| !at_cg(*r))
            && let Some(v) = log.column(col::AIRSPEED)
        {
            let angle = |name| log.column(name).map(<[f64]>::to_vec);
            let (alpha, beta) = (angle(col::ALPHA), angle(col::BETA));
            let (mut v_cg, mut alpha_cg, mut beta_cg) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            for k in 0..n {
                let (a, b) = (
                    alpha.as_ref().map_or(0.0, |x| x[k]),
                    beta.as_ref().map_or(0.0, |x| x[k]),
                );
                let at_sensor = [
                    v[k] * a.cos() * b.cos(),
                    v[k] * b.sin(),
                    v[k] * a.sin() * b.cos(),
                ];
                let lever = cross(w(k), r);
                let u = std::array::from_fn::<f64, 3, _>(|i| at_sensor[i] - lever[i]);
                let speed = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                v_cg[k] = speed;
                alpha_cg[k] = u[2].atan2(u[0]);
                beta_cg[k] = (u[1] / speed.max(f64::MIN_POSITIVE))
                    .clamp(-1.0, 1.0)
                    .asin();
            }
            out.replace_column(col::AIRSPEED, v_cg)?;
            if alpha.is_some() {
                out.replace_column(col::ALPHA, alpha_cg)?;
            }
            if beta.is_some() {
                out.replace_column(col::BETA, beta_cg)?;
            }
        }
        if let Some(r) = self.accel_position_m.filter(|r| !at_cg(*r))
            && log.has(col::ACCEL_X)
            && log.has(col::ACCEL_Y)
            && log.has(col::ACCEL_Z)
        {
            let time = log.time_s();
            let omega_dot: Vec<[f64; 3]> = (0..n)
                .map(|k| std::array::from_fn(|i| derivative(omega[i], time, k)))
                .collect();
            for (i, name) in [col::ACCEL_X, col::ACCEL_Y, col::ACCEL_Z]
                .iter()
                .enumerate()
            {
                let a = log.column(name).unwrap_or_default();
                let corrected = (0..n)
                    .map(|k| {
                        let tangential = cross(omega_dot[k], r);
                        let centripetal = cross(w(k), cross(w(k), r));
                        a[k] - tangential[i] - centripetal[i]
                    })
                    .collect();
                out.replace_column(name, corrected)?;
            }
        }
        Ok(out)
    }
}

/// Whether a position is the CG itself (exactly: a position given as 0 means no offset).
fn at_cg(r: [f64; 3]) -> bool {
    r.iter().all(|x| *x == 0.0)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The five-point least-squares derivative of `x` at `k` on the time base `t` (its mean step
/// over the five points), falling back to fewer points at the ends.
fn derivative(x: &[f64], t: &[f64], k: usize) -> f64 {
    let n = x.len();
    if n < 2 {
        return 0.0;
    }
    if k >= 2 && k + 2 < n {
        let dt = (t[k + 2] - t[k - 2]) / 4.0;
        return (-2.0 * x[k - 2] - x[k - 1] + x[k + 1] + 2.0 * x[k + 2]) / (10.0 * dt);
    }
    let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
    (x[hi] - x[lo]) / (t[hi] - t[lo])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A body turning at a constant rate about z with a boom 2 m ahead: the boom sees the
    /// CG's air velocity plus omega x r = [0, 2 r, 0], a sideslip the CG does not have; and
    /// an accelerometer 1 m ahead feels the centripetal -omega^2 r along x. Both come back
    /// to the CG's readings.
    #[test]
    fn a_steady_yaw_rate_is_taken_out_of_the_boom_and_the_accelerometer() {
        let n = 50;
        let yaw_rate = 0.5;
        let mut log = FlightLog::new((0..n).map(|k| 0.02 * k as f64).collect()).expect("time");
        let (v_cg, alpha_cg) = (20.0f64, 0.05f64);
        let at_boom = [v_cg * alpha_cg.cos(), yaw_rate * 2.0, v_cg * alpha_cg.sin()];
        let v_boom = at_boom.iter().map(|x| x * x).sum::<f64>().sqrt();
        for (name, value) in [
            (col::GYRO_X, 0.0),
            (col::GYRO_Y, 0.0),
            (col::GYRO_Z, yaw_rate),
            (col::AIRSPEED, v_boom),
            (col::ALPHA, at_boom[2].atan2(at_boom[0])),
            (col::BETA, (at_boom[1] / v_boom).asin()),
            (col::ACCEL_X, -yaw_rate * yaw_rate * 1.0),
            (col::ACCEL_Y, 0.0),
            (col::ACCEL_Z, -9.8),
        ] {
            log.push_column(name, vec![value; n]).expect("column");
        }
        let positions = SensorPositions {
            air_data_position_m: Some([2.0, 0.0, 0.0]),
            accel_position_m: Some([1.0, 0.0, 0.0]),
        };
        let cg = positions.corrected_to_cg(&log).expect("corrected");
        let at = |name| cg.column(name).expect("column")[25];
        assert!((at(col::AIRSPEED) - v_cg).abs() < 1e-12);
        assert!((at(col::ALPHA) - alpha_cg).abs() < 1e-12);
        assert!(at(col::BETA).abs() < 1e-12);
        assert!(at(col::ACCEL_X).abs() < 1e-12 && (at(col::ACCEL_Z) + 9.8).abs() < 1e-12);
    }

    /// A pitch acceleration: the accelerometer 1 m ahead feels omega_dot x r = [0, 0, -q_dot]
    /// (z down), recovered through the gyros' derivative.
    #[test]
    fn a_pitch_acceleration_is_taken_out_of_the_accelerometer() {
        let n = 60;
        let q_dot = 0.8;
        let time: Vec<f64> = (0..n).map(|k| 0.02 * k as f64).collect();
        let mut log = FlightLog::new(time.clone()).expect("time");
        log.push_column(col::GYRO_X, vec![0.0; n]).expect("p");
        log.push_column(col::GYRO_Y, time.iter().map(|t| q_dot * t).collect())
            .expect("q");
        log.push_column(col::GYRO_Z, vec![0.0; n]).expect("r");
        let q = |t: f64| q_dot * t;
        // At the CG a_z = -9.8; 1 m ahead a_z = -9.8 - q_dot (and a_x = -q^2 x 1).
        log.push_column(col::ACCEL_X, time.iter().map(|t| -q(*t).powi(2)).collect())
            .expect("ax");
        log.push_column(col::ACCEL_Y, vec![0.0; n]).expect("ay");
        log.push_column(col::ACCEL_Z, vec![-9.8 - q_dot; n])
            .expect("az");
        let positions = SensorPositions {
            air_data_position_m: None,
            accel_position_m: Some([1.0, 0.0, 0.0]),
        };
        let cg = positions.corrected_to_cg(&log).expect("corrected");
        for k in [0, 10, 30, n - 1] {
            assert!(
                (cg.column(col::ACCEL_Z).expect("az")[k] + 9.8).abs() < 1e-9,
                "row {k}"
            );
            assert!(
                cg.column(col::ACCEL_X).expect("ax")[k].abs() < 1e-9,
                "row {k}"
            );
        }
    }

    #[test]
    fn positions_are_read_from_the_block_or_the_sidecar_and_checked() {
        let block = serde_json::json!({"air_data_position_m": [13.08, -0.01, -0.027]});
        let p = SensorPositions::from_json(&block).expect("a block");
        assert_eq!(p.air_data_position_m, Some([13.08, -0.01, -0.027]));
        assert_eq!(p.accel_position_m, None);
        let sidecar = serde_json::json!({"sensors": {"accel_position_m": [-1.01, 0.886, 0.103]}});
        assert!(SensorPositions::from_json(&sidecar).is_ok());
        // A sensor description beside the positions is read past.
        let described =
            serde_json::json!({"imu": {"grade": "consumer"}, "accel_position_m": [0.1, 0.0, 0.0]});
        assert_eq!(
            SensorPositions::from_json(&described).map(|p| p.accel_position_m),
            Ok(Some([0.1, 0.0, 0.0]))
        );
        for bad in [
            serde_json::json!({"airdata_position_m": [1.0, 0.0, 0.0]}),
            serde_json::json!({"accel_position_m": [1.0, 0.0]}),
            serde_json::json!({"accel_position_m": [1300.0, 0.0, 0.0]}),
        ] {
            assert!(SensorPositions::from_json(&bad).is_err(), "{bad}");
        }
    }
}
