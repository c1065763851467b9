"""Frontier explorer with the percolator, planner and path follower (dissertation 4.1)."""
