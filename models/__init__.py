"""Pyro generative programs of goalbayes (pure: no I/O)."""
