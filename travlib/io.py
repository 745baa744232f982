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

Traversability maps go out as GeoTIFF too (:func:`save_map_geotiff`: one named band per layer),
aligned with a GeoTIFF heightmap's corner (:func:`source_georeference`).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from .errors import HeightmapError, TravlibError, require_positive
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


def source_georeference(source) -> tuple[float, float, object] | None:
    """``(left_m, bottom_m, crs)`` of a GeoTIFF heightmap file, or ``None`` for other sources."""
    p = Path(str(source))
    if p.suffix.lower() not in (".tif", ".tiff") or not p.is_file():
        return None
    import rasterio
    from rasterio.errors import NotGeoreferencedWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        with rasterio.open(p) as ds:
            t = ds.transform
            return float(t.c), float(t.f + ds.height * t.e), ds.crs


def save_map_geotiff(tmap, path, left_m: float = 0.0, bottom_m: float = 0.0, crs=None,
                     headings=None, error: type[TravlibError] = TravlibError) -> Path:
    """Write a :class:`~travlib.travmap.TraversabilityMap` as a float32 GeoTIFF aligned with its
    heightmap (NaN = unknown), atomically; a failure to write raises ``error``.

    Bands: 1 = minimum over headings, ``2 .. K+1`` = heading ``k = band - 2``, ``K+2`` =
    ``turn_prob``; with ``headings`` (indices), only those headings between the two. Each band's
    description names it (``min_prob``, ``prob_yaw_11.25deg``, ``turn_prob``). Cell ``(r, c)``
    covers ``[c s, (c+1) s] x [r s, (r+1) s]`` in the heightmap's frame, whose origin is the
    heightmap file's lower-left corner ``(left_m, bottom_m)`` (``(0, 0)`` for PNG and registered maps, as
    :func:`save_geotiff` writes them).
    """
    import rasterio
    from rasterio.transform import from_origin

    from .cache import atomic_path

    path = Path(path)
    s = tmap.stride_m
    r, c = tmap.shape
    ks = range(tmap.orientations) if headings is None else list(headings)
    bands = [tmap.min_prob(), *(tmap.prob[k] for k in ks), tmap.turn_prob]
    names = ["min_prob"] + [f"prob_yaw_{np.degrees(tmap.yaw_rad[k]):.2f}deg" for k in ks] + ["turn_prob"]
    x0 = left_m + float(tmap.x_m[0]) - s / 2
    y0 = bottom_m + float(tmap.y_m[0]) - s / 2
    try:
        with atomic_path(path) as tmp, warnings.catch_warnings():
            warnings.simplefilter("ignore", PendingDeprecationWarning)
            profile = dict(driver="GTiff", height=r, width=c, count=len(bands), dtype="float32",
                           nodata=np.nan, transform=from_origin(x0, y0 + r * s, s, s), compress="deflate",
                           predictor=3)
            if crs is not None:
                profile["crs"] = crs
            with rasterio.open(tmp, "w", **profile) as ds:
                for n, (band, name) in enumerate(zip(bands, names, strict=True), start=1):
                    ds.write(np.flipud(np.asarray(band, np.float32)), n)
                    ds.set_band_description(n, name)
                ds.update_tags(travlib_frame="x right, y up; row 0 of this file is the top (max y) edge",
                               travlib_stride_m=str(s))
    except (OSError, rasterio.errors.RasterioIOError) as exc:
        raise error(f"cannot write {path}: {exc}") from None
    return path
