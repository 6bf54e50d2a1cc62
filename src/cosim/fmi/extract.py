"""Archives (FMUs, SSPs) unzipped once per content and reused by every later run.

Each archive is extracted into ``<root>/<stem>-<sha256 of its bytes>/``, the root being
``$COSIM_EXTRACT_CACHE`` or ``~/.cache/cosim/extracted``: a second run, in this process or
another, finds the folder and uses it; a changed FMU gets a new folder.  Extraction goes to a
temporary sibling renamed into place, so concurrent runs never see half a folder.  Folders not
used for 30 days are removed when a new one is made.  Where the root cannot be written, the
archive goes to a temporary folder (removed by ``atexit`` in library use).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import time
import zipfile
from pathlib import Path, PurePosixPath

from cosim.errors import CosimError

DONE = ".cosim-extracted"  # marker written last; its mtime is the folder's last use
KEEP_DAYS = 30
_SEEN: dict[tuple[Path, int, int], Path] = {}


def root() -> Path:
    env = os.environ.get("COSIM_EXTRACT_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "cosim" / "extracted"


def safe_extract(archive: Path, dest: Path) -> Path:
    """Unzip ``archive`` into ``dest``, refusing members whose paths escape ``dest``."""
    dest = dest.resolve()
    try:
        with zipfile.ZipFile(archive) as z:
            for name in z.namelist():
                p = PurePosixPath(name.replace("\\", "/"))
                target = (dest / p).resolve()
                if p.is_absolute() or ":" in name or not str(target).startswith(str(dest)):
                    raise CosimError(f"{archive}: archive member {name!r} would be written outside the "
                                     f"extraction folder")
            z.extractall(dest)
    except (zipfile.BadZipFile, EOFError) as e:
        raise CosimError(f"{archive}: not a readable zip archive ({e})") from None
    return dest


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:20]


def extracted(archive) -> Path:
    """The folder holding ``archive`` unzipped (made once per content, reused afterwards)."""
    archive = Path(archive).resolve()
    st = archive.stat()
    key = (archive, st.st_size, st.st_mtime_ns)
    if key in _SEEN:
        return _SEEN[key]
    base = root()
    dest = base / f"{archive.stem[:40]}-{_digest(archive)}"
    try:
        if not (dest / DONE).exists():
            _make(archive, base, dest)
        os.utime(dest / DONE)
    except OSError:
        dest = _temporary(archive)
    _SEEN[key] = dest
    return dest


def _make(archive: Path, base: Path, dest: Path) -> None:
    base.mkdir(parents=True, exist_ok=True)
    _prune(base)
    tmp = base / f".{dest.name}.{os.getpid()}.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    safe_extract(archive, tmp)
    (tmp / DONE).write_text(str(archive) + "\n")
    try:
        os.rename(tmp, dest)
    except OSError:  # another process made it first: use theirs
        shutil.rmtree(tmp, ignore_errors=True)
        if not (dest / DONE).exists():
            raise


def _prune(base: Path) -> None:
    old = time.time() - KEEP_DAYS * 86400
    for d in base.iterdir():
        try:
            if d.is_dir() and not d.name.startswith(".") and (d / DONE).stat().st_mtime < old:
                shutil.rmtree(d, ignore_errors=True)
        except OSError:
            pass


def _temporary(archive: Path) -> Path:
    import atexit
    import tempfile

    dest = Path(tempfile.mkdtemp(prefix=f"cosim_{archive.stem[:20]}_"))
    atexit.register(shutil.rmtree, dest, True)
    return safe_extract(archive, dest)
