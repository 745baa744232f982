"""Reading and writing heightmaps: PNG (8/16-bit), ``.npy`` and GeoTIFF.

All readers return a :class:`~travlib.heightmap.Heightmap` in travlib's frame
(row 0 = bottom edge; image and GeoTIFF files store row 0 at the top, so rows
are flipped on the way in and out). Every problem with the input raises
:class:`~travlib.errors.HeightmapError` with a one-line message.

* PNG: gray value to metres ``z = pixel / dtype_max * height_range_m``
  (``dtype_max`` = 255 or 65535); the resolution and height range must be given.
* ``.npy``: a 2-D float array of heights [m] stored with row 0 at the *bottom*
  (travlib's order); the resolution must be given.
* GeoTIFF: a float DEM; the resolution comes from the file's geotransform
  (square, north-up pixels), its nodata value becomes NaN.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from .errors import HeightmapError, require_positive
from .heightmap import Heightmap

PNG_SUFFIXES = (".png",)
TIFF_SUFFIXES = (".tif", ".tiff")
NPY_SUFFIXES = (".npy",)


def _check_positive(value, what: str, unit: str) -> float:
    if value is None:
        raise HeightmapError(f"{what} is required")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise HeightmapError(f"{what} must be a number, got {value!r}") from None
    return require_positive(v, what, unit=unit, error=HeightmapError)


def read_png_array(path: str | Path) -> tuple[np.ndarray, int, np.ndarray | None]:
    """Gray values of a PNG as stored (row 0 at the top), the dtype maximum and the alpha channel.

    Colour images are refused unless their three channels are equal.
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    try:
        with Image.open(path) as im:
            im.load()
            mode = im.mode
            a = np.array(im)
    except FileNotFoundError:
        raise HeightmapError(f"cannot read heightmap {path}: no such file") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise HeightmapError(f"cannot read heightmap {path}: not a readable PNG ({exc})") from None
    alpha = None
    if mode in ("L", "P") and a.dtype == np.uint8:
        gray, dmax = a, 255
    elif mode.startswith("I;16") or a.dtype == np.uint16:
        gray, dmax = a.astype(np.uint16), 65535
    elif mode == "LA":
        gray, alpha, dmax = a[..., 0], a[..., 1], 255
    elif mode in ("RGB", "RGBA"):
        if not (np.array_equal(a[..., 0], a[..., 1]) and np.array_equal(a[..., 0], a[..., 2])):
            raise HeightmapError(f"cannot read heightmap {path}: colour PNG ({mode}); a heightmap is gray")
        gray, dmax = a[..., 0], 255
        alpha = a[..., 3] if mode == "RGBA" else None
    else:
        raise HeightmapError(f"cannot read heightmap {path}: unsupported PNG mode {mode!r}")
    return gray, dmax, alpha


def load_png(path: str | Path, resolution_m: float, height_range_m: float, name: str | None = None,
             nodata_value: int | None = None) -> Heightmap:
    """Read an 8- or 16-bit gray PNG as heights ``pixel / dtype_max * height_range_m``.

    Parameters
    ----------
    path : path
        The PNG file (row 0 is the far / top edge, as an image is drawn).
    resolution_m : float
        Side of one pixel [m/px], positive.
    height_range_m : float
        Height of the largest gray value [m], positive.
    nodata_value : int, optional
        A gray value meaning "unknown" (becomes NaN).
    """
    res = _check_positive(resolution_m, "resolution", "m/px")
    hrange = _check_positive(height_range_m, "height range", "m")
    gray, dmax, _ = read_png_array(path)
    z = gray.astype(np.float32) / np.float32(dmax) * np.float32(hrange)
    if nodata_value is not None:
        z[gray == nodata_value] = np.nan
    meta = {"source": str(path), "bits": 8 if dmax == 255 else 16, "height_range_m": hrange}
    return Heightmap(np.flipud(z), res, name=name or Path(path).stem, meta=meta)


def load_npy(path: str | Path, resolution_m: float, name: str | None = None) -> Heightmap:
    """Read a 2-D ``.npy`` array of heights [m] (row 0 = bottom) at ``resolution_m`` [m/px]."""
    res = _check_positive(resolution_m, "resolution", "m/px")
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise HeightmapError(f"cannot read heightmap {path}: no such file") from None
    except (ValueError, OSError) as exc:
        raise HeightmapError(f"cannot read heightmap {path}: not a readable .npy file ({exc})") from None
    if not np.issubdtype(z.dtype, np.number):
        raise HeightmapError(f"cannot read heightmap {path}: array of {z.dtype}, not numbers")
    return Heightmap(z, res, name=name or path.stem, meta={"source": str(path)})


def load_geotiff(path: str | Path, name: str | None = None) -> Heightmap:
    """Read band 1 of a GeoTIFF DEM; resolution from the geotransform, nodata as NaN."""
    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioIOError

    path = Path(path)
    if not path.exists():
        raise HeightmapError(f"cannot read heightmap {path}: no such file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            warnings.simplefilter("ignore", PendingDeprecationWarning)  # rasterio 1.4 + affine 3
            with rasterio.open(path) as ds:
                z = ds.read(1, masked=False).astype(np.float32)
                nodata = ds.nodata
                t = ds.transform
                tags = ds.tags()
    except RasterioIOError as exc:
        raise HeightmapError(f"cannot read heightmap {path}: not a readable GeoTIFF ({exc})") from None
    if abs(t.b) > 1e-12 or abs(t.d) > 1e-12:
        raise HeightmapError(f"cannot read heightmap {path}: rotated geotransform is not supported")
    if t.a <= 0 or t.e >= 0 or not np.isclose(t.a, -t.e, rtol=1e-6):
        raise HeightmapError(f"cannot read heightmap {path}: pixels must be square and north-up "
                             f"(got {t.a} x {t.e} m)")
    if nodata is not None and np.isfinite(nodata):
        z[z == np.float32(nodata)] = np.nan
    meta = json.loads(tags["travlib_meta"]) if "travlib_meta" in tags else {}
    meta.setdefault("source", str(path))
    return Heightmap(np.flipud(z), float(t.a), name=name or tags.get("travlib_name") or path.stem, meta=meta)


def save_geotiff(heightmap: Heightmap, path: str | Path) -> Path:
    """Write a heightmap as a float32 GeoTIFF (NaN nodata, square pixels, origin at (0, 0)).

    The map's name and metadata go into the file's tags, so :func:`load_geotiff`
    returns an equal heightmap. The file is written atomically.
    """
    import rasterio
    from rasterio.transform import from_origin

    from .cache import atomic_path

    path = Path(path)
    res = heightmap.resolution_m
    ny, nx = heightmap.shape
    with atomic_path(path) as tmp, warnings.catch_warnings():
        # rasterio 1.4 multiplies Affine objects with `*`, which affine 3 flags as pending deprecation
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        profile = dict(driver="GTiff", height=ny, width=nx, count=1, dtype="float32", nodata=np.nan,
                       transform=from_origin(0.0, ny * res, res, res), compress="deflate", predictor=3)
        with rasterio.open(tmp, "w", **profile) as ds:
            ds.write(np.flipud(heightmap.heights_m), 1)
            ds.update_tags(travlib_name=heightmap.name,
                           travlib_meta=json.dumps(heightmap.meta, default=str, sort_keys=True),
                           travlib_frame="x right, y up; row 0 of this file is the top (max y) edge")
    return path
