"""Orchestration (the sar command), parameter files, MCAP recorder and replayer, mission monitor and report."""
