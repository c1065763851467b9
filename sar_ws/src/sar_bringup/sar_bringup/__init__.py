"""Orchestration: the sar command, launcher, parameter files, recorder/replayer, mission
monitor and report."""
