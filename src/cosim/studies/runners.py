"""Where runs execute: local worker processes (default) or a Dask distributed cluster.

Both give every run its own operating-system process (pythonfmu FMUs share the interpreter, so
runs never share one), and both have the same failure rules: a run that raises is recorded with
its error by the worker; a worker process that dies (a crash, SIGKILL, out of memory) costs that
run one retry, and a second death marks it failed.  Each finished run's row is written durably
into its run folder (``result.json``) before it is reported, so killing anything loses no
finished result.

``runner.map(payloads, on_row)`` returns the rows in payload order and calls ``on_row`` as each
run finishes (progress bar, resume bookkeeping).

On Linux the local runner's first workers are forked from this process, which has already
imported cosim, numpy and fmpy: a worker then starts in milliseconds instead of the 0.2–0.4 s an
interpreter needs to start and import them, which on a short batch is the difference between
0.6 and 0.55 of the serial time (``benchmarks/bench_batch.py``).  A worker that replaces one that
died is a fresh interpreter (``python -m cosim.studies.worker``), as are all workers elsewhere.
"""
from __future__ import annotations

import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
import traceback
from pathlib import Path

from cosim.errors import CosimError, clip, shown
from cosim.files import open_own
from cosim.studies.worker import RESULT, die_with_parent, row_of, write_json_durably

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


def _above_stdio(fd: int) -> int:
    import fcntl  # POSIX; only the fork path (Linux) gets here

    if fd > 2:
        return fd
    high = fcntl.fcntl(fd, fcntl.F_DUPFD, 3)
    os.close(fd)
    return high


class ForkedWorker:
    """A worker process forked from this one, serving runs on a pipe pair like the subprocess
    worker; the parts of :class:`subprocess.Popen` the runner uses (stdin, stdout, poll, wait, kill).

    ``inherited`` are this process's pipe ends to other workers: the child closes them, so that each
    worker sees the end of its own input when the runner closes it."""

    def __init__(self, err_path: Path | None, inherited: list[int]):
        # above 0-2 even when this process runs with a standard stream closed, so that the
        # child's dup2 onto 0, 1 and 2 never overwrites one of them
        r_in, w_in, r_out, w_out = (_above_stdio(fd) for fd in (*os.pipe(), *os.pipe()))
        if err_path:  # the worker's log: a regular file of cosim's own (never a link, FIFO or second name)
            with open_own(err_path, "a") as f:
                err = _above_stdio(os.dup(f.fileno()))
        else:
            err = _above_stdio(os.open(os.devnull, os.O_WRONLY))
        for f in (sys.stdout, sys.stderr):
            f.flush()
        pid = os.fork()
        if pid == 0:  # the worker: never returns into the runner
            code = 1
            try:
                die_with_parent()
                os.dup2(r_in, 0)
                os.dup2(w_out, 1)
                os.dup2(err, 2)
                for fd in (r_in, w_in, r_out, w_out, err, *inherited):
                    os.close(fd)
                sys.stdin = open(0, closefd=False)
                sys.stdout = sys.stderr = open(2, "w", buffering=1, closefd=False)
                from cosim.studies.worker import serve

                serve()
                code = 0
            except BaseException:
                traceback.print_exc()
            finally:
                try:
                    from cosim.fmi.extract import remove_temporaries

                    remove_temporaries()
                    sys.stderr.flush()
                finally:
                    os._exit(code)
        os.close(r_in)
        os.close(w_out)
        os.close(err)
        self.pid, self.returncode = pid, None
        self.stdin = os.fdopen(w_in, "w", buffering=1)
        self.stdout = os.fdopen(r_out, "r")

    def fds(self) -> list[int]:
        return [f.fileno() for f in (self.stdin, self.stdout) if not f.closed]

    def _reap(self, flags: int) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, flags)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def poll(self) -> int | None:
        return self._reap(os.WNOHANG)

    def wait(self, timeout: float | None = None) -> int:
        if timeout is None:
            return self._reap(0)
        end = time.monotonic() + timeout
        while self.poll() is None:
            if time.monotonic() > end:
                raise subprocess.TimeoutExpired(f"worker {self.pid}", timeout)
            time.sleep(0.01)
        return self.returncode

    def kill(self) -> None:
        if self.poll() is None:
            os.kill(self.pid, signal.SIGKILL)


class LocalRunner:
    """A pool of ``workers`` persistent worker processes, each fed one run at a time.

    A worker that dies is replaced; only the run it held is retried (``retries`` times).  With
    ``fork`` (the default on Linux) the first workers are forked from this process before any
    of the runner's threads start; replacements are fresh interpreters."""

    def __init__(self, workers: int = 2, retries: int = 1, log_dir: Path | None = None,
                 fork: bool | None = None):
        self.workers = max(1, int(workers))
        self.retries = int(retries)
        self.log_dir = Path(log_dir) if log_dir else None
        self.fork = sys.platform.startswith("linux") if fork is None else bool(fork)
        self._procs: dict[int, subprocess.Popen | ForkedWorker] = {}

    def _err_path(self, slot: int) -> Path | None:
        if self.log_dir is None:
            return None
        self.log_dir.mkdir(parents=True, exist_ok=True)
        return self.log_dir / f"worker-{slot}.log"

    def _fork(self, slot: int) -> ForkedWorker:
        inherited = [fd for p in self._procs.values() if isinstance(p, ForkedWorker) for fd in p.fds()]
        proc = ForkedWorker(self._err_path(slot), inherited)
        self._procs[slot] = proc
        return proc

    def _start(self, slot: int) -> subprocess.Popen:
        path = self._err_path(slot)
        err = open_own(path, "a") if path else subprocess.DEVNULL
        proc = subprocess.Popen(WORKER, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err, text=True,
                                bufsize=1, preexec_fn=die_with_parent)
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

        def slot_loop(slot, proc=None):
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

        slots = range(min(self.workers, len(payloads)))
        first = [self._fork(s) if self.fork else None for s in slots]  # before any thread of ours runs
        threads = [threading.Thread(target=slot_loop, args=(s, first[s]), daemon=True) for s in slots]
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
                              capture_output=True, text=True, preexec_fn=die_with_parent)
        lines = proc.stdout.strip().splitlines()
        if proc.returncode == 0 and lines:
            return json.loads(lines[-1])
        tail = (proc.stderr.strip().splitlines() or [""])[-1]
        reasons.append(f"attempt {attempt}: {death_reason(proc.returncode)}" + (f" ({tail})" if tail else ""))
    return died_row(payload, retries + 1, reasons)


SCHEDULER = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?[A-Za-z0-9_.\-]+:\d{1,5}|(?:tcp|tls|ws|wss|ucx)://\[[0-9A-Fa-f:]+\]:\d{1,5}")


CONNECT_TIMEOUT = 15.0  # [s] to reach a Dask scheduler


def connect(address: str):
    """A ``distributed.Client`` of the Dask scheduler at ``address`` (tcp://host:port), or one line
    saying why there is none (a malformed address, nothing there, not a Dask scheduler; 10 s at most)."""
    from distributed import Client

    if not isinstance(address, str) or not SCHEDULER.fullmatch(address):
        raise CosimError(f"--scheduler {shown(address)}: expected a Dask scheduler's address, such as "
                         f"tcp://host:8786")
    got: list = []

    def attempt():
        try:
            got.append(Client(address, timeout="10s"))
        except Exception as e:  # noqa: BLE001 - refused, timed out, or a server that speaks something else
            got.append(e)

    thread = threading.Thread(target=attempt, daemon=True)  # a server that accepts and never answers
    thread.start()
    thread.join(CONNECT_TIMEOUT)
    if got and isinstance(got[0], Client):
        return got[0]
    why = (" ".join(str(got[0]).split()) or type(got[0]).__name__) if got else \
        f"nothing answered within {CONNECT_TIMEOUT:g} s"
    raise CosimError(f"--scheduler {address}: no Dask scheduler answers there ({clip(why, 200)})")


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

        client = self.scheduler if isinstance(self.scheduler, Client) else connect(self.scheduler)
        own = client is not self.scheduler
        try:
            keys = [f"cosim-run-{p['run']}-{os.getpid()}-{i}" for i, p in enumerate(payloads)]
            index = {k: i for i, k in enumerate(keys)}
            # only the as_completed queue holds the futures: each is released as its row is taken,
            # so a worker lost later costs only the runs it holds, never finished ones again
            pending = as_completed(client.map(run_isolated, payloads, retries=self.retries, pure=False, key=keys))
            rows: list[dict | None] = [None] * len(payloads)
            for fut in pending:
                i = index[fut.key]
                try:
                    row = fut.result()
                except Exception as e:  # the Dask worker itself was lost too often, or similar
                    row = row_of(payloads[i], "failed", f"dask: {type(e).__name__}: {e}", {}, None,
                                 self.retries + 1, None)
                fut.release()
                del fut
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
