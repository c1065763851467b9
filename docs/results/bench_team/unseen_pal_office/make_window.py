"""The 25 m x 25 m window of PAL Robotics' 7th-floor office map that `run.py` was given.

    ./sar exec -- python docs/results/bench_team/unseen_pal_office/make_window.py \
        <pal_maps checkout>/maps/pal_office_7th_floor OUT_DIR

Reads map.pgm (0.025 m cells), halves the resolution by taking the darkest of each 2 x 2
block (occupied over unknown over free, so no obstacle is lost), and writes the 500 x 500
cell window (0.05 m) with rows 220-719 and columns 300-799 of the halved image, the office's
desk rows, as OUT_DIR/map.pgm and map.yaml (origin shifted to the window).
"""

import sys
from pathlib import Path

import cv2
import yaml

ROW0, COL0, SIDE = 220, 300, 500


def main(src: Path, out: Path) -> None:
    meta = yaml.safe_load((src / "map.yaml").read_text())
    img = cv2.imread(str(src / meta["image"]), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise SystemExit(f"cannot read {src / meta['image']}")
    h, w = img.shape[0] // 2 * 2, img.shape[1] // 2 * 2
    small = img[:h, :w].reshape(h // 2, 2, w // 2, 2).min(axis=(1, 3))
    win = small[ROW0:ROW0 + SIDE, COL0:COL0 + SIDE]
    res = 2 * float(meta["resolution"])
    ox = float(meta["origin"][0]) + COL0 * res
    oy = float(meta["origin"][1]) + (small.shape[0] - (ROW0 + SIDE)) * res
    out.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out / "map.pgm"), win)
    (out / "map.yaml").write_text(
        f"image: map.pgm\nresolution: {res:g}\norigin: [{ox:.3f}, {oy:.3f}, 0.0]\n"
        f"negate: {int(meta.get('negate', 0))}\noccupied_thresh: {meta['occupied_thresh']}\n"
        f"free_thresh: {meta['free_thresh']}\n")
    print(f"wrote {out / 'map.pgm'} ({win.shape[1]} x {win.shape[0]} cells, {res:g} m)")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
