"""IQN-ILS with QR updates against the least-squares formula it implements (numpy's lstsq)."""
import numpy as np

from cosim.coupling.acceleration import IQNILS


def reference_next(x, xt, scale, V, W, omega):
    """x_new = xt + W·α with α = argmin |V·α + r| (r = xt − x), all scaled; relaxation without columns."""
    r, xts = (xt - x) / scale, xt / scale
    if not V:
        return x + omega * (xt - x)
    alpha = np.linalg.lstsq(np.column_stack(V), -r, rcond=None)[0]
    return (xts + np.column_stack(W) @ alpha) * scale


def test_updated_factors_give_the_least_squares_step_over_several_time_steps():
    rng = np.random.default_rng(3)
    m, reuse = 40, 3
    acc = IQNILS(relaxation=0.2, reuse=reuse)
    old = []  # (V, W) of earlier steps, newest first
    scale = rng.uniform(0.5, 2.0, m)
    for step in range(6):
        if step == 2:  # an attempt that does not converge (no end_step): its columns are not reused
            acc.start_step()
            x = rng.normal(size=m)
            for _ in range(3):
                x = acc.next(x, rng.normal(size=m), scale)
        acc.start_step()
        V, W, prev = [], [], None
        x = rng.normal(size=m)
        for it in range(5):
            xt = rng.normal(size=m)  # an H that is not linear: every column is new information
            r, xts = (xt - x) / scale, xt / scale
            if prev is not None:
                V.insert(0, r - prev[0])
                W.insert(0, xts - prev[1])
            prev = (r, xts)
            allV = V + [c for Vo, _ in old for c in Vo]
            allW = W + [c for _, Wo in old for c in Wo]
            want = reference_next(x, xt, scale, allV[:m], allW[:m], 0.2)
            got = acc.next(x, xt, scale)
            assert np.allclose(got, want, rtol=1e-9, atol=1e-9), (step, it)
            x = got
        acc.end_step()
        old = ([(list(V), list(W))] + old)[:reuse]


def test_a_dependent_column_is_filtered_and_a_linear_fixed_point_converges():
    rng = np.random.default_rng(5)
    n = 8
    A = rng.normal(size=(n, n)) * 0.9  # spectral radius above 1: plain iteration diverges
    b = rng.normal(size=n)
    x_star = np.linalg.solve(np.eye(n) - A, b)
    acc = IQNILS(relaxation=0.1, reuse=0)
    acc.start_step()
    x = np.zeros(n)
    for k in range(n + 3):
        xt = A @ x + b
        if np.max(np.abs(xt - x)) < 1e-10:
            break
        x = acc.next(x, xt, np.ones(n))
    assert np.allclose(x, x_star, atol=1e-8), k
    # a repeated residual (a zero secant column) is dropped, not a division by zero
    acc.start_step()
    x = np.zeros(n)
    xt = A @ x + b
    acc.next(x, xt, np.ones(n))
    out = acc.next(x, xt, np.ones(n))
    assert np.all(np.isfinite(out))


def test_a_secant_column_in_the_span_of_the_others_is_refused_without_an_error():
    """Residuals in arithmetic progression make every secant column the same: the update must fall
    back to the filtered factorisation (scipy's qr_insert raises on a dependent column)."""
    rng = np.random.default_rng(7)
    n = 12
    r0, d = rng.normal(size=n), rng.normal(size=n)
    acc = IQNILS(relaxation=0.1, reuse=2)
    for step in range(3):
        acc.start_step()
        for k in range(4):
            x = rng.normal(size=n)
            out = acc.next(x, x + r0 + k * d, np.ones(n))
            assert np.all(np.isfinite(out))
        acc.end_step()
