"""A batch's ``"best"`` table: per case, a metric at the first value of a grid axis and at its best
value (the lowest, or the highest with ``"maximise": true``), the change, and a paper's numbers beside.

    "best": {"metric": "rms_body_acc", "over": "strut.b",
             "paper": {"CVD / step": {"first": 1.5973, "best": 1.5313, "at": 6, "change_pct": -4.13}}}
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from cosim import schema
from cosim.errors import CosimError
from cosim.files import writing

PAPER_KEYS = ("first", "best", "at", "change_pct")


@dataclass(frozen=True)
class BestRow:
    case: str
    first_at: float
    first: float | None
    best_at: float | None
    best: float | None
    paper: dict

    @property
    def change_pct(self) -> float | None:
        if self.first in (None, 0.0) or self.best is None:
            return None
        return 100.0 * (self.best / self.first - 1.0)


def check(spec, metric_names: list[str], value_keys: list[str], case_names: list[str], where: str) -> dict:
    """The ``best`` settings, checked against the batch's metrics, grid axes and cases."""
    keys = {"metric", "over", "maximise", "paper"}
    if not isinstance(spec, dict):
        raise CosimError(f"{where}: expected {{\"metric\": ..., \"over\": ..., \"paper\": {{...}}}}")
    if set(spec) - keys:
        raise CosimError(schema.unknown_keys(where, set(spec) - keys, keys))
    if not isinstance(spec.get("maximise", False), bool):
        raise CosimError(f"{where}.maximise: expected true or false, got {spec['maximise']!r}")
    if not isinstance(spec.get("paper", {}), dict):
        raise CosimError(f"{where}.paper: expected {{\"CASE\": {{\"first\": …, \"best\": …}}}}, got {spec['paper']!r}")
    if spec.get("metric") not in metric_names:
        raise CosimError(f"{where}.metric: {spec.get('metric')!r} is not a metric of the batch "
                         f"({', '.join(metric_names)})")
    if spec.get("over") not in value_keys:
        raise CosimError(f"{where}.over: {spec.get('over')!r} is not a value the batch varies "
                         f"({', '.join(value_keys)})")
    for case, vals in spec.get("paper", {}).items():
        if case not in case_names:
            raise CosimError(f"{where}.paper: {case!r} is not a case; cases are {', '.join(case_names)}")
        if not isinstance(vals, dict) or set(vals) - set(PAPER_KEYS) or \
                not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals.values()):
            raise CosimError(f"{where}.paper.{case}: expected numbers for {', '.join(PAPER_KEYS)}")
    return dict(spec)


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def rows(spec: dict, run_rows: list[dict]) -> list[BestRow]:
    """One row per case, in the order the cases first appear."""
    by_case: dict[str, list] = {}
    for r in run_rows:
        by_case.setdefault(r["case"], []).append(r)
    sign = -1.0 if spec.get("maximise") else 1.0
    out = []
    for case, runs in by_case.items():
        first_at = runs[0]["values"].get(spec["over"])
        ok = [(r["values"].get(spec["over"]), r["metrics"][spec["metric"]]) for r in runs
              if r["status"] == "ok" and _finite(r["metrics"].get(spec["metric"]))]
        first = next((m for x, m in ok if x == first_at), None)
        best_at, best = min(ok, key=lambda p: sign * p[1]) if ok else (None, None)
        out.append(BestRow(case, first_at, first, best_at, best, spec.get("paper", {}).get(case, {})))
    return out


def _fmt(v, digits=4) -> str:
    return "–" if v is None else f"{v:.{digits}f}" if isinstance(v, float) else f"{v:g}"


def _at(v) -> str:
    """A grid value as written (0, 6, 2.5, S2)."""
    if v is None:
        return "–"
    return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def format_table(spec: dict, table: list[BestRow]) -> str:
    m, x = spec["metric"], spec["over"]
    paper = any(r.paper for r in table)
    head = ["case", f"{m} at {x}={_at(table[0].first_at) if table else ''}", f"best {m}", f"best {x}", "change %"]
    if paper:
        head += ["paper", "paper best", f"paper {x}", "paper %"]
    lines = [head]
    for r in table:
        row = [r.case, _fmt(r.first), _fmt(r.best), _at(r.best_at), _fmt(r.change_pct, 2)]
        if paper:
            p = r.paper
            row += [_fmt(p.get("first")), _fmt(p.get("best")), _at(p.get("at")), _fmt(p.get("change_pct"), 2)]
        lines.append(row)
    widths = [max(len(row[i]) for row in lines) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths)))
                     for row in lines)


def write_csv(path: Path, spec: dict, table: list[BestRow]) -> None:
    with writing(path, what="best-value table") as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case", "first_at", "first", "best_at", "best", "change_pct",
                    *(f"paper_{k}" for k in PAPER_KEYS)])
        for r in table:
            w.writerow([r.case, r.first_at, r.first, r.best_at, r.best, r.change_pct,
                        *(r.paper.get(k, "") for k in PAPER_KEYS)])
