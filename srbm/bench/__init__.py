"""Benchmarks (not tests): python -m srbm.bench.<name>."""
