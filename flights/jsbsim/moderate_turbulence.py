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

`--aircraft J3Cub --airspeed-mps 28` flies the Piper J-3 Cub instead (the doublets scaled to
its surfaces' travel: 2 / 3.5 / 9 deg), named j3cub_v28_mixed_moderate_turb by default.

The sidecar is the c172p_v50_mixed_wind5N one's with this flight's notes, condition,
manoeuvres and sensor seed."""
import argparse, math
import numpy as np
from jsbsim_flight import (AIRCRAFT, D, FT, LAT0, LON0, Sensors, airframe, altitude_hold_pitch, pilot_view,
                           speed_hold_throttle, stick, trimmed, wrap, write)
ARGS = argparse.ArgumentParser()
ARGS.add_argument('seed', type=int, nargs='?', default=131)
ARGS.add_argument('name', nargs='?')
# `calm` flies the same inputs in still air (the calm twin turbulence_bound.py measures the
# model's error on).
ARGS.add_argument('air', nargs='?', choices=['calm', 'turbulent'], default='turbulent')
ARGS.add_argument('--aircraft', default='c172p', choices=sorted(AIRCRAFT))
ARGS.add_argument('--airspeed-mps', type=float, default=50.0)
ARGS = ARGS.parse_args()
CRAFT, V0, H0 = ARGS.aircraft, ARGS.airspeed_mps, 1500.0
WIND_N, W20_MPS, SEVERITY, TURB_SEED = -5.0, 15.0, 4, 31
SEED = ARGS.seed
OUT = ARGS.name or f'{CRAFT.lower()}_v{int(round(V0))}_mixed_moderate_turb'
CALM = ARGS.air == 'calm'
if CALM:
    WIND_N, W20_MPS, SEVERITY = 0.0, 0.0, 0
DURATION = 300.0
rng = np.random.default_rng(SEED)
fdm, trim, trim_state = trimmed(CRAFT, V0, H0)
trim_state.update(calibrated_airspeed_mps=fdm['velocities/vc-fps'] * FT,
                  qbar_pa=fdm['aero/qbar-psf'] * 47.880258)
# The wind and the turbulence come on after the trim (a wind from the north blows south).
fdm['atmosphere/wind-north-fps'] = WIND_N / FT
fdm['atmosphere/turb-type'] = 3 if W20_MPS > 0 else 0  # MIL-F-8785C Dryden ("milspec")
fdm['atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps'] = W20_MPS / FT
fdm['atmosphere/turbulence/milspec/severity'] = SEVERITY
fdm['atmosphere/randomseed'] = TURB_SEED
sensors = Sensors(rng, V0)
rows = []
# Doublets of the surface amplitudes and pulse lengths below, and 70 s turns of one full
# circle and a little more.
DOUBLET_S = {'elevator': 1.0, 'aileron': 1.5, 'rudder': 1.5}
AMPLITUDE = {'c172p': {'elevator': D(3), 'aileron': D(4), 'rudder': D(5)},
             'J3Cub': {'elevator': D(2), 'aileron': D(3.5), 'rudder': D(9)}}[CRAFT]
TRAVEL = {axis: D(deg) for axis, deg in AIRCRAFT[CRAFT]['travel_deg'].items()}
events = [(15.0, 'doublet', 'elevator'), (30.0, 'doublet', 'aileron'), (45.0, 'doublet', 'rudder'),
          (60.0, 'turn', D(30)), (140.0, 'doublet', 'elevator'), (155.0, 'doublet', 'aileron'),
          (170.0, 'doublet', 'rudder'), (185.0, 'turn', D(-30)), (265.0, 'doublet', 'elevator'),
          (280.0, 'doublet', 'rudder')]
h_ref, psi_ref = H0, 0.0
n_steps = int(DURATION * 200)
for step in range(n_steps + 1):
    t = step / 200
    V, theta, q, phi, p, r, h, hdot = pilot_view(fdm)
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
    theta_cmd = altitude_hold_pitch(trim, h_ref, h, hdot)
    thr = speed_hold_throttle(trim, V0, V)
    heading_hold = 0.0 if phi_cmd != 0.0 or segment > 0 else max(-D(15), min(D(15), 1.0 * wrap(psi_ref - psi)))
    if phi_cmd != 0.0:
        psi_ref = psi
    # Elevator, aileron and rudder in degrees of surface through JSBSim's normalised commands
    # (over the surfaces' full travel, `jsbsim_flight.AIRCRAFT`).
    elev, ail, rud = stick(trim, theta, q, phi, p, r, theta_cmd, phi_cmd, heading_hold)
    fdm['fcs/elevator-cmd-norm'] = max(-1, min(1, elev - extra['elevator'] / TRAVEL['elevator']))
    fdm['fcs/aileron-cmd-norm'] = max(-1, min(1, ail + extra['aileron'] / TRAVEL['aileron']))
    fdm['fcs/rudder-cmd-norm'] = max(-1, min(1, rud + extra['rudder'] / TRAVEL['rudder']))
    fdm['fcs/throttle-cmd-norm'] = thr
    if step % 4 == 0:
        rows.append(sensors.sample(fdm, step, thr, segment, still_air=CALM))
    fdm.run()
V = [r['truth_airspeed_mps'] for r in rows]; al = [math.degrees(r['truth_alpha_rad']) for r in rows]
wn = np.array([r['truth_wind_n_mps'] for r in rows]); wd = np.array([r['truth_wind_d_mps'] for r in rows])
print(f"{len(rows)} rows; V {min(V):.1f}-{max(V):.1f} m/s, alpha {min(al):.1f} to {max(al):.1f} deg, "
      f"gust 1-sigma north {wn.std():.2f} m/s, down {wd.std():.2f} m/s")
write(OUT, rows, SEED, DURATION,
      f'JSBSim 1.3.3 simulation of the {CRAFT} at {V0:.1f} m/s true airspeed at 1500 m in a 5 m/s wind '
      'from the north and moderate MIL-F-8785C Dryden turbulence: elevator, aileron and rudder '
      'doublets and two 360 deg turns at 30 deg of bank (flights/jsbsim/moderate_turbulence.py); '
      'truth_* columns are simulation truth; consumer-grade sensors as in the other flights.',
      **(airframe(fdm, CRAFT) if CRAFT != 'c172p' else {}),
      trim=dict(trim_state, height_m=H0, **({'airspeed_mps': V0} if CRAFT != 'c172p' else {})),
      condition={'wind_ned_mps': [WIND_N, 0.0, 0.0], 'wind_speed_mps': abs(WIND_N),
                 'wind_from_deg': 0.0, 'turbulence': 'moderate',
                 'turbulence_model': 'MIL-F-8785C Dryden (JSBSim milspec)',
                 'turbulence_w20_mps': W20_MPS, 'turbulence_severity': SEVERITY,
                 'turbulence_seed': TURB_SEED,
                 'start': {'lat_deg': LAT0, 'lon_deg': LON0, 'height_m': H0, 'heading_rad': 0.0}},
      maneuver_settings={'maneuvers': 'mixed', 'doublet_pulse_s': DOUBLET_S,
                         'amplitude_rad': AMPLITUDE, 'bank_rad': D(30)},
      maneuvers=[{'id': k + 1, 'kind': kind, 't_start_s': t0,
                  ('axis' if kind == 'doublet' else 'bank_rad'): arg}
                 for k, (t0, kind, arg) in enumerate(events)])
