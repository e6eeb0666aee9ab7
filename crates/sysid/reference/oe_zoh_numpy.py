#!/usr/bin/env python3
"""A plain output-error fit in numpy, as the speed reference for `aerofit identify`.

The bench `identify` times both axes of the bundled Ultra Stick 120 identification flight
(`flights/us120_v19_id.parquet`, first 120 s, 50 Hz) on one core. This script fits the same
record the way a page of numpy does: each axis's linear model x' = A x + B u + b with the
kinematic row held, discretised with the inputs held over each sample (zero-order hold),
the states measured (u, w from airspeed and alpha; v from airspeed and beta), the whole record
as one maneuver with its own initial state and bias, Gauss-Newton on forward-difference
sensitivities (every perturbed model simulated at once), R re-estimated from the residuals
at each iteration. It has none of the tool's extras: no maneuver split, accelerometer
outputs, input delays, coloured-residual standard errors, or convergence safeguards.

Run from the repository root (needs numpy and pyarrow; not part of the test suite):

    python3 crates/sysid/reference/oe_zoh_numpy.py

It prints the time per axis and in all (one process, numpy's own threads limited to one), the
iterations, and the fitted A and B beside the bundled model's, so the two fits can be seen
to describe the same aircraft.
"""

import json
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

FLIGHT = "flights/us120_v19_id.parquet"
MODEL = "models/ultrastick120_v19.json"
DURATION_S = 120.0
QUIET_S = 2.0  # the flight's lead-in before the first input, for the trim
MAX_ITERATIONS = 30
REL_COST_TOL = 1e-6


def expm(m):
    """exp(m) for a stack of square matrices: scaling and squaring, Taylor to order 12."""
    norm = np.abs(m).sum(axis=-2).max()
    s = max(0, int(np.ceil(np.log2(max(norm, 1e-300) / 0.5))))
    a = m / 2.0**s
    out = np.broadcast_to(np.eye(m.shape[-1]), m.shape).copy()
    term = out.copy()
    for k in range(1, 13):
        term = term @ a / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def discretise(a, b, bias, dt):
    """Phi, Gamma and the bias term of the zero-order hold, stacked over the first axis."""
    nb, n, m = b.shape
    z = np.zeros((nb, n + m + 1, n + m + 1))
    z[:, :n, :n] = a
    z[:, :n, n : n + m] = b
    z[:, :n, n + m] = bias
    e = expm(z * dt)
    return e[:, :n, :n], e[:, :n, n : n + m], e[:, :n, n + m]


def simulate(a, b, bias, x0, u, dt):
    """States (batch, N, n) of every model in the stack from its x0, under the inputs u."""
    phi, gamma, g = discretise(a, b, bias, dt)
    forced = np.einsum("bij,tj->tbi", gamma, u) + g  # (N, batch, n)
    x = x0.copy()
    out = np.empty((u.shape[0],) + x0.shape)
    phi_t = np.transpose(phi, (0, 2, 1))
    for k in range(u.shape[0]):
        out[k] = x
        x = np.einsum("bj,bji->bi", x, phi_t) + forced[k]
    return np.transpose(out, (1, 0, 2))


def fit_axis(z, u, dt, kinematic_row):
    """Output-error fit of A (rows but the kinematic one), B (same rows), bias and x0."""
    n, m = z.shape[1], u.shape[1]
    free_rows = [i for i in range(n) if i != kinematic_row[0]]

    def unpack(theta):
        nb = theta.shape[0]
        a = np.zeros((nb, n, n))
        b = np.zeros((nb, n, m))
        bias = np.zeros((nb, n))
        a[:, kinematic_row[0], :] = kinematic_row[1]
        k = 0
        for i in free_rows:
            a[:, i, :] = theta[:, k : k + n]
            k += n
        for i in free_rows:
            b[:, i, :] = theta[:, k : k + m]
            k += m
        bias[:, free_rows] = theta[:, k : k + len(free_rows)]
        k += len(free_rows)
        x0 = theta[:, k : k + n]
        return a, b, bias, x0

    n_theta = len(free_rows) * (n + m + 1) + n
    theta = np.zeros(n_theta)
    # Start: A from a least-squares fit of the measured state derivatives (equation error).
    xdot = np.gradient(z, dt, axis=0)
    reg = np.hstack([z, u, np.ones((z.shape[0], 1))])
    coef, *_ = np.linalg.lstsq(reg, xdot, rcond=None)
    k = 0
    for i in free_rows:
        theta[k : k + n] = coef[:n, i]
        k += n
    for i in free_rows:
        theta[k : k + m] = coef[n : n + m, i]
        k += m
    theta[k : k + len(free_rows)] = coef[n + m, free_rows]
    k += len(free_rows)
    theta[k : k + n] = z[0]
    r = np.var(z, axis=0)
    cost_before = np.inf
    for iteration in range(1, MAX_ITERATIONS + 1):
        h = 1e-6 * np.maximum(np.abs(theta), 1e-3)
        batch = np.vstack([theta, theta + np.diag(h)])
        y = simulate(*unpack(batch), u, dt)
        v = z - y[0]
        r = np.mean(v**2, axis=0)
        cost = 0.5 * z.shape[0] * np.sum(np.log(r))
        sens = (y[1:] - y[0]) / h[:, None, None]  # (n_theta, N, n)
        s = sens.reshape(n_theta, -1).T * (1.0 / np.sqrt(np.tile(r, z.shape[0])))[:, None]
        w = (v / np.sqrt(r)).reshape(-1)
        info = s.T @ s
        step = np.linalg.solve(info, s.T @ w)
        theta = theta + step
        if abs(cost_before - cost) < REL_COST_TOL * abs(cost):
            break
        cost_before = cost
    a, b, *_ = unpack(theta[None, :])
    return a[0], b[0], iteration


def held(x):
    """A sparse column (rpm comes at 5 Hz) held from each reading to the next."""
    x = x.copy()
    for k in range(1, len(x)):
        if np.isnan(x[k]):
            x[k] = x[k - 1]
    return x


def main():
    table = pq.read_table(FLIGHT)
    d = {c: np.asarray(table[c]) for c in table.column_names}
    keep = d["time_s"] <= DURATION_S + 1e-9
    d = {c: x[keep] for c, x in d.items()}
    dt = float(np.median(np.diff(d["time_s"])))
    quiet = d["time_s"] < QUIET_S
    speed, alpha, beta = d["airspeed_mps"], d["alpha_rad"], d["beta_rad"]
    theta0 = float(np.mean(d["theta_rad"][quiet]))
    axes = {
        "longitudinal": (
            np.column_stack(
                [speed * np.cos(alpha), speed * np.sin(alpha), d["gyro_y_radps"], d["theta_rad"]]
            ),
            np.column_stack([d["elevator_rad"], held(d["rpm"])]),
            (3, np.array([0.0, 0.0, 1.0, 0.0])),
        ),
        "lateral": (
            np.column_stack([speed * np.sin(beta), d["gyro_x_radps"], d["gyro_z_radps"], d["phi_rad"]]),
            np.column_stack([d["aileron_rad"], d["rudder_rad"]]),
            (3, np.array([0.0, 1.0, np.tan(theta0), 0.0])),
        ),
    }
    model = json.load(open(MODEL))
    total = 0.0
    for name, (z, u, kin) in axes.items():
        z = z - z[quiet].mean(axis=0)
        u = u - u[quiet].mean(axis=0)
        t0 = time.perf_counter()
        a, b, iterations = fit_axis(z, u, dt, kin)
        elapsed = time.perf_counter() - t0
        total += elapsed
        print(f"{name}: {1e3 * elapsed:.0f} ms, {iterations} Gauss-Newton iterations")
        np.set_printoptions(precision=3, suppress=True, linewidth=120)
        print("  A (numpy)\n", a, "\n  A (aerofit, models/)\n", np.array(model[name]["a"]))
        print("  B (numpy)\n", b, "\n  B (aerofit, models/)\n", np.array(model[name]["b"]))
    print(f"both axes: {1e3 * total:.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
