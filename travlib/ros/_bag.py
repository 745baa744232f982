"""ROS 1 and ROS 2 bags of ``grid_map_msgs/GridMap``, read and written without ROS (:mod:`rosbags`).

:func:`read_gridmap` reads one layer of one message as a :class:`~travlib.heightmap.Heightmap`
(the frame rule: :mod:`travlib.ros._gridmap`); :func:`gridmap_message` and
:func:`occupancy_grid_message` build messages; :func:`write_bag` writes them to a ROS 1 ``.bag``,
a ROS 2 ``.mcap`` file or a rosbag2 folder. Every failure a user can cause (no such file, a bag
without the topic, a message of another type, a missing layer, a corrupt file) is a
:class:`~travlib.errors.HeightmapError` of one line.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import HeightmapError
from ..heightmap import Heightmap
from ._gridmap import (
    GridFrame,
    check_pose,
    grid_to_travlib,
    multiarray_fields,
    multiarray_matrix,
    travlib_to_grid,
    unwrap,
    wrap,
)
from ._types import GRID_MAP, OCCUPANCY_GRID, typestore

#: The keys of a bag heightmap's ``meta`` that say where its grid map lies; a map made of it
#: (``meta["heightmap"]``) and ``travlib info`` carry them on.
PLACE_KEYS = ("frame_id", "origin_m", "stamp_ns", "topic", "layer")

#: Suffixes of bag files: ROS 1 ``.bag``; ROS 2 ``.mcap`` and ``.db3`` (a rosbag2 folder also reads).
BAG_SUFFIXES = (".bag", ".mcap", ".db3")


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` names a bag: a ``.bag``/``.mcap``/``.db3`` file or a rosbag2 folder."""
    p = Path(str(path))
    return p.suffix.lower() in BAG_SUFFIXES or (p.is_dir() and (p / "metadata.yaml").is_file())


def ros_version_of(path: str | Path) -> int:
    """1 for a ``.bag`` file, else 2."""
    return 1 if Path(str(path)).suffix.lower() == ".bag" else 2


@dataclass(frozen=True)
class GridMapLayer:
    """One layer of one grid map message, in travlib's layout.

    ``values[iy, ix]`` float32 (NaN unknown, row 0 the smallest ``y``); ``frame`` places it;
    ``layers`` lists every layer of the message; ``topic`` and ``index`` say which message.
    """

    values: np.ndarray
    frame: GridFrame
    layer: str
    layers: tuple[str, ...]
    topic: str
    index: int


def _open(path: Path):
    from rosbags.highlevel import AnyReader

    if not path.exists():
        raise HeightmapError(f"cannot read bag {path}: no such file or folder")
    reader = AnyReader([path], default_typestore=typestore(ros_version_of(path)))
    return reader


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(a) for a in exc.args) or type(exc).__name__
    return " ".join(text.split())


def read_gridmap_layer(path: str | Path, topic: str | None = None, layer: str = "elevation",
                       at_time_s: float | None = None) -> GridMapLayer:
    """One layer of a grid map message in a bag.

    Parameters
    ----------
    path : str or Path
        A ROS 1 ``.bag``, a ROS 2 ``.mcap`` / ``.db3`` file or a rosbag2 folder.
    topic : str, optional
        The ``grid_map_msgs/GridMap`` topic; ``None``: the bag's only grid map topic.
    layer : str
        The layer to read (default ``elevation``, as elevation_mapping names it).
    at_time_s : float, optional
        Seconds from the bag's first message (or, if at least the bag's start, an absolute ROS time
        in seconds since the epoch): the message recorded nearest to that time; ``None``: the last
        message (the most complete map of a mapping run).
    """
    path = Path(str(path))
    try:
        with _open(path) as reader:
            conns = list(reader.connections)
            kinds = {c.topic: c.msgtype for c in conns}
            grids = sorted(t for t, k in kinds.items() if k == GRID_MAP)
            if topic is None:
                if len(grids) != 1:
                    raise HeightmapError(
                        f"{path}: {'no' if not grids else len(grids)} grid map topics"
                        f"{' (' + ', '.join(grids) + ')' if grids else ''}; name one with --topic "
                        f"(topics: {', '.join(sorted(kinds)) or 'none'})")
                topic = grids[0]
            if topic not in kinds:
                raise HeightmapError(f"{path}: no topic {topic!r} (grid map topics: "
                                     f"{', '.join(grids) or 'none'}; "
                                     f"all: {', '.join(sorted(kinds)) or 'none'})")
            if kinds[topic] != GRID_MAP:
                raise HeightmapError(f"{path}: topic {topic} holds {kinds[topic]}, not {GRID_MAP}")
            chosen = [c for c in conns if c.topic == topic]
            want = None
            if at_time_s is not None:
                t_ns = int(round(float(at_time_s) * 1e9))
                want = t_ns if t_ns >= reader.start_time else reader.start_time + t_ns
            index, raw, gap = -1, None, None   # one pass, one message held: the last, or the nearest
            for i, (_, stamp, data) in enumerate(reader.messages(connections=chosen)):
                d = 0 if want is None else abs(int(stamp) - want)
                if gap is None or d < gap or (want is None and d == gap):
                    index, raw, gap = i, data, d
            if raw is None:
                raise HeightmapError(f"{path}: topic {topic} has no messages")
            msg = reader.deserialize(raw, GRID_MAP)
            ros_version = 1 if not reader.is2 else 2
    except HeightmapError:
        raise
    except Exception as exc:
        raise HeightmapError(f"cannot read bag {path}: {_one_line(exc)}") from None
    return _layer_of(msg, ros_version, layer, f"{path}:{topic}", topic, index)


def _layer_of(msg, ros_version: int, layer: str, what: str, topic: str = "", index: int = 0) -> GridMapLayer:
    header = msg.info.header if ros_version == 1 else msg.header
    layers = tuple(msg.layers)
    if len(layers) != len(msg.data):
        raise HeightmapError(f"{what}: {len(layers)} layer names for {len(msg.data)} layers")
    if layer not in layers:
        raise HeightmapError(f"{what}: no layer {layer!r} (layers: {', '.join(layers) or 'none'})")
    res = float(msg.info.resolution)
    if not res > 0:
        raise HeightmapError(f"{what}: resolution {res} is not positive")
    check_pose(msg.info.pose, what)
    buffer = multiarray_matrix(msg.data[layers.index(layer)], f"{what} layer {layer}")
    nx, ny = buffer.shape
    lx, ly = float(msg.info.length_x), float(msg.info.length_y)
    if abs(lx - nx * res) > 0.5 * res or abs(ly - ny * res) > 0.5 * res:
        raise HeightmapError(f"{what}: a {nx} x {ny} grid at {res} m is not {lx} x {ly} m")
    values = grid_to_travlib(unwrap(buffer, (msg.outer_start_index, msg.inner_start_index)))
    px, py = float(msg.info.pose.position.x), float(msg.info.pose.position.y)
    stamp_ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    frame = GridFrame(frame_id=str(header.frame_id), origin_m=(px - nx * res / 2, py - ny * res / 2),
                      resolution_m=res, shape=values.shape, stamp_ns=stamp_ns)
    return GridMapLayer(values=values.astype(np.float32), frame=frame, layer=layer, layers=layers,
                        topic=topic, index=index)


def read_gridmap(path: str | Path, topic: str | None = None, layer: str = "elevation",
                 at_time_s: float | None = None, name: str | None = None) -> Heightmap:
    """A grid map layer of a bag as a :class:`Heightmap` (:func:`read_gridmap_layer`'s arguments).

    NaN stays unknown; resolution and origin come from the message, and the heightmap's ``meta``
    keeps where it lies: ``frame_id``, ``origin_m`` (the lower-left corner in that frame),
    ``stamp_ns``, ``topic``, ``layer``, ``message_index``.
    """
    g = read_gridmap_layer(path, topic, layer, at_time_s)
    meta = {"source": str(path), "topic": g.topic, "layer": g.layer, "message_index": g.index,
            "frame_id": g.frame.frame_id, "origin_m": list(g.frame.origin_m), "stamp_ns": g.frame.stamp_ns}
    return Heightmap(g.values, g.frame.resolution_m, name=name or Path(str(path)).stem, meta=meta)


# ------------------------------------------------------------------ writing
def _header(store, ros_version: int, frame: GridFrame):
    time = store.types["builtin_interfaces/msg/Time"](sec=int(frame.stamp_ns // 1_000_000_000),
                                                      nanosec=int(frame.stamp_ns % 1_000_000_000))
    header_t = store.types["std_msgs/msg/Header"]
    if ros_version == 1:
        return header_t(seq=0, stamp=time, frame_id=frame.frame_id)
    return header_t(stamp=time, frame_id=frame.frame_id)


def _pose(store, x: float, y: float):
    t = store.types
    position = t["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0)
    orientation = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    return t["geometry_msgs/msg/Pose"](position=position, orientation=orientation)


def gridmap_message(layers: Mapping[str, np.ndarray], frame: GridFrame, ros_version: int = 2,
                    start_index: tuple[int, int] = (0, 0), basic_layers: Sequence[str] = ()):
    """A ``grid_map_msgs/GridMap`` of travlib arrays ``layers`` (``{name: [iy, ix]}``, all of
    ``frame.shape``), stored as grid_map does (column-major), as a circular buffer whose start
    index is ``start_index`` (elevation_mapping's maps rarely start at ``(0, 0)``)."""
    store = typestore(ros_version)
    t = store.types
    dim_t, layout_t, array_t = (t["std_msgs/msg/MultiArrayDimension"], t["std_msgs/msg/MultiArrayLayout"],
                                t["std_msgs/msg/Float32MultiArray"])
    nx, ny = frame.shape[1], frame.shape[0]
    start = (int(start_index[0]) % nx, int(start_index[1]) % ny)
    data = []
    for name, values in layers.items():
        values = np.asarray(values, np.float32)
        if values.shape != tuple(frame.shape):
            raise HeightmapError(f"layer {name}: shape {values.shape}, the grid is {tuple(frame.shape)}")
        f = multiarray_fields(wrap(travlib_to_grid(values), start))
        dims = [dim_t(label=lab, size=s, stride=st) for lab, s, st in f["dims"]]
        data.append(array_t(layout=layout_t(dim=dims, data_offset=0), data=f["data"]))
    lx, ly = frame.length_m
    cx, cy = frame.centre_m
    header = _header(store, ros_version, frame)
    info_kw = dict(resolution=float(frame.resolution_m), length_x=lx, length_y=ly, pose=_pose(store, cx, cy))
    if ros_version == 1:
        info = t["grid_map_msgs/msg/GridMapInfo"](header=header, **info_kw)
        kw = {}
    else:
        info = t["grid_map_msgs/msg/GridMapInfo"](**info_kw)
        kw = {"header": header}
    return t[GRID_MAP](info=info, layers=list(layers), basic_layers=list(basic_layers), data=data,
                       outer_start_index=start[0], inner_start_index=start[1], **kw)


def occupancy_grid_message(occupancy: np.ndarray, frame: GridFrame, ros_version: int = 2):
    """A ``nav_msgs/OccupancyGrid`` of int8 ``occupancy[iy, ix]`` (0-100, -1 unknown): row-major
    from the origin, which is travlib's own layout."""
    store = typestore(ros_version)
    t = store.types
    occ = np.asarray(occupancy, np.int8)
    header = _header(store, ros_version, frame)
    info = t["nav_msgs/msg/MapMetaData"](map_load_time=header.stamp, resolution=float(frame.resolution_m),
                                         width=int(occ.shape[1]), height=int(occ.shape[0]),
                                         origin=_pose(store, *frame.origin_m))
    return t[OCCUPANCY_GRID](header=header, info=info, data=occ.ravel())


def write_bag(path: str | Path, messages: Sequence[tuple[str, str, int, object]]) -> Path:
    """Write ``(topic, msgtype, stamp_ns, message)`` to a bag; the suffix says which kind.

    ``.bag``: ROS 1 (messages built with ``ros_version=1``); ``.mcap``: one ROS 2 MCAP file (what
    ``ros2 bag play FILE.mcap`` and every MCAP reader open); any other path: a rosbag2 folder with
    MCAP storage. Existing output is replaced only when the new one is complete.
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    path = Path(str(path))
    ros_version = ros_version_of(path)
    store = typestore(ros_version)
    path.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        if ros_version == 1:
            target = scratch / path.name
            writer, serialize = Writer1(target), store.serialize_ros1
        else:
            target = scratch / "bag"
            writer = Writer2(target, version=9, storage_plugin=StoragePlugin.MCAP)
            serialize = store.serialize_cdr
        with writer:
            conns = {}
            for topic, msgtype, stamp, msg in messages:
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
                writer.write(conns[topic], int(stamp), serialize(msg, msgtype))
        result = target
        if ros_version == 2 and path.suffix.lower() == ".mcap":
            result = next(target.glob("*.mcap"))   # the folder's one MCAP file: it carries its definitions
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()
        shutil.move(str(result), str(path))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return path
