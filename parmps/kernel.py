"""MPS weight function and the reference lattice constants n0, lambda and |F|0.

The kernel of the seed paper (Zhang & Wan; Chen, Rao & Wan eq. 3):

    W(r) = re / (0.85 r + 0.15 re) - 1   for 0 <= r < re,   0 otherwise.

It is finite at r = 0 and vanishes continuously at r = re.  The reference constants are sums
over a perfect square lattice of spacing l0 around one interior particle (Koshizuka & Oka 1996):
the particle number density n0 (eq. 3 summed), the Laplacian normaliser lambda (eq. 6), and the
asymmetry magnitude |F|0 of a particle on a flat free surface (eq. 8, Zhang & Wan 2012).

The formula is written once, as the compiled scalars ``w`` and ``dw`` that the pair loops of
``parmps.operators`` inline; ``weight`` and ``weight_derivative`` apply them to arrays.  (numba
caches an inlining function by its own file: after editing the formula here, clear
``parmps/__pycache__``.)
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

#: kc of each [mps] kernel: the paper's W, or W less its tangent at re ("c1").
KERNEL_TANGENT = {"paper": 0.0, "c1": 0.85}


@numba.njit(cache=True, inline="always")
def w(r, re, kc=0.0):
    """W(r) = re/(0.85 r + 0.15 re) - 1 - kc (1 - r / re) for r < re, else 0.

    kc = 0: the seed paper's eq. 3, whose derivative jumps from -0.85 / re to 0 at re;
    kc = 0.85 ([mps] kernel = "c1"): that less its tangent at re, so W and W' both vanish
    there and a neighbour crossing re changes no kernel-derivative sum abruptly."""
    return re / (0.85 * r + 0.15 * re) - 1.0 - kc * (1.0 - r / re) if r < re else 0.0


@numba.njit(cache=True, inline="always")
def dw(r, re, kc=0.0):
    """-dW/dr = 0.85 re / (0.85 r + 0.15 re)^2 - kc / re for r < re, else 0 (positive
    inside re)."""
    q = 0.85 * r + 0.15 * re
    return 0.85 * re / (q * q) - kc / re if r < re else 0.0


@numba.njit(cache=True)
def _map(r, re, derivative, kc):
    out = np.empty_like(r)
    for i in range(r.shape[0]):
        out[i] = -dw(r[i], re, kc) if derivative else w(r[i], re, kc)
    return out


def weight(r: np.ndarray | float, re: float, kc: float = 0.0) -> np.ndarray:
    """W(r) of ``w`` on an array (any shape)."""
    r = np.asarray(r, dtype=float)
    return _map(r.ravel(), float(re), False, float(kc)).reshape(r.shape)


def weight_derivative(r: np.ndarray | float, re: float, kc: float = 0.0) -> np.ndarray:
    """dW/dr of ``dw`` (negative inside re, 0 outside) on an array."""
    r = np.asarray(r, dtype=float)
    return _map(r.ravel(), float(re), True, float(kc)).reshape(r.shape)


def lattice_offsets(l0: float, re: float, dim: int = 2) -> np.ndarray:
    """Offsets of the square-lattice neighbours j != i with |r_ij| < re."""
    m = int(np.ceil(re / l0)) + 1
    ax = np.arange(-m, m + 1) * l0
    grid = np.stack(np.meshgrid(*([ax] * dim), indexing="ij"), axis=-1).reshape(-1, dim)
    r = np.linalg.norm(grid, axis=1)
    return grid[(r > 0) & (r < re)]


@dataclass(frozen=True)
class LatticeConstants:
    """Reference values on the initial lattice; radii are absolute (m)."""

    l0: float
    re_n: float        # radius for number density, gradient, divergence, surface test
    re_lap: float      # radius for the Laplacian
    n0: float          # number density with re_n
    n0_lap: float      # number density with re_lap (normalises the Laplacian, eq. 5)
    lam: float         # lambda of eq. 6 with re_lap (m^2)
    f0: float          # |F| of eq. 8 (dimensionless) for a surface particle
    m0: float          # -sum W'(r) r with re_n: normalises the kernel-derivative operators
    m0_lap: float      # the same with re_lap (the kernel Laplacian, [mps] laplacian)
    dim: int = 2
    kc: float = 0.0    # the kernel's tangent term (KERNEL_TANGENT): every operator's kc


def lattice_constants(l0: float, re_n_over_l0: float = 2.1, re_lap_over_l0: float = 4.0,
                      dim: int = 2, kc: float = 0.0) -> LatticeConstants:
    """Direct lattice sums for n0, n0_lap, lambda and the surface-particle |F|0 with the
    kernel of tangent term kc."""
    re_n, re_lap = re_n_over_l0 * l0, re_lap_over_l0 * l0
    off_n = lattice_offsets(l0, re_n, dim)
    off_l = lattice_offsets(l0, re_lap, dim)
    r_n = np.linalg.norm(off_n, axis=1)
    r_l = np.linalg.norm(off_l, axis=1)
    w_n = weight(r_n, re_n, kc)
    w_l = weight(r_l, re_lap, kc)
    n0 = float(w_n.sum())
    n0_lap = float(w_l.sum())
    lam = float((w_l * r_l**2).sum() / w_l.sum())
    # Surface particle: neighbours only at or below its own row (half plane, row included).
    below = off_n[:, -1] <= 0.0
    rij = off_n[below]                       # r_j - r_i
    f_vec = (dim / n0) * ((-rij) / r_n[below, None] * w_n[below, None]).sum(axis=0)
    f0 = float(np.linalg.norm(f_vec))
    m0 = float((-weight_derivative(r_n, re_n, kc) * r_n).sum())
    m0_lap = float((-weight_derivative(r_l, re_lap, kc) * r_l).sum())
    return LatticeConstants(l0, re_n, re_lap, n0, n0_lap, lam, f0, m0, m0_lap, dim, kc)


@numba.njit(cache=True, inline="always")
def interp1(x, xp, fp):
    """np.interp(x, xp, fp) for one float x and increasing knots xp, bit for bit, without the
    three small arrays numba's np.interp allocates per call (a scalar is made an array, and
    so are the result and an empty slope table): the compiled loops call it once per row."""
    n = xp.shape[0]
    if np.isnan(x):
        return x
    if x < xp[0]:
        return fp[0]
    if x > xp[n - 1]:
        return fp[n - 1]
    lo = 0
    hi = n - 1                  # xp[lo] <= x <= xp[hi]: the last knot at or below x
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    j = hi if xp[hi] <= x else lo
    if j == n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    res = slope * (x - xp[j]) + fp[j]
    if np.isnan(res):           # numpy's second try from the right-hand knot
        res = slope * (x - xp[j + 1]) + fp[j + 1]
        if np.isnan(res) and fp[j] == fp[j + 1]:
            res = fp[j]
    return res
