"""Benchmark experiments: one module per experiment of the paper."""
