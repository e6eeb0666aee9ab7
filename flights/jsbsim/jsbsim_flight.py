"""What the project's own JSBSim flights share (zoom_climb.py, moderate_turbulence.py,
identification.py): an aircraft distributed with JSBSim 1.3.3 (the c172p, or the J3Cub)
trimmed, the sensor models of the handed-over flights in this folder
(README.md, consumer grade), and the flight-log-v1 CSV and sidecar they are written as. A
flight script flies the aircraft with its own loops and calls `Sensors.sample` every fourth
200 Hz step (50 Hz logging); the random draws come in the order of the first such script,
so that its flight remakes bit for bit."""
import csv
import json
import math
import os

import jsbsim
import numpy as np

FT = 0.3048
LAT0, LON0 = 44.7258, -93.0759
D = math.radians
HERE = os.path.dirname(os.path.abspath(__file__))
COLUMNS = ['time_s', 'gyro_x_radps', 'gyro_y_radps', 'gyro_z_radps', 'accel_x_mps2', 'accel_y_mps2',
           'accel_z_mps2', 'elevator_rad', 'aileron_rad', 'rudder_rad', 'rpm', 'throttle', 'gps_lat_deg',
           'gps_lon_deg', 'gps_alt_m', 'gps_vn_mps', 'gps_ve_mps', 'gps_vd_mps', 'phi_rad', 'theta_rad',
           'psi_rad', 'airspeed_mps', 'alpha_rad', 'beta_rad', 'truth_airspeed_mps', 'truth_alpha_rad',
           'truth_beta_rad', 'truth_u_mps', 'truth_v_mps', 'truth_w_mps', 'truth_p_radps', 'truth_q_radps',
           'truth_r_radps', 'truth_phi_rad', 'truth_theta_rad', 'truth_psi_rad', 'truth_wind_n_mps',
           'truth_wind_e_mps', 'truth_wind_d_mps', 'truth_vn_mps', 'truth_ve_mps', 'truth_vd_mps',
           'truth_alt_m', 'segment_id']


def wrap(x):
    """An angle in [-pi, pi)."""
    return (x + math.pi) % (2 * math.pi) - math.pi


# The aircraft the scripts fly: the sidecar's description, and the surfaces' full travel at a
# normalised command of -1 [deg] (elevator, aileron, rudder; measured in JSBSim 1.3.3), by
# which the scripts turn surface degrees into commands.
AIRCRAFT = {
    'c172p': dict(description='Cessna 172P, the c172p model distributed with JSBSim',
                  travel_deg={'elevator': 28.0, 'aileron': 20.0, 'rudder': 16.0}),
    'J3Cub': dict(description='Piper J-3 Cub, the J3Cub model distributed with JSBSim',
                  travel_deg={'elevator': 8.0, 'aileron': 17.8, 'rudder': 29.8}),
}


def trimmed_c172p(v0_mps, h0_m):
    """`trimmed('c172p', ...)`."""
    return trimmed('c172p', v0_mps, h0_m)


def trimmed(aircraft, v0_mps, h0_m):
    """`aircraft` at `v0_mps` true airspeed and `h0_m`, heading north, trimmed straight and
    level (JSBSim's simple trim), engine running: (fdm, the trim commands, the trim state
    for the sidecar)."""
    fdm = jsbsim.FGFDMExec(None); fdm.set_debug_level(0); fdm.load_model(aircraft); fdm.set_dt(1 / 200)
    fdm['ic/h-sl-ft'] = h0_m / FT; fdm['ic/lat-geod-deg'] = LAT0; fdm['ic/long-gc-deg'] = LON0
    fdm['ic/psi-true-deg'] = 0; fdm['ic/vt-fps'] = v0_mps / FT; fdm['ic/gamma-deg'] = 0
    fdm.run_ic(); fdm['propulsion/set-running'] = -1
    fdm['simulation/do_simple_trim'] = 1
    trim = {k: fdm[p] for k, p in [('elev', 'fcs/elevator-cmd-norm'), ('ail', 'fcs/aileron-cmd-norm'),
                                   ('rud', 'fcs/rudder-cmd-norm'), ('thr', 'fcs/throttle-cmd-norm'),
                                   ('theta', 'attitude/theta-rad')]}
    trim_state = dict(alpha_rad=fdm['aero/alpha-rad'], beta_rad=fdm['aero/beta-rad'],
                      theta_rad=fdm['attitude/theta-rad'], phi_rad=fdm['attitude/phi-rad'],
                      elevator_rad=fdm['fcs/elevator-pos-rad'], aileron_rad=fdm['fcs/left-aileron-pos-rad'],
                      rudder_rad=fdm['fcs/rudder-pos-rad'], throttle=trim['thr'],
                      rpm=fdm['propulsion/engine/propeller-rpm'])
    return fdm, trim, trim_state


def pilot_view(fdm):
    """What the flight scripts' loops fly on, JSBSim's truth: airspeed [m/s], pitch, pitch
    rate, bank, roll and yaw rates [rad, rad/s], height [m] and climb rate [m/s]."""
    return (fdm['velocities/vt-fps'] * FT, fdm['attitude/theta-rad'], fdm['velocities/q-rad_sec'],
            fdm['attitude/phi-rad'], fdm['velocities/p-rad_sec'], fdm['velocities/r-rad_sec'],
            fdm['position/h-sl-meters'], -fdm['velocities/v-down-fps'] * FT)


def altitude_hold_pitch(trim, h_ref_m, h_m, hdot_mps):
    """The pitch attitude the flight scripts' altitude hold commands [rad]: the trim's, plus
    0.01 rad per metre below `h_ref_m` less 0.03 rad per m/s of climb, within +-0.15 rad."""
    return trim['theta'] + max(-0.15, min(0.15, 0.01 * (h_ref_m - h_m) - 0.03 * hdot_mps))


def speed_hold_throttle(trim, v0_mps, v_mps):
    """The throttle the flight scripts' speed hold commands: the trim's, plus 0.05 per m/s
    below `v0_mps`, within [0, 1]."""
    return min(1.0, max(0.0, trim['thr'] + 0.05 * (v0_mps - v_mps)))


def stick(trim, theta, q, phi, p, r, theta_cmd, phi_cmd=0.0, heading_hold=0.0):
    """The normalised elevator, aileron and rudder commands of the flight scripts' attitude
    loops on JSBSim's truth (a pilot, not anything under test), before any input is added
    and before the commands are limited to [-1, 1]: pitch to `theta_cmd`, bank to `phi_cmd`
    plus `heading_hold`, yaw rate damped."""
    return (trim['elev'] + 2.0 * (theta - theta_cmd) + 1.0 * q,
            trim['ail'] - 1.0 * (phi - phi_cmd - heading_hold) - 0.5 * p,
            trim['rud'] + 1.0 * r)


class Sensors:
    """The consumer-grade sensors of README.md, seeded: their turn-on errors are drawn here."""

    def __init__(self, rng, v0_mps):
        self.rng = rng
        self.gyro_bias = rng.normal(0, D(0.3), 3); self.accel_bias = rng.normal(0, 0.05, 3)
        self.surf_bias = rng.normal(0, D(0.1), 3)
        self.gm_pos = np.zeros(3); self.gm_std = np.array([1.5, 1.5, 3.0]); self.gm_tau = 100.0
        self.gyro_drift = np.zeros(3); self.pitot = v0_mps

    def sample(self, fdm, step, throttle, segment_id, still_air=False):
        """The log row at 200 Hz step `step` (a multiple of 4): every sensor, and the truth.
        In `still_air` (no wind or turbulence set) the true wind is 0, where JSBSim's total
        wind reads 1e-15 m/s of rounding."""
        rng, FTs = self.rng, FT
        t = step / 200
        V = fdm['velocities/vt-fps'] * FTs
        m = fdm['inertia/mass-slugs']
        f = np.array([fdm['forces/fbx-total-lbs'], fdm['forces/fby-total-lbs'], fdm['forces/fbz-total-lbs']]) / m * FTs
        wi = np.array([fdm['velocities/pi-rad_sec'], fdm['velocities/qi-rad_sec'], fdm['velocities/ri-rad_sec']])
        self.gyro_drift = self.gyro_drift * math.exp(-0.02 / 300) + rng.normal(0, D(0.02) * math.sqrt(1 - math.exp(-0.04 / 300)), 3)
        gyro = wi + self.gyro_bias + self.gyro_drift + rng.normal(0, D(0.1), 3)
        accel = f + self.accel_bias + rng.normal(0, 0.05, 3)
        surf = np.array([fdm['fcs/elevator-pos-rad'], fdm['fcs/left-aileron-pos-rad'], fdm['fcs/rudder-pos-rad']])
        self.pitot += (V - self.pitot) * (1 - math.exp(-0.02 / 0.05))
        row = dict(time_s=round(t, 4), gyro_x_radps=gyro[0], gyro_y_radps=gyro[1], gyro_z_radps=gyro[2],
                   accel_x_mps2=accel[0], accel_y_mps2=accel[1], accel_z_mps2=accel[2],
                   elevator_rad=surf[0] + self.surf_bias[0] + rng.normal(0, D(0.25)),
                   aileron_rad=surf[1] + self.surf_bias[1] + rng.normal(0, D(0.25)),
                   rudder_rad=surf[2] + self.surf_bias[2] + rng.normal(0, D(0.25)),
                   throttle=throttle)
        k = step // 4
        lat, lon = fdm['position/lat-geod-deg'], fdm['position/long-gc-deg']
        vn, ve, vd = (fdm['velocities/v-north-fps'] * FTs, fdm['velocities/v-east-fps'] * FTs, fdm['velocities/v-down-fps'] * FTs)
        h = fdm['position/h-sl-meters']
        if k % 10 == 0:
            a = math.exp(-0.2 / self.gm_tau)
            self.gm_pos = self.gm_pos * a + rng.normal(0, 1, 3) * self.gm_std * math.sqrt(1 - a * a)
            err = self.gm_pos + rng.normal(0, 0.5, 3)
            rm = 6378137.0
            row.update(rpm=fdm['propulsion/engine/propeller-rpm'] + rng.normal(0, 10),
                       gps_lat_deg=lat + math.degrees(err[0] / rm),
                       gps_lon_deg=lon + math.degrees(err[1] / (rm * math.cos(math.radians(lat)))),
                       gps_alt_m=h + err[2], gps_vn_mps=vn + rng.normal(0, 0.1),
                       gps_ve_mps=ve + rng.normal(0, 0.1), gps_vd_mps=vd + rng.normal(0, 0.2))
        phi, theta, psi = fdm['attitude/phi-rad'], fdm['attitude/theta-rad'], fdm['attitude/psi-rad']
        row.update(phi_rad=phi + rng.normal(0, D(0.2)), theta_rad=theta + rng.normal(0, D(0.2)),
                   psi_rad=wrap(psi + rng.normal(0, D(0.5))),
                   airspeed_mps=self.pitot + rng.normal(0, 0.3),
                   alpha_rad=fdm['aero/alpha-rad'] + rng.normal(0, D(0.3)),
                   beta_rad=fdm['aero/beta-rad'] + rng.normal(0, D(0.3)),
                   truth_airspeed_mps=V, truth_alpha_rad=fdm['aero/alpha-rad'], truth_beta_rad=fdm['aero/beta-rad'],
                   truth_u_mps=fdm['velocities/u-aero-fps'] * FTs, truth_v_mps=fdm['velocities/v-aero-fps'] * FTs,
                   truth_w_mps=fdm['velocities/w-aero-fps'] * FTs,
                   truth_p_radps=fdm['velocities/p-rad_sec'], truth_q_radps=fdm['velocities/q-rad_sec'],
                   truth_r_radps=fdm['velocities/r-rad_sec'],
                   truth_phi_rad=phi, truth_theta_rad=theta, truth_psi_rad=wrap(psi),
                   **{f'truth_wind_{axis}_mps': 0.0 if still_air else fdm[f'atmosphere/total-wind-{name}-fps'] * FTs
                      for axis, name in [('n', 'north'), ('e', 'east'), ('d', 'down')]},
                   truth_vn_mps=vn, truth_ve_mps=ve, truth_vd_mps=vd, truth_alt_m=h,
                   segment_id=segment_id)
        return row


def airframe(fdm, aircraft):
    """The sidecar's `aircraft`, `aircraft_model` and `airframe` blocks of the aircraft `fdm`
    flies, from JSBSim's own mass properties and metrics."""
    slug_ft2 = 14.5939029 * FT * FT
    return dict(aircraft=aircraft, aircraft_model=AIRCRAFT[aircraft]['description'],
                airframe={'mass_kg': fdm['inertia/mass-slugs'] * 14.5939029,
                          'inertia_kgm2': {k.capitalize(): fdm[f'inertia/{k}-slugs_ft2'] * slug_ft2
                                           for k in ('ixx', 'iyy', 'izz', 'ixz')}
                          | {'note': 'JSBSim body axes; JSBSim reports Ixz with the sign of its own '
                                     'inertia-tensor convention (see JSBSim docs)'},
                          'geometry': {'S_m2': fdm['metrics/Sw-sqft'] * FT * FT, 'b_m': fdm['metrics/bw-ft'] * FT,
                                       'cbar_m': fdm['metrics/cbarw-ft'] * FT}})


def write(out, rows, seed, duration_s, notes, **sidecar):
    """`out`.csv and `out`.meta.json: the sidecar is the c172p_v50_mixed_wind5N one's with
    the consumer IMU's block, this flight's notes, length and sensor seed, and `sidecar`'s
    top-level keys replaced (a `condition` or `trim` dict updates that block instead; another
    aircraft's comes from `airframe`)."""
    with open(out + '.csv', 'w', newline='') as fh:
        w = csv.writer(fh); w.writerow(COLUMNS)
        for row in rows:
            w.writerow(['' if c not in row else (repr(float(row[c])) if isinstance(row[c], (float, np.floating)) else row[c]) for c in COLUMNS])
    meta = json.load(open(os.path.join(HERE, 'c172p_v50_mixed_wind5N.meta.json')))
    meta['notes'] = notes
    meta['n_rows'] = len(rows); meta['duration_s'] = duration_s
    for key, value in sidecar.items():
        if key in ('condition', 'trim'):
            meta[key].update(value)
        else:
            meta[key] = value
    meta['sensors']['grade'] = 'consumer'; meta['sensors']['seed'] = seed
    meta['sensors']['imu'] = json.load(open(os.path.join(HERE, 'us25e_v17_all.meta.json')))['sensors']['imu']
    meta.pop('sensor_truth', None)
    json.dump(meta, open(out + '.meta.json', 'w'), indent=1)
