"""Zero-order-hold discretisation of plant, noise and quadratic cost (Van Loan's matrix exponentials).

For ``x' = A x + B u + G w`` with ``u`` held constant over each period ``dt`` and ``w`` continuous white
noise of intensity ``W`` (``E[w(t) w(s)'] = W delta(t - s)``)::

    x[k+1] = Phi x[k] + Gamma u[k] + w_d[k],     Phi = e^(A dt),  Gamma = int_0^dt e^(A s) ds B,
    E[w_d w_d'] = Qd = int_0^dt e^(A s) G W G' e^(A' s) ds

and the continuous cost ``int x'Qx + 2 x'Nu + u'Ru dt`` over one period becomes
``[x; u]' [[Qd, Nd], [Nd', Rd]] [x; u]`` (sampled-data LQR, exact for the held input). All three come from
one block matrix exponential each [Van Loan, IEEE TAC 23(3), 1978].
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from wingtunnel.control._checks import as_matrix
from wingtunnel.errors import DesignError

__all__ = ["RATE_RANGE_HZ", "check_rate", "discrete_cost", "discrete_noise", "zoh"]

FloatArray = NDArray[np.float64]

#: Accepted controller rates (Hz).
RATE_RANGE_HZ = (100.0, 2000.0)


def check_rate(rate_hz: float) -> float:
    """Return ``rate_hz`` as float or raise a one-line :class:`DesignError` outside :data:`RATE_RANGE_HZ`."""
    lo, hi = RATE_RANGE_HZ
    r = float(rate_hz)
    if not (np.isfinite(r) and lo <= r <= hi):
        raise DesignError(f"rate_hz: expected a number >= {lo:g} and <= {hi:g}, got {rate_hz!r}")
    return r


def zoh(A: ArrayLike, B: ArrayLike, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """``Phi, Gamma`` of the zero-order-hold equivalent at sample time ``dt_s``."""
    A_, B_ = as_matrix("A", A), as_matrix("B", B)
    n, m = A_.shape[0], B_.shape[1]
    if dt_s <= 0:
        raise DesignError(f"dt_s: expected a number > 0, got {dt_s!r}")
    F = np.zeros((n + m, n + m))
    F[:n, :n] = A_
    F[:n, n:] = B_
    E = scipy.linalg.expm(F * dt_s)
    return E[:n, :n].copy(), E[:n, n:].copy()


def discrete_noise(A: ArrayLike, G: ArrayLike, W: ArrayLike, dt_s: float) -> FloatArray:
    """Covariance ``Qd`` of the sampled process noise (see module docstring)."""
    A_, G_, W_ = as_matrix("A", A), as_matrix("G", G), as_matrix("W", W)
    n = A_.shape[0]
    Qc = G_ @ W_ @ G_.T
    F = np.zeros((2 * n, 2 * n))
    F[:n, :n] = -A_
    F[:n, n:] = Qc
    F[n:, n:] = A_.T
    E = scipy.linalg.expm(F * dt_s)
    Phi_T = E[n:, n:]
    Qd = Phi_T.T @ E[:n, n:]
    return 0.5 * (Qd + Qd.T)


def discrete_cost(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, N: ArrayLike | None,
                  dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Sampled-data weights ``Qd, Rd, Nd`` of the continuous cost under a zero-order hold."""
    A_, B_, Q_, R_ = as_matrix("A", A), as_matrix("B", B), as_matrix("Q", Q), as_matrix("R", R)
    n, m = A_.shape[0], B_.shape[1]
    N_ = np.zeros((n, m)) if N is None else as_matrix("N", N)
    F = np.zeros((n + m, n + m))
    F[:n, :n] = A_
    F[:n, n:] = B_
    Qa = np.zeros((n + m, n + m))
    Qa[:n, :n] = Q_
    Qa[:n, n:] = N_
    Qa[n:, :n] = N_.T
    Qa[n:, n:] = R_
    k = n + m
    H = np.zeros((2 * k, 2 * k))
    H[:k, :k] = -F.T
    H[:k, k:] = Qa
    H[k:, k:] = F
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is the DesignError below, not warnings
        E = scipy.linalg.expm(H * dt_s)
        M = E[k:, k:].T @ E[:k, k:]
    M = 0.5 * (M + M.T)
    if not np.all(np.isfinite(M)):
        raise DesignError("discrete cost: matrix exponential overflowed; is the rate too low for this plant?")
    return M[:n, :n].copy(), M[n:, n:].copy(), M[:n, n:].copy()
