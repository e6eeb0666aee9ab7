"""The JSBSim c172p zoom-climb flight, c172p_v50_zoom: flight-log-v1 CSV and sidecar, with the
sensor models of the other flights in this folder (README.md): calm air, consumer IMU,
50 m/s at 1500 m; two pull-ups (pitch commanded to 35 and 45 deg) held until the airspeed
has fallen to 55% of the trim, each recovered in a -15 deg dive, then level flight with the
speed held on the throttle. Flown by simple pitch, bank and yaw-damper loops on JSBSim's
truth (a pilot, not anything under test).

    pip install jsbsim==1.3.3 numpy
    python3 flights/jsbsim/zoom_climb.py [SEED [NAME]]      # writes NAME.csv, NAME.meta.json
    aerofit convert NAME.csv -o flights/jsbsim/NAME.parquet

The sidecar is the c172p_v50_mixed_wind5N one's with this flight's notes, condition,
manoeuvres and sensor seed."""
import jsbsim, json, math, sys, csv, os
import numpy as np
FT = 0.3048
V0, H0 = 50.0, 1500.0
SEED = int(sys.argv[1]) if len(sys.argv) > 1 else 121
OUT = sys.argv[2] if len(sys.argv) > 2 else 'c172p_v50_zoom'
DURATION = 150.0
rng = np.random.default_rng(SEED)
fdm = jsbsim.FGFDMExec(None); fdm.set_debug_level(0); fdm.load_model('c172p'); fdm.set_dt(1 / 200)
fdm['ic/h-sl-ft'] = H0 / FT; fdm['ic/lat-geod-deg'] = 44.7258; fdm['ic/long-gc-deg'] = -93.0759
fdm['ic/psi-true-deg'] = 0; fdm['ic/vt-fps'] = V0 / FT; fdm['ic/gamma-deg'] = 0
fdm.run_ic(); fdm['propulsion/set-running'] = -1
fdm['simulation/do_simple_trim'] = 1
trim = {k: fdm[p] for k, p in [('elev', 'fcs/elevator-cmd-norm'), ('ail', 'fcs/aileron-cmd-norm'),
                               ('rud', 'fcs/rudder-cmd-norm'), ('thr', 'fcs/throttle-cmd-norm'),
                               ('theta', 'attitude/theta-rad')]}
trim_state = dict(alpha_rad=fdm['aero/alpha-rad'], theta_rad=fdm['attitude/theta-rad'],
                  elevator_rad=fdm['fcs/elevator-pos-rad'], aileron_rad=fdm['fcs/left-aileron-pos-rad'],
                  rudder_rad=fdm['fcs/rudder-pos-rad'], throttle=trim['thr'],
                  rpm=fdm['propulsion/engine/propeller-rpm'])
D = math.radians
# Sensor errors (the shared set's consumer grade).
gyro_bias = rng.normal(0, D(0.3), 3); accel_bias = rng.normal(0, 0.05, 3)
surf_bias = rng.normal(0, D(0.1), 3)
gm_pos = np.zeros(3); gm_std = np.array([1.5, 1.5, 3.0]); gm_tau = 100.0
gyro_drift = np.zeros(3); pitot = V0
rows = []
zooms = [(10.0, D(35)), (75.0, D(45))]
stage, zi, h_ref = -1, -1, H0
lat0, lon0 = 44.7258, -93.0759
n_steps = int(DURATION * 200)
for step in range(n_steps + 1):
    t = step / 200
    V = fdm['velocities/vt-fps'] * FT
    theta = fdm['attitude/theta-rad']; q = fdm['velocities/q-rad_sec']
    phi = fdm['attitude/phi-rad']; p = fdm['velocities/p-rad_sec']; r = fdm['velocities/r-rad_sec']
    h = fdm['position/h-sl-meters']; hdot = -fdm['velocities/v-down-fps'] * FT
    if zi + 1 < len(zooms) and t >= zooms[zi + 1][0]:
        zi += 1; stage = 0; t_zoom = t
    if stage == 0 and V < 0.55 * V0:
        stage = 1
    elif stage == 1 and V > 0.95 * V0:
        stage = 2; h_ref = h
    thr = trim['thr']
    if stage == 0:
        ramp = min(1.0, (t - t_zoom) / 2.0)
        theta_cmd = trim['theta'] + (zooms[zi][1] - trim['theta']) * ramp
    elif stage == 1:
        theta_cmd = D(-15)
    else:
        theta_cmd = trim['theta'] + max(-0.15, min(0.15, 0.01 * (h_ref - h) - 0.03 * hdot))
        thr = min(1.0, max(0.0, trim['thr'] + 0.05 * (V0 - V)))
    fdm['fcs/elevator-cmd-norm'] = max(-1, min(1, trim['elev'] + 2.0 * (theta - theta_cmd) + 1.0 * q))
    fdm['fcs/aileron-cmd-norm'] = max(-1, min(1, trim['ail'] - 1.0 * phi - 0.5 * p))
    fdm['fcs/rudder-cmd-norm'] = max(-1, min(1, trim['rud'] + 1.0 * r))
    fdm['fcs/throttle-cmd-norm'] = thr
    if step % 4 == 0:
        m = fdm['inertia/mass-slugs']
        f = np.array([fdm['forces/fbx-total-lbs'], fdm['forces/fby-total-lbs'], fdm['forces/fbz-total-lbs']]) / m * FT
        wi = np.array([fdm['velocities/pi-rad_sec'], fdm['velocities/qi-rad_sec'], fdm['velocities/ri-rad_sec']])
        gyro_drift = gyro_drift * math.exp(-0.02 / 300) + rng.normal(0, D(0.02) * math.sqrt(1 - math.exp(-0.04 / 300)), 3)
        gyro = wi + gyro_bias + gyro_drift + rng.normal(0, D(0.1), 3)
        accel = f + accel_bias + rng.normal(0, 0.05, 3)
        surf = np.array([fdm['fcs/elevator-pos-rad'], fdm['fcs/left-aileron-pos-rad'], fdm['fcs/rudder-pos-rad']])
        pitot += (V - pitot) * (1 - math.exp(-0.02 / 0.05))
        row = dict(time_s=round(t, 4), gyro_x_radps=gyro[0], gyro_y_radps=gyro[1], gyro_z_radps=gyro[2],
                   accel_x_mps2=accel[0], accel_y_mps2=accel[1], accel_z_mps2=accel[2],
                   elevator_rad=surf[0] + surf_bias[0] + rng.normal(0, D(0.25)),
                   aileron_rad=surf[1] + surf_bias[1] + rng.normal(0, D(0.25)),
                   rudder_rad=surf[2] + surf_bias[2] + rng.normal(0, D(0.25)),
                   throttle=thr)
        k = step // 4
        lat, lon = fdm['position/lat-geod-deg'], fdm['position/long-gc-deg']
        vn, ve, vd = (fdm['velocities/v-north-fps'] * FT, fdm['velocities/v-east-fps'] * FT, fdm['velocities/v-down-fps'] * FT)
        if k % 10 == 0:
            a = math.exp(-0.2 / gm_tau)
            gm_pos = gm_pos * a + rng.normal(0, 1, 3) * gm_std * math.sqrt(1 - a * a)
            err = gm_pos + rng.normal(0, 0.5, 3)
            rm = 6378137.0
            row.update(rpm=fdm['propulsion/engine/propeller-rpm'] + rng.normal(0, 10),
                       gps_lat_deg=lat + math.degrees(err[0] / rm),
                       gps_lon_deg=lon + math.degrees(err[1] / (rm * math.cos(math.radians(lat)))),
                       gps_alt_m=h + err[2], gps_vn_mps=vn + rng.normal(0, 0.1),
                       gps_ve_mps=ve + rng.normal(0, 0.1), gps_vd_mps=vd + rng.normal(0, 0.2))
        psi = fdm['attitude/psi-rad']
        wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi
        row.update(phi_rad=phi + rng.normal(0, D(0.2)), theta_rad=theta + rng.normal(0, D(0.2)),
                   psi_rad=wrap(psi + rng.normal(0, D(0.5))),
                   airspeed_mps=pitot + rng.normal(0, 0.3),
                   alpha_rad=fdm['aero/alpha-rad'] + rng.normal(0, D(0.3)),
                   beta_rad=fdm['aero/beta-rad'] + rng.normal(0, D(0.3)),
                   truth_airspeed_mps=V, truth_alpha_rad=fdm['aero/alpha-rad'], truth_beta_rad=fdm['aero/beta-rad'],
                   truth_u_mps=fdm['velocities/u-aero-fps'] * FT, truth_v_mps=fdm['velocities/v-aero-fps'] * FT,
                   truth_w_mps=fdm['velocities/w-aero-fps'] * FT,
                   truth_p_radps=p, truth_q_radps=q, truth_r_radps=r,
                   truth_phi_rad=phi, truth_theta_rad=theta, truth_psi_rad=wrap(psi),
                   truth_wind_n_mps=0.0, truth_wind_e_mps=0.0, truth_wind_d_mps=0.0,
                   truth_vn_mps=vn, truth_ve_mps=ve, truth_vd_mps=vd, truth_alt_m=h,
                   segment_id=0 if stage < 0 else -2)
        rows.append(row)
    fdm.run()
cols = ['time_s', 'gyro_x_radps', 'gyro_y_radps', 'gyro_z_radps', 'accel_x_mps2', 'accel_y_mps2', 'accel_z_mps2',
        'elevator_rad', 'aileron_rad', 'rudder_rad', 'rpm', 'throttle', 'gps_lat_deg', 'gps_lon_deg', 'gps_alt_m',
        'gps_vn_mps', 'gps_ve_mps', 'gps_vd_mps', 'phi_rad', 'theta_rad', 'psi_rad', 'airspeed_mps', 'alpha_rad',
        'beta_rad', 'truth_airspeed_mps', 'truth_alpha_rad', 'truth_beta_rad', 'truth_u_mps', 'truth_v_mps',
        'truth_w_mps', 'truth_p_radps', 'truth_q_radps', 'truth_r_radps', 'truth_phi_rad', 'truth_theta_rad',
        'truth_psi_rad', 'truth_wind_n_mps', 'truth_wind_e_mps', 'truth_wind_d_mps', 'truth_vn_mps', 'truth_ve_mps',
        'truth_vd_mps', 'truth_alt_m', 'segment_id']
with open(OUT + '.csv', 'w', newline='') as fh:
    w = csv.writer(fh); w.writerow(cols)
    for row in rows:
        w.writerow(['' if c not in row else (repr(float(row[c])) if isinstance(row[c], (float, np.floating)) else row[c]) for c in cols])
V = [r['truth_airspeed_mps'] for r in rows]; th = [math.degrees(r['truth_theta_rad']) for r in rows]
al = [math.degrees(r['truth_alpha_rad']) for r in rows]
print(f"{len(rows)} rows; V {min(V):.1f}-{max(V):.1f} m/s, pitch up to {max(th):.1f} deg, alpha up to {max(al):.1f} deg, end V {V[-1]:.1f}")
here = os.path.dirname(os.path.abspath(__file__))
meta = json.load(open(os.path.join(here, 'c172p_v50_mixed_wind5N.meta.json')))
meta['notes'] = ('JSBSim 1.3.3 simulation of the c172p at 50.0 m/s true airspeed in calm air: two zoom '
                 'climbs (pitch commanded to 35 and 45 deg) held until the airspeed fell to 55% of the '
                 'trim, each recovered in a -15 deg dive and level flight (flights/jsbsim/zoom_climb.py); '
                 'truth_* columns are simulation truth; consumer-grade sensors as in the other flights.')
meta['n_rows'] = len(rows); meta['duration_s'] = DURATION
meta['condition']['wind_ned_mps'] = [0.0, 0.0, 0.0]
meta['condition']['wind_speed_mps'] = 0.0; meta['condition']['wind_from_deg'] = None
meta['maneuver_settings'] = {'maneuvers': 'zoom-climb', 'zoom_start_s': [z[0] for z in zooms],
                             'pitch_cmd_rad': [z[1] for z in zooms], 'exit_airspeed_fraction': 0.55,
                             'dive_pitch_rad': D(-15), 'recovered_fraction': 0.95}
meta['maneuvers'] = []
meta['sensors']['grade'] = 'consumer'; meta['sensors']['seed'] = SEED
# The consumer IMU's block (the wind flight whose sidecar this is has the tactical one).
meta['sensors']['imu'] = json.load(open(os.path.join(here, 'us25e_v17_all.meta.json')))['sensors']['imu']
meta.pop('sensor_truth', None)
json.dump(meta, open(OUT + '.meta.json', 'w'), indent=1)
