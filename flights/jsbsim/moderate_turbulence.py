"""A JSBSim c172p flight in moderate Dryden turbulence, c172p_v50_mixed_moderate_turb:
flight-log-v1 CSV and sidecar, with the sensor models of the other flights in this folder
(README.md) and of zoom_climb.py: consumer IMU, 50 m/s at 1500 m (the height the c172p
identification flights were flown at: the models are not corrected for density) in a 5 m/s
wind from the north, JSBSim's MIL-F-8785C Dryden turbulence of probability of exceedance
1e-3 (moderate; above 2000 ft its intensity is the severity's, about 3 m/s, with 533 m scale
lengths; W20 = 15 m/s, 30 kt, would set it below 1000 ft). Elevator, aileron and rudder doublets on top
of simple attitude loops on JSBSim's truth (a pilot, not anything under test), and two
360 deg turns at 30 deg of bank.

    pip install jsbsim==1.3.3 numpy
    python3 flights/jsbsim/moderate_turbulence.py [SEED [NAME [calm]]]  # NAME.csv, NAME.meta.json
    aerofit convert NAME.csv -o flights/jsbsim/NAME.parquet

The sidecar is the c172p_v50_mixed_wind5N one's with this flight's notes, condition,
manoeuvres and sensor seed."""
import jsbsim, json, math, sys, csv, os
import numpy as np
FT = 0.3048
V0, H0 = 50.0, 1500.0
WIND_N, W20_MPS, SEVERITY, TURB_SEED = -5.0, 15.0, 4, 31
SEED = int(sys.argv[1]) if len(sys.argv) > 1 else 131
OUT = sys.argv[2] if len(sys.argv) > 2 else 'c172p_v50_mixed_moderate_turb'
# `calm` flies the same inputs in still air (the calm twin turbulence_bound.py measures the
# model's error on).
if len(sys.argv) > 3 and sys.argv[3] == 'calm':
    WIND_N, W20_MPS, SEVERITY = 0.0, 0.0, 0
DURATION = 300.0
rng = np.random.default_rng(SEED)
fdm = jsbsim.FGFDMExec(None); fdm.set_debug_level(0); fdm.load_model('c172p'); fdm.set_dt(1 / 200)
fdm['ic/h-sl-ft'] = H0 / FT; fdm['ic/lat-geod-deg'] = 44.7258; fdm['ic/long-gc-deg'] = -93.0759
fdm['ic/psi-true-deg'] = 0; fdm['ic/vt-fps'] = V0 / FT; fdm['ic/gamma-deg'] = 0
fdm.run_ic(); fdm['propulsion/set-running'] = -1
fdm['simulation/do_simple_trim'] = 1
# The wind and the turbulence come on after the trim (a wind from the north blows south).
fdm['atmosphere/wind-north-fps'] = WIND_N / FT
fdm['atmosphere/turb-type'] = 3 if W20_MPS > 0 else 0  # MIL-F-8785C Dryden ("milspec")
fdm['atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps'] = W20_MPS / FT
fdm['atmosphere/turbulence/milspec/severity'] = SEVERITY
fdm['atmosphere/randomseed'] = TURB_SEED
trim = {k: fdm[p] for k, p in [('elev', 'fcs/elevator-cmd-norm'), ('ail', 'fcs/aileron-cmd-norm'),
                               ('rud', 'fcs/rudder-cmd-norm'), ('thr', 'fcs/throttle-cmd-norm'),
                               ('theta', 'attitude/theta-rad')]}
trim_state = dict(alpha_rad=fdm['aero/alpha-rad'], theta_rad=fdm['attitude/theta-rad'],
                  elevator_rad=fdm['fcs/elevator-pos-rad'], aileron_rad=fdm['fcs/left-aileron-pos-rad'],
                  rudder_rad=fdm['fcs/rudder-pos-rad'], throttle=trim['thr'],
                  rpm=fdm['propulsion/engine/propeller-rpm'],
                  calibrated_airspeed_mps=fdm['velocities/vc-fps'] * FT,
                  qbar_pa=fdm['aero/qbar-psf'] * 47.880258)
D = math.radians
# Sensor errors (the shared set's consumer grade).
gyro_bias = rng.normal(0, D(0.3), 3); accel_bias = rng.normal(0, 0.05, 3)
surf_bias = rng.normal(0, D(0.1), 3)
gm_pos = np.zeros(3); gm_std = np.array([1.5, 1.5, 3.0]); gm_tau = 100.0
gyro_drift = np.zeros(3); pitot = V0
rows = []
# (start s, kind, axis or bank): doublets of 2 s pulses... see DOUBLET_S; turns of 360 deg.
DOUBLET_S = {'elevator': 1.0, 'aileron': 1.5, 'rudder': 1.5}
AMPLITUDE = {'elevator': D(3), 'aileron': D(4), 'rudder': D(5)}
events = [(15.0, 'doublet', 'elevator'), (30.0, 'doublet', 'aileron'), (45.0, 'doublet', 'rudder'),
          (60.0, 'turn', D(30)), (140.0, 'doublet', 'elevator'), (155.0, 'doublet', 'aileron'),
          (170.0, 'doublet', 'rudder'), (185.0, 'turn', D(-30)), (265.0, 'doublet', 'elevator'),
          (280.0, 'doublet', 'rudder')]
h_ref, psi_ref = H0, 0.0
lat0, lon0 = 44.7258, -93.0759
n_steps = int(DURATION * 200)
for step in range(n_steps + 1):
    t = step / 200
    V = fdm['velocities/vt-fps'] * FT
    theta = fdm['attitude/theta-rad']; q = fdm['velocities/q-rad_sec']
    phi = fdm['attitude/phi-rad']; p = fdm['velocities/p-rad_sec']; r = fdm['velocities/r-rad_sec']
    h = fdm['position/h-sl-meters']; hdot = -fdm['velocities/v-down-fps'] * FT
    psi = fdm['attitude/psi-rad']
    extra = {'elevator': 0.0, 'aileron': 0.0, 'rudder': 0.0}
    phi_cmd, segment = 0.0, -2
    for k_ev, (t0, kind, arg) in enumerate(events):
        if kind == 'doublet' and t0 <= t < t0 + 2 * DOUBLET_S[arg]:
            extra[arg] = AMPLITUDE[arg] * (1.0 if t < t0 + DOUBLET_S[arg] else -1.0)
            segment = k_ev + 1
        if kind == 'turn' and t0 <= t < t0 + 70.0:
            phi_cmd = arg * min(1.0, (t - t0) / 4.0, (t0 + 70.0 - t) / 4.0)
            segment = k_ev + 1
    theta_cmd = trim['theta'] + max(-0.15, min(0.15, 0.01 * (h_ref - h) - 0.03 * hdot))
    thr = min(1.0, max(0.0, trim['thr'] + 0.05 * (V0 - V)))
    wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi
    heading_hold = 0.0 if phi_cmd != 0.0 or segment > 0 else max(-D(15), min(D(15), 1.0 * wrap(psi_ref - psi)))
    if phi_cmd != 0.0:
        psi_ref = psi
    # Elevator, aileron and rudder in degrees of surface through JSBSim's normalised commands
    # (the c172p's full travel about 28, 20 and 16 deg).
    fdm['fcs/elevator-cmd-norm'] = max(-1, min(1, trim['elev'] + 2.0 * (theta - theta_cmd) + 1.0 * q - extra['elevator'] / D(28)))
    fdm['fcs/aileron-cmd-norm'] = max(-1, min(1, trim['ail'] - 1.0 * (phi - phi_cmd - heading_hold) - 0.5 * p + extra['aileron'] / D(20)))
    fdm['fcs/rudder-cmd-norm'] = max(-1, min(1, trim['rud'] + 1.0 * r + extra['rudder'] / D(16)))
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
                   truth_wind_n_mps=fdm['atmosphere/total-wind-north-fps'] * FT,
                   truth_wind_e_mps=fdm['atmosphere/total-wind-east-fps'] * FT,
                   truth_wind_d_mps=fdm['atmosphere/total-wind-down-fps'] * FT,
                   truth_vn_mps=vn, truth_ve_mps=ve, truth_vd_mps=vd, truth_alt_m=h,
                   segment_id=segment)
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
V = [r['truth_airspeed_mps'] for r in rows]; al = [math.degrees(r['truth_alpha_rad']) for r in rows]
wn = np.array([r['truth_wind_n_mps'] for r in rows]); wd = np.array([r['truth_wind_d_mps'] for r in rows])
print(f"{len(rows)} rows; V {min(V):.1f}-{max(V):.1f} m/s, alpha {min(al):.1f} to {max(al):.1f} deg, "
      f"gust 1-sigma north {wn.std():.2f} m/s, down {wd.std():.2f} m/s")
here = os.path.dirname(os.path.abspath(__file__))
meta = json.load(open(os.path.join(here, 'c172p_v50_mixed_wind5N.meta.json')))
meta['notes'] = ('JSBSim 1.3.3 simulation of the c172p at 50.0 m/s true airspeed at 1500 m in a 5 m/s wind '
                 'from the north and moderate MIL-F-8785C Dryden turbulence: elevator, aileron and rudder '
                 'doublets and two 360 deg turns at 30 deg of bank (flights/jsbsim/moderate_turbulence.py); '
                 'truth_* columns are simulation truth; consumer-grade sensors as in the other flights.')
meta['n_rows'] = len(rows); meta['duration_s'] = DURATION
meta['trim'].update(trim_state, height_m=H0)
meta['condition']['start']['height_m'] = H0
meta['condition'].update({'wind_ned_mps': [WIND_N, 0.0, 0.0], 'wind_speed_mps': abs(WIND_N),
                          'wind_from_deg': 0.0, 'turbulence': 'moderate',
                          'turbulence_model': 'MIL-F-8785C Dryden (JSBSim milspec)',
                          'turbulence_w20_mps': W20_MPS, 'turbulence_severity': SEVERITY,
                          'turbulence_seed': TURB_SEED})
meta['maneuver_settings'] = {'maneuvers': 'mixed', 'doublet_pulse_s': DOUBLET_S,
                             'amplitude_rad': AMPLITUDE, 'bank_rad': D(30)}
meta['maneuvers'] = [{'id': k + 1, 'kind': kind, 't_start_s': t0,
                      ('axis' if kind == 'doublet' else 'bank_rad'): arg} for k, (t0, kind, arg) in enumerate(events)]
meta['sensors']['grade'] = 'consumer'; meta['sensors']['seed'] = SEED
# The consumer IMU's block (the wind flight whose sidecar this is has the tactical one).
meta['sensors']['imu'] = json.load(open(os.path.join(here, 'us25e_v17_all.meta.json')))['sensors']['imu']
meta.pop('sensor_truth', None)
json.dump(meta, open(OUT + '.meta.json', 'w'), indent=1)
