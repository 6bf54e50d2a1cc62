"""Explicit integrators for the mechanical sub-steps of FMUs (never for electrical states)."""


def rk4_second_order(acc, t: float, x: float, v: float, dt: float) -> tuple[float, float]:
    """One classical Runge-Kutta step of x' = v, v' = acc(t, x, v); returns (x, v) at t + dt."""
    a1 = acc(t, x, v)
    x2, v2 = x + 0.5 * dt * v, v + 0.5 * dt * a1
    a2 = acc(t + 0.5 * dt, x2, v2)
    x3, v3 = x + 0.5 * dt * v2, v + 0.5 * dt * a2
    a3 = acc(t + 0.5 * dt, x3, v3)
    x4, v4 = x + dt * v3, v + dt * a3
    a4 = acc(t + dt, x4, v4)
    return (x + dt / 6 * (v + 2 * v2 + 2 * v3 + v4),
            v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4))
