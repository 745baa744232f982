"""Robot-centred heightmap patches: the input of every traversability classifier.

A patch is what the robot "sees" of the terrain around it, in its own frame.

Patch frame
-----------
``patch[iv, iu]`` is a square of ``size_px x size_px`` pixels covering ``side_m x side_m``
metres centred on the robot; both are the robot's (:meth:`PatchConfig.for_robot`, by the rules of
:data:`travlib.robot_spec.SCALE_RULES`) and default to the default robot's (60 px over 1.2 m for
the Pioneer 3-AT):

* ``u`` (columns, ``iu``) points *forward*, along the robot's heading: the robot
  faces the **right** of the patch;
* ``v`` (rows, ``iv``) points to the robot's *left*; row 0 is the robot's right
  side, so ``imshow(patch, origin="lower")`` shows the robot facing right with
  its left side up (like the map itself, see :mod:`travlib.heightmap`);
* pixel ``(iv, iu)`` has its centre at ``u = (iu + 0.5) * p - side_m / 2``,
  ``v = (iv + 0.5) * p - side_m / 2`` with ``p = side_m / size_px``; the robot
  sits at ``u = v = 0``, the corner shared by the four middle pixels;
* heights are offset so that the terrain height at the robot's position
  (bilinear at ``(x, y)``) is 0: a patch does not depend on absolute altitude.

Patch pixel size versus map resolution
--------------------------------------
A patch pixel is always ``side_m / size_px`` (0.02 m for the P3-AT), whatever the resolution
of the map: every pixel is sampled *bilinearly* from the map at its metric
position. A classifier therefore always sees the same metric patch, and maps of
0.019, 0.02, 0.03 or 0.0195 m/px (Table I of the paper) can be mixed. Maps much
coarser than 0.02 m/px are up-sampled (smooth), maps much finer are
point-sampled (no low-pass filter: smooth such maps first if aliasing matters).

Unknown terrain
---------------
A pixel that falls outside the map, or next to an unknown (NaN) cell, is NaN; a
patch with any NaN pixel, or whose centre is unknown, is *invalid*
(``valid[n] = False``). Datasets drop invalid patches; dense maps mark them
unknown.

The sampler is compiled with numba (parallel over patches; compiled once and
cached on disk by numba) when numba is available, else it is vectorised numpy
processed in blocks; both give the same numbers up to float rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import TravlibError, require_positive
from .heightmap import Heightmap
from .robot_spec import DEFAULT_ROBOT, ROBOTS

#: The default robot's scale: where the patch's defaults come from.
_DEFAULT = ROBOTS[DEFAULT_ROBOT].scaled

__all__ = ["PatchConfig", "extract_patches", "patch_axes_m", "patch_points_m", "patch_valid"]


@dataclass(frozen=True)
class PatchConfig:
    """Size of the robot-centred patch.

    Attributes
    ----------
    size_px : int
        Pixels on a side (default: the default robot's; the paper's CNN input is 60 x 60).
    side_m : float
        Side of the patch [m] (default: the default robot's); a pixel is ``side_m / size_px`` [m].
    """

    size_px: int = int(_DEFAULT.patch_px)  # [px]
    side_m: float = float(_DEFAULT.patch_side_m)  # [m]

    @classmethod
    def for_robot(cls, robot) -> PatchConfig:
        """The patch of ``robot`` (a :class:`~travlib.robot_spec.RobotSpec`): its scale's side and pixels."""
        s = robot.scaled
        return cls(size_px=int(s.patch_px), side_m=float(s.patch_side_m))

    def __post_init__(self) -> None:
        if int(self.size_px) != self.size_px or self.size_px < 2:
            raise TravlibError(f"patch size must be an integer >= 2 px, got {self.size_px}")
        require_positive(self.side_m, "patch side", unit="m")

    @property
    def pixel_m(self) -> float:
        """Side of one patch pixel [m/px]."""
        return self.side_m / self.size_px

    @property
    def radius_m(self) -> float:
        """Distance from the centre to a patch corner [m]: the map must extend this far."""
        return self.side_m / np.sqrt(2.0)


def patch_axes_m(config: PatchConfig = PatchConfig()) -> np.ndarray:
    """Pixel-centre coordinates along ``u`` (columns) or ``v`` (rows) [m], in patch order."""
    n = int(config.size_px)
    return ((np.arange(n) + 0.5) * config.pixel_m - config.side_m / 2.0).astype(np.float64)


def patch_points_m(x_m: float, y_m: float, yaw_rad: float,
                   config: PatchConfig = PatchConfig()) -> tuple[np.ndarray, np.ndarray]:
    """World coordinates ``(X, Y)`` [m] of the pixel centres of one patch, each ``[iv, iu]``."""
    a = patch_axes_m(config)
    u, v = np.meshgrid(a, a)  # u varies along columns, v along rows
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return x_m + u * c - v * s, y_m + u * s + v * c


def _as_arrays(x_m, y_m, yaw_rad):
    x = np.atleast_1d(np.asarray(x_m, dtype=np.float64)).ravel()
    y = np.atleast_1d(np.asarray(y_m, dtype=np.float64)).ravel()
    yaw = np.atleast_1d(np.asarray(yaw_rad, dtype=np.float64)).ravel()
    n = max(len(x), len(y), len(yaw))
    try:
        x, y, yaw = (np.broadcast_to(a, (n,)) for a in (x, y, yaw))
    except ValueError:
        raise TravlibError(f"x, y and yaw must have the same length, got {len(x)}, {len(y)}, "
                           f"{len(yaw)}") from None
    return _readonly(x), _readonly(y), _readonly(yaw)


def _readonly(a: np.ndarray, dtype=np.float64) -> np.ndarray:
    """A C-contiguous, read-only array: one type signature for the compiled kernel."""
    a = np.ascontiguousarray(a, dtype=dtype).view()
    a.flags.writeable = False
    return a


# --------------------------------------------------------------------- kernels
def _bilinear_1(g, nx, ny, fx, fy):
    """Scalar bilinear sample of ``g`` at fractional index ``(fx, fy)`` (NaN outside).

    Same rule as :func:`travlib.heightmap.bilinear`.
    """
    if not (fx >= 0.0 and fx <= nx - 1 and fy >= 0.0 and fy <= ny - 1):
        return np.nan
    x0 = min(int(fx), nx - 2)  # fx >= 0 here, so int() is floor()
    y0 = min(int(fy), ny - 2)
    tx = fx - x0
    ty = fy - y0
    return ((g[y0, x0] * (1.0 - tx) + g[y0, x0 + 1] * tx) * (1.0 - ty)
            + (g[y0 + 1, x0] * (1.0 - tx) + g[y0 + 1, x0 + 1] * tx) * ty)


def _patches_loop(g, res, x, y, yaw, axis, out, valid, centre):
    """Fill ``out[n]`` (and ``valid[n]``) for every pose; ``prange`` over patches under numba.

    Works in fractional cell indices: pixel ``(iv, iu)`` of pose ``n`` is at
    ``f = f0 + axis[iu] * eu + axis[iv] * ev`` with ``eu``, ``ev`` the patch axes in cells.
    """
    ny, nx = g.shape
    m = axis.shape[0]
    for n in _prange(x.shape[0]):
        c = np.cos(yaw[n]) / res
        s = np.sin(yaw[n]) / res
        fx0 = x[n] / res - 0.5
        fy0 = y[n] / res - 0.5
        z0 = _bilinear(g, nx, ny, fx0, fy0) if centre else 0.0
        ok = not np.isnan(z0)
        for iv in range(m):
            v = axis[iv]
            rx = fx0 - v * s
            ry = fy0 + v * c
            for iu in range(m):
                u = axis[iu]
                z = _bilinear(g, nx, ny, rx + u * c, ry + u * s) - z0
                if np.isnan(z):
                    ok = False
                out[n, iv, iu] = z
        valid[n] = ok


try:  # numba is optional: the same loop compiled, parallel over patches
    import numba

    _bilinear = numba.njit(inline="always", nogil=True)(_bilinear_1)
    _prange = numba.prange
    _kernel = numba.njit(parallel=True, nogil=True, cache=True)(_patches_loop)
except ImportError:  # pragma: no cover - numba is a dependency, the fallback is for odd platforms
    _kernel = None


def _patches_numpy(g, res, x, y, yaw, axis, out, valid, centre, block=2048):
    """Vectorised numpy version of :func:`_patches_loop`, in blocks of poses."""
    from .heightmap import bilinear

    u, v = np.meshgrid(axis, axis)
    for a in range(0, len(x), block):
        sl = slice(a, a + block)
        c, s = np.cos(yaw[sl])[:, None, None], np.sin(yaw[sl])[:, None, None]
        px = x[sl, None, None] + u * c - v * s
        py = y[sl, None, None] + u * s + v * c
        z = bilinear(g, px / res - 0.5, py / res - 0.5)
        if centre:
            z = z - bilinear(g, x[sl] / res - 0.5, y[sl] / res - 0.5)[:, None, None]
        out[sl] = z
        valid[sl] = ~np.isnan(z).any(axis=(1, 2))


# ------------------------------------------------------------------ public API
def extract_patches(heightmap: Heightmap, x_m, y_m, yaw_rad, config: PatchConfig = PatchConfig(), *,
                    centre: bool = True, out: np.ndarray | None = None,
                    backend: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Robot-centred, heading-aligned patches of ``heightmap`` at poses ``(x, y, yaw)``.

    Parameters
    ----------
    heightmap : Heightmap
        The terrain (frame of :mod:`travlib.heightmap`).
    x_m, y_m, yaw_rad : array_like
        Robot positions [m] and headings [rad, CCW from +x], broadcast to ``N`` poses.
    config : PatchConfig
        Patch size (default: the default robot's, :class:`PatchConfig`).
    centre : bool
        Offset heights so the terrain under the robot is 0 (default, as in the paper).
    out : numpy.ndarray, optional
        A ``(N, size_px, size_px)`` float32 array (e.g. a memmap) to fill instead of a new one.
    backend : {"auto", "numba", "numpy"}
        Which sampler to use (``auto``: numba when installed).

    Returns
    -------
    patches : numpy.ndarray
        ``(N, size_px, size_px)`` float32, ``patches[n, iv, iu]`` with ``u`` forward
        (columns) and ``v`` to the robot's left (rows); NaN where unknown.
    valid : numpy.ndarray
        ``(N,)`` bool, ``False`` for patches with any unknown pixel.

    Examples
    --------
    >>> hm = Heightmap(np.tile(np.arange(150.0) * 0.02, (150, 1)), resolution_m=0.02)
    >>> p, ok = extract_patches(hm, 1.5, 1.5, 0.0)  # ramp rising along +x, robot facing +x
    >>> bool(ok[0]), bool(p[0, 30, 59] > 0 > p[0, 30, 0])  # rises to the right of the patch
    (True, True)
    """
    x, y, yaw = _as_arrays(x_m, y_m, yaw_rad)
    m = int(config.size_px)
    shape = (len(x), m, m)
    if out is None:
        out = np.empty(shape, dtype=np.float32)
    elif out.shape != shape or out.dtype != np.float32:
        raise TravlibError(f"out must be float32 of shape {shape}, got {out.dtype} {out.shape}")
    valid = np.empty(len(x), dtype=bool)
    if len(x) == 0:
        return out, valid
    g = _readonly(heightmap.heights_m, np.float32)
    axis = patch_axes_m(config)
    res = float(heightmap.resolution_m)
    if backend not in ("auto", "numba", "numpy"):
        raise TravlibError(f"unknown patch backend {backend!r}; choose auto, numba or numpy")
    if backend == "numba" and _kernel is None:
        raise TravlibError("the numba patch backend needs numba installed")
    if backend != "numpy" and _kernel is not None:
        _kernel(g, res, x, y, yaw, axis, out, valid, bool(centre))
    else:
        _patches_numpy(g, res, x, y, yaw, axis, out, valid, bool(centre))
    return out, valid


def patch_valid(heightmap: Heightmap, x_m, y_m, yaw_rad, config: PatchConfig = PatchConfig(),
                block: int = 4096) -> np.ndarray:
    """Only the validity flags of :func:`extract_patches`, in blocks to bound memory."""
    x, y, yaw = _as_arrays(x_m, y_m, yaw_rad)
    valid = np.empty(len(x), dtype=bool)
    for a in range(0, len(x), block):
        valid[a:a + block] = extract_patches(heightmap, x[a:a + block], y[a:a + block],
                                             yaw[a:a + block], config)[1]
    return valid
