import functools
import http.server
import json
import threading
import urllib.error
import urllib.request
from types import SimpleNamespace

import pytest

from travlib import TravlibError
from travlib.viewer import (
    VIEWER_CSP,
    VIEWER_INFO_PATH,
    _CORSHandler,
    _ViewerProxy,
    embed,
    find_book_root,
    serve_book,
    viewer_html,
    viewer_url,
)


@pytest.fixture
def book(tmp_path):
    """A book's layout: root with _config.yml and _toc.yml, chapters in book/."""
    (tmp_path / "_config.yml").write_text("title: t\n")
    (tmp_path / "_toc.yml").write_text("format: jb-book\nroot: book/intro\n")
    (tmp_path / "book" / "deeper").mkdir(parents=True)
    return tmp_path


@pytest.fixture
def dataset(tmp_path):
    folder = tmp_path / "cache" / "dataset-abc123"
    folder.mkdir(parents=True)
    (folder / "recording.rrd").write_bytes(b"RRF2" + bytes(1000))
    return SimpleNamespace(folder=folder, meta={"name": "training"})


def test_viewer_url_points_the_local_viewer_at_the_book_server():
    assert viewer_url("_static/rerun/a.rrd") == \
        "http://localhost:9090/?url=http://localhost:8000/_static/rerun/a.rrd"


def test_find_book_root_walks_up_from_the_chapter(book):
    assert find_book_root(book / "book" / "deeper") == book.resolve()
    assert find_book_root(book) == book.resolve()


def test_find_book_root_fails_clearly_outside_a_book(tmp_path):
    with pytest.raises(TravlibError, match="no Jupyter Book"):
        find_book_root(tmp_path)


def test_embed_copies_a_dataset_recording_into_the_books_static_folder(book, dataset, monkeypatch):
    monkeypatch.chdir(book / "book")  # where Jupyter Book executes a chapter
    shown = embed(dataset)
    target = book / "_static" / "rerun" / "training.rrd"
    assert shown.path.resolve() == target.resolve()
    assert target.read_bytes() == (dataset.folder / "recording.rrd").read_bytes()
    assert shown.href == "../_static/rerun/training.rrd"
    html = shown._repr_html_()
    assert 'data-rrd="../_static/rerun/training.rrd"' in html and 'height="560"' in html
    assert "training.rrd" in repr(shown)
    # a second call with the same content leaves the copy alone; new content replaces it
    mtime = target.stat().st_mtime_ns
    embed(dataset)
    assert target.stat().st_mtime_ns == mtime
    (dataset.folder / "recording.rrd").write_bytes(b"RRF2" + bytes(999) + b"x")
    embed(dataset)
    assert target.read_bytes().endswith(b"x")


def test_embed_accepts_a_plain_rrd_file_a_name_and_a_chapter_folder(book, tmp_path):
    rrd = tmp_path / "plan-quarry.rrd"
    rrd.write_bytes(b"RRF2")
    shown = embed(rrd, height_px=400, chapter_dir=book / "book" / "deeper")
    assert shown.path.name == "plan-quarry.rrd" and shown.href == "../../_static/rerun/plan-quarry.rrd"
    assert 'height="400"' in shown._repr_html_()
    assert embed(rrd, name="best.rrd", chapter_dir=book).href == "_static/rerun/best.rrd"


def test_embed_refuses_a_missing_recording_or_a_bad_name(book, tmp_path):
    with pytest.raises(TravlibError, match="no Rerun recording"):
        embed(tmp_path / "missing.rrd", chapter_dir=book)
    with pytest.raises(TravlibError, match="no Rerun recording"):
        embed(SimpleNamespace(folder=tmp_path, meta={}), chapter_dir=book)  # a folder without one
    rrd = tmp_path / "a.rrd"
    rrd.write_bytes(b"RRF2")
    with pytest.raises(TravlibError, match="bad recording name"):
        embed(rrd, name="../escape", chapter_dir=book)


def test_viewer_html_fills_the_frame_when_served_and_explains_when_opened_as_files():
    html = viewer_html("../_static/rerun/a b.rrd", height_px=300, size_mb=1.25)
    assert html.startswith('<div class="travlib-viewer" id="travlib-viewer-a-b">')
    assert "<iframe" in html and " src=" not in html.split("<script>")[0]  # the script sets it
    script = html.split("<script>", 1)[1]
    assert 'location.protocol === "file:"' in script and "travlib serve-book" in script
    assert VIEWER_INFO_PATH in script and "9090" in script and "1.2 MB" in html


def _get(url: str):
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.headers, r.read()


def test_book_server_tells_the_viewer_port_and_allows_cross_origin_reads(tmp_path):
    (tmp_path / "index.html").write_text("<p>book</p>")
    handler = functools.partial(_CORSHandler, directory=str(tmp_path), viewer_port=9123)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        base = f"http://127.0.0.1:{server.server_address[1]}"
        headers, body = _get(base + VIEWER_INFO_PATH)
        assert json.loads(body) == {"viewer_port": 9123}
        headers, body = _get(base + "/index.html")
        assert body == b"<p>book</p>" and headers["Access-Control-Allow-Origin"] == "*"
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


def test_serve_book_needs_a_built_book(tmp_path):
    with pytest.raises(TravlibError, match="no built book"):
        serve_book(tmp_path)


VIEWER_PAGE = b"""<html><head><link rel="preconnect" href="https://fonts.googleapis.com" />
<link
  href="https://fonts.googleapis.com/css2?family=Inter"
  rel="stylesheet"
/><link rel="icon" href="favicon.ico" /></head><script src="re_viewer.js"></script></html>"""


class _FakeViewer(http.server.BaseHTTPRequestHandler):
    """Stands in for `rerun --serve-web`: a page with a web-font link, a binary, a 404."""

    def do_GET(self):
        if self.path.startswith("/?url="):
            body, ctype = VIEWER_PAGE, "text/html; charset=utf-8"
        elif self.path == "/re_viewer_bg.wasm":
            body, ctype = bytes(range(256)) * 10, "application/wasm"
        else:
            self.send_error(404)
            return
        self.send_response(200)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


def _serve(handler):
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    return server, thread, f"http://127.0.0.1:{server.server_address[1]}"


def test_viewer_relay_keeps_the_browser_on_this_machine():
    upstream, up_thread, up_url = _serve(_FakeViewer)
    relay, relay_thread, url = _serve(functools.partial(_ViewerProxy, upstream=up_url))
    try:
        headers, body = _get(url + "/?url=http://localhost:8000/_static/rerun/a.rrd")
        assert headers["Content-Security-Policy"] == VIEWER_CSP and "default-src 'self'" in VIEWER_CSP
        assert "connect-src 'self'" in VIEWER_CSP and "https:" not in VIEWER_CSP
        assert b"fonts.googleapis.com" not in body
        assert b'href="favicon.ico"' in body and b'src="re_viewer.js"' in body
        headers, body = _get(url + "/re_viewer_bg.wasm")
        assert body == bytes(range(256)) * 10 and headers["Content-Type"] == "application/wasm"
        with pytest.raises(urllib.error.HTTPError) as err:
            _get(url + "/missing")
        err.value.close()
        assert err.value.code == 404
    finally:
        for server, thread in ((relay, relay_thread), (upstream, up_thread)):
            server.shutdown()
            server.server_close()
            thread.join()


def test_serve_book_needs_two_ports(tmp_path):
    (tmp_path / "index.html").write_text("<p>book</p>")
    with pytest.raises(TravlibError, match="two ports"):
        serve_book(tmp_path, port=8123, viewer_port=8123)
