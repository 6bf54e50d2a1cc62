"""``cosim recover``: a log cut short (a killed run's ``.partial`` file) rewritten whole.

The records are walked with :func:`cosim.logs.records.scan` (chunk CRCs checked) and written
again with mcap's writer: the schema, the channel, the metadata, the attachments and the
messages of every whole chunk, then a summary and an index, so mcap's ``make_reader`` and
Foxglove open the result.  The metadata record ``status`` says the log is incomplete and
where the original ended.
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from cosim.errors import CosimError
from cosim.files import check_target
from cosim.logs.reader import epoch_ns
from cosim.logs.records import DAMAGE, ScanReport, scan
from cosim.logs.writer import lock


@dataclass
class Recovered:
    """What :func:`recover` kept: messages, whole chunks, and where the source ended."""

    source: Path
    output: Path
    messages: int
    last_time: float | None  # [s]
    report: ScanReport


def _not_live(src: Path) -> None:
    """Refuse a log that a live run is still writing (it holds the file's lock)."""
    import os

    try:
        fd = os.open(src, os.O_RDONLY)
    except OSError as e:
        raise CosimError(f"{src}: cannot read the log: {e.strerror}") from None
    try:
        if not lock(fd):
            raise CosimError(f"{src}: a live run is writing this log (it holds its lock); wait for the run to "
                             f"end, or stop it, then recover")
    finally:
        os.close(fd)  # releases the lock taken


def _writer_for(out: Path):
    try:
        f = open(out, "xb")
    except FileExistsError:
        raise CosimError(f"-o {out}: exists; recover writes a new file (choose another name)") from None
    except OSError as e:
        raise CosimError(f"-o {out}: cannot write: {e.strerror}") from None
    w = Writer(f, chunk_size=256 * 1024, compression=CompressionType.LZ4)
    w.start(profile="ros2", library="cosim recover")
    return f, w


def recover(src, out) -> Recovered:
    """Rewrite the MCAP file ``src`` as a whole, indexed MCAP file ``out`` (which must not exist)."""
    src, out = Path(src), Path(out)
    if not src.is_file():
        raise CosimError(f"{src}: no such log file" + ("" if not src.exists() else " (not a regular file)"))
    check_target(out, [(src, "the log being recovered")], "recovered log")
    _not_live(src)
    report = ScanReport()
    records = scan(src, report)
    try:
        first = next(records, None)
    except ValueError as e:
        raise CosimError(f"{src}: {e}") from None
    f, w = _writer_for(out)
    try:
        n, last, status = _copy(w, itertools.chain([first] if first is not None else [], records))
        whole = report.truncated_at is None and not report.damaged and status is not None
        w.add_metadata("status", status if whole else _status(src, report, n, last, status))
        w.finish()
    except BaseException as e:
        f.close()
        out.unlink(missing_ok=True)
        if isinstance(e, OSError):  # the disk filled, say: the source stays as it was
            raise CosimError(f"-o {out}: writing the recovered log failed: {e.strerror or e}; {src} is "
                             f"untouched") from None
        raise
    f.close()
    return Recovered(src, out, n, last, report)


def _copy(w: Writer, records) -> tuple[int, float | None, dict | None]:
    """Every record into the writer; returns (messages, last log time [s], the source's status)."""
    schemas, channels, n, last, status, epoch = {}, {}, 0, None, None, 0
    for rec in records:
        if isinstance(rec, Schema):
            schemas[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
        elif isinstance(rec, Channel):
            channels[rec.id] = w.register_channel(rec.topic, rec.message_encoding, schemas.get(rec.schema_id, 0),
                                                  dict(rec.metadata))
        elif isinstance(rec, Message) and rec.channel_id in channels:
            w.add_message(channels[rec.channel_id], log_time=rec.log_time, data=rec.data,
                          publish_time=rec.publish_time, sequence=rec.sequence)
            n, last = n + 1, (rec.log_time - epoch) / 1e9
        elif isinstance(rec, Metadata):
            if rec.name == "cosim":  # written before the first message: log times are epoch + simulated time
                epoch = epoch_ns({"cosim": dict(rec.metadata)})
            if rec.name == "status":
                status = dict(rec.metadata)
            else:
                w.add_metadata(rec.name, dict(rec.metadata))
        elif isinstance(rec, Attachment):
            w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
    return n, last, status


def _status(src: Path, report: ScanReport, n: int, last: float | None, old: dict | None) -> dict[str, str]:
    parts = [report.ending(src.name)]
    if report.damaged:
        parts.append(f"{len(report.damaged)} damaged chunk(s) left out (at bytes "
                     f"{', '.join(map(str, report.damaged))})")
    why = f"the run {old.get('reason')}" if old else "the run was killed before it finished"
    return {"complete": "false", "reason": f"recovered: {why}; " + "; ".join(parts),
            "last_time": json.dumps(last), "messages": json.dumps(n)}


def format_result(r: Recovered) -> str:
    rep = r.report
    lines = [f"wrote {r.output}: {r.messages} messages from {rep.whole_chunks} whole chunk(s)"
             + (f", up to t = {r.last_time:.6g} s" if r.last_time is not None else "")]
    if not rep.footer:
        lines.append(f"{rep.ending(str(r.source))} (a run that was killed): what followed the last whole "
                     f"chunk is lost")
    for off in rep.damaged:
        lines.append(f"{r.source}: the chunk at byte {off} is damaged ({DAMAGE}) and was left out")
    return "\n".join(lines)
