"""Seeded additive disturbances for :func:`etmpc.simulate.simulate`.

Each factory returns ``w(rng, k, x) -> (n,) array``; the simulator draws from
``np.random.default_rng(seed)``, so a run is reproducible from its seed.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

__all__ = ["uniform_box", "uniform_disk"]

Disturbance = Callable[[np.random.Generator, int, np.ndarray], np.ndarray]


def uniform_box(half_width: float, n: int) -> Disturbance:
    """``w`` uniform in ``[-half_width, half_width]^n`` (so ``||w|| <= sqrt(n) half_width``)."""
    if half_width < 0:
        raise ValueError(f"half_width must be >= 0, got {half_width}")
    return lambda rng, k, x: rng.uniform(-half_width, half_width, size=n)


def uniform_disk(radius: float, dims: Sequence[int], n: int) -> Disturbance:
    """``w`` uniform (by area) in the disk ``||w_dims|| <= radius`` of two coordinates, zero elsewhere."""
    if radius < 0:
        raise ValueError(f"radius must be >= 0, got {radius}")
    dims = tuple(dims)
    if len(dims) != 2:
        raise ValueError(f"dims must name two coordinates, got {dims}")

    def w(rng, k, x):
        a, r = rng.uniform(0, 2 * np.pi), radius * np.sqrt(rng.uniform())
        out = np.zeros(n)
        out[list(dims)] = r * np.cos(a), r * np.sin(a)
        return out

    return w
