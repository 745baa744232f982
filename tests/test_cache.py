import json
import os
from dataclasses import dataclass

import pytest

from travlib import CacheError
from travlib.cache import (
    META,
    atomic_write,
    cache_root,
    cached,
    entry_path,
    list_entries,
    load_meta,
    remove_entry,
    select_prunable,
)
from travlib.config import canonical_json, config_hash


@dataclass(frozen=True)
class Cfg:
    seed: int = 1
    n: int = 3


def test_cache_root_follows_env(tmp_path, monkeypatch):
    monkeypatch.setenv("TRAVLIB_CACHE", str(tmp_path / "c"))
    assert cache_root() == tmp_path / "c" and (tmp_path / "c").is_dir()


def test_hash_is_stable_and_sensitive():
    assert config_hash(Cfg()) == config_hash(Cfg())
    assert config_hash(Cfg(seed=2)) != config_hash(Cfg())
    assert json.loads(canonical_json(Cfg()))["__type__"] == "Cfg"


def test_cached_builds_once_and_describes_itself():
    calls = []

    def build(folder):
        calls.append(folder)
        (folder / "x.txt").write_text("hello")

    a = cached("demo", Cfg(), build)
    b = cached("demo", Cfg(), build)
    assert a == b and len(calls) == 1 and (a / "x.txt").read_text() == "hello"
    meta = load_meta(a, Cfg())
    assert meta["seed"] == 1 and meta["config"]["n"] == 3 and "travlib_version" in meta
    with pytest.raises(CacheError, match="made with config"):
        load_meta(a, Cfg(seed=5))


def test_interrupted_build_leaves_no_valid_entry():
    def build(folder):
        (folder / "partial").write_text("...")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        cached("demo", Cfg(seed=9), build)
    final = entry_path("demo", Cfg(seed=9))
    assert not final.exists()
    assert list(final.parent.iterdir()) == []


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    target = tmp_path / "f.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as fh:
            fh.write(b"new but incomplete")
            raise RuntimeError("killed")
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["f.bin"]


def test_atomic_files_get_normal_permissions(tmp_path):
    with atomic_write(tmp_path / "f.txt", "w") as fh:
        fh.write("x")
    assert (tmp_path / "f.txt").stat().st_mode & 0o044 == 0o044  # group and others can read


def _entry(seed: int, size: int, last_used_unix_s: float):
    """A complete cache entry of ``size`` bytes whose last use is ``last_used_unix_s``."""
    folder = cached("demo", Cfg(seed=seed), lambda f: (f / "data.bin").write_bytes(b"x" * size))
    os.utime(folder / META, (last_used_unix_s, last_used_unix_s))
    return folder


def test_a_cache_hit_marks_the_entry_used():
    folder = _entry(1, 10, last_used_unix_s=1_000_000.0)
    assert (folder / META).stat().st_mtime == 1_000_000.0
    cached("demo", Cfg(seed=1), lambda f: pytest.fail("a hit must not build"))
    assert (folder / META).stat().st_mtime > 1_000_000.0


def test_list_entries_sizes_and_incomplete_builds():
    folder = _entry(1, 1000, last_used_unix_s=2_000_000.0)
    leftover = folder.parent / f".{folder.name}.abc.tmp"          # an interrupted build
    leftover.mkdir()
    (leftover / "partial").write_bytes(b"y" * 50)
    entries = {e.key: e for e in list_entries()}
    done = entries[folder.name]
    assert done.kind == "demo" and done.complete and done.last_used_unix_s == 2_000_000.0
    assert done.size_bytes == 1000 + (folder / META).stat().st_size
    assert not entries[leftover.name].complete and entries[leftover.name].size_bytes == 50


def test_prune_by_age_then_by_size_least_recently_used_first():
    now = 10_000_000.0
    for seed, age_days in [(1, 30), (2, 10), (3, 2), (4, 0.5)]:
        _entry(seed, 1000, last_used_unix_s=now - age_days * 86400)
    entries = list_entries()
    key = {s: entry_path("demo", Cfg(seed=s)).name for s in (1, 2, 3, 4)}
    size = {s: next(e.size_bytes for e in entries if e.key == key[s]) for s in key}
    old = select_prunable(entries, unused_for_s=7 * 86400, now_unix_s=now)
    assert [e.key for e in old] == [key[1], key[2]]
    # room for the two newest: the two least recently used go, whatever their age
    by_size = select_prunable(entries, max_total_bytes=size[3] + size[4], now_unix_s=now)
    assert [e.key for e in by_size] == [key[1], key[2]]
    both = select_prunable(entries, unused_for_s=20 * 86400, max_total_bytes=size[4], now_unix_s=now)
    assert [e.key for e in both] == [key[1], key[2], key[3]]
    assert select_prunable(entries, unused_for_s=100 * 86400, now_unix_s=now) == []
    with pytest.raises(CacheError, match="say what to prune"):
        select_prunable(entries)
    for e in old:
        remove_entry(e)
    assert sorted(e.key for e in list_entries()) == sorted([key[3], key[4]])
