"""The time grid and where in a step inputs are used (issue 15).

A free mass driven through ``F_ext`` by another FMU (the C ``gain``, y = K·u, fed by a sine
source) against the analytic response x(t) = A/(m ω²)·(ω t − sin ω t): a run whose step does not
divide it lands on its stop time, and ``F_ext`` (a force by its unit) is given at mid-step like
the port forces, so the error falls as h²."""
import json

import numpy as np
import pytest

from cosim.errors import CosimError
from cosim.logs import read
from cosim.run import simulate

M, A, FREQ = 10.0, 100.0, 1.0
W = 2 * np.pi * FREQ


def exact(t):
    return A / (M * W * W) * (W * t - np.sin(W * t))


def _driven_mass(tmp_path, c_fmu_files, built_fmus, stop, h, algorithm="auto"):
    orch = {"description": "a free mass pushed by another FMU's output", "stop_time": stop, "step_size": h,
            "algorithm": {"name": algorithm},
            "instances": {"drive": {"fmu": str(c_fmu_files["gain"]),
                                    "parameters": {"K": 1.0, "enable": True, "sign": 1}},
                          "body": {"fmu": str(built_fmus["mass"]), "parameters": {"m": M}}},
            "connections": [{"from": "drive.y", "to": "body.F_ext"}],
            "sources": {"push": {"to": "drive.u", "kind": "sine", "value": A, "frequency": FREQ}}}
    p = tmp_path / f"driven_{algorithm}_{stop}_{h}.json"
    p.write_text(json.dumps(orch))
    out = p.with_suffix(".mcap")
    simulate(p, output=out)
    return read(out)


@pytest.mark.parametrize("algorithm", ["auto", "jacobi", "implicit"])
def test_a_step_that_does_not_divide_the_run_lands_on_the_stop_time(tmp_path, c_fmu_files, built_fmus, algorithm):
    whole = _driven_mass(tmp_path, c_fmu_files, built_fmus, 1.06, 0.01, algorithm)
    cut = _driven_mass(tmp_path, c_fmu_files, built_fmus, 1.055, 0.01, algorithm)
    assert cut.time[-1] == pytest.approx(1.055, abs=1e-12) and cut.time.size == whole.time.size
    x_cut, x_whole = cut["body.top.z.x"], whole["body.top.z.x"]
    assert np.array_equal(x_cut[:-1], x_whole[:-1])  # the same run up to the last whole step
    err_cut = abs(x_cut[-1] - exact(1.055))
    err_whole = np.abs(x_whole[-2:] - exact(whole.time[-2:]))
    assert err_cut <= 1.1 * err_whole.max()  # the short step is as accurate as a whole one


def test_a_fixed_step_fmu_refuses_a_short_last_step(tmp_path, c_fmu_files, built_fmus):
    orch = {"stop_time": 1.05, "step_size": 0.1,
            "instances": {"lag": {"fmu": str(c_fmu_files["lag"])}}, "connections": [],
            "sources": {"u": {"to": "lag.u", "kind": "constant", "value": 1.0}}}
    p = tmp_path / "lag.json"
    p.write_text(json.dumps(orch))
    with pytest.raises(CosimError, match=r"not a whole number of steps.*lag cannot change its step size.*1 or 1\.1 s"):
        simulate(p, log=False)


def test_f_ext_driven_by_another_fmu_is_second_order(tmp_path, c_fmu_files, built_fmus):
    errs = []
    for h in (0.01, 0.005, 0.0025):
        d = _driven_mass(tmp_path, c_fmu_files, built_fmus, 2.0, h)
        errs.append(np.max(np.abs(d["body.top.z.x"] - exact(d.time))))
    assert errs[0] / errs[1] > 3.6 and errs[1] / errs[2] > 3.6, errs  # O(h²); an end-of-step force gives 2
    assert errs[0] < 0.01 * A / (M * W * W), errs  # 1 % of the amplitude at 100 steps per period
