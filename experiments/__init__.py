"""Experiments: one module per paper figure or table, each with ``main(config)``."""
