"""The cache of expensive results: keyed by config hash, atomic, self-describing.

Location: ``$TRAVLIB_CACHE`` if set, else ``~/.cache/travlib``. An entry is a
folder ``<cache>/<kind>/<config-hash>/`` holding the artifact's files and a
``meta.json`` with the config, seed, library version and creation time.

Atomicity: an entry is built in a temporary sibling folder and renamed into
place only once complete, so a killed run never leaves an entry that loads as
valid (a leftover temporary folder is ignored and cleaned on the next build).
Single files are written the same way with :func:`atomic_write`.

Housekeeping: a cache hit touches the entry's ``meta.json``, so its modification
time is when the entry was last used. :func:`list_entries` lists the entries (with
their size and last use) and :func:`select_prunable` picks the ones to delete by
age or to bring the cache under a size, least recently used first;
``travlib cache list`` and ``travlib cache prune`` are the command line.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .config import config_hash, to_dict
from .errors import CacheError

ENV_VAR = "TRAVLIB_CACHE"
META = "meta.json"


def cache_root() -> Path:
    """The cache folder (created if missing)."""
    root = Path(os.environ.get(ENV_VAR) or Path.home() / ".cache" / "travlib").expanduser()
    root.mkdir(parents=True, exist_ok=True)
    return root


def library_version() -> str:
    from . import __version__

    return __version__


def describe(config, **extra) -> dict:
    """The self-description stored with an artifact: config, its hash, seed, version, time."""
    cfg = to_dict(config)
    seed = cfg.get("seed") if isinstance(cfg, dict) else None
    return {"config": cfg, "config_hash": config_hash(config), "seed": seed,
            "travlib_version": library_version(), "created_unix_s": round(time.time(), 3), **extra}


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()  # read once at import: os.umask is process-global


@contextlib.contextmanager
def atomic_path(path: Path):
    """Yield a temporary path next to ``path`` to write; rename it onto ``path`` only on success.

    For writers that want a file name (rasterio, pyarrow, numpy). The temporary
    name starts with a dot and ends in ``.tmp``, so it never looks like the artifact.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600 files; give the usual permissions
    try:
        yield Path(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_write(path: Path, mode: str = "wb"):
    """Open a temporary file next to ``path``; rename it onto ``path`` only on success."""
    with atomic_path(path) as tmp, open(tmp, mode) as fh:
        yield fh


def write_json(path: Path, data) -> None:
    """Atomically write ``data`` as indented JSON."""
    with atomic_write(path, "w") as fh:
        json.dump(data, fh, indent=2, sort_keys=True)


def entry_path(kind: str, config) -> Path:
    """Where the cache entry of ``kind`` for ``config`` lives (it may not exist)."""
    return cache_root() / kind / config_hash(config)


def load_meta(folder: Path, config=None) -> dict:
    """Read an entry's ``meta.json``; with ``config``, refuse an entry made from another one."""
    meta_file = Path(folder) / META
    if not meta_file.exists():
        raise CacheError(f"{folder} is not a travlib artifact (no {META})")
    meta = json.loads(meta_file.read_text())
    if config is not None and meta.get("config_hash") != config_hash(config):
        raise CacheError(f"{folder} was made with config {meta.get('config_hash')}, "
                         f"not the requested {config_hash(config)}")
    return meta


def cached(kind: str, config, build, **extra) -> Path:
    """Return the entry folder for ``config``, building it with ``build(folder)`` if missing.

    ``build`` writes the artifact's files into the (temporary) folder it is given.
    The finished folder is renamed into place atomically together with its ``meta.json``.
    """
    final = entry_path(kind, config)
    if (final / META).exists():
        load_meta(final, config)
        mark_used(final)
        return final
    final.parent.mkdir(parents=True, exist_ok=True)
    for stale in final.parent.glob(f".{final.name}.*.tmp"):
        shutil.rmtree(stale, ignore_errors=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent))
    try:
        build(tmp)
        write_json(tmp / META, describe(config, kind=kind, **extra))
        try:
            os.replace(tmp, final)
        except OSError:
            if not (final / META).exists():  # lost a race only if the winner finished
                raise
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


# ----------------------------------------------------------------- housekeeping
def mark_used(folder: Path) -> None:
    """Record that the entry in ``folder`` was used now (its ``meta.json`` mtime); silent if read-only."""
    with contextlib.suppress(OSError):
        os.utime(Path(folder) / META)


@dataclass(frozen=True)
class CacheEntry:
    """One folder of the cache.

    Attributes
    ----------
    kind, key : str
        ``<cache>/<kind>/<key>``; a leftover temporary build folder has a key that
        starts with a dot and ends in ``.tmp``.
    path : Path
    size_bytes : int
        Everything under the folder.
    last_used_unix_s : float
        The ``meta.json`` mtime of a complete entry (creation, then every cache hit);
        for an incomplete one the newest file in it.
    complete : bool
        False for an interrupted build: a leftover temporary folder, or a dataset whose
        generation was interrupted (resumable until it is deleted).
    what : str
        A short description from ``meta.json`` (name, mode, model kind, heightmap).
    """

    kind: str
    key: str
    path: Path
    size_bytes: int
    last_used_unix_s: float
    complete: bool
    what: str


def _describe_meta(meta: dict) -> str:
    cfg = meta.get("config") if isinstance(meta.get("config"), dict) else {}
    parts = [meta.get("name"), meta.get("mode"), meta.get("model_kind"),
             meta.get("heightmap") or cfg.get("heightmap")]
    counts = meta.get("counts")
    if isinstance(counts, dict) and "samples" in counts:
        parts.append(f"{counts['samples']:,} samples")
    return ", ".join(str(p) for p in parts if p not in (None, ""))


def _scan(folder: Path) -> tuple[int, float]:
    """Total size [bytes] and newest mtime [unix s] of the files under ``folder``."""
    size, newest = 0, folder.stat().st_mtime
    for dirpath, _, files in os.walk(folder):
        for name in files:
            with contextlib.suppress(OSError):
                st = os.stat(os.path.join(dirpath, name))
                size += st.st_size
                newest = max(newest, st.st_mtime)
    return size, newest


def _entry(kind: str, folder: Path) -> CacheEntry:
    size, newest = _scan(folder)
    meta_file = folder / META
    if folder.name.startswith(".") or not meta_file.exists():
        return CacheEntry(kind, folder.name, folder, size, newest, complete=False, what="(incomplete)")
    what = ""
    with contextlib.suppress(OSError, ValueError):
        what = _describe_meta(json.loads(meta_file.read_text()))
    return CacheEntry(kind, folder.name, folder, size, last_used_unix_s=meta_file.stat().st_mtime,
                      complete=True, what=what)


def list_entries(root: Path | None = None) -> list[CacheEntry]:
    """Every entry of the cache at ``root`` (default :func:`cache_root`), by kind then key."""
    root = Path(root) if root is not None else cache_root()
    if not root.exists():
        return []
    return [_entry(kind_dir.name, folder)
            for kind_dir in sorted(p for p in root.iterdir() if p.is_dir())
            for folder in sorted(p for p in kind_dir.iterdir() if p.is_dir())]


def select_prunable(entries: list[CacheEntry], unused_for_s: float | None = None,
                    max_total_bytes: int | None = None, now_unix_s: float | None = None) -> list[CacheEntry]:
    """The entries to delete, least recently used first.

    Parameters
    ----------
    entries : list of CacheEntry
        Candidates (for example the entries of some kinds only).
    unused_for_s : float, optional
        Delete every entry not used for this long [s].
    max_total_bytes : int, optional
        Then delete least recently used entries until the rest total at most this [bytes].
    now_unix_s : float, optional
        The present [unix s] (default: now).
    """
    if unused_for_s is None and max_total_bytes is None:
        raise CacheError("say what to prune: an age (unused_for_s) or a size (max_total_bytes)")
    if min(unused_for_s or 0, max_total_bytes or 0) < 0:
        raise CacheError("the age and the size to prune to must be >= 0")
    now = time.time() if now_unix_s is None else now_unix_s
    by_age = sorted(entries, key=lambda e: e.last_used_unix_s)
    chosen = [e for e in by_age if unused_for_s is not None and now - e.last_used_unix_s > unused_for_s]
    if max_total_bytes is not None:
        kept = by_age[len(chosen):]                    # by_age is oldest first, and so is chosen
        total = sum(e.size_bytes for e in kept)
        for e in kept:
            if total <= max_total_bytes:
                break
            chosen.append(e)
            total -= e.size_bytes
    return chosen


def remove_entry(entry: CacheEntry) -> None:
    """Delete an entry's folder (its ``meta.json`` first, so a half-deleted entry never loads)."""
    with contextlib.suppress(FileNotFoundError):
        os.unlink(entry.path / META)
    shutil.rmtree(entry.path, ignore_errors=True)
