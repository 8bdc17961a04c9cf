"""The "ghost" free-surface condition of the PPE ([mps] free_surface = "ghost").

Every fluid particle is a PPE row; the neighbours missing from its Laplacian's support count
as ghosts at p = 0 with weight kappa times the pair weight they would have on the lattice:
row i's diagonal grows by kappa max(0, full - sum_j c_ij), ``full`` the lattice sum of the
pair weight c (W or |W'| / r) and the sum over every neighbour present (walls and dummies fill
the support, so a wall is not a free surface).  Unlike a p = 0 flag this varies continuously
with the positions, so a particle crossing the surface test does not switch the pressure of the
whole wetted region from one step to the next.

kappa is not a free parameter: it places the p = 0 line of a flat surface half a spacing
beyond the last particle row, where the water that row stands for ends (the flag condition
puts it on the row itself).  ``ghost_weight`` finds it from the row-reduced Laplacian of a
lattice strip with two free edges (exact for a flat surface: the solution depends on the row
only), solving lap p = 1 and reading the p = 0 lines from the parabola through the rows past
the edge layer (``EDGE_ROWS``).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .kernel import lattice_offsets, weight, weight_derivative

#: Where the p = 0 line of a flat free surface lies beyond its last row, in spacings.
SURFACE_OFFSET = 0.5
#: Rows next to each edge left out of the parabola (the discrete edge layer).
EDGE_ROWS = 4


def pair_weights(re: float, laplacian: str, kc: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Lattice offsets (l0 = 1) within re and the PPE's pair weight c on each: W ("mps") or
    |W'| / r ("kernel"), for the kernel of tangent term kc."""
    o = lattice_offsets(1.0, re)
    r = np.linalg.norm(o, axis=1)
    c = -weight_derivative(r, re, kc) / r if laplacian == "kernel" else weight(r, re, kc)
    return o, c


def full_sum(re_over_l0: float, laplacian: str, l0: float, kc: float = 0.0) -> float:
    """Lattice sum of the pair weight over a full support at spacing l0 (W is dimensionless,
    |W'| / r scales as 1 / l0^2)."""
    c = pair_weights(re_over_l0, laplacian, kc)[1].sum()
    return float(c / l0 ** 2) if laplacian == "kernel" else float(c)


@lru_cache(maxsize=16)
def _strip(re: float, laplacian: str, rows: int, kc: float) -> tuple[np.ndarray, np.ndarray]:
    """Row-reduced PPE matrix of a strip of rows + 1 lattice rows over the neighbours present,
    and each row's missing weight (the ghosts' share of the diagonal before kappa)."""
    o, c = pair_weights(re, laplacian, kc)
    k = np.arange(rows + 1)[:, None]
    j = k + np.rint(o[:, 1]).astype(int)[None, :]            # row of each neighbour
    inside = (j >= 0) & (j <= rows)
    w = np.broadcast_to(c, j.shape)
    a = np.zeros((rows + 1, rows + 1))
    np.add.at(a, (np.broadcast_to(k, j.shape)[inside], j[inside]), -w[inside])
    a[np.diag_indices(rows + 1)] += np.where(inside, w, 0.0).sum(axis=1)
    return a, np.where(inside, 0.0, w).sum(axis=1)


def surface_offset(kappa: float, re: float, laplacian: str, rows: int = 200,
                   kc: float = 0.0) -> float:
    """Distance (l0) beyond the last row of a flat free surface at which the ghost condition
    with weight kappa puts p = 0, from a strip of ``rows`` + 1 lattice rows (thin strips read
    a few hundredths of l0 more: 0.53 at 20 rows where 200 give 0.50)."""
    a, missing = _strip(re, laplacian, rows, kc)
    # rows hold sum c (p_i - p_j) = -(norm / 2D) lap p; only the parabola's roots matter
    p = np.linalg.solve(a + np.diag(kappa * missing), -np.ones(rows + 1))
    y = np.arange(rows + 1, dtype=float)
    inner = slice(EDGE_ROWS, rows + 1 - EDGE_ROWS)     # the outer solution, past the edge layer
    y0 = np.sort(np.roots(np.polyfit(y[inner], p[inner], 2)).real)[0]
    return float(-y0)


@lru_cache(maxsize=16)
def ghost_weight(re_over_l0: float, laplacian: str, kc: float = 0.0) -> float:
    """kappa with surface_offset(kappa) = SURFACE_OFFSET, by bisection in log kappa."""
    lo, hi = 0.01, 1.0e4
    f = lambda k: surface_offset(k, re_over_l0, laplacian, kc=kc) - SURFACE_OFFSET  # noqa: E731
    if f(lo) < 0 or f(hi) > 0:
        raise ValueError(f"no ghost weight puts the surface {SURFACE_OFFSET} l0 out for "
                         f"re = {re_over_l0} l0, laplacian {laplacian!r}")
    for _ in range(60):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if f(mid) > 0 else (lo, mid)
    return float(np.sqrt(lo * hi))


@lru_cache(maxsize=16)
def linear_ghost_table(re_over_l0: float, laplacian: str, kc: float = 0.0) -> np.ndarray:
    """Knots (missing fraction m, l0 / d) of the ghost condition that is exact for a linear
    field vanishing at the water's edge ([mps] free_surface = "linear").

    Row i's ghosts at p = 0 are replaced by the linear extrapolation of p_i through the edge,
    p_g = p_i (1 - n . r_ig / d_i), n the outward normal and d_i the distance from i to the
    edge.  Their share of row i is p_i sum_g c (n . r_ig) / d_i, and the ghosts' first moment
    is the present neighbours' with its sign turned (a full lattice support has none), so the
    diagonal grows by |sum_j c_ij r_ij| / d_i over the present neighbours, no weight to fit.
    d_i comes from the missing fraction m_i = max(0, full - sum_j c_ij) / full through these
    knots: row k of a flat lattice surface has d = (k + SURFACE_OFFSET) l0; m = 0 is far inside
    (l0 / d = 0).  With the kappa ghost a hydrostatic field is not a solution (the rows below
    the surface need their zero lines 0.76, 0.24, -0.26 l0 above the top row, MPS Laplacian at
    4 l0), and the edge layer that makes starts still water moving from its surface."""
    o, c = pair_weights(re_over_l0, laplacian, kc)
    full = c.sum()
    knots = [(0.0, 0.0)]
    for k in range(int(np.ceil(re_over_l0)), -1, -1):
        m = c[o[:, 1] > k + 0.5].sum() / full
        if m > 0.0:
            knots.append((m, 1.0 / (k + SURFACE_OFFSET)))
    return np.array(knots).T.copy()
