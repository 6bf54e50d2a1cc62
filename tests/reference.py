"""Monolithic quarter-car references, written from the papers' equations with scipy.

Independent of cosim's network kernel and masters: the equations of motion are
assembled here by hand (001 paper eqs. 5-6 with an inerter in the mass matrix;
004 paper eqs. 4-6 for the damper-inerter series branch) and solved exactly
(matrix exponential for the linear cases) or with tight-tolerance ODE
integration and event location (the switching skyhook damper).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm


def parallel(ms, mu, k, c, b, kt, z_road, t):
    """S1/S2 quarter car, road step z_road at t = 0: returns body acceleration and deflection at ``t``.

    State (x_s, x_u, v_s, v_u); M = [[ms+b, -b], [-b, mu+b]].
    """
    M = np.array([[ms + b, -b], [-b, mu + b]])
    K = np.array([[k, -k], [-k, k + kt]])
    C = np.array([[c, -c], [-c, c]])
    Mi = np.linalg.inv(M)
    A = np.zeros((5, 5))  # last state is the constant road height
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -Mi @ K
    A[2:4, 2:4] = -Mi @ C
    A[2:4, 4] = Mi @ np.array([0.0, kt])
    return _free_response(A, np.array([0, 0, 0, 0, z_road], dtype=float), t)


def _free_response(A, x0, t):
    """Exact response of x' = A x from x0 on the uniform grid t; returns (body acc, x_s - x_u)."""
    Phi = expm(A * (t[1] - t[0]))
    X = np.empty((len(t), len(x0)))
    X[0] = x0
    for n in range(1, len(t)):
        X[n] = Phi @ X[n - 1]
    return (A @ X.T).T[:, 2], X[:, 0] - X[:, 1]


def series(ms, mu, k, c, b, kt, z_road, t):
    """Spring k parallel to damper c in series with inerter b (004 Fig. 6), road step z_road at t = 0.

    State (x_s, x_u, v_s, v_u, v_p): the massless node p between damper and inerter obeys
    c (v_s - v_p) = b (a_p - a_u).
    """
    A = np.zeros((6, 6))
    # x_s' = v_s, x_u' = v_u
    A[0, 2] = A[1, 3] = 1.0
    # ms a_s = -k (x_s - x_u) - c (v_s - v_p)
    A[2, :] = np.array([-k, k, -c, 0, c, 0]) / ms
    # mu a_u = k (x_s - x_u) + c (v_s - v_p) + kt (z - x_u)
    A[3, :] = np.array([k, -k - kt, c, 0, -c, kt]) / mu
    # a_p = a_u + c (v_s - v_p) / b
    A[4, :] = A[3, :] + np.array([0, 0, c, 0, -c, 0]) / b
    return _free_response(A, np.array([0, 0, 0, 0, 0, z_road], dtype=float), t)


def skyhook(ms, mu, k, c_max, c_min, b, kt, z_road, t):
    """Two-state skyhook (001 eq. 7) with a parallel inerter; switching located by events."""
    M = np.array([[ms + b, -b], [-b, mu + b]])
    Mi = np.linalg.inv(M)

    def rhs(_, y, c):
        xs, xu, vs, vu = y
        f_s = -k * (xs - xu) - c * (vs - vu)
        f = np.array([f_s, -f_s + kt * (z_road - xu)])
        a = Mi @ f
        return [vs, vu, a[0], a[1]]

    def mode(y):
        return c_max if y[2] * (y[2] - y[3]) > 0 else c_min

    def ev_vs(_, y, c):
        return y[2]

    def ev_rel(_, y, c):
        return y[2] - y[3]

    ev_vs.terminal = ev_rel.terminal = True
    y = np.zeros(4)
    t0 = t[0]
    # at t = 0+ the velocities are zero: the accelerations decide the sign of v_s (v_s - v_u)
    a0 = np.array(rhs(0, y, c_min))[2:]
    c = c_max if a0[0] * (a0[0] - a0[1]) > 0 else c_min
    pieces = []
    for _ in range(100000):
        sol = solve_ivp(rhs, (t0, t[-1]), y, args=(c,), events=(ev_vs, ev_rel), dense_output=True,
                        rtol=1e-10, atol=1e-12, max_step=1e-3, method="DOP853")
        pieces.append((sol.t[0], sol.t[-1], sol.sol, c))
        if sol.status != 1:
            break
        t_ev = sol.t[-1]
        y_ev = sol.sol(t_ev)
        # just past the switching surface: the new mode, then restart off the surface
        delta = 1e-9
        y_probe = y_ev + delta * np.array(rhs(t_ev, y_ev, c))
        c = mode(y_probe)
        y = y_ev + delta * np.array(rhs(t_ev, y_ev, c))
        t0 = t_ev + delta
    Y = np.empty((len(t), 4))
    acc = np.empty(len(t))
    for n, tn in enumerate(t):
        for a, b_, f, cc in pieces:
            if a - 1e-9 <= tn <= b_ + 1e-9:
                Y[n] = f(min(max(tn, a), b_))
                break
        acc[n] = rhs(tn, Y[n], mode(Y[n]))[2]
    return acc, Y[:, 0] - Y[:, 1]


def transfer_acc_road(ms, mu, k, c, b, kt, omega):
    """Body acceleration per unit road displacement, S1/S2 quarter car, at ω [rad/s]."""
    H = np.empty(len(omega), dtype=complex)
    for i, w in enumerate(omega):
        s = 1j * w
        Z = np.array([[ms * s**2 + (b * s**2 + c * s + k), -(b * s**2 + c * s + k)],
                      [-(b * s**2 + c * s + k), mu * s**2 + (b * s**2 + c * s + k) + kt]])
        X = np.linalg.solve(Z, np.array([0.0, kt]))
        H[i] = s**2 * X[0]
    return H


def liftoff(ms, mu, k, c, kt, F_static, z_road, t):
    """S1 quarter car whose tyre cannot pull (total load F_static + kt (z - x_u) clipped at 0)."""

    def rhs(_, y):
        xs, xu, vs, vu = y
        fs = -k * (xs - xu) - c * (vs - vu)
        ft = max(kt * (z_road - xu), -F_static)
        return [vs, vu, fs / ms, (-fs + ft) / mu]

    sol = solve_ivp(rhs, (t[0], t[-1]), np.zeros(4), t_eval=t, rtol=1e-10, atol=1e-12, max_step=2e-4,
                    method="LSODA")
    acc = np.array([rhs(0, y)[2] for y in sol.y.T])
    return acc, sol.y[0] - sol.y[1]


def one_wheel_train(q1: dict, q2: dict, t, z_rail=0.001, f_body=0.0, ms=3500.0, mb=250.0, mw=350.0,
                    kw=8e9, cw=6.7e5):
    """000 paper one-wheel train (body, bogie, wheel, rail contact) from step inputs at t = 0.

    ``q1``/``q2``: {"network": "S1"|"S2"|"S3", "k", "c", "b"} for body-bogie and bogie-wheel.
    S2 puts b in the mass matrix; S3 (spring || damper-inerter series) adds the velocity of the
    node between damper and inerter as a state.  Returns (body displacement, body acceleration).
    """
    series = [q for q in (q1, q2) if q["network"] == "S3"]
    n = 6 + len(series)  # zs zb zw vs vb vw [vp ...]

    def rhs(y):
        z, v = y[0:3], y[3:6]
        vp = list(y[6:])
        M = np.diag([ms, mb, mw]).astype(float)
        f = np.array([f_body, 0.0, kw * (z_rail - z[2]) - cw * v[2]])
        pending = []
        for q, (top, bot) in ((q1, (0, 1)), (q2, (1, 2))):
            d, dv = z[top] - z[bot], v[top] - v[bot]
            k, c, b = q["k"], q["c"], q.get("b", 0.0)
            if q["network"] == "S3":
                p = vp.pop(0)
                fs = k * d + c * (v[top] - p)  # spring + damper force, tension positive
                f[top] -= fs
                f[bot] += fs
                pending.append((top, bot, c, b, v[top] - p))
            else:
                fs = k * d + c * dv
                f[top] -= fs
                f[bot] += fs
                if q["network"] == "S2":
                    M[top, top] += b
                    M[bot, bot] += b
                    M[top, bot] -= b
                    M[bot, top] -= b
        a = np.linalg.solve(M, f)
        # node between damper and inerter: c (v_top - v_p) = b (a_p - a_bottom)
        ap = [a[bot] + c * rel / b for top, bot, c, b, rel in pending]
        return np.concatenate([v, a, ap])

    # linear: the system matrix column by column, with the constant inputs as an extra state
    A = np.zeros((n + 1, n + 1))
    base = rhs(np.zeros(n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        A[:n, j] = rhs(e) - base
    A[:n, n] = base
    Phi = expm(A * (t[1] - t[0]))
    X = np.empty((len(t), n + 1))
    X[0] = np.concatenate([np.zeros(n), [1.0]])
    for i in range(1, len(t)):
        X[i] = Phi @ X[i - 1]
    acc = (A @ X.T).T[:, 3]
    return X[:, 0], acc
