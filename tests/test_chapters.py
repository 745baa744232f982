"""Every chapter of the book executes end to end in the smoke profile.

The chapters are MyST markdown notebooks (jupytext); each is executed with
nbclient in its own folder, as Jupyter Book does, with ``TRAVLIB_PROFILE=smoke``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _toc_files() -> list[Path]:
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    files = [toc["root"]]
    for part in toc.get("parts", []):
        files += [c["file"] for c in part.get("chapters", [])]
    return [ROOT / f"{f}.md" for f in files]


def _is_notebook(path: Path) -> bool:
    return "jupytext:" in path.read_text().split("\n---", 2)[0]


CHAPTERS = [p for p in _toc_files() if _is_notebook(p)]


def execute_chapter(chapter: Path):
    """Execute ``chapter`` with nbclient in its own folder (as Jupyter Book does) in the calling
    process's environment: ``(executed notebook, wall seconds, text of its code cells' outputs)``.
    ``benchmarks/smoke_chapters.py`` times the chapters with it."""
    import jupytext
    from nbclient import NotebookClient

    nb = jupytext.read(chapter)
    start = time.perf_counter()
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(chapter.parent)}}).execute()
    elapsed_s = time.perf_counter() - start
    outputs = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                      for o in c.get("outputs", []))
    return nb, elapsed_s, outputs


def test_toc_files_exist():
    assert CHAPTERS, "no notebook chapters in _toc.yml"
    for p in _toc_files():
        assert p.exists(), p


@pytest.mark.chapters
@pytest.mark.parametrize("chapter", CHAPTERS, ids=[p.stem for p in CHAPTERS])
def test_chapter_executes(chapter, monkeypatch, record_property):
    monkeypatch.setenv("TRAVLIB_PROFILE", "smoke")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("PYTHONWARNINGS", os.environ.get("PYTHONWARNINGS", ""))
    _, elapsed_s, outputs = execute_chapter(chapter)
    # The 120 s a smoke chapter may take is judged by benchmarks/smoke_chapters.py, alone on the
    # machine; here two test processes share the cores.
    record_property("elapsed_s", round(elapsed_s, 1))
    assert "smoke" in outputs, "a chapter must print the profile it runs"
