"""Dissertation figures (`./sar experiment`) and benchmarks (`./sar bench`)."""
