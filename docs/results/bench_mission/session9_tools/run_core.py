"""`./sar bench core` with another tree's sar_sim, sar_common and sar_slam first on the path.

usage: ./sar exec -- python run_core.py DIR|after BENCH-CORE-OPTIONS...
DIR holds sar_sim/, sar_common/ and sar_slam/ packages; `after` runs the installed build.
"""
import sys

which = sys.argv.pop(1)
if which != "after":
    sys.path.insert(0, which)

import argparse  # noqa: E402

import sar_common  # noqa: E402
import sar_sim  # noqa: E402
from sar_bringup.experiments import bench_core  # noqa: E402

print("sar_sim from", sar_sim.__file__, "sar_common from", sar_common.__file__, flush=True)
parser = argparse.ArgumentParser()
bench_core.add_arguments(parser)
sys.exit(bench_core.main(parser.parse_args(sys.argv[1:])))
