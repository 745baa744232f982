"""A grid map bag as a user brings it (elevation_mapping's layout), written with rosbags alone: the
tests of :mod:`travlib.ros` read it, none of travlib's writers made it."""

from __future__ import annotations

import numpy as np

from travlib.ros import GRID_MAP
from travlib.ros._types import typestore

TOPIC = "/elevation_mapping/elevation_map_raw"


def user_bag(path, heights, res, centre, start, frame_id="odom"):
    """A ROS 2 bag as elevation_mapping leaves it, built with rosbags only: grid_map_core's index
    rule written out (cell (i, j) of the unwrapped grid at centre + L/2 - res (i + 1/2)), stored as a
    circular buffer from ``start`` and column-major, with NaN for cells never observed."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore(2)
    t = store.types
    ny, nx = heights.shape
    lx, ly = nx * res, ny * res
    buf = np.full((nx, ny), np.nan, np.float32)
    for b0 in range(nx):
        for b1 in range(ny):
            i, j = (b0 - start[0]) % nx, (b1 - start[1]) % ny
            x = centre[0] + lx / 2 - res * (i + 0.5)
            y = centre[1] + ly / 2 - res * (j + 0.5)
            ix = int(round((x - (centre[0] - lx / 2)) / res - 0.5))
            iy = int(round((y - (centre[1] - ly / 2)) / res - 0.5))
            buf[b0, b1] = heights[iy, ix]
    dim = t["std_msgs/msg/MultiArrayDimension"]
    dims = [dim(label="column_index", size=ny, stride=nx * ny), dim(label="row_index", size=nx, stride=nx)]
    layout = t["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0)
    arrays = [t["std_msgs/msg/Float32MultiArray"](layout=layout, data=layer.ravel(order="F"))
              for layer in (buf, np.where(np.isnan(buf), np.nan, 0.01).astype(np.float32))]
    stamp = t["builtin_interfaces/msg/Time"](sec=1_700_000_000, nanosec=0)
    point = t["geometry_msgs/msg/Point"](x=centre[0], y=centre[1], z=0.0)
    identity = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    pose = t["geometry_msgs/msg/Pose"](position=point, orientation=identity)
    info = t["grid_map_msgs/msg/GridMapInfo"](resolution=res, length_x=lx, length_y=ly, pose=pose)
    msg = t[GRID_MAP](header=t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id), info=info,
                      layers=["elevation", "variance"], basic_layers=["elevation"], data=arrays,
                      outer_start_index=start[0], inner_start_index=start[1])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(TOPIC, GRID_MAP, typestore=store)
        writer.write(conn, 1_700_000_000 * 10**9, store.serialize_cdr(msg, GRID_MAP))
        img = writer.add_connection("/camera/image", "sensor_msgs/msg/Image", typestore=store)
        writer.write(img, 1_700_000_000 * 10**9, store.serialize_cdr(
            t["sensor_msgs/msg/Image"](header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="cam"), height=1,
                                       width=1, encoding="mono8", is_bigendian=0, step=1,
                                       data=np.zeros(1, np.uint8)), "sensor_msgs/msg/Image"))
    return path
