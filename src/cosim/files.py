"""Reading the user's text files (orchestrations, tracks, batch and optimisation specs) with
one-line errors for what goes wrong outside cosim: a missing file, a folder, no permission, a
binary file) and writing results so that nothing the user has is lost: whole or not at all,
never onto an input or a device."""
from __future__ import annotations

import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from cosim.errors import CosimError, clip


MAX_SPEC = 64 << 20  # bytes: the largest orchestration, batch or design file read
MAX_TEXT = 1 << 30  # bytes: the largest text input read (a 1 GiB track is ~30 million rows)


def read_text(path, what: str, limit: int = MAX_TEXT) -> str:
    """The UTF-8 text of ``path`` (``what``: "orchestration file", "track file", …): a regular file
    of at most ``limit`` bytes."""
    path = Path(path)
    if not path.exists():
        raise CosimError(f"{what} {path} does not exist")
    if path.is_dir():
        raise CosimError(f"{path}: is a folder; expected the {what}")
    try:
        if not path.is_file():
            raise CosimError(f"{path}: is not a regular file (a device, pipe or socket); expected the {what}")
        size = path.stat().st_size
        if size > limit:
            raise CosimError(f"{path}: {size / 2**20:.0f} MiB is more than the {limit / 2**20:.0f} MiB a {what} "
                             f"may have")
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise CosimError(f"{path}: cannot read the {what}: {e.strerror}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise CosimError(f"{path}: not a text file (byte {e.start} is not UTF-8); expected the {what} "
                         f"as UTF-8 text") from None


def read_json(path, what: str):
    """The JSON document of ``path``, a syntax error as one line naming the line."""
    return parse_json(read_text(path, what, MAX_SPEC), path)


def _no_duplicates(pairs):
    seen = {}
    for k, v in pairs:
        if k in seen:
            raise _DuplicateKey(k)
        seen[k] = v
    return seen


class _DuplicateKey(ValueError):
    pass


class _NotJson(ValueError):
    pass


def _no_constant(name: str):
    raise _NotJson(f"{name} is not a JSON number")


def _finite(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise _NotJson(f"{clip(text, 30)} is beyond the range of a double")
    return v


def parse_json(text: str, path) -> object:
    """``text`` (the content of ``path``) as JSON; a syntax error, a key given twice in one object
    (the last would silently win), NaN or Infinity (not JSON) or nesting too deep to read is one line
    naming the file."""
    import json

    try:
        return json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_no_constant,
                          parse_float=_finite)
    except json.JSONDecodeError as e:
        raise CosimError(f"{path}: malformed JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    except _NotJson as e:
        raise CosimError(f"{path}: {e.args[0]}; give a finite number") from None
    except _DuplicateKey as e:
        raise CosimError(f"{path}: the key {e.args[0]!r} appears twice in one JSON object; give each key "
                         f"once") from None
    except ValueError as e:  # an integer of more digits than Python converts
        raise CosimError(f"{path}: malformed JSON: {e.args[0].split(';')[0]}") from None
    except RecursionError:
        raise CosimError(f"{path}: JSON nested too deep to read") from None


def same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file (symlinks, ``..`` and hard links alike)."""
    try:
        sa, sb = os.stat(a), os.stat(b)
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def fmu_cache() -> Path:
    """Where built FMUs are kept: ``$COSIM_FMU_CACHE`` or ``~/.cache/cosim/fmus``."""
    env = os.environ.get("COSIM_FMU_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "cosim" / "fmus"


def extract_cache() -> Path:
    """Where FMUs are unzipped to run: ``$COSIM_EXTRACT_CACHE`` or ``~/.cache/cosim/extracted``."""
    env = os.environ.get("COSIM_EXTRACT_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "cosim" / "extracted"


def check_not_cache(out, flag: str = "-o", folder: bool = False) -> None:
    """Refuse a file (``folder``: a folder) to write inside cosim's own caches (the built FMUs, the
    unzipped ones)."""
    where = Path(os.path.realpath(Path(out) if folder else Path(out).parent))
    for root, what in ((fmu_cache(), "built FMUs"), (extract_cache(), "unzipped FMUs")):
        real = Path(os.path.realpath(root))
        if where == real or real in where.parents:
            raise CosimError(f"{flag} {out}: is inside {root}, where cosim keeps its {what}; write it elsewhere")


def check_target(out, inputs=(), what: str = "output", flag: str = "-o") -> Path:
    """``out`` checked as a file to write: not a folder, device, pipe or socket, and not the same
    file as any of ``inputs`` (paths, or (path, "the log read") pairs naming what each is)."""
    out = Path(out)
    if out.exists():
        if out.is_dir():
            raise CosimError(f"{flag} {out}: is a folder; expected the name of the {what} file")
        if not out.is_file():
            raise CosimError(f"{flag} {out}: is not a regular file (a device, pipe or socket); "
                             f"cosim writes the {what} only to a regular file")
    for item in inputs:
        path, name = item if isinstance(item, tuple) else (item, "an input of this command")
        if path is not None and same_file(out, Path(path)):
            raise CosimError(f"{flag} {out}: is {name}; write the {what} to another file")
    check_not_cache(out, flag)
    return out


@contextmanager
def writing(out, inputs=(), what: str = "output", flag: str = "-o"):
    """Write a file whole or not at all: yields a temporary path beside ``out`` (checked by
    :func:`check_target`) and renames it onto ``out`` when the block ends without an error;
    on any error the temporary file is removed and ``out`` is as it was.  A failure of the
    file system (permissions, full disk) is one line naming ``out``."""
    out = check_target(out, inputs, what, flag)
    tmp = None
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)  # new, never followed
        tmp = Path(name)
        os.fchmod(fd, 0o666 & ~_umask())  # as a file opened for writing would be, not mkstemp's 0600
        os.close(fd)
        yield tmp
        os.replace(tmp, out)
    except OSError as e:
        if tmp is not None:
            _remove(tmp)
        raise CosimError(f"{out}: cannot write the {what}: {e.strerror or e}") from None
    except BaseException:
        if tmp is not None:
            _remove(tmp)
        raise


def open_own(path, mode: str = "w"):
    """A file cosim keeps in its own folder (a study's progress or worker log) opened for writing
    ("w") or appending ("a"), never through a symbolic link nor onto anything but a regular file."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise CosimError(f"{path}: is a symbolic link or not a regular file; cosim writes this file itself: "
                         f"move it away and run again")
    if path.exists() and path.stat().st_nlink > 1:
        raise CosimError(f"{path}: has another name (a hard link); cosim writes this file itself: move it away "
                         f"and run again")
    flags = os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | (os.O_APPEND if mode == "a" else os.O_TRUNC)
    try:
        return os.fdopen(os.open(path, flags, 0o644), mode)
    except OSError as e:
        raise CosimError(f"{path}: cannot write: {e.strerror or e}") from None


def write_text(out, text: str, inputs=(), what: str = "output", flag: str = "-o") -> Path:
    """``text`` written to ``out`` whole (UTF-8), through :func:`writing`."""
    with writing(out, inputs, what, flag) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(out)


def free_name(path: Path) -> Path:
    """``path``, or the first of ``<stem>-2<suffix>``, ``-3``, … that does not exist yet."""
    k = 2
    cand = path
    while cand.exists() or cand.is_symlink():
        cand = path.with_name(f"{path.stem}-{k}{path.suffix}")
        k += 1
    return cand


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass


def named_by_orchestration(path, raw: dict) -> list[tuple[Path, str]]:
    """The files the orchestration ``raw`` (read from ``path``) names, as (path, what) pairs for
    :func:`check_target`: the JSON itself, its FMU files and its track file."""
    path = Path(path)
    out = [(path, "the orchestration read")]

    def near(ref) -> Path:
        p = Path(ref)
        return p if p.is_absolute() else path.parent / p

    instances = raw.get("instances") if isinstance(raw, dict) else None
    for name, spec in (instances.items() if isinstance(instances, dict) else ()):
        ref = spec.get("fmu") if isinstance(spec, dict) else None
        if isinstance(ref, str) and ref.endswith(".fmu"):
            out.append((near(ref), f"the FMU of {name}"))
        data = spec.get("parameters", {}).get("file") if isinstance(spec, dict) and \
            isinstance(spec.get("parameters"), dict) else None
        if isinstance(data, str) and data:  # a file the FMU reads (the rig's profile)
            out.append((near(data), f"the data file of {name}"))
    track = raw.get("track") if isinstance(raw, dict) else None
    if isinstance(track, dict) and isinstance(track.get("file"), str):
        out.append((near(track["file"]), "the orchestration's track file"))
    return out


def relocate_orchestration(raw: dict, src, out) -> None:
    """Rewrite the relative FMU and track-file paths of ``raw`` (read from ``src``) so that they
    still name the same files from ``out``'s folder."""
    old, new = Path(src).resolve().parent, Path(out).resolve().parent
    if old == new:
        return

    def moved(ref: str) -> str:
        return ref if Path(ref).is_absolute() else os.path.relpath(old / ref, new)

    for spec in (raw.get("instances") or {}).values():
        if isinstance(spec, dict) and isinstance(spec.get("fmu"), str) and spec["fmu"].endswith(".fmu"):
            spec["fmu"] = moved(spec["fmu"])
    track = raw.get("track")
    if isinstance(track, dict) and isinstance(track.get("file"), str):
        track["file"] = moved(track["file"])
