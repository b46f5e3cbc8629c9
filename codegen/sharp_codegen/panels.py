"""The GEMM panel layout (core/sharp/ops/gemm.h PackWeights), in numpy.

A weight W [n x k] is stored as panels of P = layout.PANEL_WIDTH columns of
W^T: panel q holds columns [q*P, q*P + P) of W^T as k rows of P floats, zero
past n. Used by the companion file (pack.py) and by the single-file panel
form of the blob (blob.py); unpack_matrix is its exact inverse.
"""
from __future__ import annotations

import numpy as np

from . import layout as L

PANEL = L.PANEL_WIDTH


def packed_floats(n: int, k: int, panel: int = PANEL) -> int:
    return (n + panel - 1) // panel * panel * k


def pack_matrix(w: np.ndarray, panel: int = PANEL) -> np.ndarray:
    """W [n x k] -> its panels, flat float32."""
    n, k = w.shape
    q = (n + panel - 1) // panel
    padded = np.zeros((q * panel, k), dtype="<f4")
    padded[:n] = w
    return np.ascontiguousarray(padded.reshape(q, panel, k).transpose(0, 2, 1)).reshape(-1)


def unpack_matrix(flat: np.ndarray, n: int, k: int, panel: int = PANEL) -> np.ndarray:
    """The panels of a [n x k] weight -> W [n x k] (the padding rows dropped)."""
    q = (n + panel - 1) // panel
    return np.ascontiguousarray(np.asarray(flat, dtype="<f4").reshape(q, k, panel).transpose(0, 2, 1)
                                .reshape(q * panel, k)[:n])
