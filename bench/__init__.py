"""Benchmarks, each runnable as `python -m bench.<module>`."""
