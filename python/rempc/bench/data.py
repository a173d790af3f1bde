"""Seeded random inputs of the benchmarks.

Public (not ``_data``) because the tests draw the very inputs the benchmarks time.
"""

from __future__ import annotations

import numpy as np

__all__ = ["random_box", "random_polytope_data"]


def random_polytope_data(rng: np.random.Generator, n: int, m: int,
                         redundant_fraction: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """A bounded polytope in R^n with m rows: the box [-1, 1]^n and m - 2n random unit normals.

    Each random row ``a`` gets the offset ``u * ||a||_1``: ``u`` in [0.55, 0.9] cuts a corner
    of the box (usually irredundant), ``u`` in [1.1, 1.6] misses the box (redundant), chosen
    with probability ``redundant_fraction``. Rows are shuffled, so the box rows are not first.

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
        Dimension.
    m : int
        Number of rows, ``m >= 2 n``.
    redundant_fraction : float
        Share of random rows placed outside the box.

    Returns
    -------
    H : ndarray, shape (m, n)
    h : ndarray, shape (m,)

    Examples
    --------
    >>> H, h = random_polytope_data(np.random.default_rng(0), 3, 20)
    >>> H.shape, h.shape
    ((20, 3), (20,))
    """
    if m < 2 * n:
        raise ValueError("m must be at least 2 n")
    k = m - 2 * n
    A = rng.standard_normal((k, n))
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    red = rng.random(k) < redundant_fraction
    u = np.where(red, rng.uniform(1.1, 1.6, k), rng.uniform(0.55, 0.9, k))
    b = u * np.abs(A).sum(axis=1)
    H = np.vstack([np.eye(n), -np.eye(n), A])
    h = np.concatenate([np.ones(2 * n), b])
    perm = rng.permutation(m)
    return H[perm], h[perm]


def random_box(n: int, half_width: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """The box ``[-half_width, half_width]^n`` as (lo, hi).

    Examples
    --------
    >>> random_box(2, 0.5)
    (array([-0.5, -0.5]), array([0.5, 0.5]))
    """
    return -half_width * np.ones(n), half_width * np.ones(n)
