"""MCAP reader: a log's signals back as numpy arrays, whole or streamed by signal and time range.

Arrays are keyed by the original names (``body.top.z.a``); ``time`` [s].  A log
without a summary (a run that died) is streamed record by record up to its last
whole chunk.  Every chunk read is checked against its CRC: a damaged chunk is an
error that names it, a truncated tail is a warning.  A log whose ``status`` says it
is incomplete (stopped, interrupted, recovered) warns with its reason and last time
(:class:`IncompleteLogWarning`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.logs.writer import TOPIC
from cosim.patterns import select


class IncompleteLogWarning(UserWarning):
    """The log does not hold a whole run: stopped, interrupted, killed or recovered."""


@dataclass(frozen=True)
class LogStatus:
    """How the run of a log ended: ``complete``, why (``reason``) and its ``last_time`` [s]."""

    complete: bool
    reason: str
    last_time: float | None = None

    @classmethod
    def of(cls, metadata: dict[str, dict], has_summary: bool, ending: str | None = None) -> "LogStatus":
        st = metadata.get("status")
        if st is not None:
            try:
                last = float(json.loads(st.get("last_time", "null")))
            except (TypeError, ValueError):  # null, or a status record another program wrote
                last = None
            if not has_summary:  # the status record is written last: it cannot be there without the summary
                return cls(False, f"the file was cut short after {st.get('reason', '?')}", last)
            return cls(st.get("complete") == "true", st.get("reason", ""), last)
        if not has_summary:
            return cls(False, f"{ending or 'the file has no summary'}: the run was killed ('cosim recover' "
                              f"rewrites it whole)")
        if "run" in metadata:  # written before logs carried a status: the run statistics mark a finished run
            return cls(True, "finished")
        if "cosim" not in metadata:  # not written by a cosim run: nothing says it is short
            return cls(True, "")
        return cls(False, "the run stopped before its end (no run statistics)")

@dataclass
class LogData:
    """Signals of one log: ``data["body.top.z.a"]`` → array, ``data.time`` → array [s]."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    metadata: dict[str, dict] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    complete: bool = True
    status: LogStatus | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        return self.signals[name]

    def __contains__(self, name) -> bool:
        return name == "time" or name in self.signals

    def keys(self):
        return ["time", *self.signals]


def _select(names: list[str], signals) -> list[str]:
    if signals is None:
        return list(names)
    return select(names, signals)


def _row_dtype(names: list[str], keep: list[str]) -> np.dtype:
    """Structured dtype over one whole CDR message that picks ``time`` and the kept signals by their
    byte offsets (4-byte CDR header, then packed float64: time, then the signals in order)."""
    idx = {s: i + 1 for i, s in enumerate(names)}
    return np.dtype({"names": ["time", *keep], "formats": ["<f8"] * (1 + len(keep)),
                     "offsets": [4] + [4 + 8 * idx[s] for s in keep], "itemsize": 4 + 8 * (1 + len(names))})


@dataclass
class LogStream:
    """What :func:`stream` found before the first message: every signal name (``names``), the
    ones decoded (``keep``), metadata, attachments, and ``complete`` (False for a file without a
    summary, a run that was killed, or a run that did not finish) and its ``status``.  Iterating
    it yields the batches."""

    path: Path
    names: list[str]
    keep: list[str]
    metadata: dict[str, dict]
    attachments: dict[str, bytes]
    complete: bool
    chunks: object = None
    status: LogStatus | None = None

    def __iter__(self):
        return self.chunks


def stream(path, signals=None, t_range: tuple[float, float] | None = None, attachments: bool = False,
           chunk_messages: int = 65536, warn: bool = True) -> LogStream:
    """Read a cosim MCAP log in pieces: iterate the returned object for ``(t, {signal: array})``
    of at most ``chunk_messages`` messages each, in time order.

    Only the messages in ``t_range`` = (t0, t1) [s] (t0 ≤ t < t1) are visited (the reader seeks
    by the chunk index), and of each message only ``time`` and the signals matching ``signals``
    (names or glob patterns) are decoded, through a structured dtype at their byte offsets, so
    the memory held is one batch of messages whatever the log's size.  A file without a summary
    (a run that was killed) is streamed up to its last whole record.  With ``warn`` an
    incomplete log gives an :class:`IncompleteLogWarning`."""
    from cosim.errors import CosimError

    path = log_file(path)
    names, meta, atts, report = _summary(path, attachments)
    epoch = epoch_ns(meta)  # log times are wall-clock: the epoch plus the simulated time
    def ns(t: float) -> int:  # beyond any log's clock (1e10 s), a time is clamped: it selects all or nothing
        return epoch + int(round(min(max(t, -1e10), 1e10) * 1e9))

    start = None if t_range is None or t_range[0] is None else ns(t_range[0])
    end = None if t_range is None or t_range[1] is None else ns(t_range[1])
    has_summary = report is None
    if names is None and report is not None and report.damaged:
        raise _damaged(path, report.damaged[0])
    if names is None and report is not None and (report.truncated_at is not None or not report.footer):
        raise CosimError(f"{path}: no {TOPIC} channel before the file ends: {report.ending(path.name)} (a log cut "
                         f"short before its first chunk?); 'cosim recover {path} -o FIXED.mcap' keeps what it can")
    if names is None:
        raise CosimError(f"{path}: not a cosim log (no {TOPIC} channel)")
    status = LogStatus.of(meta, has_summary, None if has_summary else report.ending(path.name))
    if warn and not status.complete:
        import warnings

        last = f"; last time {status.last_time:.6g} s" if status.last_time is not None else ""
        warnings.warn(f"{path}: incomplete log: {status.reason}{last}", IncompleteLogWarning, stacklevel=2)
    keep = _select(names, signals)
    dtype = _row_dtype(names, keep)
    log = LogStream(path, names, keep, meta, atts, status.complete, status=status)
    raw = _messages_indexed(path, start, end) if has_summary else _messages_streamed(path, start, end)
    log.chunks = _sized(_batches(raw, dtype, keep, chunk_messages), path, len(names))
    return log


class _WrongSize(Exception):
    """A /cosim message whose size is not the one its signal list makes: (got, expected) bytes."""


def _sized(chunks, path, n_signals: int):
    """``chunks``, with a message of the wrong size one line: the file is not a log cosim wrote."""
    from cosim.errors import CosimError

    try:
        yield from chunks
    except _WrongSize as e:
        got, want = e.args
        raise CosimError(f"{path}: not a cosim log: a {TOPIC} message holds {got} bytes where its {n_signals} "
                         f"signals and the time make {want}") from None


def log_file(path) -> Path:
    """``path`` as a Path when it names a regular file; one line otherwise (a FIFO or a device
    would block or never end)."""
    from cosim.errors import CosimError

    path = Path(path)
    if not path.exists():
        raise CosimError(f"log file {path} does not exist")
    if path.is_dir():
        raise CosimError(f"{path}: is a folder; expected an MCAP log file")
    if not path.is_file():
        raise CosimError(f"{path}: not a regular file; expected an MCAP log file")
    return path


def epoch_ns(metadata: dict) -> int:
    """The log's epoch [ns since 1970]: its messages' log time is the epoch plus the simulated time
    (the message itself holds the exact simulated time).  0 for logs written before epochs, and for
    a value that is no MCAP log time (an unsigned 64-bit count of ns)."""
    try:
        v = int(metadata.get("cosim", {}).get("epoch_ns", 0))
    except (TypeError, ValueError):
        return 0
    return v if 0 <= v < 2**64 else 0


def _signal_names(metadata: dict, path) -> list[str]:
    """The signal names a cosim log's ``/cosim`` channel declares; one line for an MCAP another
    program wrote on that topic."""
    from cosim.errors import CosimError

    try:
        names = json.loads(metadata["signals"])
    except (KeyError, TypeError, ValueError):
        names = None
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
        raise CosimError(f"{path}: not a cosim log: its {TOPIC} channel does not declare cosim's signal list "
                         f"(an MCAP file written by another program?)")
    if len(set(names)) != len(names):
        import collections

        twice = next(n for n, k in collections.Counter(names).items() if k > 1)
        raise CosimError(f"{path}: not a cosim log: its {TOPIC} channel names the signal {twice!r} twice")
    return names


def _summary(path: Path, attachments: bool):
    """(names, metadata, attachments, report): from the summary when the file has one (report
    None), else by walking the records (the :class:`~cosim.logs.records.ScanReport` says how
    the file ends)."""
    from mcap.reader import make_reader

    from cosim.errors import CosimError

    names, meta, atts = None, {}, {}
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise ValueError("no summary")
            for ch in summary.channels.values():
                if ch.topic == TOPIC:
                    names = _signal_names(ch.metadata, path)
            for m in reader.iter_metadata():
                meta[m.name] = dict(m.metadata)
            if attachments:
                for a in reader.iter_attachments():
                    atts[a.name] = a.data
            return names, meta, atts, None
        except CosimError:
            raise
        except Exception:  # noqa: BLE001 - mcap raises many types for a truncated file: walk the records
            pass
    try:
        names, meta, atts, report = _scan_records(path, attachments)
    except ValueError as e:
        raise CosimError(f"{path}: {e}") from None
    return names, meta, atts, report


def _scan_records(path: Path, attachments: bool):
    """Names, metadata, attachments and the scan report of a summary-less file."""
    from mcap.records import Attachment, Channel, Metadata

    from cosim.logs.records import ScanReport, scan

    names, meta, atts, report = None, {}, {}, ScanReport()
    for rec in scan(path, report, messages=False):
        if isinstance(rec, Channel) and rec.topic == TOPIC and names is None:
            names = _signal_names(rec.metadata, path)
        elif isinstance(rec, Metadata):
            meta[rec.name] = dict(rec.metadata)
        elif isinstance(rec, Attachment) and attachments:
            atts[rec.name] = rec.data
    return names, meta, atts, report


def _damaged(path: Path, offset: int):
    from cosim.errors import CosimError

    from cosim.logs.records import DAMAGE

    return CosimError(f"{path}: the chunk at byte {offset} is damaged ({DAMAGE}); "
                      f"'cosim recover {path} -o FIXED.mcap' keeps every other chunk")


def _messages_indexed(path: Path, start, end):
    """Blocks of whole ``/cosim`` message payloads, chunk by chunk through the chunk index.

    A chunk whose records after its leading schema/channel records are all messages of one
    size (what :class:`McapLog` writes) is cut into payloads with one numpy view, selecting by
    log time; any other chunk is walked record by record."""
    from mcap.data_stream import ReadDataStream
    from mcap.reader import make_reader
    from mcap.records import Chunk

    from cosim.logs.records import DamagedChunk, chunk_data

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        cid = next(c.id for c in summary.channels.values() if c.topic == TOPIC)
        size = 4 + 8 * (1 + len(_signal_names(summary.channels[cid].metadata, path)))
        if not summary.chunk_indexes:  # an unchunked file: records in sequence
            yield from _messages_streamed(path, start, end)
            return
        for ci in sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset)):
            after = end is not None and ci.message_start_time >= end
            before = start is not None and ci.message_end_time < start
            if after or before:
                continue
            if ci.message_index_offsets and cid not in ci.message_index_offsets:
                continue
            f.seek(ci.chunk_start_offset + 9)  # opcode and record length
            chunk = Chunk.read(ReadDataStream(f))
            try:
                data = chunk_data(chunk, ci.chunk_start_offset)
            except DamagedChunk:
                raise _damaged(path, ci.chunk_start_offset) from None
            block = _chunk_payloads(data, cid, size, start, end)
            if block:
                yield block


_MESSAGE = 0x05  # MCAP opcode
_HEAD = 9 + 2 + 4 + 8 + 8  # opcode, length, channel id, sequence, log time, publish time


def _chunk_payloads(data: bytes, cid: int, size: int, start, end) -> bytes:
    """The payloads of channel ``cid`` with start ≤ log time < end in a chunk's records, joined."""
    pos = 0
    while pos < len(data) and data[pos] != _MESSAGE:  # schema and channel records come first
        pos += 9 + int.from_bytes(data[pos + 1:pos + 9], "little")
    rec = _HEAD + size
    body = memoryview(data)[pos:]
    if len(body) % rec == 0 and len(body):
        arr = np.frombuffer(body, dtype=np.uint8).reshape(-1, rec)
        length = arr[:, 1:9].copy().view("<u8")[:, 0]
        chan = arr[:, 9:11].copy().view("<u2")[:, 0]
        if np.all(arr[:, 0] == _MESSAGE) and np.all(length == rec - 9) and np.all(chan == cid):
            t = arr[:, 15:23].copy().view("<u8")[:, 0]
            sel = np.ones(t.size, bool)
            if start is not None:
                sel &= t >= start
            if end is not None:
                sel &= t < end
            return arr[sel, _HEAD:].tobytes()
    out = []  # general case: walk the records
    while pos < len(data):
        op, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        if op == _MESSAGE and int.from_bytes(data[pos + 9:pos + 11], "little") == cid:
            if length + 9 - _HEAD != size:
                raise _WrongSize(length + 9 - _HEAD, size)
            t = int.from_bytes(data[pos + 15:pos + 23], "little")
            if (start is None or t >= start) and (end is None or t < end):
                out.append(data[pos + _HEAD:pos + 9 + length])
        pos += 9 + length
    return b"".join(out)


def _messages_streamed(path: Path, start, end):
    """Payloads of the ``/cosim`` messages of a file walked record by record (to its last whole
    record); a damaged chunk is an error."""
    from mcap.records import Channel, Message

    from cosim.logs.records import ScanReport, scan

    channel_id, report = None, ScanReport()
    for rec in scan(path, report):
        if report.damaged:
            raise _damaged(path, report.damaged[0])
        if isinstance(rec, Channel) and rec.topic == TOPIC:
            channel_id = rec.id
        elif isinstance(rec, Message) and rec.channel_id == channel_id:
            if (start is None or rec.log_time >= start) and (end is None or rec.log_time < end):
                yield rec.data
    if report.damaged:
        raise _damaged(path, report.damaged[0])


def _batches(raw, dtype: np.dtype, keep: list[str], n: int):
    """Decode blocks of whole payloads (each a multiple of the message size) into batches of n."""
    pending, count = [], 0
    for block in raw:
        if len(block) % dtype.itemsize:
            raise _WrongSize(len(block), dtype.itemsize)
        pending.append(block)
        count += len(block) // dtype.itemsize
        if count >= n:
            buf = b"".join(pending)
            k = (count // n) * n
            t, sig = _decode(buf[: k * dtype.itemsize], dtype, keep)
            for i in range(0, k, n):
                yield t[i:i + n], {s: v[i:i + n] for s, v in sig.items()}
            pending, count = [buf[k * dtype.itemsize:]], count - k
    if count:
        yield _decode(b"".join(pending), dtype, keep)


def _decode(buf: bytes, dtype: np.dtype, keep: list[str]):
    rec = np.frombuffer(buf, dtype=dtype)
    return np.ascontiguousarray(rec["time"]), {s: np.ascontiguousarray(rec[s]) for s in keep}


def time_span(path) -> tuple[float, float, int]:
    """First and last message time [s] and message count of a log, from its summary when it has
    one (no message is read), else by streaming only the times."""
    from mcap.reader import make_reader

    path = log_file(path)
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
            st = summary.statistics if summary is not None else None
            if st is not None and st.message_count:
                reader = make_reader(f)
                meta = {m.name: dict(m.metadata) for m in reader.iter_metadata() if m.name == "cosim"}
                epoch = epoch_ns(meta)
                return ((st.message_start_time - epoch) / 1e9, (st.message_end_time - epoch) / 1e9,
                        int(st.message_count))
    except Exception:  # noqa: BLE001 - fall back to streaming
        pass
    t0, t1, count = None, None, 0
    for t, _ in stream(path, signals=[], warn=False):
        if t.size:
            t0 = float(t[0]) if t0 is None else t0
            t1, count = float(t[-1]), count + t.size
    return (t0, t1, count) if count else (float("nan"), float("nan"), 0)


def units(metadata: dict, attachments: dict[str, bytes]) -> dict[str, str]:
    """Unit of each logged signal ``<instance>.<variable>`` from the attached modelDescriptions
    (``fmu/<stem>/modelDescription.xml``) and the ``cosim`` metadata's instance → FMU file map."""
    import xml.etree.ElementTree as ET

    try:
        fmus = json.loads(metadata.get("cosim", {}).get("fmus", "{}"))
    except ValueError:
        return {}
    if not isinstance(fmus, dict):
        return {}  # a log another program wrote, or one edited: no units rather than a traceback
    per_stem = {}
    out = {}
    for inst, info in fmus.items():
        if not (isinstance(info, dict) and isinstance(info.get("file", ""), str)):
            continue
        stem = Path(info.get("file", "")).stem
        if stem not in per_stem:
            xml = attachments.get(f"fmu/{stem}/modelDescription.xml")
            table = {}
            try:
                root = ET.fromstring(xml) if xml else None
            except ET.ParseError:
                root = None
            if root is not None:
                for v in root.iter("ScalarVariable"):
                    real = v.find("Real")
                    if real is not None and real.get("unit"):
                        table[v.get("name")] = real.get("unit")
            per_stem[stem] = table
        for name, u in per_stem[stem].items():
            out[f"{inst}.{name}"] = u
    return out


def read(path, signals=None, t_range: tuple[float, float] | None = None, attachments: bool = False,
         warn: bool = True) -> LogData:
    """Read a cosim MCAP log into numpy arrays keyed ``<instance>.<variable>``.

    ``signals``: names or glob patterns to keep (default all); ``t_range``: (t0, t1) [s].
    Only the kept signals are decoded and held (see :func:`stream`).  A file without a summary
    (a run that was killed) is streamed up to its last whole chunk.
    """
    log = stream(path, signals=signals, t_range=t_range, attachments=attachments, warn=warn)
    times, cols = [], {s: [] for s in log.keep}
    for t, sig in log:
        times.append(t)
        for s in log.keep:
            cols[s].append(sig[s])
    cat = (lambda xs: np.concatenate(xs) if xs else np.zeros(0))
    t = cat(times)
    _check_times(path, t)
    return LogData(t, {s: cat(cols[s]) for s in log.keep}, log.metadata, log.attachments, log.complete,
                   log.status)


def _check_times(path, t: np.ndarray) -> None:
    """A cosim log's times are finite and increase (a stop's point may repeat) over a span > 0."""
    from cosim.errors import CosimError

    bad = "not finite" if not np.all(np.isfinite(t)) else "decreasing" if np.any(np.diff(t) < 0) else \
        "all equal" if t.size > 1 and t[-1] == t[0] else None
    if bad:
        raise CosimError(f"{path}: its message times are {bad}; not a log cosim wrote (each message is a later "
                         f"point of the run)")


def check_count(paths, most: int, what: str) -> None:
    """At most ``most`` logs read together (``what``: how, for the line said otherwise)."""
    from cosim.errors import CosimError

    if len(paths) > most:
        raise CosimError(f"{len(paths)} logs given; at most {most} are {what} (split them, or compare "
                         f"a batch's runs with its summary CSV)")


def check_window(path, t_range) -> None:
    """``t_range`` (start, end) [s], either None, as the --start/--end of a command reading ``path``:
    start before end, and some logged point inside (one line naming the log's span otherwise)."""
    from cosim.errors import CosimError

    if t_range is None:
        return
    lo, hi = t_range
    if lo is not None and hi is not None and not lo < hi:
        raise CosimError(f"--end {hi:g} s is not after --start {lo:g} s")
    t0, t1, count = time_span(path)
    if count and ((lo is not None and lo > t1) or (hi is not None and hi < t0)):
        raise CosimError(f"--start/--end {'start' if lo is None else f'{lo:g}'}–{'end' if hi is None else f'{hi:g}'} "
                         f"s: {path} spans {t0:g}–{t1:g} s; no logged point lies there")
