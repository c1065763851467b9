"""Disaster-world generator, multi-robot 2D simulator and radio channel."""
