"""Contact features of the paper's eq. (8) from a wrench.

Wrench convention (the hardware interface's): ``[Fx, Fy, Fz, Mx, My, Mz]``, N and N m, the
environment's action on the tool in the TCP frame. Features::

    X = ((Fx / max|Fx|)^2 + (Fy / max|Fy|)^2,  (Mx / max|Mx|)^2 + (My / max|My|)^2)

with the four normalisers ``max|Fx|, max|Fy|, max|Mx|, max|My|`` taken over the training data
and stored with the model (Fz and Mz are not used).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.errors import InvalidInput

ADVANCE = 1  #: label: the plug may advance
JAMMED = 0  #: label: jammed or misaligned, correct before advancing

FloatArray = NDArray[np.float64]

WRENCH_COLUMNS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
#: wrench components the normalisers apply to, in their order
NORMALISED_COMPONENTS = (0, 1, 3, 4)


def fit_normalizers(wrenches: ArrayLike) -> FloatArray:
    """``(max|Fx|, max|Fy|, max|Mx|, max|My|)`` over wrenches of shape (N, 6); a component that
    is zero throughout gets 1 (so it contributes nothing instead of dividing by zero)."""
    array = as_wrenches(wrenches)
    maxima = np.abs(array[:, NORMALISED_COMPONENTS]).max(axis=0)
    return np.where(maxima > 0.0, maxima, 1.0)


def wrench_features(wrenches: ArrayLike, normalizers: ArrayLike) -> FloatArray:
    """Eq. (8) features, shape (N, 2), of wrenches shape (N, 6) (or one wrench, shape (6,))."""
    array = as_wrenches(wrenches)
    scaled = array[:, NORMALISED_COMPONENTS] / np.asarray(normalizers, dtype=np.float64)
    squared = scaled * scaled
    return np.column_stack([squared[:, 0] + squared[:, 1], squared[:, 2] + squared[:, 3]])


def as_wrenches(wrenches: ArrayLike) -> FloatArray:
    """Float64 array of shape (N, 6) from (N, 6) or (6,) input."""
    array = np.asarray(wrenches, dtype=np.float64)
    if array.ndim == 1:
        array = array.reshape(1, -1)
    if array.ndim != 2 or array.shape[1] != 6:
        raise InvalidInput(f"wrench: expected shape (N, 6) [Fx, Fy, Fz, Mx, My, Mz], got {np.asarray(wrenches).shape}")
    return array
