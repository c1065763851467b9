"""The orchestration nodes: the mission monitor and the Foxglove bridge."""
