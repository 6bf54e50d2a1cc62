"""Signal and instance name patterns: a name matches itself exactly, else as a shell glob.

FMI 3.0 array elements are named ``y[1]``, ``A[2,3]``; to ``fnmatch`` the brackets are a character
class, so ``"s.y[2]"`` would not select the signal of that name without the exact test first.
"""
from __future__ import annotations

import fnmatch
import re

MAX_PATTERNS = 1000  # patterns one selection may have (each is tried against every name)
MAX_PATTERN_LENGTH = 1000  # characters of one pattern (a signal name is far shorter)


def matches(name: str, pattern: str) -> bool:
    return name == pattern or fnmatch.fnmatchcase(name, pattern)


def select(names, patterns, where: str = "--signals") -> list[str]:
    """The names (in their order) that match any of ``patterns``.  Exact names are looked up (any
    number of them), the globs tried as one regular expression, at most :data:`MAX_PATTERNS` of them
    and each at most :data:`MAX_PATTERN_LENGTH` characters (one line naming ``where`` otherwise), so
    the cost is one pass over the names."""
    from cosim.errors import CosimError

    exact = set(patterns)
    globs = [p for p in exact if any(c in p for c in "*?[")]
    if len(globs) > MAX_PATTERNS:
        raise CosimError(f"{where}: expected at most {MAX_PATTERNS} glob patterns, got {len(globs)}; "
                         f"a glob such as 'body.*' selects many signals at once")
    long = next((p for p in globs if len(p) > MAX_PATTERN_LENGTH), None)
    if long is not None:
        raise CosimError(f"{where}: a pattern of {len(long)} characters; expected at most {MAX_PATTERN_LENGTH}")
    rx = re.compile("|".join(fnmatch.translate(p) for p in globs)) if globs else None
    return [n for n in names if n in exact or (rx is not None and rx.match(n))]


def near(pattern: str, names, n: int = 4) -> str:
    """``"; close matches: a, b"`` for a pattern that matched nothing (difflib on the names and their
    instance parts), or "" when nothing is close."""
    import difflib

    names = list(dict.fromkeys(names))
    close = difflib.get_close_matches(pattern, names, n=n, cutoff=0.6)
    if not close and "." in pattern:  # a mistyped instance: bdy.* → body.*
        head, _, tail = pattern.partition(".")
        insts = difflib.get_close_matches(head, sorted({s.split(".", 1)[0] for s in names}), n=n, cutoff=0.5)
        close = [f"{i}.{tail}" for i in insts]
    return f"; close matches: {', '.join(close)}" if close else ""
