"""Exports read back by readers that are not travlib's: map_server's rules on YAML + PGM, rosbags on
the bag (with the definitions the bag itself carries), rasterio on the GeoTIFF. Every check is per
cell, in the ROS frame: an exported map lands on the same cells and headings."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from travlib.ros import ExportError, costmap_cost, export_map, occupancy_percent
from travlib.travmap import TraversabilityMap

K, R, C, S = 32, 14, 23, 0.1
ORIGIN = (12.0, -3.0)        # the heightmap's lower-left corner in the ROS frame


@pytest.fixture
def tmap():
    rng = np.random.default_rng(7)
    prob = rng.uniform(0, 1, size=(K, R, C)).astype(np.float32)
    prob[:, 2:4, 5:9] = np.nan
    prob[3, 10, 10] = 1.0
    prob[4, 10, 10] = 0.0
    turn = rng.uniform(0, 1, size=(R, C)).astype(np.float32)
    elevation = rng.normal(size=(R, C)).astype(np.float32)
    elevation[0, 0] = np.nan
    return TraversabilityMap(prob=prob, yaw_rad=2 * np.pi * np.arange(K) / K, x_m=(np.arange(C) + 0.5) * S,
                             y_m=(np.arange(R) + 0.5) * S, turn_prob=turn, elevation_m=elevation,
                             meta={"stride_m": S, "heightmap": {"name": "t", "origin_m": list(ORIGIN),
                                                                "frame_id": "odom"}})


def _expected_at(tmap, x, y, k=None):
    """travlib's probability at ROS-frame point (x, y): the map's own lookup, origin removed."""
    xl, yl = x - ORIGIN[0], y - ORIGIN[1]
    if k is None:
        r, c, inside = tmap.cell_index(xl, yl)
        return np.where(inside, tmap.min_prob()[r, c], np.nan)
    return tmap.prob_at(xl, yl, tmap.yaw_rad[k])


def _read_pgm(path):
    data = path.read_bytes()
    magic, w, h, maxval, rest = data.split(maxsplit=4)
    assert magic == b"P5" and maxval == b"255"
    return np.frombuffer(rest, np.uint8).reshape(int(h), int(w))


def _image_centres(meta, shape):
    """World centres of image pixels (row 0 at the top), as map_server places them."""
    h, w = shape
    res, (ox, oy, _) = meta["resolution"], meta["origin"]
    xs = ox + (np.arange(w) + 0.5) * res
    ys = oy + (h - 1 - np.arange(h) + 0.5) * res
    return np.meshgrid(xs, ys)


def test_nav2_raw_is_the_occupancy_of_each_cell(tmap, tmp_path):
    info = export_map(tmap, "nav2", tmp_path / "nav2", headings_deg=[90, 337.5])
    assert info["frame_id"] == "odom" and info["origin_m"] == list(ORIGIN)
    for name, k in (("traversability_min", None), ("traversability_yaw_090.00", 8),
                    ("traversability_yaw_337.50", 30)):
        meta = yaml.safe_load((tmp_path / "nav2" / f"{name}.yaml").read_text())
        assert meta["mode"] == "raw" and meta["negate"] == 0 and meta["resolution"] == S
        assert {"occupied_thresh", "free_thresh"} <= set(meta)
        pix = _read_pgm(tmp_path / "nav2" / meta["image"])
        assert pix.shape == (R, C)
        occ = np.where(pix <= 100, pix.astype(int), -1)        # map_server's raw mode
        X, Y = _image_centres(meta, pix.shape)
        p = _expected_at(tmap, X, Y, k)
        want = np.where(np.isfinite(p), np.rint(100 * (1 - np.nan_to_num(p))), -1)
        assert np.array_equal(occ, want)


def test_nav2_trinary_and_scale(tmap, tmp_path):
    from PIL import Image

    export_map(tmap, "nav2", tmp_path / "tri", mode="trinary", headings_deg=[90])
    meta = yaml.safe_load((tmp_path / "tri" / "traversability_yaw_090.00.yaml").read_text())
    pix = _read_pgm(tmp_path / "tri" / meta["image"]).astype(float)
    occ = 1 - pix / 255.0                                       # map_server: occ = 1 - shade
    lethal, free = occ > meta["occupied_thresh"], occ < meta["free_thresh"]
    X, Y = _image_centres(meta, pix.shape)
    p = _expected_at(tmap, X, Y, 8)
    o = np.rint(100 * (1 - p.astype(np.float64))) / 100         # the occupancy, in percent steps
    assert np.array_equal(lethal, np.isfinite(p) & (o > 0.65))
    assert np.array_equal(free, np.isfinite(p) & (o < 0.25))
    assert lethal.any() and free.any() and (~lethal & ~free).any()
    assert np.all(~lethal[~np.isfinite(p)] & ~free[~np.isfinite(p)])   # unknown reads back as unknown
    p = _expected_at(tmap, X, Y)
    export_map(tmap, "nav2", tmp_path / "scale", mode="scale")
    meta = yaml.safe_load((tmp_path / "scale" / "traversability_min.yaml").read_text())
    gray, alpha = np.asarray(Image.open(tmp_path / "scale" / meta["image"]).convert("LA")).transpose(2, 0, 1)
    assert np.array_equal(alpha == 0, ~np.isfinite(p))
    assert np.allclose(gray[np.isfinite(p)] / 255.0, p[np.isfinite(p)], atol=0.5 / 255 + 1e-6)


def test_costmap_values(tmap, tmp_path):
    export_map(tmap, "costmap", tmp_path / "cost", headings_deg=[112.5], lethal_prob=0.1)
    meta = yaml.safe_load((tmp_path / "cost" / "traversability_yaw_112.50_cost.yaml").read_text())
    assert meta["encoding"] == "costmap_2d"
    assert (meta["free"], meta["lethal"], meta["no_information"]) == (0, 254, 255)
    cost = _read_pgm(tmp_path / "cost" / meta["image"]).astype(int)
    X, Y = _image_centres(meta, cost.shape)
    p = _expected_at(tmap, X, Y, 10)
    known = np.isfinite(p)
    assert np.all(cost[~known] == 255)
    assert np.all(cost[known & (p <= 0.1)] == 254)
    graded = known & (p > 0.1)
    assert np.array_equal(cost[graded], np.rint(252 * (1 - p[graded]) / 0.9).astype(int))
    assert cost.max() == 255 and 253 not in cost


def test_probability_rules_at_the_ends():
    p = np.array([1.0, 0.996, 0.5, 0.05, 0.0, np.nan])
    assert occupancy_percent(p).tolist() == [0, 0, 50, 95, 100, -1]
    assert costmap_cost(p).tolist() == [0, 1, 133, 254, 254, 255]
    with pytest.raises(ExportError, match="lethal"):
        costmap_cost(p, lethal_prob=1.0)


def test_bag_read_back_by_rosbags(tmap, tmp_path):
    from rosbags.highlevel import AnyReader

    out = tmp_path / "traversability.mcap"
    info = export_map(tmap, "bag", out, frame_id="map")
    assert info["files"] == [str(out)] and out.is_file()
    with AnyReader([out]) as reader:    # no typestore given: the definitions the bag carries
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics == {"/traversability": "grid_map_msgs/msg/GridMap",
                          "/traversability/occupancy": "nav_msgs/msg/OccupancyGrid"}
        msgs = {c.topic: reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()}
    grid, occ = msgs["/traversability"], msgs["/traversability/occupancy"]
    assert grid.header.frame_id == occ.header.frame_id == "map"
    layers = list(grid.layers)
    assert layers[0] == "elevation" and layers[1] == "traversability_min" and layers[-1] == "turnability"
    assert len(layers) == K + 3 and "traversability_yaw_011.25" in layers
    res, lx, ly = grid.info.resolution, grid.info.length_x, grid.info.length_y
    cx, cy = grid.info.pose.position.x, grid.info.pose.position.y
    assert (lx, ly) == pytest.approx((C * S, R * S))
    s0, s1 = grid.outer_start_index, grid.inner_start_index
    for name, want in (("traversability_yaw_045.00", 4), ("traversability_min", None), ("elevation", "z"),
                       ("turnability", "turn")):
        arr = grid.data[layers.index(name)]
        assert arr.layout.dim[0].label == "column_index"
        cols, rows = arr.layout.dim[0].size, arr.layout.dim[1].size
        buf = np.asarray(arr.data).reshape(cols, rows).T     # column-major
        for b0 in range(rows):
            for b1 in range(cols):
                i, j = (b0 - s0) % rows, (b1 - s1) % cols
                x, y = cx + lx / 2 - res * (i + 0.5), cy + ly / 2 - res * (j + 0.5)
                if want == "z" or want == "turn":
                    r, c, _ = tmap.cell_index(x - ORIGIN[0], y - ORIGIN[1])
                    exp = (tmap.elevation_m if want == "z" else tmap.turn_prob)[r, c]
                else:
                    exp = _expected_at(tmap, x, y, want)
                assert np.array_equal(buf[b0, b1], exp, equal_nan=True), (name, b0, b1)
    assert (occ.info.width, occ.info.height) == (C, R)
    assert (occ.info.origin.position.x, occ.info.origin.position.y) == pytest.approx(ORIGIN)
    data = np.asarray(occ.data).reshape(R, C)
    X = ORIGIN[0] + (np.arange(C) + 0.5) * S
    Y = ORIGIN[1] + (np.arange(R) + 0.5) * S
    p = _expected_at(tmap, *np.meshgrid(X, Y))
    assert np.array_equal(data, np.where(np.isfinite(p), np.rint(100 * (1 - np.nan_to_num(p))), -1))


def test_bag_chosen_headings_and_folder(tmap, tmp_path):
    from rosbags.highlevel import AnyReader

    out = tmp_path / "bagdir"
    export_map(tmap, "bag", out, headings_deg=[0, 180])
    assert (out / "metadata.yaml").is_file()
    with AnyReader([out]) as reader:
        grid = next(reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                    if c.msgtype.endswith("GridMap"))
    assert list(grid.layers) == ["elevation", "traversability_min", "traversability_yaw_000.00",
                                 "traversability_yaw_180.00", "turnability"]


def test_geotiff_bands(tmap, tmp_path):
    import rasterio

    out = tmp_path / "m.tif"
    export_map(tmap, "geotiff", out, headings_deg=[22.5])
    with rasterio.open(out) as ds:
        assert ds.descriptions == ("min_prob", "prob_yaw_22.50deg", "turn_prob")
        assert (ds.transform.c, ds.transform.f) == pytest.approx((ORIGIN[0], ORIGIN[1] + R * S))
        band = np.flipud(ds.read(2))
    assert np.array_equal(band, tmap.prob[2], equal_nan=True)


@pytest.mark.parametrize("to, out, kwargs, match", [
    ("nav2", "d", {"headings_deg": [7.0]}, "no heading 7 deg"),
    ("pdf", "d", {}, "unknown export target"),
    ("bag", "m.bag", {}, "ROS 2 bags"),
    ("geotiff", "m.png", {}, "FILE.tif"),
    ("nav2", "d", {"mode": "fancy"}, "unknown map_server mode"),
])
def test_bad_exports_are_one_line(tmap, tmp_path, to, out, kwargs, match):
    with pytest.raises(ExportError, match=match) as err:
        export_map(tmap, to, tmp_path / out, **kwargs)
    assert "\n" not in str(err.value)


def test_origin_and_frame_given(tmap, tmp_path):
    info = export_map(tmap, "nav2", tmp_path / "o", frame_id="map", origin_m=(1.0, 2.0))
    meta = yaml.safe_load((tmp_path / "o" / "traversability_min.yaml").read_text())
    assert meta["origin"] == [1.0, 2.0, 0.0] and info["frame_id"] == "map"


@pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")
def test_geotiff_keeps_a_georeferenced_heightmaps_place_and_crs(tmp_path):
    import rasterio
    from rasterio.transform import from_origin

    dem = tmp_path / "dem.tif"
    with rasterio.open(dem, "w", driver="GTiff", height=40, width=40, count=1, dtype="float32",
                       crs="EPSG:32632", transform=from_origin(500000.0, 5100004.0, 0.1, 0.1)) as ds:
        ds.write(np.zeros((40, 40), np.float32), 1)
    tm = TraversabilityMap(prob=np.full((4, 20, 20), 0.5, np.float32), yaw_rad=np.arange(4) * np.pi / 2,
                           x_m=np.arange(20) * 0.2 + 0.1, y_m=np.arange(20) * 0.2 + 0.1,
                           turn_prob=np.full((20, 20), 0.5, np.float32),
                           meta={"heightmap": {"source": str(dem)}, "stride_m": 0.2})
    export_map(tm, "geotiff", tmp_path / "out.tif")
    with rasterio.open(tmp_path / "out.tif") as out, rasterio.open(dem) as src:
        assert out.crs == src.crs and tuple(out.bounds) == pytest.approx(tuple(src.bounds))

