"""Time-domain critical speed: disturb a wheelset, measure the decay rate, search over speed.

The critical speed V_cr is the lowest speed at which the hunting motion stops
decaying.  Each trial runs the orchestration at one forward speed (the track's
``speed``) with an initial lateral displacement of one wheelset, and takes the
decay rate σ [1/s] of the least damped oscillation seen in the watched signals
(by default every wheelset's lateral displacement and yaw): the largest real
part of the poles that eigensystem realisation finds in the free response
(``cosim.review.analysis.poles``; σ < 0 decays, σ > 0 grows).  A single fitted
exponential would not do near V_cr: the growing hunting mode of one bogie sits
beside a decaying one of nearly the same frequency and hides its growth for
seconds.  A coarse grid of speeds brackets the first sign change of σ; the
bracket is then narrowed by regula falsi on σ(V), several speeds per round, in
parallel worker processes (pythonfmu FMUs share an interpreter, so trials run
in separate processes).  V_cr is where the linear interpolation of σ between the
final bracket's ends is zero.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import tempfile
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from cosim.coupling.energy import CouplingEnergyWarning
from cosim import options
from cosim.errors import CosimError, RunInterrupted, SimulationStopped, shown

SAMPLE_TIME = 0.005  # [s] the trials' logs are decimated to about this (200 Hz)


@dataclass
class Trial:
    speed: float  # [m/s]
    sigma: float  # decay rate [1/s], > 0 grows
    frequency: float  # dominant frequency [Hz]
    amplitude: float  # peak |signal| in the fitted window
    numerical: str | None = None  # why the trial is a numerical failure, not hunting (None: physical)


@dataclass
class CriticalSpeed:
    orchestration: str
    signals: list
    disturbance: str
    v_cr: float | None  # [m/s]; None when not bracketed
    # "found" | "stable" (above the range) | "unstable" (below the range) | "failed" (every trial
    # numerically) | "undetermined" (decaying up to a speed above which every trial failed numerically)
    status: str
    sigma_below: float | None = None  # decay rate at the bracket's lower end [1/s]
    sigma_above: float | None = None
    bracket: tuple | None = None  # (V_lo, V_hi) [m/s]
    trials: list = field(default_factory=list)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["v_cr_kmh"] = None if self.v_cr is None else self.v_cr * 3.6
        return d


def decay_rate(t: np.ndarray, y: np.ndarray, windows: int = 4) -> float:
    """Envelope decay rate σ [1/s] of a free response: slope of log RMS over ``windows`` equal
    windows of its second half (the fallback when no oscillatory pole is resolved)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    keep = t >= 0.5 * (t[0] + t[-1])
    parts = [(tt.mean(), np.sqrt(np.mean(yy ** 2)))
             for tt, yy in zip(np.array_split(t[keep], windows), np.array_split(y[keep], windows)) if len(tt)]
    parts = [(c, r) for c, r in parts if r > 0.0 and np.isfinite(r)]
    if len(parts) < 2:
        return -np.inf
    c, r = np.array(parts).T
    return float(np.polyfit(c, np.log(r), 1)[0])


def growth_rate(t, Y, tolerance: float | None = None) -> tuple[float, float]:
    """(σ [1/s], frequency [Hz]) of the least damped oscillation in the free responses Y (N, p);
    ``tolerance``: of a run by tolerance, whose step changes leave an error of about that order, which
    the realisation must not fit as modes (its singular values below a tenth of it are dropped)."""
    from cosim.review.analysis import poles

    p = poles(t, Y, tol=max(1e-6, 0.1 * tolerance) if tolerance else 1e-6)
    if len(p):
        return float(p[0].real), float(p[0].imag / (2 * np.pi))
    return decay_rate(t, np.asarray(Y)[:, 0]), 0.0  # no oscillation resolved: envelope fit


def _trial(job) -> dict:
    """One run at one speed (in a worker process); returns a Trial as a dict or an error."""
    path, speed, sets, signals, stop_time, step_size, tolerance, max_step = job
    from cosim import orchestration as _orch
    from cosim.logs import read
    from cosim.run import simulate

    try:
        orch = _orch.load(path, sets=sets, speed=speed, stop_time=stop_time, step_size=step_size,
                          tolerance=tolerance, max_step=max_step)
        orch.log_patterns = list(signals)
        if orch.step is None:
            orch.decimation = max(1, int(round(SAMPLE_TIME / orch.step_size)))
        else:  # by tolerance: the steps land on a uniform log grid, which the realisation needs
            orch.decimation, orch.log_interval = 1, SAMPLE_TIME
        with tempfile.TemporaryDirectory(prefix="cosim_vcr_") as tmp:
            out = Path(tmp) / "trial.mcap"
            stopped = False
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", CouplingEnergyWarning)  # judged below, per trial
                try:
                    flagged = simulate(orch, output=out).stats.energy_warnings
                except SimulationStopped as e:  # a run-away (NaN/Inf): read what was logged
                    if isinstance(e, RunInterrupted) or not out.exists():
                        raise
                    stopped, flagged = True, getattr(e, "energy_warnings", [])
            data = read(out, signals=list(signals))
            Y = np.column_stack([data[s] for s in signals])
            ok = np.all(np.isfinite(Y), axis=1)
            sigma, freq = growth_rate(data.time[ok], Y[ok], orch.step.tolerance if orch.step else None)
            if not ok.all():
                sigma = max(sigma, 1.0)
            amp = float(np.max(np.abs(Y[ok]))) if ok.any() else float("inf")
        return {"speed": speed, "sigma": sigma, "frequency": freq, "amplitude": amp,
                "numerical": _numerical(flagged, stopped, sigma, freq)}
    except RunInterrupted:
        raise
    except CosimError as e:
        return {"speed": speed, "error": str(e)}


def _numerical(flagged, stopped: bool, sigma: float, freq: float) -> str | None:
    """Why a trial's growth is numerical, not hunting; None when it is physical."""
    if flagged:
        name, t, _ = flagged[0]
        return f"the energy monitor flagged the coupling of {name} at t = {t:.4g} s"
    if sigma > 0.0 and freq == 0.0:
        return "it " + ("ran away" if stopped else "grew") + " without oscillating"
    return None


def _pool(workers: int):
    if workers <= 1:
        return None
    # one BLAS thread per worker: the trials are many small products, and BLAS threads spinning for
    # cores the other workers hold cost milliseconds a step
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    return mp.get_context("spawn").Pool(workers, initializer=_quiet_worker)


def _quiet_worker() -> None:
    """A trial process: Ctrl-C is for the search (it terminates the pool), SIGTERM ends it at once."""
    import cosim.run

    cosim.run.HANDLE_SIGNALS = False
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class _InterruptsPool:
    """SIGINT and SIGTERM in the searching process raise RunInterrupted (the pool's trials are then
    terminated, not left writing to a closed pipe); the previous handlers restored after."""

    def __enter__(self):
        self.saved = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.saved[sig] = signal.signal(sig, self._handler)
        return self

    @staticmethod
    def _handler(signum, frame):
        name = signal.Signals(signum).name
        raise RunInterrupted(f"critical speed: interrupted by {name}", name)

    def __exit__(self, *exc):
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)
        return False


def _default_disturbance(orch) -> str:
    """3 mm lateral offset of the first wheelset, and in a train (instances ``cNN_…``) of every
    car's first wheelset: disturbing only the leading car, the motion spreading down the train
    grows for seconds even below V_cr and reads as growth."""
    for name, spec in orch.instances.items():
        if spec["fmu"] == "wheelset":
            head, sep, tail = name.partition("_")
            if sep and head[:1] == "c" and head[1:].isdigit():
                return f"c*_{tail}.y0=0.003"
            return f"{name}.y0=0.003"
    raise CosimError(f"{orch.path}: no wheelset instance to disturb; give --disturb INSTANCE.PARAM=VALUE")


def search(path, v_min: float, v_max: float, points: int = 6, bracket: float = 0.005, workers: int = 2,
           sets=(), disturbance: str | None = None, signals=None, stop_time: float | None = None,
           step_size: float | None = None, max_rounds: int = 12, progress=None, tolerance: float | None = None,
           max_step: float | None = None) -> CriticalSpeed:
    """Find the critical speed of orchestration ``path`` in [v_min, v_max] m/s to a relative ``bracket``;
    ``tolerance``, ``max_step``: each trial runs by tolerance (:mod:`cosim.execution.stepcontrol`)."""
    from cosim import orchestration as _orch

    if not (0.0 < v_min < v_max):
        raise CosimError(f"critical speed: expected 0 < --min < --max, got {v_min} and {v_max} m/s")
    orch = _orch.load(path, sets=list(sets), speed=v_min)  # validates everything once, builds FMUs
    if disturbance:  # checked as --disturb, before the first trial
        try:
            _orch.load(path, sets=[*sets, disturbance], speed=v_min)
        except CosimError as e:
            problem = e.problem if isinstance(e, options.OptionError) else str(e)
            raise CosimError(f"--disturb {shown(disturbance)}: {problem}") from None
    disturbance = disturbance or _default_disturbance(orch)
    if not signals:
        signals = [f"{n}.cog.{c}.x" for n, spec in orch.instances.items() if spec["fmu"] == "wheelset"
                   for c in ("y", "yaw")]
    signals = list(dict.fromkeys(signals))  # each output once: at most the system's outputs
    for watched in signals:
        inst, var = watched.split(".", 1) if "." in watched else (watched, "")
        if inst not in orch.fmus or var not in orch.fmus[inst].variables or \
                orch.fmus[inst].variables[var].causality != "output":
            raise CosimError(f"critical speed: --signal {watched!r} is not an output of the orchestration")
    all_sets = [*sets, disturbance]
    trials: list[Trial] = []
    pool = _pool(workers)

    def run(speeds):
        jobs = [(str(path), float(v), all_sets, list(signals), stop_time, step_size, tolerance, max_step)
                for v in speeds]
        results = pool.map(_trial, jobs) if pool else [_trial(j) for j in jobs]
        for r in results:
            if "error" in r:
                raise CosimError(f"critical speed: run at {r['speed']:g} m/s failed: {r['error']}")
            trials.append(Trial(**r))
            if progress:
                progress(trials[-1])
        return [Trial(**r) for r in results]

    guard = _InterruptsPool().__enter__() if pool else None
    interrupted = None
    try:
        grid = np.linspace(v_min, v_max, max(points, 2))
        res = CriticalSpeed(str(path), list(signals), disturbance, None, "stable", trials=trials)
        first = [tr for tr in run(grid) if tr.numerical is None]
        if not first:
            res.status = "failed"
            return res
        if first[0].sigma >= 0.0:
            res.status, res.sigma_above = "unstable", first[0].sigma
            return res
        lo = hi = None
        for a, b in zip(first[:-1], first[1:]):
            if a.sigma < 0.0 <= b.sigma:
                lo, hi = a, b
                break
        if lo is None:
            res.sigma_below = first[-1].sigma
            if any(tr.numerical and tr.speed > first[-1].speed for tr in trials):
                res.status = "undetermined"  # V_cr lies above the last decaying trial, not necessarily above the range
            return res
        lo, hi = _narrow(run, lo, hi, bracket, workers, max_rounds)
        v_cr = lo.speed - lo.sigma * (hi.speed - lo.speed) / (hi.sigma - lo.sigma)
        res.v_cr, res.status = float(v_cr), "found"
        res.sigma_below, res.sigma_above, res.bracket = lo.sigma, hi.sigma, (lo.speed, hi.speed)
        return res
    except RunInterrupted as e:
        if pool is None:
            raise
        interrupted = (str(e), e.signal_name)
        pool.terminate()  # the trials running are of no use now
        pool.join()
    finally:
        if guard is not None:
            guard.__exit__()
        if pool and interrupted is None:
            pool.close()
            pool.join()
    import gc

    pool = None  # the traceback that held it is gone: its semaphores are released before os._exit
    gc.collect()
    raise RunInterrupted(*interrupted)


def _narrow(run, lo: Trial, hi: Trial, bracket: float, workers: int, max_rounds: int) -> tuple[Trial, Trial]:
    """Regula falsi on σ(V) between lo (σ < 0) and hi (σ >= 0), several speeds a round."""
    for _ in range(max_rounds):
        if (hi.speed - lo.speed) <= bracket * lo.speed:
            break
        v_star = lo.speed - lo.sigma * (hi.speed - lo.speed) / (hi.sigma - lo.sigma)
        width = hi.speed - lo.speed
        v_star = min(max(v_star, lo.speed + 0.02 * width), hi.speed - 0.02 * width)
        d = 0.5 * bracket * v_star
        speeds = [v_star - d, v_star + d] if workers >= 2 else [v_star]
        speeds += list(np.linspace(lo.speed, hi.speed, workers + 1)[1:-1])[: max(0, workers - 2)]
        valid = [tr for tr in run(speeds) if tr.numerical is None]
        if not valid:
            break  # every trial of the round failed numerically: keep the bracket found so far
        for tr in sorted(valid, key=lambda x: x.speed):
            if lo.speed < tr.speed < hi.speed:
                if tr.sigma < 0.0:
                    lo = tr if tr.speed > lo.speed else lo
                elif tr.speed < hi.speed:
                    hi = tr
    return lo, hi


def format_result(r: CriticalSpeed) -> str:
    lines = [f"{r.orchestration}: disturbance {r.disturbance}, watching {', '.join(r.signals)}"]
    for tr in sorted(r.trials, key=lambda x: x.speed):
        lines.append(f"  V {tr.speed:9.3f} m/s ({tr.speed * 3.6:8.2f} km/h)  decay rate {tr.sigma:+9.4f} 1/s  "
                     f"{tr.frequency:6.3f} Hz" + (f"  numerical failure: {tr.numerical}" if tr.numerical else ""))
    if r.status == "found":
        lines.append(f"critical speed {r.v_cr:.3f} m/s = {r.v_cr * 3.6:.2f} km/h "
                     f"(bracket {r.bracket[0]:.3f}–{r.bracket[1]:.3f} m/s, decay rate {r.sigma_below:+.4f} → "
                     f"{r.sigma_above:+.4f} 1/s)")
    elif r.status == "stable":
        lines.append(f"stable over the whole range (decay rate {r.sigma_below:+.4f} 1/s at the top): "
                     f"V_cr is above it")
    elif r.status == "undetermined":
        top = max(tr.speed for tr in r.trials if tr.numerical is None)
        lines.append(f"decaying up to {top:.3f} m/s (decay rate {r.sigma_below:+.4f} 1/s), every trial above it "
                     f"failed numerically: V_cr is above {top:.3f} m/s, not determined (try a range ending "
                     f"closer to it, or a smaller step_size)")
    elif r.status == "unstable":
        lines.append(f"unstable already at the lowest speed (decay rate {r.sigma_above:+.4f} 1/s)")
    else:
        lines.append("every trial failed numerically: no critical speed (try a smaller step_size)")
    failed = [tr for tr in r.trials if tr.numerical]
    if failed:
        lines.append(f"numerical failures (not hunting) at {', '.join(f'{tr.speed:.3f}' for tr in failed)} m/s: "
                     f"left out of the bracket")
    return "\n".join(lines)


def default_workers() -> int:
    return max(1, min(os.cpu_count() or 1, 4))
