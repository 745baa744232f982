"""The message types travlib reads and writes in bags, registered in a :mod:`rosbags` typestore.

``grid_map_msgs`` is not in rosbags' stores: its definitions are written here as the grid_map
package states them (ANYbotics/grid_map, ``grid_map_msgs/msg``; BSD-3-Clause). ROS 1 (noetic)
and ROS 2 differ in one place: ROS 1 keeps the header inside ``GridMapInfo``, ROS 2 moved it to
``GridMap``. Everything else (``std_msgs``, ``geometry_msgs``, ``nav_msgs``) comes from rosbags'
own stores of ROS 1 Noetic and ROS 2 Humble.
"""

from __future__ import annotations

from functools import lru_cache

#: The grid map message in rosbags' normalised naming (``pkg/msg/Name``), for both ROS versions.
GRID_MAP = "grid_map_msgs/msg/GridMap"
GRID_MAP_INFO = "grid_map_msgs/msg/GridMapInfo"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"

#: The header line, which ROS 2's ``GridMap`` holds and ROS 1's ``GridMapInfo``.
_HEADER = "std_msgs/Header header\n"
#: ``GridMap`` after its header, and ``GridMapInfo`` after its header: the same in both versions.
_GRID_MAP_BODY = """\
grid_map_msgs/GridMapInfo info
string[] layers
string[] basic_layers
std_msgs/Float32MultiArray[] data
uint16 outer_start_index
uint16 inner_start_index
"""
_GRID_MAP_INFO_BODY = """\
float64 resolution
float64 length_x
float64 length_y
geometry_msgs/Pose pose
"""


@lru_cache(maxsize=2)
def typestore(ros_version: int):
    """A rosbags typestore of ROS 1 Noetic (``ros_version=1``) or ROS 2 Humble (``2``) with
    ``grid_map_msgs`` registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if ros_version not in (1, 2):
        raise ValueError(f"ros_version must be 1 or 2, got {ros_version!r}")
    store = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    grid, info = ((_GRID_MAP_BODY, _HEADER + _GRID_MAP_INFO_BODY) if ros_version == 1
                  else (_HEADER + _GRID_MAP_BODY, _GRID_MAP_INFO_BODY))
    types = {}
    types.update(get_types_from_msg(info, GRID_MAP_INFO))
    types.update(get_types_from_msg(grid, GRID_MAP))
    store.register(types)
    return store
