"""Per-process CPU profiles of a mission's nodes (``./sar bench mission --profile``).

When the environment variable ``SAR_PROFILE_DIR`` names a folder, the launcher starts each
node as ``python -m sar_common.profiling LABEL MODULE ARGS...``: the module is imported (imports are
not profiled), then its ``main()`` runs under cProfile, timed by the main thread's CPU clock
(``time.thread_time``, so time spent waiting in the executor is not counted), and the
profile is written to ``<dir>/<label>.<pid>.prof`` when the node ends (Ctrl-C, SIGTERM or a
normal exit). ``summarize`` reads those files back: per node role (every ``rK/slam``
together, ...), the functions with the largest own CPU time and the project's functions with
the largest cumulative time (which callback the time is spent under).
"""

from __future__ import annotations

import cProfile
import importlib
import os
import pstats
import re
import signal
import sys
import time
from pathlib import Path

PROFILE_ENV = "SAR_PROFILE_DIR"


def profile_dir() -> Path | None:
    """The folder profiles go to, or None when profiling is off."""
    value = os.environ.get(PROFILE_ENV, "").strip()
    return Path(value) if value else None


def profile_path(folder: Path, label: str) -> Path:
    """``<folder>/<label with / as .>.<pid>.prof``: a restarted node writes a second file."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", ".", label.strip("/")) or "node"
    return Path(folder) / f"{safe}.{os.getpid()}.prof"


def wrapped_command(label: str, module: str) -> list[str]:
    """The ``python -m`` prefix that runs `module` under this profiler."""
    return [sys.executable, "-m", "sar_common.profiling", label, module]


def run_profiled(label: str, module: str, argv: list[str], folder: Path) -> int:
    """Import `module`, then run its ``main()`` with `argv` under cProfile; dump at the end."""
    folder.mkdir(parents=True, exist_ok=True)
    entry = importlib.import_module(module).main
    profiler = cProfile.Profile(time.thread_time)

    def on_term(signum, frame):  # SIGTERM ends the node through its normal clean-up path
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    sys.argv = [module, *argv]
    code = 0
    profiler.enable()
    try:
        result = entry()
        code = result if isinstance(result, int) else 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    except KeyboardInterrupt:
        code = 0
    finally:
        profiler.disable()
        profiler.dump_stats(str(profile_path(folder, label)))
    return code


def role_of(label: str) -> str:
    """``r3/slam`` -> ``slam``; ``merge`` -> ``merge``: robots' nodes share a role."""
    return label.rsplit("/", 1)[-1]


def _short(path: str, line: int, name: str) -> str:
    if path == "~":
        return name
    parts = Path(path).parts
    for i, p in enumerate(parts):
        if p.startswith("sar_") and i + 1 < len(parts) and parts[i + 1].endswith(".py"):
            return f"{p}/{parts[i + 1]}:{line}({name})"
    return f"{Path(path).name}:{line}({name})"


def summarize(folder: Path, top: int = 8) -> dict:
    """Per role: profiled CPU seconds, the `top` functions by own time and the `top` project
    functions (modules of a ``sar_*`` package) by cumulative time.

    Returns:
        {role: {"files": n, "cpu_s": total, "top": [[function, own_s, cumulative_s], ...],
        "top_cumulative": [...]}}
    """
    by_role: dict[str, list[Path]] = {}
    for f in sorted(Path(folder).glob("*.prof")):
        label = f.name.rsplit(".", 2)[0].replace(".", "/")
        by_role.setdefault(role_of(label), []).append(f)
    out = {}
    for role, files in sorted(by_role.items()):
        stats = pstats.Stats(*(str(f) for f in files))
        rows = []
        for (path, line, name), (_, _, own, cum, _) in stats.stats.items():
            rows.append((_short(path, line, name), own, cum, "/sar_" in path))
        by_own = sorted(rows, key=lambda r: -r[1])[:top]
        by_cum = sorted((r for r in rows if r[3]), key=lambda r: -r[2])[:top]
        out[role] = {"files": len(files), "cpu_s": round(float(stats.total_tt), 3),
                     "top": [[n, round(o, 3), round(c, 3)] for n, o, c, _ in by_own],
                     "top_cumulative": [[n, round(o, 3), round(c, 3)] for n, o, c, _ in by_cum]}
    return out


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) < 2:
        print("usage: python -m sar_common.profiling LABEL MODULE [ARGS...]", file=sys.stderr)
        return 2
    folder = profile_dir()
    if folder is None:
        print(f"sar_common.profiling: {PROFILE_ENV} is not set", file=sys.stderr)
        return 2
    return run_profiled(argv[0], argv[1], argv[2:], folder)


if __name__ == "__main__":
    sys.exit(main())
