"""Side-by-side benchmarks: each ``bench_*.py`` has ``main(argv=None) -> dict``."""
