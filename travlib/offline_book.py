"""The built book reads offline: what a page may load, and a Sphinx extension that enforces it.

A page of the book may load only files of the book itself, and frames of the local Rerun web
viewer (``http://localhost:PORT``, see :mod:`travlib.viewer`). Math is rendered by MathJax 3
served from ``_static/mathjax`` (``mathjax_path`` in ``_config.yml``; version, source and
licence in ``_static/mathjax/README.md``), not from a CDN.

``_config.yml`` lists this module in ``sphinx: extra_extensions``. It

* keeps MathJax's script to the pages with math, loaded once (Jupyter Book would add every
  ``.js`` file under ``_static`` to every page);
* removes sphinx-thebe's page scripts: Jupyter Book always loads that extension, whose inline
  configuration names thebe on a CDN; the book has no live-code buttons (they would need a
  remote Binder kernel anyway);
* after an HTML build, reads every page and warns once for each resource it would load from
  outside the book (:func:`external_resources`), so ``jupyter-book build -W`` fails.
"""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path

#: ``(tag, attribute)`` pairs whose URL a browser loads without a click.
RESOURCE_ATTRS = {("script", "src"), ("link", "href"), ("img", "src"), ("iframe", "src"),
                  ("embed", "src"), ("object", "data"), ("audio", "src"), ("video", "src"),
                  ("video", "poster"), ("source", "src"), ("track", "src"), ("input", "src")}
_LOCAL_VIEWER = re.compile(r"^https?://(localhost|127\.0\.0\.1)(:\d+)?(/|$)", re.IGNORECASE)
_EXTERNAL = re.compile(r"^\s*(https?:)?//", re.IGNORECASE)
# a script or stylesheet URL written inside an inline script (e.g. a loader's configuration)
_URL_IN_SCRIPT = re.compile(r"""["'](?:https?:)?//[^"'\s]+\.(?:m?js|css)(?:\?[^"'\s]*)?["']""", re.IGNORECASE)


def is_external(url: str) -> bool:
    """True for an absolute ``http(s)://`` or protocol-relative URL, except the local viewer."""
    return bool(_EXTERNAL.match(url)) and not _LOCAL_VIEWER.match(url.strip())


class _ResourceParser(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.found: list[str] = []
        self._in_script = False

    def handle_starttag(self, tag, attrs) -> None:
        for name, value in attrs:
            if (tag, name) in RESOURCE_ATTRS and value and is_external(value):
                self.found.append(f"<{tag} {name}={value}>")
            elif tag in ("img", "source") and name == "srcset" and value:
                self.found += [f"<{tag} srcset={u}>" for u in re.findall(r"\S+://\S+|//\S+", value)
                               if is_external(u)]
        self._in_script = tag == "script"

    def handle_endtag(self, tag) -> None:
        self._in_script = False

    def handle_data(self, data) -> None:
        if self._in_script:
            self.found += [f"<script> {m.group(0)[1:-1]}" for m in _URL_IN_SCRIPT.finditer(data)
                           if is_external(m.group(0)[1:-1])]


def external_resources(page_html: str) -> list[str]:
    """What a page would load from outside the book: one line per resource, e.g.
    ``<script src=https://cdn.example/x.js>``. Links (``<a href>``) are not resources."""
    parser = _ResourceParser()
    parser.feed(page_html)
    parser.close()
    return parser.found


def check_html_dir(html_dir: str | Path) -> dict[str, list[str]]:
    """:func:`external_resources` of every ``.html`` file under ``html_dir`` that has some,
    keyed by its path relative to ``html_dir``."""
    html_dir = Path(html_dir)
    found = {}
    for page in sorted(html_dir.rglob("*.html")):
        bad = external_resources(page.read_text(encoding="utf-8", errors="replace"))
        if bad:
            found[page.relative_to(html_dir).as_posix()] = bad
    return found


# ------------------------------------------------------------------ Sphinx extension
def _drop_thebe(app, pagename, templatename, context, doctree) -> None:
    # in place: this list is the builder's, which other handlers of this event extend (mathjax)
    # and which Sphinx resets for each page
    scripts = context.get("script_files")
    if scripts:
        scripts[:] = [s for s in scripts
                      if "THEBE_JS_URL" not in (getattr(s, "attributes", {}).get("body") or "")
                      and "sphinx-thebe.js" not in str(getattr(s, "filename", s))]


def _check_build(app, exception) -> None:
    if exception is not None or app.builder.format != "html":
        return
    from sphinx.util import logging

    logger = logging.getLogger(__name__)
    for page, bad in check_html_dir(app.outdir).items():
        for item in bad:
            logger.warning(f"{page} loads {item} from outside the book (the book must read offline)")


def _keep_mathjax_out_of_every_page(app, config) -> None:
    # Jupyter Book adds every .js file under _static to every page's html_js_files; MathJax's
    # own script is loaded by sphinx.ext.mathjax (deferred, on pages with math) from mathjax_path
    path = str(config.mathjax_path or "")
    if _EXTERNAL.match(path) or "/" not in path:
        return
    folder = path.rsplit("/", 1)[0] + "/"
    config.html_js_files = [js for js in config.html_js_files
                            if not str(js[0] if isinstance(js, tuple) else js).startswith(folder)]


def setup(app):
    app.connect("config-inited", _keep_mathjax_out_of_every_page)
    app.connect("html-page-context", _drop_thebe)
    app.connect("build-finished", _check_build)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
