"""Rerun recordings in the book: embedding them in a chapter, and serving the built book.

A chapter shows a recording with one call, run in the chapter's notebook::

    from travlib.viewer import embed
    embed(dataset)            # a dataset (its recording.rrd), a dataset folder or a .rrd file

:func:`embed` copies the recording into the book's ``_static/rerun/`` (the book's root is the
nearest folder at or above the notebook's, which is where Jupyter Book executes it, holding
``_config.yml`` and ``_toc.yml``) and returns an object that Jupyter displays as the viewer's
place in the page: an ``<iframe>`` on a Rerun web viewer on the reader's machine, filled in by a
small inline script. A static build cannot carry a live viewer, so ``travlib serve-book``
starts both halves on this machine, with no internet:

* the web viewer bundled in the ``rerun`` executable of ``rerun-sdk``
  (``rerun --serve-web`` on a free local port), relayed on ``--viewer-port`` (default 9090)
  with a Content-Security-Policy that keeps the browser on this machine (the viewer would
  otherwise fetch web fonts, check GitHub for a new release and send usage analytics);
* a static file server for ``_build/html`` on ``--port`` (default 8000) that
  allows cross-origin reads, so the viewer can fetch the book's ``.rrd`` files, and that
  tells the pages the viewer's port (``/_travlib/viewer.json``).

Then open ``http://localhost:8000``. A page opened as plain files (``file://``) shows, in the
viewer's place, a note with the command that serves it. A single recording opens with
``rerun FILE.rrd`` (native viewer) or in the browser at
``http://localhost:9090/?url=http://localhost:8000/_static/rerun/FILE.rrd``.
"""

from __future__ import annotations

import contextlib
import functools
import html
import http.server
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from .cache import atomic_path
from .errors import TravlibError

BOOK_PORT = 8000
VIEWER_PORT = 9090
#: Where the recordings go, relative to the book's root (copied into the build by Sphinx).
STATIC_RERUN = Path("_static") / "rerun"
#: Served by ``serve-book``: ``{"viewer_port": N}``, read by the embedded pages.
VIEWER_INFO_PATH = "/_travlib/viewer.json"
RECORDING = "recording.rrd"  # the recording in a dataset folder


def viewer_url(rrd_path_in_book: str, book_port: int = BOOK_PORT, viewer_port: int = VIEWER_PORT) -> str:
    """URL of the local web viewer showing a recording served by the book server."""
    rrd = f"http://localhost:{book_port}/{rrd_path_in_book.lstrip('/')}"
    return f"http://localhost:{viewer_port}/?url={rrd}"


def find_book_root(start: str | Path | None = None) -> Path:
    """The book's root: the nearest folder at or above ``start`` (default: the working folder,
    which is the chapter's folder when Jupyter Book or nbclient executes a chapter) that holds
    ``_config.yml`` and ``_toc.yml``."""
    start = Path.cwd() if start is None else Path(start)
    start = start.resolve()
    for folder in (start, *start.parents):
        if (folder / "_config.yml").is_file() and (folder / "_toc.yml").is_file():
            return folder
    raise TravlibError(f"no Jupyter Book (a folder with _config.yml and _toc.yml) at or above {start}; "
                       f"pass book_dir=")


def _recording_of(source) -> tuple[Path, str]:
    """``(path of the .rrd, default name)`` of a dataset, a dataset folder or a ``.rrd`` file."""
    folder = getattr(source, "folder", None)
    if folder is not None:  # a Dataset (duck-typed: the viewer sits below the stages)
        name = (getattr(source, "meta", None) or {}).get("name") or Path(folder).name
        return Path(folder) / RECORDING, name
    path = Path(source)
    if path.is_dir():
        return path / RECORDING, path.name
    return path, path.stem


@dataclass(frozen=True)
class EmbeddedRecording:
    """A recording copied into the book, displayed by Jupyter as the viewer's place in the page.

    Attributes
    ----------
    path : Path
        The copy, ``<book>/_static/rerun/<name>.rrd``.
    href : str
        Its URL relative to the chapter's page (e.g. ``../_static/rerun/training.rrd``).
    height_px : int
        Height of the viewer's frame.
    """

    path: Path
    href: str
    height_px: int = 560

    @property
    def name(self) -> str:
        return self.path.stem

    def _repr_html_(self) -> str:
        return viewer_html(self.href, height_px=self.height_px, size_mb=self.path.stat().st_size / 1e6)

    def __repr__(self) -> str:
        size_mb = self.path.stat().st_size / 1e6
        return (f"Rerun recording {self.path.name} ({size_mb:.1f} MB) in {self.path.parent}: live in the "
                f"book served by `travlib serve-book`, or `rerun {self.path}`")


def embed(source, name: str | None = None, height_px: int = 560, *, book_dir: str | Path | None = None,
          chapter_dir: str | Path | None = None) -> EmbeddedRecording:
    """Copy a recording into the book's ``_static/rerun/`` and return its viewer for the page.

    Parameters
    ----------
    source : Dataset, folder or path
        A dataset (its ``recording.rrd``), a dataset folder, or a ``.rrd`` file.
    name : str, optional
        File name in ``_static/rerun`` (without ``.rrd``); default: the dataset's name or the
        file's stem. Letters, digits, ``_``, ``-`` and ``.`` only.
    height_px : int
        Height of the viewer's frame.
    book_dir : path, optional
        The book's root; default: :func:`find_book_root` from ``chapter_dir``.
    chapter_dir : path, optional
        The folder of the chapter (default: the working folder, where Jupyter Book executes it).

    Returns
    -------
    EmbeddedRecording
        Displays (``_repr_html_``) as the viewer's frame, or, when the page is opened as plain
        files, as a note saying how to serve it.
    """
    rrd, default_name = _recording_of(source)
    if not rrd.is_file():
        raise TravlibError(f"no Rerun recording at {rrd}")
    name = default_name if name is None else name
    name = name.removesuffix(".rrd")
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name):
        raise TravlibError(f"bad recording name {name!r}: use letters, digits, '_', '-' and '.'")
    chapter_dir = Path.cwd() if chapter_dir is None else Path(chapter_dir)
    root = find_book_root(chapter_dir) if book_dir is None else Path(book_dir)
    target = root / STATIC_RERUN / f"{name}.rrd"
    if not _same_file_content(rrd, target):
        with atomic_path(target) as tmp:
            shutil.copyfile(rrd, tmp)
    href = Path(os.path.relpath(target.resolve(), chapter_dir.resolve())).as_posix()
    return EmbeddedRecording(path=target, href=href, height_px=height_px)


def _same_file_content(a: Path, b: Path) -> bool:
    if not b.is_file() or a.stat().st_size != b.stat().st_size:
        return False
    with open(a, "rb") as fa, open(b, "rb") as fb:
        while chunk := fa.read(1 << 20):
            if chunk != fb.read(len(chunk)):
                return False
    return True


# The page fills in the frame: the recording's URL from the page's own address (so any book port
# works), the viewer's port from serve-book (default 9090); opened as file://, a note instead.
_SCRIPT = """<script>(function () {
  var box = document.getElementById("%(id)s"), frame = box.querySelector("iframe");
  if (location.protocol === "file:") {
    box.innerHTML = %(note)s;
    return;
  }
  var rrd = new URL(frame.dataset.rrd, location.href).href;
  function show(port) {
    var viewer = location.protocol + "//" + location.hostname + ":" + port;
    frame.src = viewer + "/?url=" + encodeURIComponent(rrd);
  }
  fetch("%(info)s").then(function (r) { return r.json(); })
    .then(function (info) { show(info.viewer_port); }, function () { show(%(port)d); });
})();</script>"""


def viewer_html(rrd_href: str, height_px: int = 560, size_mb: float | None = None,
                viewer_port: int = VIEWER_PORT) -> str:
    """The viewer's place in a page: an ``<iframe>`` that an inline script points at the local
    Rerun web viewer on the recording at ``rrd_href`` (relative to the page), or, in a page
    opened as plain files, a note with the command that serves the book."""
    file = html.escape(Path(rrd_href).name)
    size = f", {size_mb:.1f} MB" if size_mb is not None else ""
    box_id = "travlib-viewer-" + re.sub(r"[^A-Za-z0-9_-]", "-", Path(rrd_href).stem)
    note = (f'<div style="border:1px dashed #999;padding:1em;font-size:90%">'
            f'<b>Live Rerun viewer of <code>{file}</code>{size}.</b> It plays when the book is served: '
            f'run <code>travlib serve-book</code> in the project folder, then open '
            f'<code>http://localhost:{BOOK_PORT}</code>. Or open the recording with '
            f'<code>rerun _static/rerun/{file}</code>.</div>')
    frame = (f'<iframe data-rrd="{html.escape(rrd_href)}" width="100%" height="{int(height_px)}" '
             f'style="border:1px solid #ccc" title="Rerun viewer: {file}" loading="lazy"></iframe>'
             f'<p style="font-size:85%">Live Rerun viewer of <code>{file}</code>{size}, served by '
             f'<code>travlib serve-book</code>; or open the recording with <code>rerun {file}</code>.</p>')
    script = _SCRIPT % {"id": box_id, "note": json.dumps(note), "info": VIEWER_INFO_PATH, "port": viewer_port}
    return f'<div class="travlib-viewer" id="{box_id}">{frame}</div>{script}'


class _CORSHandler(http.server.SimpleHTTPRequestHandler):
    def __init__(self, *args, viewer_port: int = VIEWER_PORT, **kwargs) -> None:
        self.viewer_port = viewer_port
        super().__init__(*args, **kwargs)

    def end_headers(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")
        super().end_headers()

    def do_GET(self) -> None:
        if self.path.split("?", 1)[0] != VIEWER_INFO_PATH:
            return super().do_GET()
        body = json.dumps({"viewer_port": self.viewer_port}).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format, *args) -> None:  # noqa: A002 - signature of the base class
        pass


#: Content-Security-Policy of the viewer's pages: the browser loads and connects to this machine
#: only (the web viewer would fetch web fonts, check GitHub for updates and send usage analytics).
VIEWER_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline' 'wasm-unsafe-eval'; "
              "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data:; "
              "worker-src 'self' blob:; connect-src 'self' data: blob: http://localhost:* http://127.0.0.1:* "
              "ws://localhost:* ws://127.0.0.1:*")
_EXTERNAL_LINK = re.compile(r"""<link\b[^>]*?\bhref\s*=\s*["']?(https?:)?//[^>]*>""",
                            re.IGNORECASE | re.DOTALL)


class _ViewerProxy(http.server.BaseHTTPRequestHandler):
    """Relays the web viewer that ``rerun --serve-web`` serves on ``upstream``, with
    :data:`VIEWER_CSP` and without its pages' links to web fonts."""

    def __init__(self, *args, upstream: str, **kwargs) -> None:
        self.upstream = upstream
        super().__init__(*args, **kwargs)

    def do_GET(self) -> None:
        try:
            with urllib.request.urlopen(self.upstream + self.path, timeout=60) as r:
                status, ctype, body = r.status, r.headers.get("Content-Type", ""), r.read()
        except urllib.error.HTTPError as exc:
            with exc:
                status, ctype, body = exc.code, exc.headers.get("Content-Type", ""), exc.read()
        except OSError as exc:
            status, ctype, body = 502, "text/plain", f"Rerun web viewer unreachable: {exc}".encode()
        if ctype.startswith("text/html"):
            body = _EXTERNAL_LINK.sub("", body.decode("utf-8", errors="replace")).encode()
        self.send_response(status)
        self.send_header("Content-Type", ctype or "application/octet-stream")
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Content-Security-Policy", VIEWER_CSP)
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format, *args) -> None:  # noqa: A002 - signature of the base class
        pass


def serve_book(html_dir: str | Path = "_build/html", port: int = BOOK_PORT,
               viewer_port: int = VIEWER_PORT) -> int:
    """Serve ``html_dir`` and a Rerun web viewer until interrupted (Ctrl-C)."""
    html_dir = Path(html_dir)
    if not (html_dir / "index.html").exists():
        raise TravlibError(f"no built book in {html_dir} (run `./run book` first)")
    if port == viewer_port:
        raise TravlibError(f"the book and the viewer need two ports, got {port} for both")
    rerun_exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not Path(rerun_exe).exists():
        raise TravlibError("the `rerun` executable of rerun-sdk was not found")
    env = {**os.environ, "RERUN_TELEMETRY_ENABLED": "false"}
    # rerun serves its web viewer on a free local port, relayed on `viewer_port` by _ViewerProxy;
    # its gRPC port (unused here) is free too (`--port auto` would take 9876, maybe `viewer_port`);
    # its own process group, so that stopping it also stops the binary the `rerun` script starts
    upstream_port = _free_port(avoid={port, viewer_port})
    grpc_port = _free_port(avoid={port, viewer_port, upstream_port})
    log = tempfile.TemporaryFile()
    cmd = [rerun_exe, "--serve-web", "--web-viewer-port", str(upstream_port), "--port", str(grpc_port)]
    viewer = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    if not _wait_for_port(upstream_port, viewer, timeout_s=20.0):
        _stop_group(viewer)
        log.seek(0)
        last = log.read().decode(errors="replace").strip().splitlines()[-1:] or ["no message"]
        raise TravlibError(f"the Rerun web viewer did not start: {last[0]}")
    handlers = {port: functools.partial(_CORSHandler, directory=str(html_dir), viewer_port=viewer_port),
                viewer_port: functools.partial(_ViewerProxy, upstream=f"http://127.0.0.1:{upstream_port}")}
    servers = []
    for p, handler in handlers.items():
        try:
            servers.append(http.server.ThreadingHTTPServer(("127.0.0.1", p), handler))
        except OSError as exc:
            for server in servers:
                server.server_close()
            _stop_group(viewer)
            raise TravlibError(f"cannot serve on port {p}: {exc.strerror}") from None
    book_server, viewer_server = servers
    print(f"book:   http://localhost:{port}/\nviewer: http://localhost:{viewer_port}/  (Ctrl-C stops both)")

    def _stop(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _stop)
    relay = threading.Thread(target=viewer_server.serve_forever, daemon=True)
    relay.start()
    try:
        book_server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        viewer_server.shutdown()
        for server in servers:
            server.server_close()
        _stop_group(viewer)
    return 0


def _wait_for_port(port: int, proc: subprocess.Popen, timeout_s: float) -> bool:
    """Wait until something listens on ``127.0.0.1:port``; False if ``proc`` exits first or time runs out."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return True
        time.sleep(0.1)
    return False


def _free_port(avoid: set[int]) -> int:
    """A TCP port free on this machine right now, not in ``avoid``."""
    for _ in range(20):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
            sock.bind(("127.0.0.1", 0))
            port = sock.getsockname()[1]
        if port not in avoid:
            return port
    raise TravlibError("no free TCP port for the Rerun web viewer")


def _stop_group(proc: subprocess.Popen) -> None:
    """Stop ``proc`` and every process of its group."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
