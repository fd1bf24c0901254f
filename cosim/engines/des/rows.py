"""Row gathers and scatters of 2-D arrays, as numpy's fancy indexing does them but faster.

``a[idx]`` and ``a[idx] = v`` on a 2-D array go through numpy's general indexing machinery, which
copies element by element: 4-10 times slower than ``np.take(a, idx, axis=0)`` for the few-column
arrays the radio moves (link blocks of 2-8 floats). The results are the same arrays, bit for bit:
these only copy. ``a[idx, k]`` and ``a[idx, k] = v`` (one column of a row block) mix an index array
with a number, which numpy also takes through its general machinery; as a flat index into the
C-contiguous array they cost half as much (``take_col``, ``put_col``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["take_rows", "mask_rows", "put_rows", "take_col", "put_col"]


def take_rows(a: np.ndarray, idx) -> np.ndarray:
    """``a[idx]`` for an integer index array along the first axis."""
    return np.take(a, idx, axis=0)


def mask_rows(a: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``a[mask]`` for a boolean mask along the first axis."""
    return np.compress(mask, a, axis=0)


def put_rows(a: np.ndarray, idx, values) -> None:
    """``a[idx] = values`` (rows; the last of repeated indices wins, as in numpy): each row is
    copied as one block of bytes when ``a`` is a C-contiguous 2-D array."""
    if a.ndim != 2 or not a.flags.c_contiguous or a.shape[1] == 0:
        a[idx] = values
        return
    shape = (len(idx), a.shape[1])
    v = values
    if not (isinstance(v, np.ndarray) and v.dtype == a.dtype and v.shape == shape):
        v = np.broadcast_to(np.asarray(v, dtype=a.dtype), shape)
    if not v.flags.c_contiguous:
        v = np.ascontiguousarray(v)
    row = np.dtype((np.void, shape[1] * a.itemsize))
    a.view(row).reshape(-1)[idx] = v.view(row).reshape(-1)


def take_col(a: np.ndarray, idx, k: int) -> np.ndarray:
    """``a[idx, k]`` for a C-contiguous 2-D ``a`` and an integer index array."""
    if not a.flags.c_contiguous:
        return a[idx, k]
    w = a.shape[1]
    return a.reshape(-1).take(np.asarray(idx) * w + k)


def put_col(a: np.ndarray, idx, k: int, values) -> None:
    """``a[idx, k] = values`` for a C-contiguous 2-D ``a`` (the last of repeated indices wins)."""
    if not a.flags.c_contiguous:
        a[idx, k] = values
        return
    a.reshape(-1)[np.asarray(idx) * a.shape[1] + k] = values
