"""Heightmap sources: a registered map name or a heightmap file, read as a :class:`Heightmap`.

:func:`read_heightmap` is what every command that takes a heightmap calls: a registered map
(:mod:`travlib.maps`: the paper's real maps and the Gazebo terrains, at their known scale)
or a file in one of :mod:`travlib.io`'s formats (GeoTIFF, PNG with a resolution and a height
range, ``.npy`` with a resolution), or a ROS bag of ``grid_map_msgs/GridMap`` (:mod:`travlib.ros`:
a topic, a layer and a time pick the grid). It sits above both: the registry reads its files through
the formats, and neither knows of the other's callers.
"""

from __future__ import annotations

from pathlib import Path

from .errors import HeightmapError
from .heightmap import Heightmap
from .io import NPY_SUFFIXES, PNG_SUFFIXES, TIFF_SUFFIXES, load_geotiff, load_npy, load_png
from .maps import MAPS, load_map, registered_map

__all__ = ["read_heightmap"]


def read_heightmap(source: str | Path, resolution_m: float | None = None,
                   height_range_m: float | None = None, *, topic: str | None = None,
                   layer: str | None = None, at_time_s: float | None = None) -> Heightmap:
    """Read a heightmap from a registered map name, a GeoTIFF, a PNG, a ``.npy`` file or a bag.

    PNG needs ``resolution_m`` and ``height_range_m``; ``.npy`` needs ``resolution_m``;
    GeoTIFF, bags and registered names take their scale from the file or the registry
    (giving a resolution there is an error, to avoid silently rescaling). A bag (ROS 1 ``.bag``,
    ROS 2 ``.mcap``/``.db3`` or rosbag2 folder) gives one layer (default ``elevation``) of one
    ``grid_map_msgs/GridMap`` message: ``topic`` (default: its only grid map topic), ``at_time_s``
    (seconds from the bag's start; default: the last message); :func:`travlib.ros.read_gridmap`.
    """
    from .ros._bag import is_bag

    text = str(source)
    if is_bag(text):
        if resolution_m is not None or height_range_m is not None:
            raise HeightmapError(f"{text} is a bag: its resolution and heights come from the grid map")
        from .ros._bag import read_gridmap

        return read_gridmap(text, topic=topic, layer=layer or "elevation", at_time_s=at_time_s)
    if topic is not None or layer is not None or at_time_s is not None:
        raise HeightmapError(f"--topic, --layer and --at-time are for bags (.bag, .mcap, .db3 or a rosbag2 "
                             f"folder), not {text}")
    if registered_map(text) is not None:
        if resolution_m is not None or height_range_m is not None:
            raise HeightmapError(f"{text} is a registered map with a known scale; "
                                 "do not pass a resolution or height range")
        return load_map(text)
    path = Path(text)
    suffix = path.suffix.lower()
    if not path.exists():
        if suffix in PNG_SUFFIXES + TIFF_SUFFIXES + NPY_SUFFIXES:
            raise HeightmapError(f"cannot read heightmap {path}: no such file")
        raise HeightmapError(f"no such file or registered map: {text!r} "
                             f"(registered: {', '.join(MAPS)})")
    if path.is_dir():
        raise HeightmapError(f"cannot read heightmap {path}: it is a directory (not a rosbag2 folder: "
                             "no metadata.yaml)")
    if suffix in TIFF_SUFFIXES:
        if resolution_m is not None or height_range_m is not None:
            raise HeightmapError(f"{path} is a GeoTIFF: its resolution and heights come from the file")
        return load_geotiff(path)
    if suffix in PNG_SUFFIXES:
        if resolution_m is None or height_range_m is None:
            raise HeightmapError(f"PNG heightmap {path} needs --resolution M and --height-range M")
        return load_png(path, resolution_m, height_range_m)
    if suffix in NPY_SUFFIXES:
        if resolution_m is None:
            raise HeightmapError(f".npy heightmap {path} needs --resolution M")
        return load_npy(path, resolution_m)
    raise HeightmapError(f"unsupported heightmap format {suffix or '(no suffix)'!r} for {path} "
                         "(use .tif/.tiff, .png, .npy, a bag (.bag, .mcap, .db3), or a registered map name)")
