"""``./sar bench merge``: map-merging benchmark (dissertation 5.3 / 5.5, figs. 5.19-5.23).

Builds pairs with known transforms from generated rubble worlds (``full``: perfect maps of
each robot's window; ``slam``: maps built from noisy range beams, see
:mod:`sar_merge.synthetic`) and from Nav2's real maps vendored in tests/data/maps (windows cut, one
map rotated, different origins), over obstacle density 0.1-0.9, overlap 0-100 %, noise-bound
differences 0-100 points, random rotations and translations; then runs, on the very same
pairs, the hybrid method (SIFT + area keypoints, RANSAC, verification), the same pipeline
with SIFT only and with area keypoints only, the hybrid method with unknown cells drawn grey
instead of free and with SIFT on both renderings pooled, and an ORB + RANSAC similarity
pipeline (what common ROS map-merge packages do). Success = accepted with translation error
< 3 cells (at B's centre) and rotation error < 2 degrees; false accept = accepted but wrong.
Prints one table row per condition and, as the last line, JSON with every number and the
targets. Runtime is measured as process CPU time with one OpenCV thread (robust on a shared
machine) and as wall time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import zlib
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from sar_common.grid import GridMeta
from sar_merge.merger import MergeParams, estimate_transform
from sar_merge.orb_baseline import orb_estimate
from sar_merge.synthetic import MapPair, is_correct, make_pair, random_world

METHODS = ("hybrid", "hybrid_grey", "hybrid_both", "sift", "area", "orb")
DENSITIES = (0.1, 0.2, 0.35, 0.5, 0.65, 0.75, 0.85, 0.9)
OVERLAPS = (0.1, 0.2, 0.35, 0.6, 1.0)
NOISE_DIFFS = (0, 10, 20, 40, 60, 100)   # noise-bound difference, percentage points
REAL_MAPS = {"depot": ("nav2_depot/depot.yaml", 180), "warehouse":
             ("nav2_warehouse/warehouse.yaml", 400),
             "tb3_sandbox": ("nav2_tb3_sandbox/tb3_sandbox.yaml", 90)}


@dataclass(frozen=True)
class Condition:
    """One benchmark cell: how its pairs are built."""

    group: str
    label: str
    kind: str = "slam"
    density: float = 0.5
    overlap: float = 0.5
    noise_a: float = 0.05
    noise_b: float = 0.05
    world: int = 300
    window: int = 150
    real: str = ""


def _estimators(params: MergeParams) -> dict:
    return {
        "hybrid": lambda a, ma, b, mb: estimate_transform(a, ma, b, mb, params),
        "hybrid_grey": lambda a, ma, b, mb: estimate_transform(
            a, ma, b, mb, replace(params, unknown_as="grey")),
        "hybrid_both": lambda a, ma, b, mb: estimate_transform(
            a, ma, b, mb, replace(params, unknown_as="both")),
        "sift": lambda a, ma, b, mb: estimate_transform(a, ma, b, mb,
                                                        replace(params, keypoints="sift")),
        "area": lambda a, ma, b, mb: estimate_transform(a, ma, b, mb,
                                                        replace(params, keypoints="area")),
        "orb": lambda a, ma, b, mb: orb_estimate(a, ma, b, mb),
    }


REAL_OVERLAPS = (0.35, 0.6, 0.9)


def map_conditions(names) -> list[Condition]:
    """Windows of real maps, at each of REAL_OVERLAPS."""
    return [Condition("real", f"{name} ov={ov:.2f}", kind="full", overlap=ov, real=name)
            for name in names for ov in REAL_OVERLAPS]


def conditions(quick: bool) -> list[Condition]:
    """The benchmark grid (``quick``: a handful of small conditions for tests)."""
    if quick:
        return [Condition("density_overlap", "slam d=0.5 ov=0.60", density=0.5, overlap=0.6,
                          world=200, window=100),
                Condition("world", "full d=0.35 ov=0.35", kind="full", density=0.35,
                          overlap=0.35, world=200, window=100),
                Condition("no_overlap", "slam d=0.5 ov=0", density=0.5, overlap=0.0,
                          world=220, window=100),
                Condition("real", "depot ov=0.90", kind="full", overlap=0.9, real="depot")]
    out = []
    for d in DENSITIES:
        for ov in OVERLAPS:
            out.append(Condition("density_overlap", f"slam d={d:.2f} ov={ov:.2f}", density=d,
                                 overlap=ov))
    for d in (0.1, 0.35, 0.65, 0.9):
        for ov in (0.2, 0.5):
            out.append(Condition("world", f"full d={d:.2f} ov={ov:.2f}", kind="full",
                                 density=d, overlap=ov))
    for diff in NOISE_DIFFS:
        out.append(Condition("noise", f"slam d=0.50 ov=0.40 noise diff={diff:3d}",
                             overlap=0.4, noise_a=0.05, noise_b=0.05 + diff / 100.0))
    out += map_conditions(REAL_MAPS)
    for d in (0.2, 0.5, 0.75):
        out.append(Condition("no_overlap", f"slam d={d:.2f} ov=0", density=d, overlap=0.0,
                             world=320, window=150))
    for d in (0.35, 0.65):
        out.append(Condition("timing_500", f"slam 500x500 d={d:.2f} ov=0.50", density=d,
                             overlap=0.5, world=700, window=350))
    return out


def _real_world(name: str, path: Path, cache: dict, crop_known: bool = False):
    """A real map, cropped to its known cells' bounding box with `crop_known` (a --map
    file: a map_server map is often mostly unknown around the building)."""
    from sar_common.map_io import load_map

    if name not in cache:
        occ, meta = load_map(path)
        if crop_known and (occ >= 0).any():
            rows, cols = np.nonzero(occ >= 0)
            r0, c0 = int(rows.min()), int(cols.min())
            occ = occ[r0:int(rows.max()) + 1, c0:int(cols.max()) + 1]
            meta = GridMeta(meta.resolution, meta.origin_x + c0 * meta.resolution,
                            meta.origin_y + r0 * meta.resolution)
        elif name == "tb3_sandbox":  # the arena is the middle of a mostly unknown file
            occ = occ[110:280, 110:280]
            meta = GridMeta(meta.resolution, meta.origin_x + 110 * meta.resolution,
                            meta.origin_y + 110 * meta.resolution)
        cache[name] = (occ, meta)
    return cache[name]


def default_maps_dir() -> Path:
    """The Nav2 maps vendored in the project's tests/data/maps, found upwards from here or the
    cwd (then ../shared/maps beside the project root)."""
    for start in (Path(__file__).resolve(), Path.cwd().resolve()):
        for p in (start, *start.parents):
            if not (p / "sar_ws").is_dir():
                continue
            for cand in (p / "tests" / "data" / "maps", p.parent / "shared" / "maps"):
                if cand.is_dir():
                    return cand
    return Path.cwd() / "tests" / "data" / "maps"


def _sim_world(c: Condition, seed: int, cache: dict):
    """One sar_sim.world rubble field per (density, size), reused by every pair cut from it
    (the simulator's generator checks reachability and is too slow for one world per pair).
    Returns None when it cannot reach the density."""
    from sar_sim.world import WorldGenerationError, WorldParams, generate_world

    key = ("sim", c.density, c.world)
    if key not in cache:
        size = c.world * 0.1
        try:
            g = generate_world(WorldParams(size_x=size, size_y=size, density=c.density,
                                           n_robots=2, n_victims=0), seed=seed)
            cache[key] = (g.world.occupancy(), g.world.meta)
        except WorldGenerationError:
            cache[key] = None
    return cache[key]


def parse_map_option(text: str) -> tuple[str, tuple[str, int]]:
    """``NAME=FILE.yaml[:WINDOW]`` (--map) -> (NAME, (FILE, WINDOW cells; 0 = from the map)).

    Raises:
        ValueError: malformed text or window.
    """
    name, eq, rest = text.partition("=")
    if not eq or not name or not rest or not name.replace("_", "").replace("-", "").isalnum():
        raise ValueError(f"--map {text!r}: expected NAME=FILE.yaml[:WINDOW]")
    path, _, window = rest.rpartition(":") if rest.rsplit(":", 1)[-1].isdigit() else \
        (rest, "", "0")
    if int(window) != 0 and int(window) < 20:
        raise ValueError(f"--map {text!r}: WINDOW must be >= 20 cells")
    return name, (path, int(window))


def default_window(world: np.ndarray) -> int:
    """Half the smaller side of the map's known cells' bounding box (cells), >= 20."""
    rows, cols = np.nonzero(world >= 0)
    if rows.size == 0:
        return 20
    return max(20, int(min(np.ptp(rows), np.ptp(cols)) // 2))


def build_pair(c: Condition, trial: int, seed: int, maps_dir: Path, cache: dict,
               sim_worlds: bool = False, given_maps: dict | None = None) -> MapPair:
    """One trial's pair of `c`; a real condition's map comes from ``given_maps`` (--map
    files, cropped to their known cells) when given, else from the vendored REAL_MAPS."""
    rng = np.random.default_rng([seed, zlib.crc32(c.label.encode()), trial])
    if c.real:
        path, window = (given_maps or REAL_MAPS)[c.real]
        world, meta = _real_world(c.real, maps_dir / path, cache,
                                  crop_known=given_maps is not None)
        return make_pair(world, meta, window or default_window(world), c.overlap, rng,
                         kind="full")
    sim = _sim_world(c, seed, cache) if sim_worlds else None
    if sim is not None:
        return make_pair(sim[0], sim[1], c.window, c.overlap, rng, kind=c.kind,
                         noise_a=c.noise_a, noise_b=c.noise_b)
    world = random_world(c.world, c.density, rng)
    return make_pair(world, GridMeta(0.1), c.window, c.overlap, rng, kind=c.kind,
                     noise_a=c.noise_a, noise_b=c.noise_b)


def run(quick: bool = False, trials: int | None = None, seed: int = 0,
        methods: tuple[str, ...] = METHODS, maps_dir: Path | None = None,
        out=None, sim_worlds: bool = False, extra_maps: dict | None = None) -> dict:
    """Run the benchmark; returns the summary dict that is also printed as JSON.

    ``extra_maps`` ({name: (map_server YAML, window cells or 0)}, --map): only windows of
    those maps are benchmarked, at each of REAL_OVERLAPS."""
    out = out or sys.stdout
    maps_dir = (maps_dir or default_maps_dir()).resolve()
    trials = trials or (1 if quick else 4)
    # One OpenCV thread: CPU time per merge then equals wall time on an idle core, and the
    # numbers do not depend on what else runs on a shared machine (wall time is reported too).
    cv2.setNumThreads(1)
    est = _estimators(MergeParams())
    cache: dict = {}
    rows = []
    t_start = time.perf_counter()
    header = f"{'condition':40s} {'overlap':>7s} " + " ".join(f"{m:>19s}" for m in methods)
    print("success % / false-accept % / median CPU s per merge, per method", file=out)
    print(header, file=out)
    real_maps = dict(extra_maps) if extra_maps else REAL_MAPS
    for c in (map_conditions(real_maps) if extra_maps else conditions(quick)):
        if c.real and not (maps_dir / real_maps[c.real][0]).is_file():
            print(f"{c.label:40s} skipped: {maps_dir / real_maps[c.real][0]} missing", file=out)
            continue
        stats = {m: {"ok": 0, "false": 0, "times": [], "cpu": []} for m in methods}
        overlaps = []
        for t in range(trials):
            pr = build_pair(c, t, seed, maps_dir, cache, sim_worlds,
                            real_maps if extra_maps else None)
            overlaps.append(pr.overlap)
            for m in methods:
                c0 = time.process_time()
                r = est[m](pr.occ_a, pr.meta_a, pr.occ_b, pr.meta_b)
                stats[m]["cpu"].append(time.process_time() - c0)
                good = c.overlap > 0 and is_correct((r.x, r.y, r.theta), pr)
                stats[m]["ok"] += int(r.accepted and good)
                stats[m]["false"] += int(r.accepted and not good)
                stats[m]["times"].append(r.seconds)
        row = {"group": c.group, "condition": c.label, "density": c.density,
               "overlap_nominal": c.overlap, "overlap_measured": float(np.mean(overlaps)),
               "noise_diff_points": round(100 * (c.noise_b - c.noise_a)),
               "kind": c.kind, "real": c.real, "trials": trials,
               "shape": list(pr.occ_a.shape)}
        for m in methods:
            s = stats[m]
            row[m] = {"success": s["ok"] / trials, "false_accept": s["false"] / trials,
                      "median_s": float(np.median(s["times"])),
                      "median_cpu_s": float(np.median(s["cpu"]))}
        rows.append(row)
        cells = " ".join(f"{100 * row[m]['success']:5.0f} {100 * row[m]['false_accept']:4.0f} "
                         f"{row[m]['median_cpu_s']:6.3f}s  " for m in methods)
        print(f"{c.label:40s} {row['overlap_measured']:7.2f} {cells}", file=out, flush=True)
    summary = summarise(rows, methods)
    summary["seconds_total"] = round(time.perf_counter() - t_start, 1)
    summary["generator"] = "sar_sim.world" if sim_worlds else "sar_merge.synthetic.random_world"
    summary["success_definition"] = "accepted, translation error < 3 cells, rotation < 2 deg"
    summary["rows"] = rows
    return summary


def _rate(rows, method, key, pred) -> float | None:
    sel = [r for r in rows if pred(r)]
    if not sel:
        return None
    n = sum(r["trials"] for r in sel)
    return round(sum(r[method][key] * r["trials"] for r in sel) / n, 4)


def summarise(rows: list[dict], methods) -> dict:
    """The target numbers per method."""

    def dens_ok(r):
        return r["group"] in ("density_overlap", "world") and 0.2 <= r["density"] <= 0.85

    out: dict = {"methods": {}}
    for m in methods:
        timing = [r[m]["median_s"] for r in rows if r["group"] == "timing_500"]
        cpu = [r[m]["median_cpu_s"] for r in rows if r["group"] == "timing_500"]
        out["methods"][m] = {
            "success_overlap_ge_35": _rate(
                rows, m, "success", lambda r: dens_ok(r) and r["overlap_nominal"] >= 0.35),
            "success_overlap_20": _rate(
                rows, m, "success", lambda r: dens_ok(r) and r["overlap_nominal"] == 0.2),
            "success_real_maps": _rate(rows, m, "success", lambda r: r["group"] == "real"),
            "false_accept_rate": _rate(rows, m, "false_accept", lambda r: True),
            "false_accept_no_overlap": _rate(rows, m, "false_accept",
                                             lambda r: r["group"] == "no_overlap"),
            "median_s_500x500": round(float(np.median(timing)), 4) if timing else None,
            "median_cpu_s_500x500": round(float(np.median(cpu)), 4) if cpu else None,
        }
    h = out["methods"].get("hybrid")
    if h:
        out["targets"] = {
            "success_overlap_ge_35 >= 0.90": _meets(h["success_overlap_ge_35"], 0.90, True),
            "success_overlap_20 >= 0.60": _meets(h["success_overlap_20"], 0.60, True),
            "false_accept_rate <= 0.02": _meets(h["false_accept_rate"], 0.02, False),
            "median_cpu_s_500x500 <= 0.5": _meets(h["median_cpu_s_500x500"], 0.5, False),
        }
    return out


def _meets(v, target, higher):
    if v is None:
        return None
    return bool(v >= target) if higher else bool(v <= target)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true",
                        help="a few small conditions, one trial each (for tests)")
    parser.add_argument("--trials", type=int, default=None,
                        help="pairs per condition (default 5, quick 1)")
    parser.add_argument("--seed", type=int, default=0, help="base seed of the pairs")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help=f"comma-separated subset of {','.join(METHODS)}")
    parser.add_argument("--maps", default=None, help="folder of the real maps "
                        "(default: the vendored tests/data/maps)")
    parser.add_argument("--json", default=None, help="also write the JSON summary here")
    parser.add_argument("--map", action="append", default=[], metavar="NAME=FILE.yaml[:WINDOW]",
                        help="benchmark windows of this map_server map instead of the grid "
                             "(repeatable; cropped to its known cells): pairs of WINDOW x "
                             "WINDOW cells (default half the known extent's smaller side) at "
                             "overlaps "
                             f"{', '.join(str(o) for o in REAL_OVERLAPS)}")
    parser.add_argument("--sim-worlds", action="store_true",
                        help="cut the generated pairs from sar_sim.world rubble fields (one "
                             "per density, slow to generate) instead of this package's "
                             "random-obstacle generator")


def main(args: argparse.Namespace) -> int:
    from sar_common.map_io import load_map

    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        print(f"sar bench merge: unknown method(s) {bad}; choose from {METHODS}",
              file=sys.stderr)
        return 2
    if args.trials is not None and args.trials < 1:
        print("sar bench merge: --trials must be >= 1", file=sys.stderr)
        return 2
    extra = {}
    for text in args.map:
        try:
            name, (path, window) = parse_map_option(text)
        except ValueError as e:
            print(f"sar bench merge: {e}", file=sys.stderr)
            return 2
        try:
            load_map(path)
        except (OSError, ValueError) as e:   # MapFileError is a ValueError
            print(f"sar bench merge: --map {name}: {e}", file=sys.stderr)
            return 2
        extra[name] = (str(Path(path).resolve()), window)
    summary = run(args.quick, args.trials, args.seed, methods,
                  Path(args.maps) if args.maps else None, sim_worlds=args.sim_worlds,
                  extra_maps=extra or None)
    line = json.dumps({k: v for k, v in summary.items() if k != "rows"})
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=1))
    print(line)
    return 0


def _entry() -> None:
    parser = argparse.ArgumentParser(prog="sar bench merge", description=__doc__.splitlines()[0])
    add_arguments(parser)
    sys.exit(main(parser.parse_args()))


if __name__ == "__main__":
    _entry()
