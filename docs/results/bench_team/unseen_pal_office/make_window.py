"""The 25 m x 25 m windows of PAL Robotics' maps that `../unseen_house/run.py` was given.

    ./sar exec -- python docs/results/bench_team/unseen_pal_office/make_window.py \
        <pal_maps checkout>/maps/pal_office_7th_floor OUT_DIR
    ./sar exec -- python docs/results/bench_team/unseen_pal_office/make_window.py \
        <pal_maps checkout>/maps/hospital OUT_DIR --factor 1 --row0 320 --col0 5

Reads map.pgm, coarsens it by `--factor` (default 2: 0.025 m -> 0.05 m cells) taking the
darkest of each block (occupied over unknown over free, so no obstacle is lost), and writes
the 500 x 500 cell window whose top-left cell is (--row0, --col0) of the coarsened image
(defaults 220 / 300: the 7th-floor office's desk rows) as OUT_DIR/map.pgm and map.yaml
(origin shifted to the window).
"""

import argparse
from pathlib import Path

import cv2
import yaml

SIDE = 500


def main(src: Path, out: Path, factor: int, row0: int, col0: int) -> None:
    if factor < 1:
        raise SystemExit(f"--factor must be >= 1, got {factor}")
    meta = yaml.safe_load((src / "map.yaml").read_text())
    img = cv2.imread(str(src / meta["image"]), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise SystemExit(f"cannot read {src / meta['image']}")
    h, w = img.shape[0] // factor * factor, img.shape[1] // factor * factor
    small = img[:h, :w].reshape(h // factor, factor, w // factor, factor).min(axis=(1, 3))
    if row0 < 0 or col0 < 0 or row0 + SIDE > small.shape[0] or col0 + SIDE > small.shape[1]:
        raise SystemExit(f"window {row0}+{SIDE}, {col0}+{SIDE} outside the "
                         f"{small.shape[0]} x {small.shape[1]} cell map")
    win = small[row0:row0 + SIDE, col0:col0 + SIDE]
    res = factor * float(meta["resolution"])
    ox = float(meta["origin"][0]) + col0 * res
    oy = float(meta["origin"][1]) + (small.shape[0] - (row0 + SIDE)) * res
    out.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out / "map.pgm"), win)
    (out / "map.yaml").write_text(
        f"image: map.pgm\nresolution: {res:g}\norigin: [{ox:.3f}, {oy:.3f}, 0.0]\n"
        f"negate: {int(meta.get('negate', 0))}\noccupied_thresh: {meta['occupied_thresh']}\n"
        f"free_thresh: {meta['free_thresh']}\n")
    print(f"wrote {out / 'map.pgm'} ({win.shape[1]} x {win.shape[0]} cells, {res:g} m)")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("src", type=Path, help="folder with map.yaml and its image")
    p.add_argument("out", type=Path)
    p.add_argument("--factor", type=int, default=2, help="coarsening factor (2)")
    p.add_argument("--row0", type=int, default=220)
    p.add_argument("--col0", type=int, default=300)
    a = p.parse_args()
    main(a.src, a.out, a.factor, a.row0, a.col0)
