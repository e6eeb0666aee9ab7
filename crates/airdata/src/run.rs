//! Running the INS over a flight log.

use crate::{AirDataError, GpsFix, Innovation, Ins, InsConfig, InsEstimate};
use aerofit_core::{GeodeticOrigin, ned_from_geodetic};
use aerofit_flightlog::{FlightLog, columns as col};
use nalgebra::Vector3;

/// The INS solution over a flight, from the alignment on.
#[derive(Clone, Debug)]
pub struct InsTrack {
    /// Sample times [s] of the estimates.
    pub time_s: Vec<f64>,
    /// Index in the flight log of each estimate.
    pub row: Vec<usize>,
    /// The solution at each sample (after that sample's GPS update, if any).
    pub estimates: Vec<InsEstimate>,
    /// Each GPS update: (time [s], innovation record).
    pub gps_updates: Vec<(f64, Innovation)>,
    /// Geodetic origin of the NED frame (the first GPS fix).
    pub origin: GeodeticOrigin,
}

/// Speed the alignment waits for, so that the GPS course gives the heading [m/s].
const ALIGN_MIN_SPEED_MPS: f64 = 5.0;

/// Runs the INS/GPS filter over a flight: IMU at every row, GPS on the rows that have a fix.
///
/// # Errors
/// Missing or bad IMU/GPS columns; no fix to align on.
pub fn run_ins(log: &FlightLog, cfg: &InsConfig) -> Result<InsTrack, AirDataError> {
    let needed: Vec<&str> = col::IMU.iter().chain(col::GPS).copied().collect();
    log.require(&needed)?;
    let column = |n: &str| log.column(n).unwrap_or(&[]);
    let (gx, gy, gz) = (
        column(col::GYRO_X),
        column(col::GYRO_Y),
        column(col::GYRO_Z),
    );
    let (ax, ay, az) = (
        column(col::ACCEL_X),
        column(col::ACCEL_Y),
        column(col::ACCEL_Z),
    );
    let gcols: Vec<&[f64]> = col::GPS.iter().map(|n| column(n)).collect();
    let t = log.time_s();
    let fix_at = |k: usize| -> Option<[f64; 6]> {
        let v = [
            gcols[0][k],
            gcols[1][k],
            gcols[2][k],
            gcols[3][k],
            gcols[4][k],
            gcols[5][k],
        ];
        v.iter().all(|x| x.is_finite()).then_some(v)
    };
    let first = (0..log.len()).find_map(|k| fix_at(k).map(|f| (k, f)));
    let file = log
        .source()
        .map_or_else(|| "<in-memory log>".to_owned(), |p| p.display().to_string());
    let Some((_, f0)) = first else {
        return Err(AirDataError::NoAlignment {
            file,
            min_speed_mps: ALIGN_MIN_SPEED_MPS,
        });
    };
    let origin = GeodeticOrigin {
        lat_deg: f0[0],
        lon_deg: f0[1],
        alt_m: f0[2],
    };
    let to_fix = |f: [f64; 6]| GpsFix {
        pos_ned_m: ned_from_geodetic(&origin, f[0], f[1], f[2]),
        v_ned_mps: Vector3::new(f[3], f[4], f[5]),
    };
    let align = (0..log.len()).find_map(|k| {
        let f = fix_at(k)?;
        (f[3].hypot(f[4]) >= ALIGN_MIN_SPEED_MPS).then_some((k, f))
    });
    let Some((k0, fa)) = align else {
        return Err(AirDataError::NoAlignment {
            file,
            min_speed_mps: ALIGN_MIN_SPEED_MPS,
        });
    };
    let mut ins = Ins::align(
        cfg.clone(),
        &to_fix(fa),
        &Vector3::new(ax[k0], ay[k0], az[k0]),
    );
    let mut track = InsTrack {
        time_s: Vec::with_capacity(log.len() - k0),
        row: Vec::with_capacity(log.len() - k0),
        estimates: Vec::with_capacity(log.len() - k0),
        gps_updates: Vec::new(),
        origin,
    };
    track.time_s.push(t[k0]);
    track.row.push(k0);
    track.estimates.push(ins.estimate());
    for k in (k0 + 1)..log.len() {
        // The logged IMU values are samples, not interval averages: integrate over
        // [t_{k-1}, t_k] with the mean of its two end samples (holding the first would lag
        // the attitude by half a sample, 0.3 deg in a 0.5 rad/s roll at 50 Hz).
        let dt = t[k] - t[k - 1];
        let mean = |a: &[f64]| 0.5 * (a[k - 1] + a[k]);
        ins.predict(
            &Vector3::new(mean(gx), mean(gy), mean(gz)),
            &Vector3::new(mean(ax), mean(ay), mean(az)),
            dt,
        );
        if let Some(f) = fix_at(k) {
            let innovation = ins.update_gps(&to_fix(f));
            track.gps_updates.push((t[k], innovation));
        }
        if ins
            .covariance()
            .diagonal()
            .iter()
            .any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(AirDataError::CovarianceNotPositiveDefinite { time_s: t[k] });
        }
        track.time_s.push(t[k]);
        track.row.push(k);
        track.estimates.push(ins.estimate());
    }
    Ok(track)
}
