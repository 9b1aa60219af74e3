"""Benchmark studies, each run from the repository root as ``python -m benchmarks.<study>``."""
