"""The PPE operator of an exact projection ([mps] exact_projection = w > 0).

Why: the correction u = u* - dt / rho <grad p> is followed by the kernel divergence of the
source, so the velocity it leaves has divergence D u* - dt / rho D G p.  The PPE solves
L p = rho / dt D u* with the MPS Laplacian L (4 l0) instead, and D G != L: next to the body
the correction removes 4-14 % of the particle-scale divergence the PPE answers (eleventh
session, results/validation/projection_candidates.md), which is there again the next step.
With D G as the operator the correction removes exactly what the source asks (an exact, or
"approximate-free", projection: Cummins & Rudman 1999 for SPH; IISPH, Ihmsen et al. 2014,
builds D G implicitly).  D G has a checkerboard null space on the lattice (a two-hop
operator), so it is stabilised by the Laplacian (a compact-stencil term, as in the
stabilised exact projections of finite volumes):

    A = (1 - w) L + w D M G        on the fluid rows (the walls keep their extrapolation rows),

D the kernel divergence at re_n (``operators.divergence_kernel``) over every neighbour, G the
linear part of the consistent gradient (``consistent``: renormalised, the linear ghosts
where the surface cuts the support, without the p_min repulsion, which is not linear in p)
on the fluid, and M the velocity the source's divergence gives each particle: its own for
fluid, the free-slip wall's (``operators.slip_velocity``: the fluid's tangential velocity,
the wall's normal one) for solids, so the correction's change of the fluid's tangential
velocity reaches the walls' (without M the hydrostatic field is not the solution next to the
side walls).  With w = 1 the corrected velocity has the kernel divergence the source asks
for (tests/test_exact.py: 8e-7 of the initial one, 0.51 left with w = 0).  D M G is not
symmetric: the PPE runs FGMRES (as with Neumann walls).

This module computes the coefficients of D, M and G as CSR rows; the PPE
(``ppe.PressureSolver.set_operator``) forms the product in PETSc, so rows held by another
rank are fetched there.
"""
from __future__ import annotations

import numba
import numpy as np

from . import neumann as nm
from . import operators as op
from .consistent import LAYER_BAND, layer_normal, normal_code, renormalised_weight, surface_normal
from .freesurface import ghost_knots
from .geometry import FLUID
from .kernel import dw as _dw
from .kernel import interp1
from .kernel import w as _w


def operator_factors(loc, solved: np.ndarray, lc, factor: float, gdt: np.ndarray,
                     rho_dt: float, with_halo, normal: str = "kernel"
                     ) -> tuple[tuple, np.ndarray]:
    """The factors D (times ``factor``: the PPE's row scale times w), M and G of the operator
    as rows with global columns (``ppe.PressureSolver.set_operator``'s ``product``) and the
    right-hand side they add on the rows solved by the source (``solved`` == 1): the
    solids' normal velocity dt g . n that the source's divergence counts
    (``operators.slip_velocity``) is what the walls' condition removes, -(rho / dt) D of it.
    ``loc`` is the step's ``solver.Local`` at x*, with the long list still whole;
    ``with_halo`` appends the halo's values to an owned field.  Every particle is a PPE row
    (Neumann walls), so particle i owns row i (M and G: 2 i and 2 i + 1)."""
    n_own = loc.n_own
    fluid = loc.kind == FLUID
    rows = solved[:n_own] == 1
    scale = np.full(n_own, factor)
    d_ip, d_cols, d_vals = divergence_rows(loc.x, loc.sp, loc.si, lc, n_own, rows,
                                           np.ones(len(fluid), bool), scale)
    m_ip, m_cols, m_vals = slip_rows(loc.x, loc.kind, FLUID, loc.indptr, loc.indices, lc,
                                     n_own)
    sp, si = nm.without(loc.sp, loc.si, loc.air, n_own)
    g_ip, g_cols, g_coef = gradient_rows(loc.x, sp, si, lc, n_own, fluid[:n_own], normal)
    g_ip, g_cols, g_vals = interleaved(g_ip, g_cols, g_coef)
    v = with_halo(op.slip_velocity(loc.x, np.zeros_like(loc.u), loc.kind, FLUID, loc.indptr,
                                   loc.indices, lc.re_lap, n_own, lc.kc, gdt[0], gdt[1]))
    extra = np.where(rows, -factor * rho_dt * op.divergence_kernel(
        loc.x, v, loc.sp, loc.si, lc.re_n, lc.m0, n_own, lc.kc), 0.0)
    return ((d_ip, global_columns(d_cols, loc.grow, True), d_vals),
            (m_ip, global_columns(m_cols, loc.grow, True), m_vals),
            (g_ip, global_columns(g_cols, loc.grow, False), g_vals)), extra


def gradient_rows(x: np.ndarray, indptr: np.ndarray, indices: np.ndarray, lc, n_rows: int,
                  on: np.ndarray, normal: str = "kernel"
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ptr, cols, coef): the linear part of the consistent gradient of rows i < n_rows with
    ``on[i]`` (other rows empty) as <grad p>_i = sum_k coef[k] p[cols[k]], coef (nnz, 2);
    equal to ``consistent_rows(..., repulsion=False, normal=normal)`` for any p."""
    full, table = ghost_knots(lc.re_n / lc.l0, "kernel", lc.l0, lc.kc)
    return _gradient_rows(x, indptr, indices, lc.re_n, lc.m0, n_rows, lc.kc, full, table,
                          table[0][1], 0.5 * table[0][-1], on, normal_code(normal),
                          LAYER_BAND * lc.l0)


def divergence_rows(x: np.ndarray, indptr: np.ndarray, indices: np.ndarray, lc, n_rows: int,
                    rows_on: np.ndarray, moves: np.ndarray,
                    factor: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ptr, cols, vals): factor_i times the kernel divergence of rows i < n_rows with
    ``rows_on[i]`` acting on a velocity that is nonzero only where ``moves`` (owned + halo),
    with columns 2 j (x component) and 2 j + 1 (y) for particle j."""
    return _divergence_rows(x, indptr, indices, lc.re_n, lc.m0, n_rows, lc.kc, rows_on,
                            moves, factor)


@numba.njit(cache=True)
def _gradient_rows(x, indptr, indices, re, m0, n_rows, kc, full, table, lo, hi, on, renormal,
                   band):
    """The linear part of ``consistent._consistent`` as coefficients: with a_j = (2 / m0)
    c_ij r_ij and a_i = -(2 / m0) S_i, the raw gradient is g = sum_j a_j p_j + a_i p_i; the
    output is T g + (1 - w_i) p_i f_i with T = w_i (m0 / 2) M_i^-1 + (1 - w_i) I and f_i the
    linear ghosts' term."""
    re2 = re * re
    ptr = np.zeros(n_rows + 1, np.int64)
    for i in range(n_rows):
        cnt = 0
        if on[i]:
            cnt = 1
            for k in range(indptr[i], indptr[i + 1]):
                dx, dy = op._offset(x, i, indices[k])
                r2 = dx * dx + dy * dy
                if r2 < re2 and r2 > 0.0:
                    cnt += 1
        ptr[i + 1] = ptr[i] + cnt
    cols = np.empty(ptr[n_rows], np.int64)
    coef = np.zeros((ptr[n_rows], 2))
    for i in range(n_rows):
        if not on[i]:
            continue
        present = 0.0
        sx = 0.0
        sy = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        pos = ptr[i] + 1
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = op._offset(x, i, j)
            r2 = dx * dx + dy * dy
            if r2 >= re2 or r2 <= 0.0:
                continue
            r = np.sqrt(r2)
            c = _dw(r, re, kc) / r
            cols[pos] = j
            coef[pos, 0] = 2.0 / m0 * c * dx
            coef[pos, 1] = 2.0 / m0 * c * dy
            pos += 1
            present += c
            sx += c * dx
            sy += c * dy
            mxx += c * dx * dx
            mxy += c * dx * dy
            myy += c * dy * dy
        s0 = ptr[i]
        cols[s0] = i
        coef[s0, 0] = -2.0 / m0 * sx
        coef[s0, 1] = -2.0 / m0 * sy
        fx = 0.0
        fy = 0.0
        ss = np.hypot(sx, sy)
        if present < full and ss > 0.0:
            miss = (full - present) / full
            if renormal == 3:
                nx, ny = layer_normal(x, i, indptr, indices, re2, band, sx, sy, re, kc, None)
            else:
                nx, ny = surface_normal(sx, sy, mxx, mxy, myy, renormal, miss)
            f = -2.0 / m0 * interp1(miss, table[0], table[1])
            fx = f * ((0.5 * m0 - mxx) * nx - mxy * ny)
            fy = f * (-mxy * nx + (0.5 * m0 - myy) * ny)
        wi, det = renormalised_weight(present, mxx, mxy, myy, full, lo, hi)
        txx = 1.0
        txy = 0.0
        tyy = 1.0
        if wi > 0.0:
            h = 0.5 * m0 / det
            txx = wi * h * myy + (1.0 - wi)
            txy = -wi * h * mxy
            tyy = wi * h * mxx + (1.0 - wi)
        for k in range(s0, ptr[i + 1]):
            ax = coef[k, 0]
            ay = coef[k, 1]
            coef[k, 0] = txx * ax + txy * ay
            coef[k, 1] = txy * ax + tyy * ay
        coef[s0, 0] += (1.0 - wi) * fx
        coef[s0, 1] += (1.0 - wi) * fy
    return ptr, cols, coef


@numba.njit(cache=True)
def _divergence_rows(x, indptr, indices, re, m0, n_rows, kc, rows_on, moves, factor):
    """Row i: factor_i (2 / m0) sum_j |W'| (u_j - u_i) . r_ij / r over j within re, as
    coefficients of u_j (where moves[j]) and of u_i (where moves[i])."""
    ptr = np.zeros(n_rows + 1, np.int64)
    re2 = re * re
    for i in range(n_rows):
        cnt = 0
        if rows_on[i]:
            cnt = 2 if moves[i] else 0
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                dx, dy = op._offset(x, i, j)
                r2 = dx * dx + dy * dy
                if r2 < re2 and r2 > 0.0 and moves[j]:
                    cnt += 2
        ptr[i + 1] = ptr[i] + cnt
    cols = np.empty(ptr[n_rows], np.int64)
    vals = np.zeros(ptr[n_rows])
    for i in range(n_rows):
        if not rows_on[i]:
            continue
        pos = ptr[i] + (2 if moves[i] else 0)
        a = factor[i] * 2.0 / m0
        sx = 0.0
        sy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = op._offset(x, i, j)
            r2 = dx * dx + dy * dy
            if r2 >= re2 or r2 <= 0.0:
                continue
            r = np.sqrt(r2)
            c = a * _dw(r, re, kc) / r
            sx += c * dx
            sy += c * dy
            if moves[j]:
                cols[pos] = 2 * j
                vals[pos] = c * dx
                cols[pos + 1] = 2 * j + 1
                vals[pos + 1] = c * dy
                pos += 2
        if moves[i]:
            cols[ptr[i]] = 2 * i
            vals[ptr[i]] = -sx
            cols[ptr[i] + 1] = 2 * i + 1
            vals[ptr[i] + 1] = -sy
    return ptr, cols, vals


def global_columns(cols: np.ndarray, grow: np.ndarray, pairs: bool) -> np.ndarray:
    """Local columns to the PPE's global rows (``pairs``: 2 j + c -> 2 grow_j + c)."""
    if not pairs:
        return grow[cols]
    return 2 * grow[cols // 2] + cols % 2


@numba.njit(cache=True)
def interleaved(ptr, cols, coef):
    """Rows of vector coefficients (ptr, cols, coef (nnz, 2)) as CSR rows 2 i (x) and
    2 i + 1 (y) with the same columns."""
    n = ptr.shape[0] - 1
    ptr2 = np.zeros(2 * n + 1, np.int64)
    cols2 = np.empty(2 * ptr[n], np.int64)
    vals2 = np.empty(2 * ptr[n])
    pos = 0
    for i in range(n):
        for c in range(2):
            for k in range(ptr[i], ptr[i + 1]):
                cols2[pos] = cols[k]
                vals2[pos] = coef[k, c]
                pos += 1
            ptr2[2 * i + c + 1] = pos
    return ptr2, cols2, vals2


@numba.njit(cache=True)
def _slip_rows(x, kind, fluid, indptr, indices, re, n_rows, kc):
    """``operators.slip_velocity`` as a linear map of the fluid's velocity: rows 2 i, 2 i + 1
    of particle i; a fluid particle keeps its own, a solid with fluid and a normal takes
    (I - n n) sum_j W_ij u_j / sum_j W_ij over its fluid neighbours j, other solids none."""
    n_pairs = 0
    for i in range(n_rows):
        if kind[i] == fluid:
            n_pairs += 1
            continue
        for k in range(indptr[i], indptr[i + 1]):
            if kind[indices[k]] == fluid:
                n_pairs += 1
    ptr = np.zeros(2 * n_rows + 1, np.int64)
    cols = np.empty(4 * n_pairs, np.int64)
    vals = np.empty(4 * n_pairs)
    pos = 0
    for i in range(n_rows):
        if kind[i] == fluid:
            cols[pos] = 2 * i
            vals[pos] = 1.0
            ptr[2 * i + 1] = pos + 1
            cols[pos + 1] = 2 * i + 1
            vals[pos + 1] = 1.0
            pos += 2
            ptr[2 * i + 2] = pos
            continue
        nx = 0.0
        ny = 0.0
        sw = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = op._offset(x, i, j)
            w = _w(np.sqrt(dx * dx + dy * dy), re, kc)
            if w <= 0.0:
                continue
            if kind[j] == fluid:
                sw += w
            else:
                nx -= w * dx
                ny -= w * dy
        nn = np.hypot(nx, ny)
        if sw <= 0.0 or nn <= 0.0:
            ptr[2 * i + 1] = pos
            ptr[2 * i + 2] = pos
            continue
        nx /= nn
        ny /= nn
        txx, txy, tyy = 1.0 - nx * nx, -nx * ny, 1.0 - ny * ny
        for c in range(2):
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if kind[j] != fluid:
                    continue
                dx, dy = op._offset(x, i, j)
                w = _w(np.sqrt(dx * dx + dy * dy), re, kc)
                if w <= 0.0:
                    continue
                a = w / sw
                cols[pos] = 2 * j
                vals[pos] = a * (txx if c == 0 else txy)
                cols[pos + 1] = 2 * j + 1
                vals[pos + 1] = a * (txy if c == 0 else tyy)
                pos += 2
            ptr[2 * i + c + 1] = pos
    return ptr, cols[:pos].copy(), vals[:pos].copy()


def slip_rows(x: np.ndarray, kind: np.ndarray, fluid: int, indptr: np.ndarray,
              indices: np.ndarray, lc, n_rows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ptr, cols, vals): the free-slip map M of the velocity the source's divergence sees
    (``operators.slip_velocity`` at re_lap, linear part) for rows i < n_rows, 2 rows each,
    columns 2 j + c."""
    return _slip_rows(x, kind, fluid, indptr, indices, lc.re_lap, n_rows, lc.kc)
