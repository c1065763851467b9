"""sar_common.profiling: a module's main() runs under cProfile in its own process and the
profile is summarized per node role."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from sar_common.profiling import PROFILE_ENV, profile_path, role_of, summarize


def test_role_groups_robots_nodes():
    assert role_of("r3/slam") == "slam"
    assert role_of("merge") == "merge"
    assert profile_path(Path("/x"), "/r1/explore").name == f"r1.explore.{os.getpid()}.prof"


def test_wrapped_module_main_is_profiled_and_summarized(tmp_path):
    pkg = tmp_path / "busy_mod.py"
    pkg.write_text("import sys\n"
                   "def burn(n):\n"
                   "    return sum(i * i for i in range(n))\n"
                   "def main():\n"
                   "    burn(300000)\n"
                   "    return 3\n"
                   "if __name__ == '__main__':\n"
                   "    sys.exit(main())\n")
    env = {**os.environ, PROFILE_ENV: str(tmp_path / "prof"),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-m", "sar_common.profiling", "r2/busy", "busy_mod"],
                          env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 3, done.stderr          # main()'s exit code is kept
    files = list((tmp_path / "prof").glob("r2.busy.*.prof"))
    assert len(files) == 1
    summary = summarize(tmp_path / "prof", top=5)
    assert set(summary) == {"busy"}
    info = summary["busy"]
    assert info["files"] == 1 and info["cpu_s"] > 0
    names = [row[0] for row in info["top"]]
    assert any("<genexpr>" in n or "burn" in n for n in names)


def test_wrapper_without_the_environment_is_a_usage_error():
    env = {k: v for k, v in os.environ.items() if k != PROFILE_ENV}
    done = subprocess.run([sys.executable, "-m", "sar_common.profiling", "x", "json"],
                          env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1
