"""fig5_9_same_world's world (the spec's density, world seed and size, 3 robots) written to a
folder, for `trace.py` and `draw.py`."""

import contextlib
import io
from pathlib import Path

from sar_bringup.experiments.specs import EXPERIMENTS
from sar_bringup.mission.run_mission import generate_world_files

FIXED = EXPERIMENTS["fig5_9_same_world"].fixed


def same_world(folder: Path) -> Path:
    """The scenario file of the same world, generated into ``folder``."""
    with contextlib.redirect_stdout(io.StringIO()):
        return generate_world_files(folder / "world", density=FIXED["density"],
                                    seed=FIXED["world_seed"], n_robots=3, size=FIXED["size"],
                                    radio_range=10.0, extra=["--noise-pct", "0"])
