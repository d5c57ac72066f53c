"""Benchmark measurements (the scripts/bench_*.py command lines print their tables)."""
