"""MCAP logging of every signal, and the reader that gives them back as numpy arrays.

One message per logged communication point on topic ``/cosim``: schema
``cosim_msgs/msg/Step`` (ros2msg) with one nested struct per instance, CDR
encoded (4-byte header + packed float64), so Foxglove decodes and plots it
(``/cosim.body.top_z_a``).  Each message holds ``time`` and every logged
variable.  The original names (``body.top.z.a``) are kept in the channel
metadata, and the reader keys arrays by them.

The orchestration, the track file and each FMU's modelDescription.xml are
attached; metadata record ``cosim`` holds versions, FMU GUIDs and seeds.  Chunks
are small and flushed as they fill, so a run that dies leaves a readable
prefix; :func:`read` falls back to streaming a file that has no summary.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

TOPIC = "/cosim"
CDR_HEADER = b"\x00\x01\x00\x00"  # CDR, little endian


def _field(name: str, taken: set) -> str:
    f = re.sub(r"[^a-z0-9_]", "_", name.lower())
    if not f or not f[0].isalpha():
        f = "v_" + f
    f = re.sub(r"_+", "_", f).rstrip("_") or "v"
    base, k = f, 2
    while f in taken:
        f, k = f"{base}_{k}", k + 1
    taken.add(f)
    return f


def ros2msg_schema(groups: dict[str, list[str]]) -> tuple[str, dict[str, dict[str, str]]]:
    """Schema text for ``{instance: [variables]}`` and the field name of each variable."""
    top, sub, fields = ["float64 time"], [], {}
    taken_inst, types = {"time"}, set()
    for inst, names in groups.items():
        f_inst = _field(inst, taken_inst)
        typ = "Instance" + "".join(part.capitalize() for part in f_inst.split("_"))
        while typ in types:
            typ += "X"
        types.add(typ)
        top.append(f"{typ} {f_inst}")
        taken, fields[inst] = set(), {}
        lines = []
        for n in names:
            fields[inst][n] = _field(n, taken)
            lines.append(f"float64 {fields[inst][n]}")
        sub.append("=" * 80 + f"\nMSG: cosim_msgs/{typ}\n" + "\n".join(lines or ["float64 empty"]))
    return "\n".join(top) + "\n" + "\n".join(sub) + "\n", fields


class McapLog:
    """Writes one ``/cosim`` message per logged step from a float64 row."""

    def __init__(self, path, groups: dict[str, list[str]], metadata: dict, attachments: dict[str, bytes],
                 chunk_size: int = 256 * 1024):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb")
        self._w = Writer(self._f, chunk_size=chunk_size, compression=CompressionType.LZ4)
        self._w.start(profile="ros2", library="cosim")
        schema, fields = ros2msg_schema(groups)
        sid = self._w.register_schema("cosim_msgs/msg/Step", "ros2msg", schema.encode())
        names = [f"{i}.{n}" for i, ns in groups.items() for n in ns]
        self.names = names
        self._ch = self._w.register_channel(TOPIC, "cdr", sid, metadata={
            "signals": json.dumps(names), "fields": json.dumps(fields)})
        for name, data in attachments.items():
            self._w.add_attachment(0, 0, name, "application/octet-stream", data)
        self._w.add_metadata("cosim", {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in metadata.items()})
        self._f.flush()
        self.count = 0

    def write(self, t: float, values: np.ndarray) -> None:
        """Log ``values`` (len(names) floats) at time ``t`` [s]."""
        ns = int(round(t * 1e9))
        self._w.add_message(self._ch, log_time=ns, data=CDR_HEADER + np.float64(t).tobytes() + values.tobytes(),
                            publish_time=ns, sequence=self.count)
        self.count += 1

    def add_metadata(self, name: str, data: dict) -> None:
        self._w.add_metadata(name, {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in data.items()})

    def close(self) -> None:
        if self._f is not None:
            self._w.finish()
            self._f.close()
            self._f = None


@dataclass
class LogData:
    """Signals of one log: ``data["body.top.z.a"]`` → array, ``data.time`` → array [s]."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    metadata: dict[str, dict] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    complete: bool = True

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        return self.signals[name]

    def __contains__(self, name) -> bool:
        return name == "time" or name in self.signals

    def keys(self):
        return ["time", *self.signals]


def read(path, signals=None, t_range: tuple[float, float] | None = None, attachments: bool = False) -> LogData:
    """Read a cosim MCAP log into numpy arrays keyed ``<instance>.<variable>``.

    ``signals``: names or glob patterns to keep (default all); ``t_range``: (t0, t1) [s].
    A file without a summary (a run that was killed) is streamed up to its last whole chunk.
    """
    import fnmatch

    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from mcap.records import Attachment, Channel, Message, Metadata

    from cosim.errors import CosimError

    path = Path(path)
    if not path.exists():
        raise CosimError(f"log file {path} does not exist")
    names, rows, meta, atts, complete = None, [], {}, {}, True
    start = None if t_range is None else int(t_range[0] * 1e9)
    end = None if t_range is None else int(t_range[1] * 1e9)
    channel_id = None
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise McapError("no summary")
            for ch in summary.channels.values():
                if ch.topic == TOPIC:
                    names = json.loads(ch.metadata["signals"])
            for m in reader.iter_metadata():
                meta[m.name] = dict(m.metadata)
            if attachments:
                for a in reader.iter_attachments():
                    atts[a.name] = a.data
            for _, _, msg in reader.iter_messages(topics=[TOPIC], start_time=start, end_time=end):
                rows.append(msg.data)
        except Exception:  # noqa: BLE001 - truncated or summary-less file: stream what is there
            complete = False
            names, rows, meta = None, [], {}
            f.seek(0)
            try:
                for rec in StreamReader(f, skip_magic=False, validate_crcs=False).records:
                    if isinstance(rec, Channel) and rec.topic == TOPIC:
                        names, channel_id = json.loads(rec.metadata["signals"]), rec.id
                    elif isinstance(rec, Message) and rec.channel_id == channel_id:
                        if (start is None or rec.log_time >= start) and (end is None or rec.log_time < end):
                            rows.append(rec.data)
                    elif isinstance(rec, Metadata):
                        meta[rec.name] = dict(rec.metadata)
                    elif isinstance(rec, Attachment) and attachments:
                        atts[rec.name] = rec.data
            except Exception:  # noqa: BLE001 - stop at the truncation point
                pass
    if names is None:
        raise CosimError(f"{path}: not a cosim log (no {TOPIC} channel)")
    n = 1 + len(names)
    if rows:
        arr = np.frombuffer(b"".join(r[4:] for r in rows), dtype="<f8").reshape(len(rows), n)
    else:
        arr = np.zeros((0, n))
    keep = names if signals is None else [s for s in names if any(fnmatch.fnmatchcase(s, p) for p in signals)]
    idx = {s: i + 1 for i, s in enumerate(names)}
    return LogData(arr[:, 0].copy(), {s: arr[:, idx[s]].copy() for s in keep}, meta, atts, complete)
