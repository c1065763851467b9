"""Test-wide setup: source-tree imports for the pure cores, and ROS isolation fixtures."""

from __future__ import annotations

import itertools
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent
SHARED = ROOT.parent / "shared"
# Apache-2.0 Nav2 maps vendored with their license, so a fresh clone needs no ../shared.
VENDORED_MAPS = ROOT / "tests" / "data" / "maps"
# Pure cores are imported from the source tree, so their unit tests need no colcon build.
for pkg in sorted((ROOT / "sar_ws" / "src").iterdir()):
    if (pkg / "package.xml").is_file() and str(pkg) not in sys.path:
        sys.path.insert(0, str(pkg))

_domain_ids = itertools.count()


def _domain_range() -> tuple[int, int]:
    """Test domains, [lo, hi]: SAR_TEST_DOMAINS="lo-hi" keeps concurrent suites apart."""
    spec = os.environ.get("SAR_TEST_DOMAINS", "1-100")
    try:
        lo, hi = (int(v) for v in spec.split("-"))
    except ValueError as e:
        raise pytest.UsageError(f"SAR_TEST_DOMAINS={spec!r}: expected 'lo-hi'") from e
    if not 0 <= lo <= hi <= 101:
        raise pytest.UsageError(f"SAR_TEST_DOMAINS={spec!r}: domains must lie in 0-101")
    return lo, hi


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID for one test: distinct per test in a run, spread across runs by pid."""
    lo, hi = _domain_range()
    return lo + (os.getpid() * 7 + next(_domain_ids)) % (hi - lo + 1)


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """Isolate this test's ROS traffic (and that of child processes) on its own domain."""
    from sar_common.domain import isolation_env

    domain = next_domain_id()
    for key, value in isolation_env(domain).items():
        monkeypatch.setenv(key, value)
    return domain


@pytest.fixture
def rclpy_context(ros_domain):
    """An initialised rclpy context on the test's own domain, shut down afterwards."""
    rclpy = pytest.importorskip("rclpy") if os.environ.get("SAR_ALLOW_NO_ROS") else None
    if rclpy is None:
        import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def source_tree_env() -> dict:
    """The environment for a child process, importing our packages from the source tree (the
    colcon build copy may lag behind the working tree)."""
    paths = [str(ROOT / "sar_ws" / "src" / p) for p in ("sar_sim", "sar_bringup", "sar_interfaces")]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(paths + [env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


@pytest.fixture
def shared_maps() -> Path:
    """The real map_server maps (Nav2's depot, warehouse, tb3 sandbox), vendored in tests/data."""
    if not VENDORED_MAPS.is_dir():
        pytest.fail(f"{VENDORED_MAPS} is missing: the vendored maps are part of the test data")
    return VENDORED_MAPS
