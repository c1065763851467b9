"""Per-robot Rao-Blackwellized particle-filter SLAM (dissertation ch. 3)."""
