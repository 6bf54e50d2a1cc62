"""Where runs execute: local worker processes (default) or a Dask distributed cluster.

Both give every run its own operating-system process (pythonfmu FMUs share the interpreter, so
runs never share one), and both have the same failure rules: a run that raises is recorded with
its error by the worker; a worker process that dies (a crash, SIGKILL, out of memory) costs that
run one retry, and a second death marks it failed.  Each finished run's row is written durably
into its run folder (``result.json``) before it is reported, so killing anything loses no
finished result.

``runner.map(payloads, on_row)`` returns the rows in payload order and calls ``on_row`` as each
run finishes (progress bar, resume bookkeeping).
"""
from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path

from cosim.studies.worker import RESULT, row_of, write_json_durably

WORKER = [sys.executable, "-m", "cosim.studies.worker"]


def death_reason(returncode: int) -> str:
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = "?"
        return f"killed by signal {-returncode} ({name})"
    return f"exited with code {returncode} before reporting"


def died_row(payload: dict, attempt: int, reasons: list[str]) -> dict:
    """Result row of a run whose worker process died on every attempt (written durably)."""
    row = row_of(payload, "failed", "worker process died on every attempt: " + "; ".join(reasons), {},
                 None, attempt, None)
    run_dir = Path(payload["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json_durably(run_dir / RESULT, row)
    return row


class LocalRunner:
    """A pool of ``workers`` persistent worker processes, each fed one run at a time.

    A worker that dies is replaced; only the run it held is retried (``retries`` times)."""

    def __init__(self, workers: int = 2, retries: int = 1, log_dir: Path | None = None):
        self.workers = max(1, int(workers))
        self.retries = int(retries)
        self.log_dir = Path(log_dir) if log_dir else None
        self._procs: dict[int, subprocess.Popen] = {}

    def _start(self, slot: int) -> subprocess.Popen:
        err = subprocess.DEVNULL
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            err = open(self.log_dir / f"worker-{slot}.log", "a")
        proc = subprocess.Popen(WORKER, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err, text=True,
                                bufsize=1)
        if err is not subprocess.DEVNULL:
            err.close()
        self._procs[slot] = proc
        return proc

    def map(self, payloads: list[dict], on_row=None) -> list[dict]:
        rows: list[dict | None] = [None] * len(payloads)
        if not payloads:
            return []
        todo: queue.Queue = queue.Queue()
        for i in range(len(payloads)):
            todo.put((i, 1, []))
        lock = threading.Lock()
        done = threading.Event()
        count = [0]

        def finish(i, row):
            with lock:
                rows[i] = row
                count[0] += 1
                if on_row is not None:
                    on_row(row)
                if count[0] == len(payloads):
                    done.set()

        def slot_loop(slot):
            proc = None
            while not done.is_set():
                try:
                    i, attempt, reasons = todo.get(timeout=0.1)
                except queue.Empty:
                    continue
                if proc is None or proc.poll() is not None:
                    proc = self._start(slot)
                line = ""
                try:
                    proc.stdin.write(json.dumps({"payload": payloads[i], "attempt": attempt}) + "\n")
                    proc.stdin.flush()
                    line = proc.stdout.readline()
                except (BrokenPipeError, OSError):
                    pass
                if line:
                    finish(i, json.loads(line))
                    continue
                reasons = reasons + [f"attempt {attempt}: {death_reason(proc.wait())}"]
                proc = None
                if attempt <= self.retries:
                    todo.put((i, attempt + 1, reasons))
                else:
                    finish(i, died_row(payloads[i], attempt, reasons))
            if proc is not None and proc.poll() is None:
                proc.stdin.close()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()

        threads = [threading.Thread(target=slot_loop, args=(s,), daemon=True)
                   for s in range(min(self.workers, len(payloads)))]
        for t in threads:
            t.start()
        try:
            while not done.wait(0.2):
                if not any(t.is_alive() for t in threads):
                    raise RuntimeError("local runner: every worker thread ended before the batch finished")
        except BaseException:
            done.set()
            for p in list(self._procs.values()):
                if p.poll() is None:
                    p.kill()
            raise
        for t in threads:
            t.join()
        return rows


def run_isolated(payload: dict, retries: int = 1) -> dict:
    """Run one payload in a fresh worker subprocess (on a Dask worker); retry once if it dies."""
    reasons = []
    for attempt in range(1, retries + 2):
        proc = subprocess.run([*WORKER, "--one"], input=json.dumps({"payload": payload, "attempt": attempt}) + "\n",
                              capture_output=True, text=True)
        lines = proc.stdout.strip().splitlines()
        if proc.returncode == 0 and lines:
            return json.loads(lines[-1])
        tail = (proc.stderr.strip().splitlines() or [""])[-1]
        reasons.append(f"attempt {attempt}: {death_reason(proc.returncode)}" + (f" ({tail})" if tail else ""))
    return died_row(payload, retries + 1, reasons)


class DaskRunner:
    """Runs on a Dask distributed cluster: ``address`` of a scheduler or a ``distributed.Client``.

    Each task starts its own worker subprocess on the Dask worker, so any number of threads per
    Dask worker is safe.  The batch folder must be the same path on every worker (a shared
    volume) for the MCAP logs; the result rows also come back to the client, which writes them."""

    def __init__(self, scheduler, retries: int = 1):
        self.scheduler = scheduler
        self.retries = int(retries)

    def map(self, payloads: list[dict], on_row=None) -> list[dict]:
        from distributed import Client, as_completed

        client = self.scheduler if isinstance(self.scheduler, Client) else Client(self.scheduler)
        own = client is not self.scheduler
        try:
            futures = client.map(run_isolated, payloads, retries=self.retries, pure=False,
                                 key=[f"cosim-run-{p['run']}-{os.getpid()}-{i}" for i, p in enumerate(payloads)])
            index = {f.key: i for i, f in enumerate(futures)}
            rows: list[dict | None] = [None] * len(payloads)
            for fut in as_completed(futures):
                i = index[fut.key]
                try:
                    row = fut.result()
                except Exception as e:  # the Dask worker itself was lost too often, or similar
                    row = row_of(payloads[i], "failed", f"dask: {type(e).__name__}: {e}", {}, None,
                                 self.retries + 1, None)
                run_dir = Path(payloads[i]["run_dir"])
                run_dir.mkdir(parents=True, exist_ok=True)
                write_json_durably(run_dir / RESULT, row)
                rows[i] = row
                if on_row is not None:
                    on_row(row)
            return rows
        finally:
            if own:
                client.close()
