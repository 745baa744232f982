"""The command line as a user runs it: real subprocesses, one-line errors, no tracebacks."""

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from travlib.io import load_geotiff


def travlib(*args, check=True):
    proc = subprocess.run([sys.executable, "-m", "travlib", *map(str, args)], capture_output=True, text=True,
                          timeout=300)
    if check and proc.returncode != 0:
        raise AssertionError(f"travlib {args} failed ({proc.returncode}):\n{proc.stderr}")
    return proc


def test_help_lists_commands():
    out = travlib("--help").stdout
    for cmd in ("terrain", "info", "maps", "cache"):
        assert cmd in out


def test_terrain_writes_geotiffs(tmp_path):
    proc = travlib("terrain", "--set", "evaluation", "--seed", "3", "--out", tmp_path / "t")
    paths = proc.stdout.split()
    assert len(paths) == 10 and all(p.endswith(".tif") for p in paths)
    hm = load_geotiff(paths[0])
    assert hm.shape == (512, 512) and hm.width_m == pytest.approx(10.0)
    again = travlib("terrain", "--set", "evaluation", "--seed", "3", "--out", tmp_path / "u").stdout.split()
    np.testing.assert_array_equal(load_geotiff(again[0]).heights_m, hm.heights_m)


def test_info_reads_png_geotiff_and_names(tmp_path):
    Image.fromarray(np.full((80, 100), 128, np.uint8)).save(tmp_path / "m.png")
    info = json.loads(travlib("info", tmp_path / "m.png", "--resolution", "0.02", "--height-range", "2",
                              "--json").stdout)
    assert info["shape_px"] == [80, 100] and info["width_m"] == pytest.approx(2.0)
    info = json.loads(travlib("info", "eth_asl", "--json").stdout)
    assert 0.55 < info["known_fraction"] < 0.7


@pytest.mark.parametrize("args,message", [
    (["info", "nowhere"], "no such file or registered map"),
    (["info", "{png}"], "needs --resolution"),
    (["info", "{png}", "--resolution", "-1", "--height-range", "1"], "resolution must be positive"),
    (["info", "{png}", "--resolution", "0.02", "--height-range", "0"], "height range must be positive"),
    (["info", "{small}", "--resolution", "0.02", "--height-range", "1"], "smaller than one"),
    (["info", "{bad}", "--resolution", "0.02", "--height-range", "1"], "not a readable PNG"),
    (["info", "{txt}"], "unsupported heightmap format"),
    (["info", "{nan}", "--resolution", "0.02"], "no known cell"),
])
def test_bad_input_one_line_error(tmp_path, args, message):
    files = {"png": tmp_path / "m.png", "small": tmp_path / "s.png", "bad": tmp_path / "b.png",
             "txt": tmp_path / "m.txt", "nan": tmp_path / "n.npy"}
    Image.fromarray(np.zeros((80, 80), np.uint8)).save(files["png"])
    Image.fromarray(np.zeros((30, 30), np.uint8)).save(files["small"])
    files["bad"].write_bytes(b"garbage")
    files["txt"].write_text("1 2 3")
    np.save(files["nan"], np.full((80, 80), np.nan))
    proc = travlib(*[a.format(**files) for a in args], check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("travlib: error:") and message in lines[0]
    assert "Traceback" not in proc.stderr


def test_cache_list_and_prune(tmp_path, monkeypatch):
    from travlib.cache import cached

    root = tmp_path / "cache"
    monkeypatch.setenv("TRAVLIB_CACHE", str(root))
    folder = cached("model", {"seed": 1}, lambda f: (f / "model.npz").write_bytes(b"0" * 2000),
                    model_kind="cnn")
    listing = json.loads(travlib("cache", "list", "--json").stdout)
    assert listing["root"] == str(root) and listing["total_bytes"] > 2000
    (entry,) = listing["entries"]
    assert entry["kind"] == "model" and entry["complete"] and entry["what"] == "cnn"
    assert "total: 1 entries" in travlib("cache").stdout
    bad_calls = [((), "say what to prune"), (("--unused-days", "0", "--kind", "nope"), "no cache kind")]
    for bad, message in bad_calls:
        proc = travlib("cache", "prune", *bad, check=False)
        assert proc.returncode == 2 and message in proc.stderr
        assert proc.stderr.strip().count("\n") == 0
    dry = travlib("cache", "prune", "--max-size-gb", "0", "--dry-run")
    assert "would remove model/" in dry.stdout and folder.exists()
    travlib("cache", "prune", "--unused-days", "0")
    assert not folder.exists() and json.loads(travlib("cache", "list", "--json").stdout)["entries"] == []


def test_a_closed_pipe_is_no_traceback():
    """``travlib maps | head -0``: the reader is gone before the command writes."""
    proc = subprocess.run(f"{sys.executable} -m travlib maps | head -c 0", shell=True, capture_output=True,
                          text=True, timeout=300)
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr
