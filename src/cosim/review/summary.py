"""The summary of a run as ``cosim run`` prints it: steps, coupling, step control, energy, and each
output's min, max and RMS (over time: a run by tolerance logs uneven steps)."""
from __future__ import annotations

from cosim.execution.observers import RunStats
from cosim.logs import read
from cosim.review import analysis
from cosim.run import RunResult


def _step_lines(s: RunStats) -> list[str]:
    if s.tolerance is None:
        return [f"tolerance ignored: {s.pinned}"] if s.pinned else []
    top = sorted(s.worst.items(), key=lambda kv: -kv[1])[:3]
    lines = [f"step control: tolerance {s.tolerance:g}, {s.steps} steps of {s.h_min:.3g}–{s.h_max:.3g} s, "
             f"{s.rejected} rejected; error at most {s.max_error:.3g} × tolerance, on average "
             f"{s.error_sum / max(s.sim_time, 1e-300):.3g} (see master.h, master.step_error)"]
    if top:
        lines.append(f"limiting inputs: {', '.join(f'{n} ({c} steps)' for n, c in top)}")
    if s.no_rollback:
        lines.append(f"note: {s.no_rollback}")
    return lines


def _energy_lines(s: RunStats, o) -> list[str]:
    """The coupling energy monitor's verdict: the element whose coupling created the most energy."""
    if not s.energy:
        return []
    worst = s.energy[0]
    line = (f"coupling energy: at most {100 * worst['ratio']:.3g} % of the energy crossing an element "
            f"({worst['element']}: {worst['energy']:.4g} J of {worst['crossed']:.4g} J; "
            f"threshold {100 * o.energy_warning:g} %, see master.coupling_energy.*)")
    out = [line]
    over = [e for e in s.energy if e["ratio"] > o.energy_warning]
    if over:
        out.append(f"warning: the coupling of {', '.join(e['element'] for e in over)} created more energy than "
                   f"the threshold: a smaller step_size or the implicit master will help")
    return out


def summary(result: RunResult) -> str:
    """Human summary: the run, its coupling, and each output's min / max / RMS."""

    s, o = result.stats, result.orchestration
    how = {"auto": "auto (Gauss-Seidel, impedance coupling)"}.get(o.algorithm, o.algorithm)
    if o.impedance and o.algorithm != "auto":
        how += " with impedance coupling"
    steps = f"{s.steps} steps by tolerance" if s.tolerance is not None else f"{s.steps} steps of {o.step_size:g} s"
    lines = [f"{o.path.name}: {steps} with {how} "
             f"(extrapolation order {o.extrapolation}), {s.wall_time:.3f} s wall, "
             f"{s.us_per_step:.1f} µs/step, real-time factor {s.real_time_factor:.1f}"]
    if o.algorithm == "implicit":
        lines.append(f"implicit coupling: {s.iterations_per_step:.2f} iterations per step on average, "
                     f"final residual at most {s.max_loop_residual:.3g} × scale (see master.iterations)")
    elif s.torn and s.loops_solved:
        lines.append(f"algebraic loop(s) through {', '.join(s.torn)}: inertance loops solved at every point "
                     f"(linear, measured at the start); largest prediction residual {s.max_loop_residual:.3g} "
                     f"(see master.loop_residual)")
    elif s.torn:
        lines.append(f"algebraic loop(s) broken at {', '.join(s.torn)}: solved at the start "
                     f"({s.initial_loop_iterations} Newton iteration(s)), predicted afterwards; "
                     f"max loop residual {s.max_loop_residual:.3g} (see master.loop_residual; "
                     f"auto or the implicit master solve them)")
    lines += _step_lines(s) + _energy_lines(s, o)
    if s.ended:
        lines.append(f"ended early: {s.ended}")
    if result.log_path:
        lines.append(f"log: {result.log_path}")
        data = read(result.log_path)
        outs = [n for n in data.signals if n.split(".", 1)[0] in o.fmus
                and n.split(".", 1)[1] in o.fmus[n.split(".", 1)[0]].names("output")]
        lines.append(f"{'signal':32s} {'min':>12s} {'max':>12s} {'rms':>12s}")
        for n in outs:
            x = data[n]
            lines.append(f"{n:32s} {x.min():12.5g} {x.max():12.5g} {analysis.rms(x, data.time):12.5g}")
    return "\n".join(lines)
