"""A JSBSim identification flight of the c172p (or the J3Cub) at any airspeed, in calm air, in
the design of the handed-over c172p_v45_all and c172p_v60_all (README.md in this folder, "How
they were made"): 10 s hands-off at trim, then open-loop windows (2 s lead-in, the input on
top of the trim controls, an 8 s free response) of elevator, aileron and rudder doublets and
3-2-1-1s (c172p 3 deg; J3Cub 1 / 2.5 / 5 deg, about the same shares of its travel; doublet
pulses 0.5 / 1.0 / 1.0 s, 3-2-1-1 unit 0.3 / 0.5 / 0.5 s) and a 10 s
throttle step of 0.05, then the doublets and 3-2-1-1s again with reversed sign. Between
windows the loops of moderate_turbulence.py bring the aircraft back to trim speed, height and
wings level (at least 10 s). A window is cut short past 45 deg of bank or 20 deg of pitch
change (`aborted`). Flown at 1500 m, the other c172p flights' height. It gives the speeds the
handed-over flights leave out (a 50 m/s model for the 50 m/s flights).

    pip install jsbsim==1.3.3 numpy
    python3 flights/jsbsim/identification.py V_MPS [SEED [NAME]] [--aircraft c172p|J3Cub]
    aerofit convert NAME.csv -o flights/jsbsim/NAME.parquet

NAME defaults to c172p_v<V>_all (j3cub_v<V>_all), SEED to 100 + V."""
import argparse
import math

import numpy as np
from jsbsim_flight import (AIRCRAFT, D, LAT0, LON0, Sensors, airframe, altitude_hold_pitch, pilot_view,
                           speed_hold_throttle, stick, trimmed, wrap, write)

ARGS = argparse.ArgumentParser()
ARGS.add_argument('v_mps', type=float)
ARGS.add_argument('seed', type=int, nargs='?')
ARGS.add_argument('name', nargs='?')
ARGS.add_argument('--aircraft', default='c172p', choices=sorted(AIRCRAFT))
ARGS = ARGS.parse_args()
V0, CRAFT = ARGS.v_mps, ARGS.aircraft
SEED = ARGS.seed if ARGS.seed is not None else 100 + int(round(V0))
OUT = ARGS.name or f'{CRAFT.lower()}_v{int(round(V0))}_all'
H0, DURATION, QUIET_S, LEAD_S, FREE_S, RECOVERY_MIN_S = 1500.0, 300.0, 10.0, 2.0, 8.0, 10.0
THROTTLE_STEP = {'c172p': 0.05, 'J3Cub': 0.1}[CRAFT]
THROTTLE_S = 10.0
AMPLITUDE_DEG = {'c172p': {'elevator': 3.0, 'aileron': 3.0, 'rudder': 3.0},
                 'J3Cub': {'elevator': 2.0, 'aileron': 2.5, 'rudder': 5.0}}[CRAFT]
DOUBLET_S = {'elevator': 0.5, 'aileron': 1.0, 'rudder': 1.0}
PULSE_3211_S = {'elevator': 0.3, 'aileron': 0.5, 'rudder': 0.5}
TRAVEL_DEG = AIRCRAFT[CRAFT]['travel_deg']
AXES = ('elevator', 'aileron', 'rudder')
PLAN = ([('doublet', a, 1.0) for a in AXES] + [('3211', a, 1.0) for a in AXES]
        + [('step', 'throttle', 1.0)] + [('doublet', a, -1.0) for a in AXES]
        + [('3211', a, -1.0) for a in AXES])


def input_value(kind, axis, t_in):
    """The input at `t_in` s into it, in units of the amplitude (None once it has ended)."""
    if kind == 'doublet':
        p = DOUBLET_S[axis]
        return 1.0 if t_in < p else -1.0 if t_in < 2 * p else None
    if kind == '3211':
        p = PULSE_3211_S[axis]
        for end, v in ((3, 1.0), (5, -1.0), (6, 1.0), (7, -1.0)):
            if t_in < end * p:
                return v
        return None
    return 1.0 if t_in < THROTTLE_S else None


def input_length(kind, axis):
    return {'doublet': 2 * DOUBLET_S.get(axis, 0), '3211': 7 * PULSE_3211_S.get(axis, 0),
            'step': THROTTLE_S}[kind]


rng = np.random.default_rng(SEED)
fdm, trim, trim_state = trimmed(CRAFT, V0, H0)
trim_state.update(calibrated_airspeed_mps=fdm['velocities/vc-fps'] * 0.3048,
                  qbar_pa=fdm['aero/qbar-psf'] * 47.880258)
sensors = Sensors(rng, V0)
rows, maneuvers = [], []
# State machine: 'quiet' (hands-off), 'window' k (open loop), 'recovery' (loops).
mode, mode_start, k_plan, theta_window = 'quiet', 0.0, 0, trim['theta']
for step in range(int(DURATION * 200) + 1):
    t = step / 200
    V, theta, q, phi, p, r, h, hdot = pilot_view(fdm)
    psi = fdm['attitude/psi-rad']
    cmd = {'elevator': trim['elev'], 'aileron': trim['ail'], 'rudder': trim['rud'], 'throttle': trim['thr']}
    segment = 0
    if mode == 'quiet' and t >= QUIET_S:
        mode, mode_start, theta_window = 'window', t, theta
    elif mode == 'recovery' and t - mode_start >= RECOVERY_MIN_S and abs(V - V0) < 0.5 \
            and abs(phi) < D(2) and abs(h - H0) < 10.0 and abs(q) < D(1) and k_plan < len(PLAN):
        mode, mode_start, theta_window = 'window', t, theta
    if mode == 'window':
        kind, axis, sign = PLAN[k_plan]
        t_in = t - mode_start - LEAD_S
        length = input_length(kind, axis)
        aborted = abs(phi) > D(45) or abs(theta - theta_window) > D(20)
        if aborted or t_in >= length + FREE_S:
            maneuvers.append({'id': k_plan + 1, 'kind': kind, 'axis': axis, 'sign': sign,
                              't_start_s': mode_start, 't_input_s': mode_start + LEAD_S, 't_end_s': t,
                              'amplitude': THROTTLE_STEP if kind == 'step' else D(AMPLITUDE_DEG[axis]),
                              'amplitude_unit': '' if kind == 'step' else 'rad',
                              'pulse_s': THROTTLE_S if kind == 'step' else
                              (DOUBLET_S if kind == 'doublet' else PULSE_3211_S)[axis],
                              'input_length_s': length, 'aborted': aborted,
                              'description': 'open loop on top of the trim controls, then free response'})
            mode, mode_start, k_plan = 'recovery', t, k_plan + 1
        else:
            segment = k_plan + 1
            v = input_value(kind, axis, t_in) if t_in >= 0 else None
            if v is not None and kind == 'step':
                cmd['throttle'] += sign * THROTTLE_STEP * v
            elif v is not None:
                cmd[axis] += sign * D(AMPLITUDE_DEG[axis]) * v / D(TRAVEL_DEG[axis])
    if mode == 'recovery':
        segment = -1
        heading_hold = max(-D(15), min(D(15), 1.0 * wrap(0.0 - psi)))
        cmd['throttle'] = speed_hold_throttle(trim, V0, V)
        cmd['elevator'], cmd['aileron'], cmd['rudder'] = stick(
            trim, theta, q, phi, p, r, altitude_hold_pitch(trim, H0, h, hdot), heading_hold=heading_hold)
    for axis in AXES:
        fdm[f'fcs/{axis}-cmd-norm'] = max(-1, min(1, cmd[axis]))
    fdm['fcs/throttle-cmd-norm'] = min(1.0, max(0.0, cmd['throttle']))
    if step % 4 == 0:
        rows.append(sensors.sample(fdm, step, fdm['fcs/throttle-cmd-norm'], segment, still_air=True))
    fdm.run()
Vs = [r['truth_airspeed_mps'] for r in rows]
print(f"{len(rows)} rows; {len(maneuvers)} windows ({sum(m['aborted'] for m in maneuvers)} aborted); "
      f"V {min(Vs):.1f}-{max(Vs):.1f} m/s")
write(OUT, rows, SEED, DURATION,
      f'JSBSim 1.3.3 simulation of the {CRAFT} at {V0:.1f} m/s true airspeed at 1500 m in calm air: '
      'identification windows in the design of c172p_v45_all (flights/jsbsim/identification.py); '
      'truth_* columns are simulation truth; consumer-grade sensors as in the other flights.',
      **(airframe(fdm, CRAFT) if CRAFT != 'c172p' else {}),
      trim=dict(trim_state, airspeed_mps=V0, height_m=H0),
      condition={'wind_ned_mps': [0.0, 0.0, 0.0], 'wind_speed_mps': 0.0, 'wind_from_deg': None,
                 'turbulence': 'none', 'turbulence_model': None, 'turbulence_w20_mps': None,
                 'turbulence_seed': None,
                 'start': {'lat_deg': LAT0, 'lon_deg': LON0, 'height_m': H0, 'heading_rad': 0.0}},
      maneuver_settings={'maneuvers': 'all', 'amplitude_rad': {a: D(x) for a, x in AMPLITUDE_DEG.items()},
                         'amplitude_throttle': THROTTLE_STEP, 'doublet_pulse_s': DOUBLET_S,
                         'pulse_3211_s': PULSE_3211_S, 'quiet_s': QUIET_S, 'free_response_s': FREE_S,
                         'recovery_min_s': RECOVERY_MIN_S},
      maneuvers=maneuvers)
