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
from .freesurface import ghost_knots
from .kernel import dw as _dw
from .kernel import interp1

#: Rows with det M / tr(M)^2 at or below the corrected gradient's bound (1/4 on the lattice)
#: are not renormalised.  A pair of particles much closer than l0 weighs c = |W'| / r without
#: bound, so the missing fraction reads a full support while M is the pair's rank-one
#: r (x) r: the paper's 30 deg set-up divided by det M = 0 there at t = 0.204 s.
DET_MIN = op.CORRECTION_DET


#: [mps] surface_normal: the outward normal the linear ghosts lie along (``surface_normal``,
#: ``layer_normal``).
NORMALS = ("renormalised", "kernel", "hybrid", "layer")

#: "hybrid": the renormalised normal up to this missing fraction of the kernel sum at re_n, -S
#: from HYBRID_HI on, blended between.  A flat surface's top row misses 0.305 (its second row
#: 0.004): still water's rows keep the renormalised normal; a sheet one or two particles thick
#: (the jet, spray) misses 0.5 and more and takes -S.
HYBRID_LO, HYBRID_HI = 0.35, 0.45


def gradient_consistent(x: np.ndarray, p: np.ndarray, indptr: np.ndarray, indices: np.ndarray,
                        lc, n_rows: int, normal: str = "kernel",
                        presence: np.ndarray | None = None) -> np.ndarray:
    """The consistent gradient of the module docstring for rows 0 .. n_rows - 1, (n_rows, 2)."""
    return consistent_rows(x, p, indptr, indices, lc, n_rows, normal=normal,
                           presence=presence)[0]


def consistent_rows(x: np.ndarray, p: np.ndarray, indptr: np.ndarray, indices: np.ndarray,
                    lc, n_rows: int, repulsion: bool = True, normal: str = "kernel",
                    presence: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(gradient, w): the consistent gradient and each row's renormalised weight w_i (1: exact
    for linear fields; 0: the linear ghosts); ``repulsion`` False leaves the residual p_min
    repulsion out (for its test); ``normal`` one of NORMALS (``surface_normal``); ``presence``
    (rows and halo) scales each neighbour's pair weight (``neumann.presence``; None: 1)."""
    full, table = ghost_knots(lc.re_n / lc.l0, "kernel", lc.l0, lc.kc)
    # renormalised up to the missing fraction of a flat surface's second row (a moved
    # arrangement inside the water misses about as much), linear ghosts from half the top
    # row's: renormalising the top rows does not see p = 0 beyond them (526 1/s in still water)
    return _consistent(x, p, indptr, indices, lc.re_n, lc.m0, n_rows, lc.kc, full, table,
                       table[0][1], 0.5 * table[0][-1], repulsion, normal_code(normal),
                       presence, LAYER_BAND * lc.l0)


def normal_code(normal: str) -> int:
    """The compiled loops' code for [mps] surface_normal: 0 "kernel", 1 "renormalised",
    2 "hybrid", 3 "layer"."""
    if normal not in NORMALS:
        raise ValueError(f"surface normal {normal!r}: one of {', '.join(NORMALS)}")
    return {"kernel": 0, "renormalised": 1, "hybrid": 2, "layer": 3}[normal]


@numba.njit(cache=True, inline="always")
def renormalised_weight(present, mxx, mxy, myy, full, lo, hi):
    """(w_i, det M_i): the row's renormalised weight, 1 up to the missing fraction lo, 0 from
    hi, linear between, and 0 where det M_i <= DET_MIN tr(M_i)^2 (M nearly singular)."""
    miss = max(full - present, 0.0) / full
    wi = 1.0 - min(max((miss - lo) / (hi - lo), 0.0), 1.0)
    det = mxx * myy - mxy * mxy
    if det <= DET_MIN * (mxx + myy) ** 2:
        wi = 0.0
    return wi, det


@numba.njit(cache=True, inline="always")
def surface_normal(sx, sy, mxx, mxy, myy, mode=1, miss=0.0):
    """The outward unit normal n_i = -M_i^-1 S_i / |M_i^-1 S_i| (Marrone et al. 2010), or
    -S_i / |S_i| where M_i is nearly singular (det M_i <= DET_MIN tr(M_i)^2) or
    ``mode`` is 0 ([mps] surface_normal = "kernel", the default); ``mode`` 2 ("hybrid")
    blends the two by the row's missing fraction ``miss`` (HYBRID_LO, HYBRID_HI).

    Why not -S_i alone: a top row sliding along itself by d tilts S_i by O(d) while the
    surface stays flat, and the ghosts, linear along n_i, then push it on (still water, 10 mm:
    the top row and the row below slide apart at 4.3 1/s).  The renormalised normal, the
    least-squares direction of the side the neighbours lie on, tilts 55 times less and the
    other way, a restoring push (0.8 1/s left; ``tests/test_consistent.py``).  Not the
    default: on the 45 deg wedge (5 mm, g = 0) it reads 3.648 / 3.617 / 3.939 at dt 0.4 / 0.2 /
    0.1 ms where -S_i reads 3.612 / 3.652 / 3.680.  M_i is positive definite, so
    n_i . (-S_i) > 0: the same side."""
    kk = np.hypot(sx, sy)
    kx = -sx / kk
    ky = -sy / kk
    det = mxx * myy - mxy * mxy
    if mode == 0 or det <= DET_MIN * (mxx + myy) ** 2:
        return kx, ky
    vx = -(myy * sx - mxy * sy) / det
    vy = -(mxx * sy - mxy * sx) / det
    vv = np.hypot(vx, vy)
    vx /= vv
    vy /= vv
    if mode == 1:
        return vx, vy
    a = (miss - HYBRID_LO) / (HYBRID_HI - HYBRID_LO)
    if a <= 0.0:
        return vx, vy
    if a >= 1.0:
        return kx, ky
    vx = (1.0 - a) * vx + a * kx
    vy = (1.0 - a) * vy + a * ky
    vv = np.hypot(vx, vy)
    return vx / vv, vy / vv


#: "layer": the neighbours within LAYER_BAND l0 of the row's tangent line (across -S) make
#: its surface layer; where that layer's moment is less anisotropic than LAYER_ANISO[0] (no
#: line: a droplet, a corner) the normal is -S, from LAYER_ANISO[1] the layer's, blended between.
LAYER_BAND = 0.5
LAYER_ANISO = (0.4, 0.7)


@numba.njit(cache=True, inline="always")
def layer_normal(x, i, indptr, indices, re2, band, sx, sy, re, kc, presence):
    """The outward unit normal of the row's own surface layer ([mps] surface_normal = "layer").

    With n0 = -S_i / |S_i| (S_i = (sx, sy)), the layer is the neighbours with |h_j| < 1,
    h_j = n0 . r_ij / band, weighted a_j = (1 - h_j^2)^2 c_ij (c = |W'| / r, times the
    presence); its tangent t is the principal axis of L_i = sum_j a_j r_ij (x) r_ij and
    n_L = t_perp.  The normal keeps -S's normal part and the layer's own
    tangential imbalance, l_i = sum_j a_j r_ij:

        n_i ~ (-S_i . n_L) n_L - (l_i . t) t,

    on -S_i's side whatever the signs of t and n_L (both terms are even in them).

    Why: a top row sliding along itself over the row below keeps its particles on one line
    and its own spacing, so n_i does not tilt (-S_i tilts by 0.22 of the slide and the ghosts,
    linear along n_i, push the row on: still water's 4.3 1/s), while a row bunched along
    itself tilts n_i towards its sparser side as -S_i does, and the ghosts push it back
    (without that term the bunching mode grows at 1.64 1/s); a bent or inclined surface
    turns the line with it.  Continuous in the positions: a_j vanishes at the band's edges
    and at re."""
    ss = np.hypot(sx, sy)
    kx = -sx / ss
    ky = -sy / ss
    txx = 0.0
    txy = 0.0
    tyy = 0.0
    lx = 0.0
    ly = 0.0
    for k in range(indptr[i], indptr[i + 1]):
        dx, dy = op._offset(x, i, indices[k])
        r2 = dx * dx + dy * dy
        if r2 >= re2 or r2 <= 0.0:
            continue
        h = (kx * dx + ky * dy) / band
        if h * h >= 1.0:
            continue
        c = (1.0 - h * h) ** 2 * _dw(np.sqrt(r2), re, kc) / np.sqrt(r2)
        if presence is not None:
            c *= presence[indices[k]]
        lx += c * dx
        ly += c * dy
        txx += c * dx * dx
        txy += c * dx * dy
        tyy += c * dy * dy
    tr = txx + tyy
    if tr <= 0.0:
        return kx, ky
    aniso = np.sqrt((txx - tyy) ** 2 + 4.0 * txy * txy) / tr
    b = min(max((aniso - LAYER_ANISO[0]) / (LAYER_ANISO[1] - LAYER_ANISO[0]), 0.0), 1.0)
    if b <= 0.0:
        return kx, ky
    th = 0.5 * np.arctan2(2.0 * txy, txx - tyy)
    tx = np.cos(th)
    ty = np.sin(th)
    nx = -ty
    ny = tx
    a = -(sx * nx + sy * ny)
    bt = -(lx * tx + ly * ty)
    nx, ny = a * nx + bt * tx, a * ny + bt * ty
    nn = np.hypot(nx, ny)
    nx /= nn
    ny /= nn
    nx = b * nx + (1.0 - b) * kx
    ny = b * ny + (1.0 - b) * ky
    nn = np.hypot(nx, ny)
    return nx / nn, ny / nn


@numba.njit(cache=True)
def _consistent(x, p, indptr, indices, re, m0, n_rows, kc, full, table, lo, hi, repulsion,
                renormal, presence=None, band=0.0):
    """Two passes over each row's neighbours within re (2D, c = |W'| / r):

    1. g = (D / m0) sum_j c (p_j - p_i) r_ij, the missing fraction max(0, full - sum_j c) /
       full, S_i = sum_j c r_ij and M_i = sum_j c r_ij (x) r_ij; from these the renormalised
       value (m0 / D) M_i^-1 g with weight w_i (1 up to the missing fraction lo, 0 from hi,
       linear between; 0 where det M_i <= DET_MIN tr(M_i)^2) and the linear ghosts' value
       g + (D / m0) [-(p_i / d_i) (M0 - M_i) n_i] (``freesurface.gradient_ghost`` with the
       self reference, n_i from ``surface_normal`` or ``layer_normal``), blended;
    2. where w_i > 0, g_i += w_i (D / m0) (p_i - q_i) S_i, q_i = min(p_i, min_j p_j - g_i . r_ij).
    """
    out = np.zeros((n_rows, 2))
    w = np.zeros(n_rows)
    re2 = re * re
    for i in range(n_rows):
        gx = 0.0
        gy = 0.0
        present = 0.0
        sx = 0.0
        sy = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = op._offset(x, i, j)
            r2 = dx * dx + dy * dy
            if r2 >= re2 or r2 <= 0.0:
                continue
            r = np.sqrt(r2)
            c = _dw(r, re, kc) / r
            if presence is not None:
                c *= presence[j]
            dp = c * (p[j] - p[i])
            gx += dp * dx
            gy += dp * dy
            present += c
            sx += c * dx
            sy += c * dy
            mxx += c * dx * dx
            mxy += c * dx * dy
            myy += c * dy * dy
        gx *= 2.0 / m0
        gy *= 2.0 / m0
        # the linear ghosts where the support is cut (the self reference: no S_i term)
        hx, hy = gx, gy
        ss = np.hypot(sx, sy)
        if present < full and ss > 0.0:
            miss = (full - present) / full
            if renormal == 3 and band > 0.0:
                nx, ny = layer_normal(x, i, indptr, indices, re2, band, sx, sy, re, kc,
                                      presence)
            else:
                nx, ny = surface_normal(sx, sy, mxx, mxy, myy, renormal, miss)
            f = -2.0 / m0 * p[i] * interp1(miss, table[0], table[1])
            hx += f * ((0.5 * m0 - mxx) * nx - mxy * ny)    # the ghosts' moment M0 - M_i
            hy += f * (-mxy * nx + (0.5 * m0 - myy) * ny)
        wi, det = renormalised_weight(present, mxx, mxy, myy, full, lo, hi)
        w[i] = wi
        if wi <= 0.0:
            out[i, 0] = hx
            out[i, 1] = hy
            continue
        h = 0.5 * m0 / det
        rx = h * (myy * gx - mxy * gy)
        ry = h * (-mxy * gx + mxx * gy)
        ox = wi * rx + (1.0 - wi) * hx
        oy = wi * ry + (1.0 - wi) * hy
        if repulsion:
            q = p[i]
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                dx, dy = op._offset(x, i, j)
                r2 = dx * dx + dy * dy
                if r2 >= re2 or r2 <= 0.0:
                    continue
                q = min(q, p[j] - ox * dx - oy * dy)
            f = wi * 2.0 / m0 * (p[i] - q)
            ox += f * sx
            oy += f * sy
        out[i, 0] = ox
        out[i, 1] = oy
    return out, w
