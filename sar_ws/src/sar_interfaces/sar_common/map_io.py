"""ROS map_server map files: a YAML description plus a PGM/PNG image.

Semantics follow nav2_map_server (map_io.cpp): ``p = (255 - v) / 255`` (``v / 255`` with
``negate: 1``); trinary mode gives 100 above ``occupied_thresh``, 0 below ``free_thresh`` and
-1 otherwise; scale mode interpolates in between; raw mode takes the pixel value itself.
Grids come back in the project's convention (row 0 at the origin, see ``sar_common.grid``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import yaml

from sar_common.grid import GridMeta

MAP_MODES = ("trinary", "scale", "raw")


class MapFileError(ValueError):
    """A map YAML or image is missing, unreadable or malformed (message names file and field)."""


def _field(doc: dict, key: str, path: Path, kind, default=None):
    if key not in doc:
        if default is None:
            raise MapFileError(f"{path}: missing field '{key}'")
        return default
    value = doc[key]
    try:
        if kind is float:
            value = float(value)
            if not math.isfinite(value):
                raise ValueError
        elif kind is int:
            value = int(value)
        elif kind is str:
            if not isinstance(value, str):
                raise ValueError
    except (TypeError, ValueError):
        raise MapFileError(f"{path}: field '{key}' has a bad value {value!r}") from None
    return value


def read_map_yaml(yaml_path: str | os.PathLike) -> dict:
    """Parse and check a map YAML; returns its fields with defaults filled in."""
    path = Path(yaml_path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as e:
        raise MapFileError(f"{path}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise MapFileError(f"{path}: not a text file (a map YAML is expected, e.g. the .yaml "
                           "beside the .pgm)") from None
    except yaml.YAMLError as e:
        raise MapFileError(f"{path}: not valid YAML ({str(e).splitlines()[0]})") from None
    if not isinstance(doc, dict):
        raise MapFileError(f"{path}: expected a mapping of map fields")
    image = _field(doc, "image", path, str)
    resolution = _field(doc, "resolution", path, float)
    if resolution <= 0:
        raise MapFileError(f"{path}: field 'resolution' must be > 0, got {resolution}")
    origin = doc.get("origin")
    if (not isinstance(origin, list | tuple) or len(origin) != 3
            or not all(isinstance(v, int | float) and math.isfinite(v) for v in origin)):
        raise MapFileError(f"{path}: field 'origin' must be [x, y, yaw], got {origin!r}")
    mode = doc.get("mode", "trinary")
    if mode not in MAP_MODES:
        raise MapFileError(f"{path}: field 'mode' must be one of {MAP_MODES}, got {mode!r}")
    negate = _field(doc, "negate", path, int, 0)
    occ_t = _field(doc, "occupied_thresh", path, float, 0.65)
    free_t = _field(doc, "free_thresh", path, float, 0.25)
    if not 0.0 <= free_t <= occ_t <= 1.0:
        raise MapFileError(
            f"{path}: need 0 <= free_thresh <= occupied_thresh <= 1, got {free_t}, {occ_t}")
    image_path = Path(image) if os.path.isabs(image) else path.parent / image
    return {"image": image_path, "resolution": resolution, "origin": [float(v) for v in origin],
            "mode": mode, "negate": negate, "occupied_thresh": occ_t, "free_thresh": free_t,
            "extra": {k: v for k, v in doc.items() if k not in (
                "image", "resolution", "origin", "mode", "negate", "occupied_thresh",
                "free_thresh")}}


def _read_image(image_path: Path) -> np.ndarray:
    import cv2  # local import: only map files need OpenCV here

    if not image_path.is_file():
        raise MapFileError(f"{image_path}: image file not found")
    # OpenCV logs its own [ERROR] line for a damaged image: the one-line error below says it.
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        img = cv2.imread(str(image_path), cv2.IMREAD_UNCHANGED)
    except cv2.error:
        img = None
    finally:
        cv2.utils.logging.setLogLevel(level)
    if img is None or img.size == 0:
        raise MapFileError(f"{image_path}: not a readable image")
    if img.dtype != np.uint8:
        img = (img.astype(np.float64) * 255.0 / np.iinfo(img.dtype).max).astype(np.uint8)
    if img.ndim == 3:
        # map_server averages the colour channels and ignores alpha.
        img = img[..., :3].mean(axis=2).astype(np.uint8)
    return img


def load_map(yaml_path: str | os.PathLike, frame_id: str = "map") -> tuple[np.ndarray, GridMeta]:
    """Load a map_server map.

    Returns:
        (occupancy int8 array in grid convention, GridMeta with resolution and origin).

    Raises:
        MapFileError: naming the file and the field that is wrong.
    """
    info = read_map_yaml(yaml_path)
    img = _read_image(info["image"])
    v = img.astype(np.float32)
    if info["mode"] == "raw":
        occ = np.where(img <= 100, img, 255).astype(np.int16)
        occ[occ == 255] = -1
        occ = occ.astype(np.int8)
    else:
        p = v / 255.0 if info["negate"] else (255.0 - v) / 255.0
        occ = np.full(img.shape, -1, dtype=np.int8)
        occ[p > info["occupied_thresh"]] = 100
        occ[p < info["free_thresh"]] = 0
        if info["mode"] == "trinary":
            # map_saver writes unknown as the fixed grey 205; with the free_thresh 0.25 of
            # ROS 2 map files it would load as free (navigation2 #5278, slam_toolbox #587).
            occ[img == (50 if info["negate"] else 205)] = -1
        if info["mode"] == "scale":
            mid = (p >= info["free_thresh"]) & (p <= info["occupied_thresh"])
            span = max(info["occupied_thresh"] - info["free_thresh"], 1e-9)
            occ[mid] = np.rint(99.0 * (p[mid] - info["free_thresh"]) / span).astype(np.int8)
    ox, oy, oyaw = info["origin"]
    meta = GridMeta(info["resolution"], ox, oy, oyaw, frame_id)
    return np.ascontiguousarray(np.flipud(occ)), meta


def save_map(yaml_path: str | os.PathLike, occ: np.ndarray, meta: GridMeta,
             extra: dict | None = None) -> Path:
    """Write a trinary map_server pair (``<name>.pgm`` beside ``<name>.yaml``), as map_saver does:
    occupied (>= 65) black 0, free (<= 25) white 254, unknown and in-between grey 205.

    Returns:
        The path of the written YAML.
    """
    import cv2

    path = Path(yaml_path)
    if path.suffix not in (".yaml", ".yml"):
        path = path.with_suffix(".yaml")
    path.parent.mkdir(parents=True, exist_ok=True)
    occ = np.asarray(occ)
    img = np.full(occ.shape, 205, dtype=np.uint8)
    img[(occ >= 0) & (occ <= 25)] = 254
    img[occ >= 65] = 0
    pgm = path.with_suffix(".pgm")
    if not cv2.imwrite(str(pgm), np.flipud(img)):
        raise MapFileError(f"{pgm}: could not write image")
    doc = {"image": pgm.name, "mode": "trinary", "resolution": float(meta.resolution),
           "origin": [float(meta.origin_x), float(meta.origin_y), float(meta.origin_yaw)],
           "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}
    if extra:
        doc.update(extra)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path
