"""Independent random streams for the virtual lab's generators.

One `numpy.random.SeedSequence` per campaign seed is spawned into one child
per generator, always in the order of `STREAMS`. A child depends only on the
seed and its position, so

- the data of one kind never depends on which effects are switched on in
  another kind (an actuator effect leaves the drill-off, sieve and AE files
  byte-identical);
- a generator may draw more or fewer numbers in a new version without
  changing the other kinds' data;
- a new kind must be *appended* to `STREAMS`, never inserted, so that existing
  campaigns keep their data.
"""
from __future__ import annotations

import numbers

import numpy as np

from ..errors import InputError

__all__ = ["STREAMS", "spawn_streams", "check_seed"]

# Spawn order; append only (see the module docstring).
STREAMS = ("actuator", "drilloff", "sieve", "ae")


def check_seed(seed) -> int:
    """Return ``seed`` as a non-negative int, or raise `InputError` naming it."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"seed: expected a non-negative integer, got {seed!r}")
    return int(seed)


def spawn_streams(seed: int) -> dict[str, np.random.Generator]:
    """One independent generator per entry of `STREAMS`.

    Parameters
    ----------
    seed : int
        Campaign seed (non-negative). [-]

    Returns
    -------
    dict of str to numpy.random.Generator
        ``{"actuator": ..., "drilloff": ..., "sieve": ..., "ae": ...}``.
    """
    children = np.random.SeedSequence(check_seed(seed)).spawn(len(STREAMS))
    return {name: np.random.default_rng(child) for name, child in zip(STREAMS, children)}
