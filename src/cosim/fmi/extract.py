"""Archives (FMUs, SSPs) unzipped once per content and reused by every later run.

Each archive is extracted into ``<root>/<stem>-<sha256 of its bytes>/``, the root being
``$COSIM_EXTRACT_CACHE`` or ``~/.cache/cosim/extracted``: a second run, in this process or
another, finds the folder and uses it; a changed FMU gets a new folder.  Extraction goes to a
temporary sibling renamed into place, so concurrent runs never see half a folder.  Folders not
used for 30 days are removed when a new one is made.  Where the root cannot be written, the
archive goes to a temporary folder, removed at exit (:func:`remove_temporaries`).

Extraction is bounded: at most ``$COSIM_EXTRACT_MAX_MB`` (default 2048) MiB in all, 20 000
members, and no member over 1 MiB that inflates more than 1000× (a zip bomb); a limit hit, or
a failure of the disk, removes what was written.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import time
import zipfile
from pathlib import Path, PurePosixPath

from cosim.errors import CosimError, shown
from cosim.files import extract_cache

DONE = ".cosim-extracted"  # marker written last; its mtime is the folder's last use
KEEP_DAYS = 30
MAX_MEMBERS = 20_000
MAX_RATIO = 1000.0  # uncompressed / compressed, for members over 1 MiB
_SEEN: dict[tuple[Path, int, int], Path] = {}
_TEMPORARY: list[Path] = []  # fallback folders of this process, removed at exit


def max_bytes() -> int:
    """The most an archive may unzip to [bytes] ($COSIM_EXTRACT_MAX_MB, default 2048 MiB)."""
    try:
        return int(float(os.environ.get("COSIM_EXTRACT_MAX_MB", "2048")) * 2**20)
    except ValueError:
        raise CosimError(f"COSIM_EXTRACT_MAX_MB={os.environ['COSIM_EXTRACT_MAX_MB']!r}: expected a number of "
                         f"MiB") from None


def _check_sizes(archive: Path, infos) -> None:
    """Refuse an archive whose members are too many, too big in all, or inflate like a zip bomb."""
    if len(infos) > MAX_MEMBERS:
        raise CosimError(f"{archive}: {len(infos)} archive members is more than the {MAX_MEMBERS} cosim unzips")
    total, limit = 0, max_bytes()
    for i in infos:
        total += i.file_size
        if i.file_size > 2**20 and i.file_size > MAX_RATIO * max(i.compress_size, 1):
            raise CosimError(f"{archive}: archive member {i.filename[:80]!r} inflates {i.file_size / 2**20:.0f} "
                             f"MiB from {i.compress_size / 2**10:.0f} KiB (more than {MAX_RATIO:.0f}×): refused as "
                             f"a zip bomb")
    if total > limit:
        raise CosimError(f"{archive}: unzips to {total / 2**20:.0f} MiB, more than the {limit / 2**20:.0f} MiB "
                         f"allowed (set COSIM_EXTRACT_MAX_MB to allow more)")


def root() -> Path:
    return extract_cache()


def safe_extract(archive: Path, dest: Path) -> Path:
    """Unzip ``archive`` into ``dest``, refusing members whose paths escape ``dest``."""
    dest = dest.resolve()
    try:
        with zipfile.ZipFile(archive) as z:
            _check_sizes(archive, z.infolist())
            for name in z.namelist():
                p = PurePosixPath(name.replace("\\", "/"))
                target = (dest / p).resolve()
                if p.is_absolute() or ":" in name or not target.is_relative_to(dest):
                    raise CosimError(f"{archive}: archive member {shown(name)} would be written outside the "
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
    import tempfile

    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=base))  # a new folder, never a link
    try:
        safe_extract(archive, tmp)
        (tmp / DONE).write_text(str(archive) + "\n")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)  # a limit, a full disk: nothing half-made is left
        raise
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
    if not _TEMPORARY:
        atexit.register(remove_temporaries)
    _TEMPORARY.append(dest)
    try:
        return safe_extract(archive, dest)
    except OSError as e:
        shutil.rmtree(dest, ignore_errors=True)
        raise CosimError(f"{archive}: cannot unzip it into {dest}: {e.strerror or e}") from None
    except BaseException:
        shutil.rmtree(dest, ignore_errors=True)
        raise


def remove_temporaries() -> None:
    """Remove the fallback folders this process made (called before ``os._exit`` and at exit)."""
    while _TEMPORARY:
        shutil.rmtree(_TEMPORARY.pop(), ignore_errors=True)
