"""Reduction of large sparse FE matrices to a small modal model.

For (M, K) sparse, symmetric, K positive definite (the structure is held),
and the degrees of freedom where forces act and responses are read (the
holes, the measurement points, the excitation: B, one unit column each),
the reduced basis T (n x r) is

- the modes below ``cutoff`` (shift-invert Lanczos about 0, ``eigsh``), plus
- a static correction: the loads' static shapes K^-1 B, and further Krylov
  blocks (K^-1 M)^k K^-1 B, each deflated against what is already in,

made M-orthonormal with T^T K T diagonal by a Rayleigh-Ritz step. The exact
modes below the cutoff stay exact; the truncated ones enter by their static
flexibility and its first corrections. Blocks are added until the reduced
receptance at the location DOFs, at four frequencies up to ``fmax``, changes
by less than ``tol`` (relative) from one block to the next, or the basis
spans the whole space. Only sparse products and one sparse LU of K are used:
no n x n matrix is ever formed densely (except for a model of at most 64
DOFs, whose modes are all computed by a dense eigensolver).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

__all__ = ["Reduced", "reduce", "CUTOFF_FACTOR", "REDUCTION_TOL"]

#: Modes kept: below CUTOFF_FACTOR x fmax.
CUTOFF_FACTOR = 2.0
#: Relative change of the reduced receptance at which the Krylov blocks stop.
REDUCTION_TOL = 1e-9
MAX_BLOCKS = 12


@dataclass
class Reduced:
    """The reduced model: M_r = I, K_r = diag(omega_r^2), ``basis`` T (n, r).

    ``omega2`` (r,) [rad2/s2]; ``modes`` the number of exact modes kept (the
    first columns); ``blocks`` the Krylov blocks of the static correction.
    """

    basis: np.ndarray
    omega2: np.ndarray
    modes: int
    blocks: int
    change: float


def _modes_below(K, M, lu, cutoff_w2: float, n: int) -> tuple:
    """Eigenpairs of (K, M) with omega^2 < cutoff_w2 (all of them)."""
    op = scipy.sparse.linalg.LinearOperator((n, n), matvec=lu.solve, dtype=float)
    start = np.random.default_rng(0).standard_normal(n)
    k = min(24, n - 2)
    while True:
        w2, vecs = scipy.sparse.linalg.eigsh(K, k=k, M=M, sigma=0.0, which="LM", OPinv=op,
                                             v0=start)           # reproducible digits
        order = np.argsort(w2)
        w2, vecs = w2[order], vecs[:, order]
        if w2[-1] >= cutoff_w2 or k >= n - 2:
            keep = w2 < cutoff_w2
            return w2[keep], vecs[:, keep]
        k = min(2 * k, n - 2)


def _ritz(V: np.ndarray, K, M) -> tuple:
    """M-orthonormal Ritz basis of span(V): (T, omega^2), dropping dependent columns."""
    G = V.T @ (M @ V)
    d = np.sqrt(np.maximum(np.diag(G), 1e-300))    # columns scaled to unit M-norm first
    g, U = scipy.linalg.eigh(0.5 * (G + G.T) / np.outer(d, d))
    keep = g > 1e-12 * g.max()
    W = (V / d) @ (U[:, keep] / np.sqrt(g[keep]))
    # W^T M W is I only to round-off x cond(G): solve the projected pencil with it
    Mr, Kr = W.T @ (M @ W), W.T @ (K @ W)
    w2, X = scipy.linalg.eigh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T))
    return W @ X, w2


def _receptance(T, w2, at, freqs) -> np.ndarray:
    """T_d diag(1 / (w2 - w^2 (1 - 0.02 i))) T_d^T at the location DOFs (``at`` an
    index array) or along the load vectors (``at`` an (n, m) array)."""
    Td = at.T @ T if at.ndim == 2 else T[at]
    out = []
    for f in freqs:
        w = 2 * math.pi * f
        out.append((Td / (w2 - w * w * (1 - 0.02j))) @ Td.T)
    return np.array(out)


def reduce(K, M, dofs, fmax: float, tol: float = REDUCTION_TOL, loads=None) -> Reduced:
    """Reduce sparse (K, M) for forces and responses at ``dofs`` below ``fmax`` [Hz].

    With ``loads`` (n, m), the forces and responses are along those vectors only
    (e.g. the attachment vectors of the holes, points and excitation): the
    static correction starts from K^-1 loads instead of a unit load at every
    DOF they touch, and the receptance is checked along them. ``dofs`` is then
    ignored.

    Parameters
    ----------
    tol : float
        The reduction's tolerance [-].
    """
    K = scipy.sparse.csc_matrix(K)
    M = scipy.sparse.csc_matrix(M)
    n = K.shape[0]
    dofs = np.unique(np.asarray(dofs, dtype=int))
    lu = scipy.sparse.linalg.splu(K)
    cutoff = CUTOFF_FACTOR * fmax
    if n <= 64:                      # tiny: every mode (no Lanczos below n - 1)
        w2, vecs = scipy.linalg.eigh(K.toarray(), M.toarray())
        keep = w2 < (2 * math.pi * cutoff) ** 2
        w2, phi = w2[keep], vecs[:, keep]
    else:
        w2, phi = _modes_below(K, M, lu, (2 * math.pi * cutoff) ** 2, n)
    if loads is None:
        B = np.zeros((n, len(dofs)))
        B[dofs, np.arange(len(dofs))] = 1.0
        at = dofs
    else:
        B = at = np.asarray(loads, dtype=float)
    block = lu.solve(B)
    V = phi
    test = fmax * np.array([0.25, 0.5, 0.75, 1.0])
    last, change, blocks = None, math.inf, 0
    T, r_w2 = phi, w2
    while blocks < MAX_BLOCKS and V.shape[1] < n:
        for _ in range(2):                              # deflate, twice (Gram-Schmidt)
            block = block - V @ (V.T @ (M @ block))
        V = np.column_stack([V, block])
        T, r_w2 = _ritz(V, K, M)
        V = T
        blocks += 1
        now = _receptance(T, r_w2, at, test)
        if last is not None:
            change = float(np.max(np.abs(now - last)) / np.max(np.abs(now)))
            if change < tol:
                break
        last = now
        block = lu.solve(M @ block)
    return Reduced(T, r_w2, phi.shape[1], blocks, change)
