"""The pressure gradient exact for linear fields on any arrangement ([mps] gradient = "consistent").

Why: still water under gravity is a field p linear in the positions.  A gradient whose error
for that field depends on where the particles are turns gravity into a position-dependent
force, and unless that force derives from a potential (a symmetric position stiffness) it
grows: the linearised step of still water (``linearise.step_map``) has modes growing
at about sqrt(g / l0) / 2 (10 mm: 28 1/s in a 0.1 m x 0.08 m tank, halved at g / 4, the same
at dt 0.25 and 0.5 ms), whatever the surface or wall treatment.  Two terms of the kernel
gradient do it: the p_min reference (Koshizuka & Oka 1996), a repulsion
(D / m0) (p_i - p_min) S_i, S_i = sum_j |W'| / r r_ij, whose size is the pressure change
across the support, rho g re, and the kernel gradient's own error for a linear field off the
lattice, (T_i - I) grad p with T_i = (D / m0) M_i.

The consistent gradient is

    <grad p>_i = (m0 / D) M_i^-1 (D / m0) sum_j c_ij (p_j - p_i) r_ij            (renormalised)
               + (D / m0) (p_i - q_i) S_i,   q_i = min(p_i, min_j [p_j - <grad p>_i . r_ij]),

c = |W'| / r, M_i = sum_j c_ij r_ij (x) r_ij: the corrective matrix of Randles & Libersky
(1996) and Khayyer & Gotoh (2011) on the self-referenced kernel gradient, exact for linear p
on any arrangement; and the p_min repulsion kept, but of the pressure less its linear part,
so it vanishes for hydrostatics (second order in the displacement) and still pushes apart
particles that crowd under a pressure peak (without it the 45 deg wedge, 10 mm, g = 0,
dt 0.4 ms, reads +176 % against the exact value).
Where the surface cuts the support (missing fraction above a flat surface's second row's,
fully from half its top row's) the linear ghosts of ``freesurface.gradient_ghost``
stand in for the missing neighbours instead (self-referenced; exact for a linear field
vanishing at a flat surface's edge), and the repulsion fades out with the renormalisation.
The missing fraction is a coarse surface test: inside moved water some rows miss as much as
a second row does (13 % of them at 0.05 l0 displacements, 22 % at 0.1 l0), and those get a
share of the ghost terms and are not exact.
"""
from __future__ import annotations

import numba
import numpy as np

from . import operators as op
from .freesurface import _add_ghosts, ghost_knots
from .kernel import dw as _dw


def gradient_consistent(x: np.ndarray, p: np.ndarray, indptr: np.ndarray, indices: np.ndarray,
                        lc, n_rows: int) -> np.ndarray:
    """The consistent gradient of the module docstring for rows 0 .. n_rows - 1, (n_rows, 2)."""
    g = op._gradient(x, p, indptr, indices, lc.re_n, lc.m0, n_rows, True, op._REF_SELF, lc.kc)
    full, table = ghost_knots(lc.re_n / lc.l0, "kernel", lc.l0, lc.kc)
    ghost = g.copy()
    _add_ghosts(ghost, x, p, indptr, indices, lc.re_n, lc.m0, n_rows, lc.kc, full, table, True)
    # renormalised up to the missing fraction of a flat surface's second row (a moved
    # arrangement inside the water misses about as much), linear ghosts from half the top
    # row's: renormalising the top rows does not see p = 0 beyond them (526 1/s in still water)
    w, s = renormalise(g, x, indptr, indices, lc.re_n, lc.m0, n_rows, lc.kc, full,
                       table[0][1], 0.5 * table[0][-1])
    g = w[:, None] * g + (1.0 - w[:, None]) * ghost
    residual_repulsion(g, w, s, x, p, indptr, indices, lc.re_n, lc.m0, n_rows)
    return g


@numba.njit(cache=True)
def renormalise(g, x, indptr, indices, re, m0, n_rows, kc, full, lo, hi):
    """g_i <- (m0 / D) M_i^-1 g_i in place (2D), M_i = sum_j |W'| / r r_ij (x) r_ij over the
    neighbours within re; returns (w, S): the weight w_i of that row's renormalised value, 1
    up to the missing fraction lo, 0 from hi (g_i left as it is), linear between (the
    missing fraction is max(0, full - sum_j |W'| / r) / full), and the first moment
    S_i = sum_j |W'| / r r_ij over the same neighbours (``residual_repulsion``'s)."""
    w = np.zeros(n_rows)
    s = np.zeros((n_rows, 2))
    for i in range(n_rows):
        present = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = op._offset(x, i, j)
            r = np.hypot(dx, dy)
            if r >= re or r <= 0.0:
                continue
            c = _dw(r, re, kc) / r
            present += c
            s[i, 0] += c * dx
            s[i, 1] += c * dy
            mxx += c * dx * dx
            mxy += c * dx * dy
            myy += c * dy * dy
        miss = max(full - present, 0.0) / full
        w[i] = 1.0 - min(max((miss - lo) / (hi - lo), 0.0), 1.0)
        if w[i] > 0.0:
            h = 0.5 * m0 / (mxx * myy - mxy * mxy)
            gx, gy = g[i, 0], g[i, 1]
            g[i, 0] = h * (myy * gx - mxy * gy)
            g[i, 1] = h * (-mxy * gx + mxx * gy)
    return w, s


@numba.njit(cache=True)
def residual_repulsion(g, w, s, x, p, indptr, indices, re, m0, n_rows):
    """g_i += w_i (D / m0) (p_i - q_i) S_i in place, q_i = min(p_i, min_j p_j - g_i . r_ij)
    over the neighbours within re, S_i the first moment from ``renormalise`` (2D)."""
    for i in range(n_rows):
        if w[i] <= 0.0:
            continue
        q = p[i]
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = op._offset(x, i, j)
            r = np.hypot(dx, dy)
            if r >= re or r <= 0.0:
                continue
            q = min(q, p[j] - g[i, 0] * dx - g[i, 1] * dy)
        f = w[i] * 2.0 / m0 * (p[i] - q)
        g[i, 0] += f * s[i, 0]
        g[i, 1] += f * s[i, 1]
