"""The built book reads offline: a small book with this project's ``_config.yml`` and vendored
MathJax, built by Jupyter Book in a temporary folder (a few seconds), loads nothing from outside
the book; a page that would is a build error."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from travlib.offline_book import check_html_dir, external_resources, is_external

ROOT = Path(__file__).resolve().parents[1]
MATHJAX = ROOT / "_static" / "mathjax"
CDN = "https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js"

PAGE = r"""# Math

The pose at time $t$ is **traversable** iff the displacement exceeds $d$:

$$ \big(p(t+T) - p(t)\big) \cdot \big(\cos\theta(t), \sin\theta(t)\big) > d,
\qquad T = 1\,\mathrm{s},\ d = 0.12\,\mathrm{m}. $$
"""

CHAPTER = '''---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
    format_version: 0.13
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---

# A recording

```{code-cell} ipython3
from travlib.viewer import embed

embed("../demo.rrd")
```
'''


def test_external_resources_finds_what_a_page_loads_from_outside():
    page = f"""<html><head><script defer src="{CDN}"></script>
    <link rel="stylesheet" href="//fonts.example.org/a.css"><link rel="stylesheet" href="_static/b.css">
    <script>const URL = "https://unpkg.com/thebe@0.8.2/lib/index.js"</script></head>
    <body><a href="https://example.org/paper.pdf">a link is not a resource</a>
    <img src="data:image/png;base64,AAAA"><img src="HTTPS://img.example.org/x.png">
    <iframe src="http://localhost:9090/?url=http://localhost:8000/_static/rerun/a.rrd"></iframe>
    <script src="_static/mathjax/tex-chtml-full.js"></script></body></html>"""
    assert external_resources(page) == [
        f"<script src={CDN}>", "<link href=//fonts.example.org/a.css>",
        "<script> https://unpkg.com/thebe@0.8.2/lib/index.js", "<img src=HTTPS://img.example.org/x.png>"]
    assert not is_external("http://127.0.0.1:9090/") and is_external("http://localhost.example.org/x.js")


def test_mathjax_is_vendored_with_its_licence_and_fonts():
    assert (MATHJAX / "tex-chtml-full.js").stat().st_size > 1_000_000
    assert "Apache License" in (MATHJAX / "LICENSE").read_text()
    fonts = list((MATHJAX / "output" / "chtml" / "fonts" / "woff-v2").glob("*.woff"))
    assert len(fonts) >= 20 and any(f.name == "MathJax_Main-Regular.woff" for f in fonts)


def _book(folder: Path, files: dict[str, str]) -> Path:
    """A Jupyter Book in ``folder`` with this project's _config.yml and _static/mathjax."""
    folder.mkdir()
    shutil.copy(ROOT / "_config.yml", folder / "_config.yml")
    shutil.copytree(MATHJAX, folder / "_static" / "mathjax")
    for name, text in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text)
    return folder


def _build(book: Path) -> subprocess.CompletedProcess:
    jb = Path(sys.executable).with_name("jupyter-book")
    return subprocess.run([str(jb), "build", str(book), "-W", "-n", "--keep-going"], capture_output=True,
                          text=True, timeout=300, cwd=book)


def test_the_book_renders_math_and_recordings_from_its_own_files(tmp_path):
    toc = "format: jb-book\nroot: intro\nchapters:\n- file: book/rec\n"
    book = _book(tmp_path / "book", {"_toc.yml": toc, "intro.md": PAGE, "book/rec.md": CHAPTER})
    (book / "demo.rrd").write_bytes(b"RRF2" + bytes(100))
    result = _build(book)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    html = book / "_build" / "html"
    assert check_html_dir(html) == {}
    intro = (html / "intro.html").read_text()
    # MathJax from the book, once, on the page with math; the fonts it loads beside it
    assert intro.count('src="_static/mathjax/tex-chtml-full.js') == 1 and "cdn." not in intro
    assert r"\(t\)" in intro and r"\cos\theta(t)" in intro  # inline and display math for MathJax
    assert (html / "_static" / "mathjax" / "output" / "chtml" / "fonts" / "woff-v2" /
            "MathJax_Main-Regular.woff").is_file()
    assert "THEBE_JS_URL" not in intro
    # the chapter's one-line embed: the recording copied into the book, the viewer's place in the page
    assert (html / "_static" / "rerun" / "demo.rrd").read_bytes() == (book / "demo.rrd").read_bytes()
    rec = (html / "book" / "rec.html").read_text()
    assert 'data-rrd="../_static/rerun/demo.rrd"' in rec and "travlib serve-book" in rec
    assert "tex-chtml-full.js" not in rec  # no math on that page, no MathJax


def test_a_page_loading_from_a_cdn_fails_the_build(tmp_path):
    page = PAGE + f'\n<script src="{CDN}"></script>\n'
    book = _book(tmp_path / "book", {"_toc.yml": "format: jb-book\nroot: intro\n", "intro.md": page})
    result = _build(book)
    assert result.returncode != 0
    assert f"intro.html loads <script src={CDN}> from outside the book" in result.stderr
