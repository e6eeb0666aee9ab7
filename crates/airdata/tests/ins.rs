//! Filter 1 against truth: the bundled simulator flights and the independent JSBSim ones.

use aerofit_airdata::{InsConfig, run_ins};
use aerofit_core::wrap_pi;
use aerofit_flightlog::columns as col;

struct Errors {
    rms_deg: [f64; 3],
    inside_3sigma: [f64; 3],
    vel_rms_mps: f64,
    rejected: usize,
}

/// Attitude and velocity errors after the first `settle_s` seconds (alignment transient).
fn errors(log: &aerofit_flightlog::FlightLog, settle_s: f64) -> Errors {
    let track = run_ins(log, &InsConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    let c = |n: &str| log.column(n).expect(n);
    let truth = [c(col::TRUTH_PHI), c(col::TRUTH_THETA), c(col::TRUTH_PSI)];
    let (vn, ve, vd) = (c(col::TRUTH_VN), c(col::TRUTH_VE), c(col::TRUTH_VD));
    let t0 = track.time_s[0] + settle_s;
    let mut sq = [0.0; 3];
    let mut inside = [0usize; 3];
    let mut vel_sq = 0.0;
    let mut count = 0usize;
    for ((t, &row), est) in track.time_s.iter().zip(&track.row).zip(&track.estimates) {
        if *t < t0 {
            continue;
        }
        let e = [est.euler.phi_rad, est.euler.theta_rad, est.euler.psi_rad];
        for a in 0..3 {
            let err = wrap_pi(e[a] - truth[a][row]);
            sq[a] += err * err;
            if err.abs() <= 3.0 * est.v_att_cov[(3 + a, 3 + a)].sqrt() {
                inside[a] += 1;
            }
        }
        vel_sq +=
            (est.v_ned_mps - nalgebra::Vector3::new(vn[row], ve[row], vd[row])).norm_squared();
        count += 1;
    }
    let n = count as f64;
    Errors {
        rms_deg: sq.map(|s| (s / n).sqrt().to_degrees()),
        inside_3sigma: inside.map(|i| i as f64 / n),
        vel_rms_mps: (vel_sq / n).sqrt(),
        rejected: track
            .gps_updates
            .iter()
            .filter(|(_, i)| !i.accepted)
            .count(),
    }
}

fn check(path: std::path::PathBuf) {
    let log = aerofit_flightlog::read(&path).unwrap_or_else(|e| panic!("{e}"));
    let e = errors(&log, 60.0);
    eprintln!(
        "{}: attitude rms {:?} deg, inside 3 sigma {:?}, velocity rms {:.3} m/s, {} GPS rejected",
        path.display(),
        e.rms_deg,
        e.inside_3sigma,
        e.vel_rms_mps,
        e.rejected
    );
    // A consumer MEMS IMU aided by GPS: roll and pitch to a few tenths of a degree, heading
    // to about a degree once the turns and accelerations make it observable.
    assert!(
        e.rms_deg[0] < 0.5 && e.rms_deg[1] < 0.5,
        "roll/pitch rms {:?}",
        e.rms_deg
    );
    assert!(e.rms_deg[2] < 3.0, "heading rms {}", e.rms_deg[2]);
    assert!(e.vel_rms_mps < 0.3, "velocity rms {}", e.vel_rms_mps);
    for a in 0..3 {
        assert!(
            e.inside_3sigma[a] >= 0.99,
            "axis {a}: only {:.3} inside 3 sigma",
            e.inside_3sigma[a]
        );
    }
    assert_eq!(e.rejected, 0, "no GPS fix of a clean flight is rejected");
}

#[test]
fn ins_tracks_truth_on_the_bundled_mixed_flight() {
    check(aerofit_testkit::bundled_flights_dir().join("us120_v19_mixed_wind5_turb.parquet"));
}

#[test]
fn ins_tracks_truth_on_an_independent_jsbsim_flight() {
    check(aerofit_testkit::jsbsim_flight("c172p_v50_mixed_wind5N"));
}

#[test]
fn ins_tracks_truth_on_a_jsbsim_flight_with_a_consumer_imu() {
    check(aerofit_testkit::jsbsim_flight(
        "us25e_v19_mixed_wind3N_turb",
    ));
}
