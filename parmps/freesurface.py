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

import numba
import numpy as np

from .kernel import dw as _dw
from .kernel import interp1, lattice_offsets, weight, weight_derivative
from .operators import gradient_kernel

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


@lru_cache(maxsize=16)
def ghost_knots(re_over_l0: float, laplacian: str, l0: float,
                kc: float = 0.0) -> tuple[float, np.ndarray]:
    """(full lattice sum of the pair weight, ``linear_ghost_table`` with d in metres) at
    spacing l0: what ``pperows.ppe_rows`` and ``gradient_ghost`` read, derived once."""
    table = linear_ghost_table(re_over_l0, laplacian, kc) / np.array([[1.0], [l0]])
    return full_sum(re_over_l0, laplacian, l0, kc), table


def gradient_ghost(x: np.ndarray, p: np.ndarray, indptr: np.ndarray, indices: np.ndarray,
                   lc, n_rows: int) -> np.ndarray:
    """The kernel gradient (``operators.gradient_kernel``, p_min reference) with the neighbours
    missing from its support taken as the linear ghosts of [mps] free_surface = "linear":

        <grad p>_i += (D / m0) [-(p_i - p^_i) S_i - (p_i / d_i) (M0 - M_i) n_i],

    S_i = sum_j |W'| / r r_ij and M_i = sum_j |W'| / r r_ij (x) r_ij over the neighbours
    present, M0 = m0 / D I the lattice's, n_i = -S_i / |S_i| and d_i the distance to the
    water's edge from the missing fraction (``linear_ghost_table`` of these weights): the
    ghosts' share of the sum, sum_g (p_g - p^_i) r_ig c_ig with p_g = p_i (1 - n . r_ig / d_i)
    and sum_g r c = -S_i.  Exact for a linear field vanishing at the edge of a flat surface, the
    field the PPE rows of the linear ghost solve exactly, where the plain kernel gradient reads
    half of it (still water's top row falls at g / 2) and the renormalised one doubles its
    noise; the kernel gradient wherever the support is full."""
    g = gradient_kernel(x, p, indptr, indices, lc.re_n, lc.m0, n_rows, lc.kc)
    full, table = ghost_knots(lc.re_n / lc.l0, "kernel", lc.l0, lc.kc)
    _add_ghosts(g, x, p, indptr, indices, lc.re_n, lc.m0, n_rows, lc.kc, full, table)
    return g


@numba.njit(cache=True)
def _add_ghosts(g, x, p, indptr, indices, re, m0, n_rows, kc, full, table):
    """The ghosts' terms of ``gradient_ghost``, added to the kernel gradient g in place (the
    consistent gradient's self-referenced version is inlined in ``consistent._consistent``)."""
    for i in range(n_rows):
        q = p[i]                            # the kernel gradient's reference, p^_i
        pres = 0.0
        sx = 0.0
        sy = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            r = np.sqrt(dx * dx + dy * dy)
            if r >= re or r <= 0.0:
                continue
            q = min(q, p[j])
            c = _dw(r, re, kc) / r
            pres += c
            sx += c * dx
            sy += c * dy
            mxx += c * dx * dx
            mxy += c * dx * dy
            myy += c * dy * dy
        ss = np.hypot(sx, sy)
        if pres >= full or ss <= 0.0:
            continue
        nx = -sx / ss
        ny = -sy / ss
        inv_d = interp1((full - pres) / full, table[0], table[1])
        gxx = 0.5 * m0 - mxx                # the ghosts' second moment M0 - M_i
        gyy = 0.5 * m0 - myy
        ex = -(p[i] - q) * sx - p[i] * inv_d * (gxx * nx - mxy * ny)
        ey = -(p[i] - q) * sy - p[i] * inv_d * (-mxy * nx + gyy * ny)
        g[i, 0] += 2.0 / m0 * ex
        g[i, 1] += 2.0 / m0 * ey
