"""grid_map's layout against travlib's: the index rule of grid_map_core, written out here on its own."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from travlib.errors import HeightmapError
from travlib.ros._gridmap import (
    GridFrame,
    grid_to_travlib,
    multiarray_fields,
    multiarray_matrix,
    travlib_to_grid,
    unwrap,
    wrap,
)


def _cell_centre(frame: GridFrame, i: int, j: int) -> tuple[float, float]:
    """grid_map_core's getPositionFromIndex for the *unwrapped* index (i, j)."""
    (cx, cy), (lx, ly), r = frame.centre_m, frame.length_m, frame.resolution_m
    return cx + lx / 2 - r * (i + 0.5), cy + ly / 2 - r * (j + 0.5)


def test_layout_puts_every_cell_where_grid_map_does():
    frame = GridFrame("odom", (3.0, -1.5), 0.1, (4, 6))   # ny=4 rows (y), nx=6 columns (x)
    heights = np.arange(24, dtype=np.float32).reshape(4, 6)  # travlib: [iy, ix], row 0 = smallest y
    grid = travlib_to_grid(heights)
    assert grid.shape == (6, 4)                                # grid_map: size(0) along x
    for i in range(6):
        for j in range(4):
            x, y = _cell_centre(frame, i, j)
            ix = int(np.floor((x - frame.origin_m[0]) / 0.1))
            iy = int(np.floor((y - frame.origin_m[1]) / 0.1))
            assert grid[i, j] == heights[iy, ix]
    assert np.array_equal(grid_to_travlib(grid), heights)


def test_circular_buffer_start_index():
    m = np.arange(30.0).reshape(5, 6)
    start = (2, 5)
    buf = wrap(m, start)
    for i in range(5):
        for j in range(6):   # grid_map: unwrapped u lives at buffer index (u + start) mod size
            assert buf[(i + start[0]) % 5, (j + start[1]) % 6] == m[i, j]
    assert np.array_equal(unwrap(buf, start), m)


def _multiarray(dims, data, offset=0):
    return SimpleNamespace(layout=SimpleNamespace(
        dim=[SimpleNamespace(label=lab, size=s, stride=st) for lab, s, st in dims], data_offset=offset),
        data=np.asarray(data, np.float32))


def test_multiarray_both_storage_orders():
    m = np.arange(12, dtype=np.float32).reshape(3, 4)
    f = multiarray_fields(m)
    assert f["dims"][0][0] == "column_index" and f["dims"][0][1] == 4 and f["dims"][1][1] == 3
    assert np.array_equal(multiarray_matrix(_multiarray(f["dims"], f["data"])), m)
    row_major = _multiarray([("row_index", 3, 12), ("column_index", 4, 4)], m.ravel())
    assert np.array_equal(multiarray_matrix(row_major), m)
    offset = _multiarray(f["dims"], np.concatenate([[9.0, 9.0], f["data"]]), offset=2)
    assert np.array_equal(multiarray_matrix(offset), m)


@pytest.mark.parametrize("dims, data, match", [
    ([("column_index", 4, 12)], range(12), "2 dimensions"),
    ([("x", 4, 12), ("y", 3, 3)], range(12), "storage order"),
    ([("column_index", 4, 12), ("row_index", 3, 3)], range(5), "5 values"),
])
def test_bad_multiarray_is_one_line(dims, data, match):
    with pytest.raises(HeightmapError, match=match) as err:
        multiarray_matrix(_multiarray(dims, data))
    assert "\n" not in str(err.value)
