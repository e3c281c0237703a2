"""LAPACK kernels for the per-tick code, without numpy.linalg's per-call argument checking."""

from __future__ import annotations

import numpy as np

try:  # numpy.linalg.eigh's own LAPACK kernel, without its argument checking on every call
    from numpy.linalg import _umath_linalg

    def eigh(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``numpy.linalg.eigh(M)`` (lower triangle) for one symmetric matrix."""
        return _umath_linalg.eigh_lo(M, signature="d->dd")

except (ImportError, AttributeError):  # pragma: no cover - other numpy builds

    def eigh(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``numpy.linalg.eigh(M)`` (lower triangle) for one symmetric matrix."""
        return np.linalg.eigh(M)
