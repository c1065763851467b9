"""``./sar merge A.yaml B.yaml [-o merged.yaml] [--png matches.png]``: align and fuse two
map_server maps offline.

The last line printed is JSON: accepted, x, y [m], theta [rad], confidence, inliers, method,
seconds (and reason when rejected), with p_A = R(theta) p_B + (x, y) in the frames the YAML
origins define. Exit codes: 0 accepted, 3 rejected, 2 bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

EXIT_ACCEPTED = 0
EXIT_BAD_INPUT = 2
EXIT_REJECTED = 3


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("map_a", help="map_server YAML of the reference map A")
    parser.add_argument("map_b", help="map_server YAML of the map B to align to A")
    parser.add_argument("-o", "--output", help="write the fused map (YAML + PGM) here")
    parser.add_argument("--png", help="draw keypoint matches (inliers green) to this PNG")
    parser.add_argument("--keypoints", choices=("hybrid", "sift", "area"), default="hybrid",
                        help="keypoint kinds (default: hybrid, dissertation 4.2)")
    parser.add_argument("--alpha", type=float, default=0.5,
                        help="eq. 4.49 weight of map A in overlapping cells, 0 < alpha < 1")
    parser.add_argument("--fusion", choices=("weighted", "logodds"), default="weighted",
                        help="how overlapping cells are combined")
    parser.add_argument("--seed", type=int, default=0, help="RANSAC seed")


def _bad(msg: str) -> int:
    print(f"sar merge: {msg}", file=sys.stderr)
    return EXIT_BAD_INPUT


def draw_matches(path: str, occ_a: np.ndarray, occ_b: np.ndarray, result) -> None:
    """Both maps side by side (north up) with the correspondences: inliers of the chosen
    transform green, the rest red."""
    import cv2

    from sar_merge.render import render_intensity

    ia = render_intensity(occ_a, "grey", 0.0)
    ib = render_intensity(occ_b, "grey", 0.0)
    h = max(ia.shape[0], ib.shape[0])
    canvas = np.full((h, ia.shape[1] + ib.shape[1] + 10), 60, np.uint8)
    canvas[h - ia.shape[0]:, :ia.shape[1]] = np.flipud(ia)
    canvas[h - ib.shape[0]:, ia.shape[1] + 10:] = np.flipud(ib)
    img = cv2.cvtColor(canvas, cv2.COLOR_GRAY2BGR)
    corr = result.details.get("corr")
    if corr is not None and len(corr):
        s = result.details.get("work_scale", 1.0)
        inl = np.zeros(len(corr), bool)
        idx = result.details.get("inlier_idx")
        if idx is not None:
            inl[idx] = True

        def to_px(p, shape, dx):
            u = (p[:, 0] + 0.5) / s - 0.5
            v = (p[:, 1] + 0.5) / s - 0.5
            return np.column_stack([u + dx, h - 1 - v]).round().astype(int)

        # correspondences are in the known-area crops: back to the whole maps
        (ra, ca), (rb, cb) = result.details.get("crop_a", (0, 0)), result.details.get(
            "crop_b", (0, 0))
        pa = to_px(corr.pts_a + s * np.array([ca, ra]), ia.shape, 0)
        pb = to_px(corr.pts_b + s * np.array([cb, rb]), ib.shape, ia.shape[1] + 10)
        for k in np.argsort(inl):  # inliers drawn last, on top
            colour = (0, 200, 0) if inl[k] else (0, 0, 220)
            cv2.line(img, tuple(pa[k]), tuple(pb[k]), colour, 1, cv2.LINE_AA)
    if not cv2.imwrite(path, img):
        raise OSError(f"could not write {path}")


def main(args: argparse.Namespace) -> int:
    from sar_common.grid import GridMeta
    from sar_common.map_io import MapFileError, load_map, read_map_yaml, save_map
    from sar_common.outputs import OutputPathError, check_output
    from sar_merge.fusion import FusionError, fuse_pair
    from sar_merge.merger import MergeInputError, MergeParams, estimate_transform
    from sar_merge.render import rescale_grid

    if not 0.0 < args.alpha < 1.0:
        return _bad(f"--alpha must be in (0, 1), got {args.alpha}")
    try:
        occ_a, meta_a = load_map(args.map_a, frame_id="a/map")
        occ_b, meta_b = load_map(args.map_b, frame_id="b/map")
        inputs = [args.map_a, args.map_b, read_map_yaml(args.map_a)["image"],
                  read_map_yaml(args.map_b)["image"]]
        if args.output:   # the fused map's YAML and the PGM written beside it
            check_output(args.output, inputs, option="-o")
            check_output(Path(args.output).with_suffix(".pgm"), inputs, option="-o")
        if args.png:
            check_output(args.png, inputs, option="--png")
    except (MapFileError, OutputPathError) as e:
        return _bad(str(e))
    try:
        result = estimate_transform(occ_a, meta_a, occ_b, meta_b,
                                    MergeParams(keypoints=args.keypoints, seed=args.seed))
    except MergeInputError as e:
        return _bad(str(e))
    if args.png:
        res = max(meta_a.resolution, meta_b.resolution)
        try:
            draw_matches(args.png, rescale_grid(occ_a, meta_a.resolution / res),
                         rescale_grid(occ_b, meta_b.resolution / res), result)
        except OSError as e:
            return _bad(str(e))
    if result.accepted:
        print(f"accepted: {result.method}, {result.inliers} inliers, confidence "
              f"{result.confidence:.2f}")
        if args.output:
            try:
                occ, meta = fuse_pair(occ_a, meta_a, occ_b, meta_b, result.x, result.y,
                                      result.theta, args.alpha, args.fusion)
                out = save_map(args.output, occ, GridMeta(meta.resolution, meta.origin_x,
                                                          meta.origin_y, meta.origin_yaw))
                print(f"wrote {out}")
            except (FusionError, OSError, MapFileError) as e:
                return _bad(f"cannot write the fused map: {e}")
    else:
        print(f"rejected: {result.reason}")
    print(json.dumps(result.summary()))
    return EXIT_ACCEPTED if result.accepted else EXIT_REJECTED


def _entry() -> None:
    parser = argparse.ArgumentParser(prog="sar merge", description=__doc__.splitlines()[0])
    add_arguments(parser)
    sys.exit(main(parser.parse_args()))


if __name__ == "__main__":
    _entry()
