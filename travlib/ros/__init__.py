"""ROS formats without ROS: grid_map bags in, map_server / costmap_2d / grid_map / GeoTIFF out.

Public API
----------
Reading: :func:`read_gridmap` (one layer of a ``grid_map_msgs/GridMap`` in a ROS 1 ``.bag``, a
ROS 2 ``.mcap`` / ``.db3`` file or a rosbag2 folder, as a :class:`~travlib.heightmap.Heightmap`),
:func:`read_gridmap_layer`, :func:`is_bag`. Every command that reads a
heightmap takes a bag with ``--topic``, ``--layer`` and ``--at-time`` (:mod:`travlib.sources`).

Writing: :func:`export_map` (``travlib export MAP.npz --to nav2|costmap|bag|geotiff``; the
probability-to-value rules are in :mod:`travlib.ros._export`), :func:`gridmap_message`,
:func:`occupancy_grid_message`, :func:`write_bag`, :func:`occupancy_percent`,
:func:`costmap_cost`, :class:`GridFrame`, :class:`ExportError`.

Frames: REP-103 (``x`` forward, yaw counter-clockwise); travlib's frame is the ROS frame shifted
by the map's origin, with no rotation (:mod:`travlib.ros._gridmap` states it once, with grid_map's
column-major circular-buffer layout). Messages are (de)serialised by the pure-Python
:mod:`rosbags`, with grid_map's message definitions registered (:mod:`travlib.ros._types`).
"""

from __future__ import annotations

from .._lazy import lazy_face

_EXPORTS = {
    "._bag": ("read_gridmap", "read_gridmap_layer", "is_bag", "gridmap_message",
              "occupancy_grid_message", "write_bag", "GridMapLayer", "BAG_SUFFIXES",
              "PLACE_KEYS"),
    "._export": ("export_map", "occupancy_percent", "costmap_cost", "ExportError", "map_frame",
                 "heading_layer_name", "TARGETS", "NAV2_MODES"),
    "._gridmap": ("GridFrame", "grid_to_travlib", "travlib_to_grid"),
    "._types": ("typestore", "GRID_MAP", "OCCUPANCY_GRID"),
}
__getattr__, __dir__, __all__ = lazy_face(__name__, _EXPORTS, globals())
