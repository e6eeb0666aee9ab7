#!/usr/bin/env python3
"""How well could any linear filter know the airspeed in Dryden turbulence? (issue 4)

An idealised reference for the air data filter's light-turbulence error, not part of the
build or the tests (needs python3 and numpy). It computes the error covariance of the
*optimal* linear Kalman filter for the longitudinal axis of a model file, on a problem
that is kinder than the real one in every way but one:

- the aircraft is exactly the linear model (no nonlinearity, no lateral coupling);
- the gusts are exactly the simulator's: Dryden u (first order) and w (second order),
  MIL-F-8785C low-altitude intensity and scale length at the given height and airspeed;
- the model's error is a stationary Gauss-Markov process whose spectrum is *measured*:
  the residual of the model against the truth states of a calm flight (`--calm`, the
  truth columns of an `aerofit simulate` log), split into a slow part (its 1 s moving
  mean) and a fast remainder, each with its standard deviation and 1/e correlation time;
- the sensors are white: gyro q and accelerometer x, z at the IMU rate, GPS velocity at
  5 Hz, Filter 1's pitch at 2.5 Hz, the elevator reading with white noise (the meta file
  next to the flight gives the numbers), and no offset unless `--surface-offset`;
- the mean wind is a random constant (`--known-mean-wind` makes it known).

The one way it is not kinder: it has no heading changes, which in a real flight also
expose the mean wind. With the mean wind known the number barely moves (0.352 against
0.356 m/s on the bundled Ultra Stick flight's calm twin), so this does not matter.

What it prints is sqrt(P) of the air-relative u, averaged from 30 s to the end: the RMS
airspeed error an optimal filter would have, if the world were this linear-Gaussian one.
It is a reference for how much of the filter's error is information and how much is
design, not a proof of a limit either way: the real model error is not stationary (it
peaks in turns and large inputs), and the real filter must stay consistent on flights it
was not tuned on.

Measured with models/ultrastick120_v19.json (Dryden light at 300 m: sigma_u 0.78 m/s,
L_u 305 m, 16 s at 19 m/s), the error spectrum taken from three calm flights:

| calm flight (`aerofit simulate --aircraft ultrastick120 --airspeed-mps 19 ...`) | RMS V |
|---|---|
| the bundled turbulent flight's twin: `--maneuver mixed --input-set holdout --duration-s 150 --seed 2119 --wind-ned 5,0,0` | 0.36 m/s |
| doublets: `--maneuver doublets --input-set holdout --duration-s 150 --seed 21` | 0.33 m/s |
| 45 deg turns: `--maneuver turns --duration-s 120 --seed 23` | 0.71 m/s |

The x-force error dominates: with it ten times smaller the first row reads 0.13 m/s.

With `--surface-offset` the elevator reading also has an unknown constant offset from the
identification flight's (the simulator draws the surface sensors' bias, std in the meta
file, for every flight; two draws differ by sqrt(2) of it), which the optimal filter
estimates as a constant state: the first row then reads 0.39 m/s. An offset the filter
models costs little; the air data filter's pitch-moment mean
(`aero_pitch_moment_mean_std_radps2`) is that state, as a pitch moment.

Usage: turbulence_bound.py MODEL.json CALM_FLIGHT.csv [--altitude-agl-m H]
       [--airspeed-mps V] [--model-error-scale S] [--known-mean-wind] [--surface-offset]
       [--w20-mps W] [--high-altitude-sigma-mps S]
"""
import argparse
import json
import os

import numpy as np

G0_MPS2 = 9.80665
FT_TO_M = 0.3048
KT_TO_MPS = 1852.0 / 3600.0
W20_LIGHT_KT = 15.0


def expm(m):
    """Matrix exponential by scaling and squaring of a 14-term Taylor series."""
    norm = np.linalg.norm(m, 1)
    s = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0 else 0
    x = m / 2**s
    e = np.eye(len(m))
    term = np.eye(len(m))
    for k in range(1, 14):
        term = term @ x / k
        e = e + term
    for _ in range(s):
        e = e @ e
    return e


def dryden_light(altitude_agl_m, w20_mps=W20_LIGHT_KT * KT_TO_MPS):
    """MIL-F-8785C low-altitude turbulence of wind speed `w20_mps` at 20 ft (light by
    default, 15 kt; moderate is 30 kt): (sigma_u, sigma_w [m/s], L_u, L_w [m])."""
    h_ft = min(max(altitude_agl_m / FT_TO_M, 10.0), 1000.0)
    sigma_w = 0.1 * w20_mps
    sigma_u = sigma_w / (0.177 + 0.000823 * h_ft) ** 0.4
    length_u_m = h_ft / (0.177 + 0.000823 * h_ft) ** 1.2 * FT_TO_M
    return sigma_u, sigma_w, length_u_m, h_ft * FT_TO_M


def load_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1)
    return {name: data[:, i] for i, name in enumerate(header)}


def hold_last(x):
    """Sparse column (rpm): hold the last sample."""
    out = x.copy()
    last = np.nan
    for i, v in enumerate(out):
        if np.isnan(v):
            out[i] = last
        else:
            last = v
    return out


def gauss_markov_fit(x, dt_s):
    """(std, 1/e correlation time [s]) of a residual series."""
    x = x - x.mean()
    ac = np.correlate(x, x, "full")[len(x) - 1:] / np.dot(x, x)
    return x.std(), max(np.argmax(ac < np.exp(-1)) * dt_s, dt_s)


def model_error_spectrum(model, flight):
    """Residual of the longitudinal rows u, w, q of `model` against a calm flight's truth:
    d/dt[u w q] - (A dx + B du + bias), with the full gravity g [-sin theta, ., cos theta]
    in place of A's small-angle theta column, as the filter does (thesis (3.43))."""
    trim = model["trim"]
    lon = model["longitudinal"]
    a, b, bias = np.array(lon["a"]), np.array(lon["b"]), np.array(lon["bias"])
    t = flight["time_s"]
    dt_s = t[1] - t[0]
    x = np.vstack([
        flight["truth_u_mps"] - trim["u_mps"],
        flight["truth_w_mps"] - trim["w_mps"],
        flight["truth_q_radps"],
        flight["truth_theta_rad"] - trim["theta_rad"],
    ]).T
    u = np.vstack([
        # A flight without the true surface (JSBSim's) gives its reading, noise and all.
        flight.get("truth_elevator_rad", flight["elevator_rad"]) - trim["elevator_rad"],
        hold_last(flight["rpm"]) - trim["rpm"],
    ]).T
    predicted = x[:, :3] @ a[:3, :3].T + u @ b[:3].T + bias[:3]
    theta = flight["truth_theta_rad"]
    phi = flight["truth_phi_rad"]
    predicted[:, 0] += -G0_MPS2 * (np.sin(theta) - np.sin(trim["theta_rad"]))
    predicted[:, 1] += G0_MPS2 * (np.cos(theta) * np.cos(phi)
                                  - np.cos(trim["theta_rad"]) * np.cos(trim["phi_rad"]))
    residual = np.gradient(x[:, :3], dt_s, axis=0) - predicted
    residual = residual[int(5.0 / dt_s):]  # skip the start
    residual = residual[~np.isnan(residual).any(axis=1)]
    window = int(round(1.0 / dt_s))
    parts = []
    for j in range(3):
        slow = np.convolve(residual[:, j], np.ones(window) / window, "same")
        parts.append((gauss_markov_fit(slow, dt_s), gauss_markov_fit(residual[:, j] - slow, dt_s)))
    return parts


def sensor_numbers(sensors):
    """The sidecar's IMU, GPS, surface and attitude noise, in the keys of `aerofit simulate`'s
    sidecars; a JSBSim flight's (flights/jsbsim) names them otherwise and is translated."""
    imu, gps, surfaces = sensors["imu"], sensors["gps"], sensors["surfaces"]
    att = sensors["ins_attitude"]
    if "gyro_white_std_radps" in imu:
        return imu, gps, surfaces, att
    return (
        {"gyro_white_std_radps": imu["gyro_white_noise_std_radps"],
         "accel_white_std_mps2": imu["accel_white_noise_std_mps2"],
         "accel_turn_on_bias_std_mps2": imu["accel_bias_turn_on_std_mps2"]},
        {"rate_hz": gps["rate_hz"],
         "vel_white_std_ne_mps": gps["velocity_white_noise_std_mps"]["north"],
         "vel_white_std_d_mps": gps["velocity_white_noise_std_mps"]["down"]},
        {"white_std_rad": surfaces["white_noise_std_rad"],
         "bias_std_rad": surfaces["constant_bias_std_rad"]},
        {"theta_std_rad": att["white_noise_std_rad"]["theta"]},
    )


def dryden_high_altitude(sigma_mps):
    """MIL-F-8785C above 2000 ft: one intensity for all components (read from its
    probability-of-exceedance table for the severity), L_u = 1750 ft, L_w = 875 ft."""
    return sigma_mps, sigma_mps, 1750.0 * FT_TO_M, 875.0 * FT_TO_M


def optimal_airspeed_sigma(model, meta, parts, dt_s, airspeed_mps, altitude_agl_m, scale,
                           known_mean_wind, surface_offset, w20_mps=W20_LIGHT_KT * KT_TO_MPS,
                           high_altitude_sigma_mps=None):
    a = np.array(model["longitudinal"]["a"])
    b = np.array(model["longitudinal"]["b"])
    trim = model["trim"]
    imu, gps, surfaces, att = sensor_numbers(meta["sensors"])
    if high_altitude_sigma_mps is None:
        sigma_u, sigma_w, length_u_m, length_w_m = dryden_light(altitude_agl_m, w20_mps)
    else:
        sigma_u, sigma_w, length_u_m, length_w_m = dryden_high_altitude(high_altitude_sigma_mps)
    names = ["ue", "we", "q", "theta", "mean_wind", "gust_u", "gust_w1", "gust_w2",
             "bx_slow", "bz_slow", "bm_slow", "bx_fast", "bz_fast", "bm_fast",
             "accel_bias_x", "accel_bias_z", "elevator_error", "elevator_offset"]
    n = len(names)
    ix = {k: i for i, k in enumerate(names)}
    f = np.zeros((n, n))
    q_cont = np.zeros(n)
    t_u, t_w = length_u_m / airspeed_mps, length_w_m / airspeed_mps
    # w gust, second-order Dryden (1 + sqrt(3) T s) / (1 + T s)^2: output C [x1, x2].
    c_w = np.array([1.0, np.sqrt(3.0) * t_w]) / t_w**2

    def air_relative_row(row):
        """A's row on the air-relative [u_a, w_a] = [ue - mean - gust_u, we - gust_w], q, theta."""
        r = np.zeros(n)
        r[ix["ue"]] += a[row, 0]
        r[ix["mean_wind"]] -= a[row, 0]
        r[ix["gust_u"]] -= a[row, 0]
        r[ix["we"]] += a[row, 1]
        r[ix["gust_w1"]] -= a[row, 1] * c_w[0]
        r[ix["gust_w2"]] -= a[row, 1] * c_w[1]
        r[ix["q"]] += a[row, 2]
        r[ix["theta"]] += a[row, 3]
        return r

    # Ground-relative velocity: the inertial acceleration is the model's, at the air-relative
    # state, plus its error.
    for row, state, axis in [(0, "ue", "x"), (1, "we", "z"), (2, "q", "m")]:
        f[ix[state]] = air_relative_row(row)
        f[ix[state], ix[f"b{axis}_slow"]] = 1.0
        f[ix[state], ix[f"b{axis}_fast"]] = 1.0
        f[ix[state], ix["elevator_error"]] = b[row, 0]
        f[ix[state], ix["elevator_offset"]] = b[row, 0]
    f[ix["theta"], ix["q"]] = 1.0

    def gauss_markov(name, std, tau_s):
        f[ix[name], ix[name]] = -1.0 / tau_s
        q_cont[ix[name]] = 2.0 * std**2 / tau_s

    gauss_markov("gust_u", sigma_u, t_u)
    f[ix["gust_w1"], ix["gust_w2"]] = 1.0
    f[ix["gust_w2"], ix["gust_w1"]] = -1.0 / t_w**2
    f[ix["gust_w2"], ix["gust_w2"]] = -2.0 / t_w
    # Unit white noise into x2 makes var(w) = C P C' with P from the Lyapunov equation
    # F P + P F' + e2 e2' = 0 of this companion form: P = diag(T^3/4, T/4).
    var_w_unit = c_w @ np.diag([t_w**3 / 4.0, t_w / 4.0]) @ c_w
    q_cont[ix["gust_w2"]] = sigma_w**2 / var_w_unit
    for axis, ((slow, tau_slow), (fast, tau_fast)) in zip("xzm", parts):
        gauss_markov(f"b{axis}_slow", scale * slow, tau_slow)
        gauss_markov(f"b{axis}_fast", scale * fast, tau_fast)
    gauss_markov("elevator_error", surfaces["white_std_rad"], dt_s)
    # Van Loan (1978): Phi and the discrete process noise of one step.
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = -f
    big[:n, n:] = np.diag(q_cont)
    big[n:, n:] = f.T
    e = expm(big * dt_s)
    phi = e[n:, n:].T
    q_d = phi @ e[:n, n:]

    def unit(name):
        r = np.zeros(n)
        r[ix[name]] = 1.0
        return r

    # The accelerometer feels the aerodynamic and thrust force: A's row without gravity and
    # without the kinematic part of the q column (-w_trim for x, +u_trim for z).
    h_fast, r_fast = [unit("q")], [imu["gyro_white_std_radps"] ** 2]
    for row, axis, kinematic in [(0, "x", -trim["w_mps"]), (1, "z", trim["u_mps"])]:
        h = air_relative_row(row)
        h[ix["theta"]] = 0.0
        h[ix["q"]] = a[row, 2] - kinematic
        h[ix[f"b{axis}_slow"]] = h[ix[f"b{axis}_fast"]] = 1.0
        h[ix["elevator_error"]] = b[row, 0]
        h[ix["elevator_offset"]] = b[row, 0]
        h[ix[f"accel_bias_{axis}"]] = 1.0
        h_fast.append(h)
        r_fast.append(imu["accel_white_std_mps2"] ** 2)
    h_gps = np.array([unit("ue"), unit("we")])
    r_gps = np.diag([gps["vel_white_std_ne_mps"] ** 2, gps["vel_white_std_d_mps"] ** 2])
    h_att, r_att = np.array([unit("theta")]), np.array([[att["theta_std_rad"] ** 2]])
    h_fast, r_fast = np.array(h_fast), np.diag(r_fast)
    # Start: the stationary covariance of the coloured processes, the INS's own accuracy,
    # the mean wind unknown to 5 m/s, and (`--surface-offset`) the elevator reading's
    # constant offset from the identification flight's: two independent draws of the
    # sensor's bias differ by sqrt(2) of its std.
    offset_std = np.sqrt(2.0) * surfaces["bias_std_rad"] if surface_offset else 0.0
    p_stat = np.zeros((n, n))
    for _ in range(5000):
        p_stat = phi @ p_stat @ phi.T + q_d
    p = p_stat.copy()
    for k, s in [("ue", 0.2), ("we", 0.2), ("q", 0.01), ("theta", 0.005),
                 ("mean_wind", 0.0 if known_mean_wind else 5.0),
                 ("accel_bias_x", imu["accel_turn_on_bias_std_mps2"]),
                 ("accel_bias_z", imu["accel_turn_on_bias_std_mps2"]),
                 ("elevator_offset", offset_std)]:
        p[ix[k], :] = p[:, ix[k]] = 0.0
        p[ix[k], ix[k]] = s**2

    def update(p, h, r):
        s = h @ p @ h.T + r
        k = np.linalg.solve(s, h @ p).T
        i_kh = np.eye(n) - k @ h
        return i_kh @ p @ i_kh.T + k @ r @ k.T  # Joseph form

    u_air = unit("ue") - unit("mean_wind") - unit("gust_u")
    sigma = []
    gps_every = int(round(1.0 / gps["rate_hz"] / dt_s))
    att_every = int(round(0.4 / dt_s))  # Filter 2's update period
    for k in range(int(150.0 / dt_s)):
        p = phi @ p @ phi.T + q_d
        p = update(p, h_fast, r_fast)
        if k % gps_every == 0:
            p = update(p, h_gps, r_gps)
        if k % att_every == 0:
            p = update(p, h_att, r_att)
        sigma.append(np.sqrt(u_air @ p @ u_air))
    return np.mean(sigma[int(30.0 / dt_s):]), sigma_u, length_u_m


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model")
    ap.add_argument("calm_flight", help="calm twin of the flight, CSV with truth columns")
    ap.add_argument("--altitude-agl-m", type=float, default=300.0)
    ap.add_argument("--airspeed-mps", type=float, default=None)
    ap.add_argument("--model-error-scale", type=float, default=1.0)
    ap.add_argument("--known-mean-wind", action="store_true")
    ap.add_argument("--w20-mps", type=float, default=W20_LIGHT_KT * KT_TO_MPS,
                    help="MIL-F-8785C wind speed at 20 ft (light 15 kt, the default; moderate 30 kt)")
    ap.add_argument("--high-altitude-sigma-mps", type=float, default=None,
                    help="above 2000 ft: the turbulence intensity (all components) instead of W20")
    ap.add_argument("--surface-offset", action="store_true",
                    help="the elevator reading has an unknown constant offset (a state)")
    args = ap.parse_args()
    model = json.load(open(args.model))
    meta = json.load(open(os.path.splitext(args.calm_flight)[0] + ".meta.json"))
    flight = load_csv(args.calm_flight)
    parts = model_error_spectrum(model, flight)
    for axis, unit_name, ((s, ts), (fs, tf)) in zip("xzm", ["m/s^2", "m/s^2", "rad/s^2"], parts):
        print(f"model error {axis}: slow {s:.3f} {unit_name} over {ts:.1f} s, "
              f"fast {fs:.3f} over {tf:.2f} s")
    airspeed = args.airspeed_mps or model["trim"]["airspeed_mps"]
    dt_s = flight["time_s"][1] - flight["time_s"][0]
    sigma, sigma_u, length_u = optimal_airspeed_sigma(
        model, meta, parts, dt_s, airspeed, args.altitude_agl_m, args.model_error_scale,
        args.known_mean_wind, args.surface_offset, args.w20_mps, args.high_altitude_sigma_mps)
    air = (f"W20 {args.w20_mps:.1f} m/s at {args.altitude_agl_m:.0f} m"
           if args.high_altitude_sigma_mps is None else "high altitude")
    print(f"Dryden {air}: sigma_u {sigma_u:.2f} m/s, "
          f"L_u {length_u:.0f} m ({length_u / airspeed:.1f} s at {airspeed:.1f} m/s)")
    print(f"optimal linear filter: RMS airspeed error {sigma:.3f} m/s (30 s to 150 s)")


if __name__ == "__main__":
    main()
