"""Signal and instance name patterns: a name matches itself exactly, else as a shell glob.

FMI 3.0 array elements are named ``y[1]``, ``A[2,3]``; to ``fnmatch`` the brackets are a character
class, so ``"s.y[2]"`` would not select the signal of that name without the exact test first.
"""
from __future__ import annotations

import fnmatch


def matches(name: str, pattern: str) -> bool:
    return name == pattern or fnmatch.fnmatchcase(name, pattern)
