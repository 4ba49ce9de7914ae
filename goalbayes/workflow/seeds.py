"""Seeds: every random draw of an experiment comes from its config's ``seed``.

Child seeds are derived through ``numpy.random.SeedSequence`` from the seed and a path of
keys (docs/design.md §2), never from global state, so a cell computed on any worker, in
any order, draws the same numbers.
"""

from __future__ import annotations

import numpy as np

__all__ = ["child_seed", "numpy_rng"]


def child_seed(seed: int, *keys: int | str) -> int:
    """A 63-bit seed derived from ``seed`` and a path of keys (ints or strings).

    ``child_seed(s, "demo", 3)`` is stable across runs, Python versions and machines
    (strings are hashed with a fixed byte encoding, not Python's salted ``hash``).

    Args:
        seed: The root seed (>= 0).
        *keys: The path of the child (ints or strings).

    Returns:
        An int in ``[0, 2**63)``.
    """
    words = [int(seed)]
    for k in keys:
        if isinstance(k, str):
            words.extend(k.encode("utf-8"))
            words.append(0x1F)
        else:
            words.append(int(k))
    state = np.random.SeedSequence(words).generate_state(2, np.uint32)
    return (int(state[0]) << 31 | int(state[1]) >> 1) & ((1 << 63) - 1)


def numpy_rng(seed: int, *keys: int | str) -> np.random.Generator:
    """A NumPy ``Generator`` seeded by :func:`child_seed` of the same arguments."""
    return np.random.default_rng(child_seed(seed, *keys))
