"""Export of logged signals to CSV and Parquet, streamed batch by batch (signals by glob, a time range)."""
from __future__ import annotations


import numpy as np

from cosim.errors import CosimError
from cosim.files import check_target, writing
from cosim.logs import stream, units
from cosim.logs.reader import check_window


def _export_stream(path, signals, t_range):
    log = stream(path, signals=signals, t_range=t_range)
    if signals and not log.keep:
        raise CosimError(f"{path}: no signal matches {' '.join(signals)}")
    return log


def export_csv(path, csv_path, signals=None, t_range=None) -> int:
    """Write ``time`` and one column per signal (named ``<instance>.<variable>``), streaming
    the log batch by batch; returns the number of rows."""
    inputs = [(path, "the log being exported")]
    check_target(csv_path, inputs, "CSV", "--csv")
    check_window(path, t_range)
    log = _export_stream(path, signals, t_range)
    n = 0
    with writing(csv_path, inputs, "CSV", "--csv") as tmp, open(tmp, "w") as f:
        f.write(",".join(["time"] + log.keep) + "\n")
        for t, sig in log:
            np.savetxt(f, np.column_stack([t] + [sig[s] for s in log.keep]), delimiter=",", fmt="%.10g")
            n += t.size
    return n


def export_parquet(path, parquet_path, signals=None, t_range=None) -> int:
    """Write a Parquet file (pyarrow): float64 columns ``time`` and ``<instance>.<variable>``,
    each with its unit in the field metadata, one row group per streamed batch; returns rows."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    inputs = [(path, "the log being exported")]
    check_target(parquet_path, inputs, "Parquet file", "--parquet")
    check_window(path, t_range)
    log = stream(path, signals=signals, t_range=t_range, attachments=True)
    if signals and not log.keep:
        raise CosimError(f"{path}: no signal matches {' '.join(signals)}")
    unit = units(log.metadata, log.attachments)
    schema = pa.schema([pa.field("time", pa.float64(), metadata={"unit": "s"})]
                       + [pa.field(s, pa.float64(), metadata={"unit": unit.get(s, "")}) for s in log.keep],
                       metadata={"source": str(path),
                                 "description": log.metadata.get("cosim", {}).get("description", "")})
    n = 0
    with writing(parquet_path, inputs, "Parquet file", "--parquet") as tmp, pq.ParquetWriter(tmp, schema) as w:
        for t, sig in log:
            w.write_table(pa.Table.from_arrays([pa.array(t)] + [pa.array(sig[s]) for s in log.keep], schema=schema))
            n += t.size
    return n
