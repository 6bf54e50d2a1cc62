"""MCAP writer: one message per logged communication point, every signal, CDR-encoded.

One message per logged communication point on topic ``/cosim``: schema
``cosim_msgs/msg/Step`` (ros2msg) with one nested struct per instance, CDR
encoded (4-byte header + packed float64), so Foxglove decodes and plots it
(``/cosim.body.top_z_a``).  Each message holds ``time`` [s] and every logged
variable.  The original names (``body.top.z.a``) are kept in the channel
metadata, and the reader keys arrays by them.

The orchestration, the track file and each FMU's modelDescription.xml are
attached; metadata record ``cosim`` holds versions, FMU GUIDs and seeds.  Chunks
are small and flushed as they fill, so a run that dies leaves a readable prefix.

The log is written to ``<name>.partial`` beside the target, locked against a second run, and
renamed onto the target when it is closed: an existing log is replaced only by a whole new one,
and a run that fails before its first step leaves it untouched (:meth:`McapLog.discard`).  The
metadata record ``status`` says whether the run completed, why it ended and its last time; a
run that was killed leaves the ``.partial`` file, which ``cosim recover`` makes whole.
"""
from __future__ import annotations

import errno
import json
import os
import re
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from cosim.errors import CosimError
from cosim.files import free_name

TOPIC = "/cosim"
CDR_HEADER = b"\x00\x01\x00\x00"  # CDR, little endian
RESERVE = 256 * 2**20  # [bytes] a log stops before its disk has less free (a small disk: 5 % of it)
ROOM_CHECK = 4096  # messages between two looks at the free space
BEST_RATIO = 4.0  # LZ4 shrinks a cosim log by at most about this (measured: 2.4 on the quarter car)
RECORD = 4 + 31  # [bytes] per message beside its float64 values: CDR header, MCAP record and index


def _reserve(st: os.statvfs_result) -> int:
    return min(RESERVE, st.f_blocks * st.f_frsize // 20)


def _mib(n: float) -> str:
    return f"{n / 2**20:,.1f} MiB"


def check_room(path, points: float, signals: int) -> None:
    """Refuse a log of ``points`` messages of ``signals`` values that could not fit on its disk even
    compressed as well as a cosim log ever is, before the run starts (one line)."""
    folder = Path(os.path.abspath(path)).parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        st = os.statvfs(folder)
    except OSError:
        return  # the log's own open says what is wrong with the folder
    raw = points * (8 * (signals + 1) + RECORD)
    free = st.f_bavail * st.f_frsize - _reserve(st)
    if raw / BEST_RATIO > free:
        raise CosimError(f"{path}: a log of {points:.3g} points of {signals} signals takes about {_mib(raw)} "
                         f"(at least {_mib(raw / BEST_RATIO)} compressed) and its disk has {_mib(max(free, 0))} "
                         f"free beyond a reserve of {_mib(_reserve(st))}; log fewer points (log.decimation), "
                         f"fewer signals (log.signals), or write it to another disk")


def _field(name: str, taken: dict) -> str:
    """A message field name for ``name``: lower case, [a-z0-9_], the first free of f, f_2, f_3, …
    (``taken``: the names given, each with the next suffix to try, so many that collide stay linear)."""
    f = re.sub(r"[^a-z0-9_]", "_", name.lower())
    if not f or not f[0].isalpha():
        f = "v_" + f
    f = re.sub(r"_+", "_", f).rstrip("_") or "v"
    if f in taken:
        base, k = f, taken[f]
        while f"{base}_{k}" in taken:
            k += 1
        f, taken[base] = f"{base}_{k}", k + 1
    taken[f] = 2
    return f


def _unique(name: str, taken: dict) -> str:
    """``name``, or with the fewest X appended that make it new (``taken``: names given → X's tried)."""
    if name not in taken:
        taken[name] = 1
        return name
    k = taken[name]
    while name + "X" * k in taken:
        k += 1
    taken[name] = k + 1
    taken[name + "X" * k] = 1
    return name + "X" * k


def message_paths(groups: dict[str, list[str]]) -> dict[str, str]:
    """Each logged signal's path in the message as Foxglove writes it (``body.top.z.a`` ->
    ``/cosim.body.top_z_a``), in the field names :func:`ros2msg_schema` gives."""
    _, fields = ros2msg_schema(groups)
    taken, out = {"time": 2}, {}
    for inst, names in groups.items():
        f_inst = _field(inst, taken)
        out.update({f"{inst}.{n}": f"{TOPIC}.{f_inst}.{fields[inst][n]}" for n in names})
    return out


def ros2msg_schema(groups: dict[str, list[str]]) -> tuple[str, dict[str, dict[str, str]]]:
    """Schema text for ``{instance: [variables]}`` and the field name of each variable."""
    top, sub, fields = ["float64 time"], [], {}
    taken_inst, types = {"time": 2}, {}
    for inst, names in groups.items():
        f_inst = _field(inst, taken_inst)
        typ = _unique("Instance" + "".join(part.capitalize() for part in f_inst.split("_")), types)
        top.append(f"{typ} {f_inst}")
        taken, fields[inst] = {}, {}
        lines = []
        for n in names:
            fields[inst][n] = _field(n, taken)
            lines.append(f"float64 {fields[inst][n]}")
        sub.append("=" * 80 + f"\nMSG: cosim_msgs/{typ}\n" + "\n".join(lines or ["float64 empty"]))
    return "\n".join(top) + "\n" + "\n".join(sub) + "\n", fields


def partial_path(path) -> Path:
    """Where the log of ``path`` is written until it is closed."""
    path = Path(path)
    return path.with_name(path.name + ".partial")


def lock(fd: int) -> bool:
    """An exclusive lock on the open partial file (released when the process ends, however)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock, the partial file's existence is the guard
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def open_partial(path: Path):
    """The partial file of ``path`` opened for writing and locked; one line if that cannot be."""
    part = partial_path(path)
    if path.is_dir():
        raise CosimError(f"{path}: is a folder; expected the name of an MCAP log file")
    if part.is_symlink() or (part.exists() and not part.is_file()):
        raise CosimError(f"{part}: is a symbolic link or not a regular file; cosim writes the log's partial "
                         f"file itself there: move it away and run again")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(part, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as e:
        raise CosimError(f"{path}: cannot write the log: {e.strerror}") from None
    if os.fstat(fd).st_nlink > 1:  # a second name: the log would be written into someone's file
        os.close(fd)
        raise CosimError(f"{part}: has another name (a hard link); cosim writes the log's partial file itself "
                         f"there: move it away and run again")
    if not lock(fd):
        os.close(fd)
        raise CosimError(f"{path}: another run is writing this log ({part} is locked); choose another "
                         f"output or wait for it to finish")
    if os.fstat(fd).st_size > 0:
        os.close(fd)
        raise CosimError(f"{part} holds the log of a run that was killed: recover it with "
                         f"'cosim recover {part} -o FIXED.mcap' or delete it, then run again")
    return os.fdopen(fd, "wb")


def remove_stale_partial(path) -> bool:
    """Delete the partial file a killed run left for ``path`` (not one a live run holds); for a
    batch, whose retry of a run replaces that run's killed attempt.  Returns whether one was."""
    part = partial_path(path)
    try:
        fd = os.open(part, os.O_RDWR)
    except FileNotFoundError:
        return False
    try:
        if not lock(fd):
            return False
        part.unlink()
        return True
    finally:
        os.close(fd)


def _strings(data: dict) -> dict[str, str]:
    return {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in data.items()}


class McapLog:
    """Writes one ``/cosim`` message per logged step from a float64 row."""

    def __init__(self, path, groups: dict[str, list[str]], metadata: dict, attachments: dict[str, bytes],
                 chunk_size: int = 256 * 1024, epoch_ns: int = 0, live=None):
        self.path = self.target = Path(path)  # path: where the log ends up (beside target if incomplete)
        self.epoch_ns = int(epoch_ns)  # log time = epoch + simulated time, so viewers show real dates
        self.partial = partial_path(self.path)
        self._f = open_partial(self.path)
        self.last_time = None
        self._w = Writer(self._f, chunk_size=chunk_size, compression=CompressionType.LZ4)
        self._w.start(profile="ros2", library="cosim")
        schema, fields = ros2msg_schema(groups)
        self.live = live  # a cosim.logs.live.LiveView offered every message (or None)
        sid = self._w.register_schema("cosim_msgs/msg/Step", "ros2msg", schema.encode())
        names = [f"{i}.{n}" for i, ns in groups.items() for n in ns]
        self.names = names
        self._ch = self._w.register_channel(TOPIC, "cdr", sid, metadata={
            "signals": json.dumps(names), "fields": json.dumps(fields)})
        for name, data in attachments.items():
            self._w.add_attachment(0, 0, name, "application/octet-stream", data)
        self._w.add_metadata("cosim", _strings(metadata))
        self._f.flush()
        self.count = 0

    def write(self, t: float, values: np.ndarray) -> None:
        """Log ``values`` (len(names) floats) at time ``t`` [s]."""
        ns = self.epoch_ns + int(round(t * 1e9))
        data = CDR_HEADER + np.float64(t).tobytes() + values.tobytes()
        self._w.add_message(self._ch, log_time=ns, data=data, publish_time=ns, sequence=self.count)
        if self.live is not None:
            self.live.offer(ns, data)
        self.count += 1
        self.last_time = t
        if self.count % ROOM_CHECK == 0:
            self._check_room()

    def _check_room(self) -> None:
        """Stop (ENOSPC) before the log leaves less than the reserve free on its disk."""
        st = os.fstatvfs(self._f.fileno())
        if st.f_bavail * st.f_frsize < _reserve(st):
            raise OSError(errno.ENOSPC, f"less than {_mib(_reserve(st))} is left on its disk (a log stops "
                                        f"there rather than fill it)")

    def add_metadata(self, name: str, data: dict) -> None:
        self._w.add_metadata(name, _strings(data))

    def close(self, complete: bool = True, reason: str = "finished") -> None:
        """Finish the file with its ``status`` (complete or not, why, last time) and rename it onto
        the target; an incomplete log never replaces a file already there: it goes beside it as
        ``<stem>.incomplete.mcap`` (``path`` says where).  Idempotent."""
        if self._f is None:
            return
        self._close_live()
        f, self._f = self._f, None
        try:
            self._w.add_metadata("status", _strings({"complete": complete, "reason": reason,
                                                      "last_time": self.last_time, "messages": self.count}))
            self._w.finish()
            f.flush()
            os.fsync(f.fileno())
            if not complete and (self.target.exists() or self.target.is_symlink()):
                self.path = free_name(self.target.with_name(f"{self.target.stem}.incomplete{self.target.suffix}"))
            os.replace(self.partial, self.path)  # while still locked
        except OSError as e:
            raise CosimError(f"{self.path}: finishing the log failed: {e.strerror}; what was written is "
                             f"kept in {self.partial} ('cosim recover' makes it whole)") from None
        finally:
            f.close()

    def _close_live(self) -> None:
        """Stop the live view; its failure never costs the log."""
        if self.live is not None:
            live, self.live = self.live, None
            try:
                live.close()
            except Exception:  # noqa: BLE001 - the viewer's server is gone: the file is what matters
                pass

    def abandon(self) -> None:
        """Stop writing and keep the partial file as it is (the disk is full, say)."""
        self._close_live()
        if self._f is None:
            return
        f, self._f = self._f, None
        try:
            f.close()
        except OSError:
            pass

    def discard(self) -> None:
        """Remove the partial file (a run that failed before its first step): the target is untouched."""
        self._close_live()
        if self._f is None:
            return
        f, self._f = self._f, None
        try:
            self.partial.unlink()
        except OSError:
            pass
        f.close()
