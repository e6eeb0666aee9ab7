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
import math, sys
import numpy as np
from jsbsim_flight import D, FT, Sensors, altitude_hold_pitch, pilot_view, speed_hold_throttle, stick, trimmed_c172p, write
V0, H0 = 50.0, 1500.0
SEED = int(sys.argv[1]) if len(sys.argv) > 1 else 121
OUT = sys.argv[2] if len(sys.argv) > 2 else 'c172p_v50_zoom'
DURATION = 150.0
rng = np.random.default_rng(SEED)
fdm, trim, trim_state = trimmed_c172p(V0, H0)
sensors = Sensors(rng, V0)
rows = []
zooms = [(10.0, D(35)), (75.0, D(45))]
stage, zi, h_ref = -1, -1, H0
n_steps = int(DURATION * 200)
for step in range(n_steps + 1):
    t = step / 200
    V, theta, q, phi, p, r, h, hdot = pilot_view(fdm)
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
        theta_cmd = altitude_hold_pitch(trim, h_ref, h, hdot)
        thr = speed_hold_throttle(trim, V0, V)
    for axis, command in zip(('elevator', 'aileron', 'rudder'), stick(trim, theta, q, phi, p, r, theta_cmd)):
        fdm[f'fcs/{axis}-cmd-norm'] = max(-1, min(1, command))
    fdm['fcs/throttle-cmd-norm'] = thr
    if step % 4 == 0:
        rows.append(sensors.sample(fdm, step, thr, 0 if stage < 0 else -2, still_air=True))
    fdm.run()
V = [r['truth_airspeed_mps'] for r in rows]; th = [math.degrees(r['truth_theta_rad']) for r in rows]
al = [math.degrees(r['truth_alpha_rad']) for r in rows]
print(f"{len(rows)} rows; V {min(V):.1f}-{max(V):.1f} m/s, pitch up to {max(th):.1f} deg, alpha up to {max(al):.1f} deg, end V {V[-1]:.1f}")
write(OUT, rows, SEED, DURATION,
      'JSBSim 1.3.3 simulation of the c172p at 50.0 m/s true airspeed in calm air: two zoom '
      'climbs (pitch commanded to 35 and 45 deg) held until the airspeed fell to 55% of the '
      'trim, each recovered in a -15 deg dive and level flight (flights/jsbsim/zoom_climb.py); '
      'truth_* columns are simulation truth; consumer-grade sensors as in the other flights.',
      condition={'wind_ned_mps': [0.0, 0.0, 0.0], 'wind_speed_mps': 0.0, 'wind_from_deg': None},
      maneuver_settings={'maneuvers': 'zoom-climb', 'zoom_start_s': [z[0] for z in zooms],
                         'pitch_cmd_rad': [z[1] for z in zooms], 'exit_airspeed_fraction': 0.55,
                         'dive_pitch_rad': D(-15), 'recovered_fraction': 0.95},
      maneuvers=[])
