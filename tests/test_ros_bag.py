"""Grid map bags read as heightmaps: round trips through ROS 1 and ROS 2 bags, a bag written the way
elevation_mapping publishes (with rosbags alone, not travlib's writer), and one-line errors."""

from __future__ import annotations

import numpy as np
import pytest
from ros_bags import TOPIC
from ros_bags import user_bag as _user_bag

from travlib.errors import HeightmapError
from travlib.ros import GRID_MAP, GridFrame, gridmap_message, occupancy_grid_message, read_gridmap, write_bag
from travlib.sources import read_heightmap


@pytest.fixture
def heights():
    rng = np.random.default_rng(3)
    z = (np.cumsum(rng.normal(size=(70, 90)), 0) * 0.01).astype(np.float32)
    z[5:12, 30:44] = np.nan
    z[-3:, :4] = np.nan
    return z


@pytest.mark.parametrize("name", ["map.bag", "map.mcap", "rosbag2_folder"])
def test_heights_round_trip_to_float32(tmp_path, heights, name):
    ros = 1 if name.endswith(".bag") else 2
    frame = GridFrame("odom", (12.25, -3.5), 0.05, heights.shape, stamp_ns=1_700_000_000_123_456_789)
    msgs = [(TOPIC, GRID_MAP, frame.stamp_ns + k * 10**9,
             gridmap_message({"elevation": heights + k, "variance": np.zeros_like(heights)}, frame, ros,
                             start_index=(17, 33))) for k in range(3)]
    path = write_bag(tmp_path / name, msgs)
    hm = read_gridmap(path)                                   # the only grid map topic, the last message
    assert np.array_equal(hm.heights_m, heights + 2, equal_nan=True)
    assert hm.resolution_m == 0.05 and hm.meta["frame_id"] == "odom"
    assert hm.meta["origin_m"] == pytest.approx([12.25, -3.5])
    assert hm.meta["stamp_ns"] == frame.stamp_ns and hm.meta["message_index"] == 2
    first = read_heightmap(str(path), topic=TOPIC, at_time_s=0.3)   # nearest to 0.3 s after the start
    assert np.array_equal(first.heights_m, heights, equal_nan=True)
    second = read_heightmap(str(path), at_time_s=(frame.stamp_ns + 1.2e9) / 1e9)   # an absolute ROS time
    assert np.array_equal(second.heights_m, heights + 1, equal_nan=True)
    var = read_heightmap(str(path), layer="variance")
    assert np.nanmax(var.heights_m) == 0


def test_a_bag_as_elevation_mapping_writes_it(tmp_path, heights):
    path = _user_bag(tmp_path / "elevation_mapping", heights, 0.05, (4.0, -2.0), start=(40, 9))
    hm = read_heightmap(str(path), topic=TOPIC)               # a rosbag2 folder
    assert np.array_equal(hm.heights_m, heights, equal_nan=True)
    assert hm.meta["origin_m"] == pytest.approx([4.0 - 90 * 0.05 / 2, -2.0 - 70 * 0.05 / 2])


def test_unknown_cells_stay_unknown(tmp_path, heights):
    path = write_bag(tmp_path / "m.mcap", [(TOPIC, GRID_MAP, 0, gridmap_message(
        {"elevation": heights}, GridFrame("map", (0.0, 0.0), 0.05, heights.shape), 2, start_index=(5, 5)))])
    hm = read_gridmap(path)
    assert np.array_equal(hm.known, np.isfinite(heights))


def _bag_with_image(tmp_path, heights):
    return _user_bag(tmp_path / "user", heights, 0.05, (0.0, 0.0), start=(0, 0))


@pytest.mark.parametrize("kwargs, match", [
    ({"topic": "/nope"}, "no topic '/nope'"),
    ({"topic": "/camera/image"}, "holds sensor_msgs/msg/Image, not grid_map_msgs/msg/GridMap"),
    ({"topic": TOPIC, "layer": "traversability"}, "no layer 'traversability' .layers: elevation, variance"),
])
def test_bad_requests_are_one_line(tmp_path, heights, kwargs, match):
    path = _bag_with_image(tmp_path, heights)
    with pytest.raises(HeightmapError, match=match) as err:
        read_heightmap(str(path), **kwargs)
    assert "\n" not in str(err.value)


def test_two_grid_map_topics_need_a_topic(tmp_path, heights):
    frame = GridFrame("map", (0.0, 0.0), 0.05, heights.shape)
    msg = gridmap_message({"elevation": heights}, frame)
    path = write_bag(tmp_path / "two.mcap", [("/a", GRID_MAP, 0, msg), ("/b", GRID_MAP, 0, msg)])
    with pytest.raises(HeightmapError, match="2 grid map topics .*--topic"):
        read_gridmap(path)
    assert read_gridmap(path, topic="/b").shape == heights.shape


@pytest.mark.parametrize("name, content", [
    ("corrupt.mcap", b"\x89MCAP0\r\n" + b"\x00" * 40),
    ("corrupt.bag", b"#ROSBAG V2.0\n" + b"\x01" * 40),
    ("empty.db3", b""),
])
def test_corrupt_files_are_one_line(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(HeightmapError, match="cannot read bag") as err:
        read_heightmap(str(path))
    assert "\n" not in str(err.value)


def test_rotated_map_and_missing_bag(tmp_path, heights):
    frame = GridFrame("map", (0.0, 0.0), 0.05, heights.shape)
    msg = gridmap_message({"elevation": heights}, frame)
    msg.info.pose.orientation.z, msg.info.pose.orientation.w = np.sin(0.3), np.cos(0.3)
    path = write_bag(tmp_path / "rot.mcap", [(TOPIC, GRID_MAP, 0, msg)])
    with pytest.raises(HeightmapError, match="rotated"):
        read_gridmap(path)
    with pytest.raises(HeightmapError, match="no such file"):
        read_heightmap(str(tmp_path / "missing.mcap"))


def test_scale_flags_and_bag_flags_where_they_do_not_belong(tmp_path, heights):
    path = write_bag(tmp_path / "m.mcap", [(TOPIC, GRID_MAP, 0, gridmap_message(
        {"elevation": heights}, GridFrame("map", (0.0, 0.0), 0.05, heights.shape)))])
    with pytest.raises(HeightmapError, match="is a bag"):
        read_heightmap(str(path), resolution_m=0.05)
    with pytest.raises(HeightmapError, match="are for bags"):
        read_heightmap("quarry", topic=TOPIC)


def test_occupancy_grid_is_row_major_from_the_origin():
    occ = np.arange(12, dtype=np.int8).reshape(3, 4)
    msg = occupancy_grid_message(occ, GridFrame("map", (1.0, 2.0), 0.5, occ.shape))
    assert (msg.info.width, msg.info.height) == (4, 3)
    assert msg.data[1 * 4 + 2] == occ[1, 2]               # data[y * width + x]
    assert (msg.info.origin.position.x, msg.info.origin.position.y) == (1.0, 2.0)
