import numpy as np
import pytest
from PIL import Image

from travlib import HeightmapError
from travlib.io import load_geotiff, load_npy, load_png, save_geotiff
from travlib.sources import read_heightmap


def _write_png(path, array, mode=None):
    Image.fromarray(array, mode=mode).save(path)
    return path


@pytest.mark.parametrize("dtype,dmax", [(np.uint8, 255), (np.uint16, 65535)])
def test_png_round_trip_scale_and_flip(tmp_path, dtype, dmax):
    img = np.zeros((70, 90), dtype)
    img[0, :] = dmax  # row 0 of the image = top edge = max y
    img[:, 5] = dmax // 2
    path = _write_png(tmp_path / "m.png", img)
    hm = load_png(path, resolution_m=0.02, height_range_m=2.0)
    assert hm.shape == (70, 90) and hm.resolution_m == 0.02
    assert hm.heights_m[-1, 20] == pytest.approx(2.0)  # top row of the image is the last row
    assert hm.heights_m[0, 5] == pytest.approx((dmax // 2) / dmax * 2.0, rel=1e-6)
    assert hm.meta["bits"] == (8 if dmax == 255 else 16)


def test_geotiff_round_trip(tmp_path, ramp_map):
    z = np.array(ramp_map.heights_m)
    z[3, 7] = np.nan
    hm = ramp_map.with_heights(z, meta={"family": "ramp", "seed": 3})
    path = save_geotiff(hm, tmp_path / "r.tif")
    back = load_geotiff(path)
    assert back.resolution_m == pytest.approx(hm.resolution_m)
    np.testing.assert_array_equal(back.heights_m, hm.heights_m)
    assert back.name == "ramp" and back.meta["family"] == "ramp" and back.meta["seed"] == 3
    assert read_heightmap(path).shape == hm.shape


def test_npy_round_trip(tmp_path, ramp_map):
    np.save(tmp_path / "r.npy", ramp_map.heights_m)
    back = load_npy(tmp_path / "r.npy", 0.02)
    np.testing.assert_array_equal(back.heights_m, ramp_map.heights_m)


def test_read_heightmap_dispatch_and_errors(tmp_path):
    png = _write_png(tmp_path / "m.png", np.zeros((80, 80), np.uint8))
    assert read_heightmap(png, 0.02, 1.0).shape == (80, 80)
    with pytest.raises(HeightmapError, match="needs --resolution"):
        read_heightmap(png)
    with pytest.raises(HeightmapError, match="resolution must be positive"):
        read_heightmap(png, 0.0, 1.0)
    with pytest.raises(HeightmapError, match="height range must be positive"):
        read_heightmap(png, 0.02, -1.0)
    with pytest.raises(HeightmapError, match="no such file or registered map"):
        read_heightmap("nowhere")
    with pytest.raises(HeightmapError, match="no such file"):
        read_heightmap(tmp_path / "missing.tif")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(HeightmapError, match="not a readable PNG"):
        read_heightmap(bad, 0.02, 1.0)
    badtif = tmp_path / "bad.tif"
    badtif.write_bytes(b"not a tiff")
    with pytest.raises(HeightmapError, match="not a readable GeoTIFF"):
        read_heightmap(badtif)
    (tmp_path / "m.xyz").write_text("1 2 3")
    with pytest.raises(HeightmapError, match="unsupported heightmap format"):
        read_heightmap(tmp_path / "m.xyz")
    small = _write_png(tmp_path / "small.png", np.zeros((40, 40), np.uint8))
    with pytest.raises(HeightmapError, match="smaller than one"):
        read_heightmap(small, 0.02, 1.0)
    with pytest.raises(HeightmapError, match="no known cell"):
        np.save(tmp_path / "nan.npy", np.full((80, 80), np.nan))
        read_heightmap(tmp_path / "nan.npy", 0.02)


def test_colour_png_is_refused(tmp_path):
    rgb = np.zeros((80, 80, 3), np.uint8)
    rgb[..., 0] = 200
    path = _write_png(tmp_path / "c.png", rgb)
    with pytest.raises(HeightmapError, match="colour PNG"):
        read_heightmap(path, 0.02, 1.0)
