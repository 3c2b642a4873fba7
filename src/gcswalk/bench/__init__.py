"""Benchmark harnesses (the Table 1 reproduction)."""
