"""grid_map's layout, and travlib's, in numpy: the one place where the two frames meet.

Frames (stated once)
--------------------
travlib's map frame is REP-103's: ``x`` forward (east in a ``map`` frame), ``y`` to the left
(north), ``z`` up, yaw counter-clockwise from ``+x``. A travlib heightmap or traversability map
read from, or written to, a ROS frame ``F`` is that frame shifted by the map's *origin*
``(x0, y0)``: the lower-left corner of cell ``(0, 0)``, in ``F`` [m]. There is no rotation and
no mirror, so a heading ``yaw_rad[k]`` in travlib is the same yaw in ``F``.

grid_map (ANYbotics) stores a layer as an Eigen matrix ``M`` of ``size(0) x size(1)`` cells,
``size(0)`` along ``x`` and ``size(1)`` along ``y``; index ``(0, 0)`` is the corner of *largest*
``x`` and ``y``, and the index grows towards ``-x`` and ``-y``: the centre of the cell of
unwrapped index ``(i, j)`` is ``position + length / 2 - resolution * ((i, j) + 0.5)``. The
matrix is a circular buffer: unwrapped index ``u`` lives at buffer index
``(u + start_index) mod size``. A ``Float32MultiArray`` carries it column-major (layout label
``column_index`` first) or row-major (``row_index`` first).

travlib's arrays are ``heights[iy, ix]``, row 0 the *smallest* ``y``: so
``heights = M[::-1, ::-1].T`` and back ``M = heights[::-1, ::-1].T``
(:func:`grid_to_travlib`, :func:`travlib_to_grid`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import HeightmapError

#: grid_map's labels of a Float32MultiArray's storage order (GridMapMsgHelpers).
COLUMN_MAJOR, ROW_MAJOR = "column_index", "row_index"


@dataclass(frozen=True)
class GridFrame:
    """Where a travlib grid lies in a ROS frame.

    Attributes
    ----------
    frame_id : str
        The ROS frame (``header.frame_id``).
    origin_m : tuple of float
        ``(x0, y0)`` [m]: the lower-left corner of travlib's cell ``(0, 0)`` in ``frame_id``.
    resolution_m : float
        Side of a cell [m].
    shape : tuple of int
        ``(ny, nx)`` cells, travlib's order.
    stamp_ns : int
        The message's stamp [ns].
    """

    frame_id: str
    origin_m: tuple[float, float]
    resolution_m: float
    shape: tuple[int, int]
    stamp_ns: int = 0

    @property
    def length_m(self) -> tuple[float, float]:
        """grid_map's ``(length_x, length_y)`` [m]."""
        return (self.shape[1] * self.resolution_m, self.shape[0] * self.resolution_m)

    @property
    def centre_m(self) -> tuple[float, float]:
        """grid_map's ``pose.position`` (the centre of the grid) [m]."""
        lx, ly = self.length_m
        return (self.origin_m[0] + lx / 2, self.origin_m[1] + ly / 2)


def grid_to_travlib(matrix: np.ndarray) -> np.ndarray:
    """An unwrapped grid_map matrix ``M[i, j]`` as travlib's ``[iy, ix]`` array (module docstring)."""
    return np.ascontiguousarray(np.asarray(matrix)[::-1, ::-1].T)


def travlib_to_grid(array: np.ndarray) -> np.ndarray:
    """A travlib ``[iy, ix]`` array as grid_map's unwrapped matrix ``M[i, j]``."""
    return np.ascontiguousarray(np.asarray(array)[::-1, ::-1].T)


def unwrap(buffer: np.ndarray, start_index: tuple[int, int]) -> np.ndarray:
    """The circular buffer ``buffer`` with its start index moved to ``(0, 0)``."""
    return np.roll(buffer, (-int(start_index[0]), -int(start_index[1])), axis=(0, 1))


def wrap(matrix: np.ndarray, start_index: tuple[int, int]) -> np.ndarray:
    """The inverse of :func:`unwrap`: ``matrix`` stored as a buffer starting at ``start_index``."""
    return np.roll(matrix, (int(start_index[0]), int(start_index[1])), axis=(0, 1))


def multiarray_matrix(array, what: str = "layer") -> np.ndarray:
    """The matrix of a ``std_msgs/Float32MultiArray`` as grid_map lays it out (either storage order)."""
    dims = list(array.layout.dim)
    if len(dims) != 2:
        raise HeightmapError(f"{what}: a grid map layer has 2 dimensions, this one has {len(dims)}")
    data = np.asarray(array.data, dtype=np.float32)[int(array.layout.data_offset):]
    first, second = dims
    if first.label == COLUMN_MAJOR:
        rows, cols, order = int(second.size), int(first.size), "F"
    elif first.label == ROW_MAJOR:
        rows, cols, order = int(first.size), int(second.size), "C"
    else:
        raise HeightmapError(f"{what}: unknown storage order label {first.label!r} (grid_map writes "
                             f"{COLUMN_MAJOR!r} or {ROW_MAJOR!r})")
    if data.size < rows * cols:
        raise HeightmapError(f"{what}: {data.size} values for a {rows} x {cols} grid")
    return data[:rows * cols].reshape((rows, cols), order=order)


def multiarray_fields(matrix: np.ndarray) -> dict:
    """``layout`` dims and ``data`` of a column-major ``Float32MultiArray`` for ``matrix``, as
    grid_map's ``matrixEigenCopyToMultiArrayMessage`` writes them: ``[(label, size, stride), ...]``."""
    rows, cols = matrix.shape
    return {"dims": [(COLUMN_MAJOR, cols, rows * cols), (ROW_MAJOR, rows, rows)],
            "data": np.asarray(matrix, np.float32).ravel(order="F")}


def check_pose(pose, what: str) -> None:
    """grid_map's maps are axis-aligned: refuse a rotated one (grid_map itself ignores the rotation)."""
    q = pose.orientation
    quat = np.array([q.x, q.y, q.z, q.w], dtype=float)
    if not (np.allclose(quat, [0, 0, 0, 1], atol=1e-6) or np.allclose(quat, 0.0)):
        raise HeightmapError(f"{what}: the grid map is rotated in its frame (orientation "
                             f"{quat.round(4).tolist()}); grid_map maps are axis-aligned and travlib reads "
                             "only those")
