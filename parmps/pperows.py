"""The PPE's rows as compiled CSR loops: the Laplacian's matrix with the free-surface ghosts and
the fused kernel divergence of u* (``ppe_rows``), the screening diagonal of the
quasi-compressibility term, and the CSR utilities the assembly and the PETSc hand-over use
(rows kept in column order, split into a rank's owned-column block and the rest, rows dropped).
The formulas are those of ``operators`` (seed paper eq. 6 and 7); ``ppe`` hands the result to
PETSc.
"""
from __future__ import annotations

import numba
import numpy as np

from .kernel import dw as _dw
from .kernel import interp1
from .kernel import w as _w


def screening_diagonal(rho: float, alpha: float, dt: float, n0_lap: float, lam: float,
                       dim: int = 2) -> float:
    """``diag_extra`` of ``ppe_rows`` for the quasi-compressibility term rho alpha / dt^2 p_i.

    The rows hold the Laplacian times -n0 lam / (2D), so the term enters as
    rho alpha / dt^2 * n0 lam / (2D).  With no alpha p^n on the right-hand side this is not a
    sound speed: the PPE becomes lap p - k^2 p = source with k^2 = rho alpha / dt^2, which
    screens the pressure over 1 / k = dt / sqrt(rho alpha) (0.2 m at 1e-9 1/Pa, dt 0.2 ms).
    """
    return rho * alpha / dt ** 2 * n0_lap * lam / (2.0 * dim)


@numba.njit(cache=True)
def ppe_rows(x, u, grow, solved, indptr, indices, re, n0, n_rows, diag_extra, diag_surface,
             kernel=False, ghost_full=0.0, ghost_kappa=1.0, kc=0.0, ghost_table=None,
             presence=None, with_div=True, take=None, ext_ip=None, ext_cols=None,
             ext_vals=None):
    """CSR of the negated PPE operator for the owned PPE particles, global column numbers, and
    <div u>_i at the same radius for the solved rows (0 elsewhere), from the same pairs.

    ``grow[j]`` is the global PPE row of particle j (-1 outside the PPE: dummies), ``solved[j]``
    is false for free-surface particles, whose p_j = 0 is known, 2 for an unknown whose row
    is not a Laplacian (``parmps.neumann``: its row here is a placeholder diagonal, its column
    is kept in the neighbours' rows), and 3 for a wall or dummy above the water that the rows
    leave out altogether (``neumann.air_solids``).  A solved row i reads
    sum_j W_ij (p_i - p_j) + diag_extra p_i over PPE neighbours j, i.e. the MPS Laplacian
    (eq. 5) times -n0 lam / (2D): symmetric positive definite.  Surface rows read
    diag_surface p_i = 0.  Rows are the owned particles i < n_rows with grow[i] >= 0, in that
    order; columns are sorted within a row (insertion sort: rows arrive nearly sorted because
    particles are kept in spatial order).  Indices are int32 (PETSc's PetscInt here) and the
    arrays are cut to their exact length, so the step holds no oversized buffer while hypre
    builds its hierarchy (views instead of copies: no whole-step gain measured, README
    Benchmark).  The divergence is ``divergence`` with radius re over every neighbour
    (dummies included: they carry their wall's velocity).

    With ``kernel`` the pair weight is |W'(r_ij)| / r_ij instead of W (and ``n0`` is m0 at
    re): row i reads sum_j |W'|/r (p_i - p_j), i.e. the kernel Laplacian
    <lap p>_i = 2D / m0 sum_j |W'(r_ij)| / r_ij (p_j - p_i) (exact for quadratics on the
    lattice, since sum |W'| r = m0) times -m0 / 2D, and the divergence is
    ``divergence_kernel``'s form at re.  Its symbol grows to the lattice's Nyquist corner
    (2.7 times the MPS Laplacian's at re = 2.1 l0), so particle-scale source noise makes
    less pressure; the MPS form saturates at k l0 ~ 1.5.

    With ``ghost_full`` > 0 (the lattice sum of the pair weight over a full support) the
    neighbours missing from row i's support count as particles at p = 0: its diagonal grows by
    ghost_kappa max(0, ghost_full - sum_j c_ij) over every neighbour (walls and dummies fill
    the support), a free-surface condition that varies continuously with the positions instead
    of a flag (``parmps.freesurface``).  With ``ghost_table`` (knots (m, l0 / d) of
    ``freesurface.linear_ghost_table``, divided by l0) the ghosts extrapolate p_i linearly to
    zero at the water's edge instead: the diagonal grows by
    max(|sum_j c_ij r_ij| / d(m_i), full - sum_j c_ij), m_i the missing fraction.

    ``presence`` (rows and halo; None: 1) scales each neighbour's pair weight: a solid part in
    the air (``neumann.presence``) counts that much less as present, the ghosts the rest.

    ``with_div`` False leaves the divergence out (zeros; a division and four products a pair):
    only [mps] divergence = "laplacian" reads it.

    ``take`` (one flag per row, None: none) with the CSR ``ext_ip, ext_cols, ext_vals`` (one
    row per flagged row, in order; ``neumann.extrapolation_rows``): the flagged rows are those
    rows instead (their divergence is still formed).  The arrays are allocated at their exact
    size from a counting pass over the same pairs (``_is_column``), so the step holds neither an
    oversized buffer nor a second copy of the matrix (the step's memory peak at 2.5 mm).
    """
    re2 = re * re
    n_loc = 0
    size = 0
    e = 0
    for i in range(n_rows):         # the exact size: the rows' entries, counted
        if grow[i] < 0:
            continue
        given = False
        if take is not None:            # (a None test alone: numba drops the branch)
            if take[n_loc]:
                given = True
                size += ext_ip[e + 1] - ext_ip[e]
                e += 1
        if not given:
            size += 1
            if not _placeholder(solved[i]):
                xi, yi = x[i, 0], x[i, 1]
                for k in range(indptr[i], indptr[i + 1]):
                    j = indices[k]
                    dx = x[j, 0] - xi
                    dy = x[j, 1] - yi
                    if _is_column(dx * dx + dy * dy, re2, solved[j], grow[j]):
                        size += 1
        n_loc += 1
    ip = np.zeros(n_loc + 1, np.int32)
    cols = np.empty(size, np.int32)
    vals = np.empty(size)
    div = np.zeros(n_rows)
    r = 0
    e = 0
    pos = 0
    for i in range(n_rows):
        if grow[i] < 0:
            continue
        start = pos
        emit = True
        if take is not None:
            if take[r]:                 # this row is the given one
                emit = False
                lo, hi = ext_ip[e], ext_ip[e + 1]
                cols[pos:pos + hi - lo] = ext_cols[lo:hi]
                vals[pos:pos + hi - lo] = ext_vals[lo:hi]
                pos += hi - lo
                e += 1
        if emit:
            cols[pos] = grow[i]
            pos += 1
        if _placeholder(solved[i]):
            if emit:
                vals[start] = diag_surface
        else:
            diag = diag_extra
            sd = 0.0
            present = 0.0
            sx = 0.0
            sy = 0.0
            # row i's own values held in registers: the stores into cols / vals below would
            # otherwise make the compiler reload them for every pair (it cannot rule out that
            # vals and x overlap)
            xi, yi, ui0, ui1 = x[i, 0], x[i, 1], u[i, 0], u[i, 1]
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                dx = x[j, 0] - xi
                dy = x[j, 1] - yi
                r2 = dx * dx + dy * dy
                if r2 >= re2 or solved[j] == 3:     # (3: a solid in the air, not there)
                    continue
                if kernel:              # |W'| / r for both: the kernel Laplacian
                    dist = np.sqrt(r2)
                    w = _dw(dist, re, kc) / dist
                    if presence is not None:
                        w *= presence[j]
                    if with_div:
                        sd += ((u[j, 0] - ui0) * dx + (u[j, 1] - ui1) * dy) * w
                else:
                    w = _w(np.sqrt(r2), re, kc)
                    if presence is not None:
                        w *= presence[j]
                    if with_div:
                        sd += ((u[j, 0] - ui0) * dx + (u[j, 1] - ui1) * dy) / r2 * w
                present += w
                sx += w * dx
                sy += w * dy
                if grow[j] < 0:
                    continue
                diag += w
                if emit and solved[j]:      # (_is_column: the counting pass's test)
                    cols[pos] = grow[j]
                    vals[pos] = -w
                    pos += 1
            if ghost_full > 0.0 and present < ghost_full:
                miss = ghost_full - present
                if ghost_table is not None:
                    inv_d = interp1(miss / ghost_full, ghost_table[0], ghost_table[1])
                    diag += max(np.hypot(sx, sy) * inv_d, miss)
                else:
                    diag += ghost_kappa * miss
            div[i] = 2.0 / n0 * sd
            if emit:
                vals[start] = diag
                sort_row(cols, vals, start, pos)
        r += 1
        ip[r] = pos
    return ip, cols, vals, div


@numba.njit(cache=True, inline="always")
def _placeholder(solved_i):
    """Whether row i of ``ppe_rows`` is its diagonal alone (a known p = 0, a row that is not a
    Laplacian, or a solid in the air): the counting pass and the row loop read this one test."""
    return not solved_i or solved_i >= 2


@numba.njit(cache=True, inline="always")
def _is_column(r2, re2, solved_j, grow_j):
    """Whether neighbour j at squared distance r2 is a column of a solved row of ``ppe_rows``:
    within re, in the PPE, not at a known p = 0 and not a solid in the air.  Written as the
    negation of the row loop's skip test, so that a NaN distance is counted as it is written
    (the arrays are sized by this count)."""
    return not (r2 >= re2 or solved_j == 3) and grow_j >= 0 and solved_j != 0


@numba.njit(cache=True)
def sort_row(cols, vals, start, stop):
    """Insertion sort of one CSR row by column, in place (rows arrive nearly sorted because
    particles are kept in spatial order)."""
    for a in range(start + 1, stop):
        ck = cols[a]
        vk = vals[a]
        c = a - 1
        while c >= start and cols[c] > ck:
            cols[c + 1] = cols[c]
            vals[c + 1] = vals[c]
            c -= 1
        cols[c + 1] = ck
        vals[c + 1] = vk


@numba.njit(cache=True)
def split_rows(indptr, cols, vals, lo, hi):
    """Split CSR rows with global columns into the block of owned columns [lo, hi) (columns
    renumbered from 0) and the rest (global columns): PETSc's MPIAIJ "split arrays", which it
    takes without copying.  Column order within each part is kept.

    In place: the owned block is compacted to the front of ``cols`` and ``vals`` (its entry k
    never lies behind entry k of the input) and returned as views of them, so that the input is
    consumed rather than copied (a second copy of the matrix was the step's memory peak on
    several ranks); only the rest, the halo's columns, is new.  The input is not usable
    after."""
    n = indptr.shape[0] - 1
    no = 0
    for k in range(indptr[n]):
        if not lo <= cols[k] < hi:
            no += 1
    dp = np.zeros(n + 1, np.int32)
    op_ = np.zeros(n + 1, np.int32)
    oc = np.empty(no, np.int32)
    ov = np.empty(no)
    a = 0
    b = 0
    for i in range(n):
        for k in range(indptr[i], indptr[i + 1]):
            c = cols[k]
            if lo <= c < hi:
                cols[a] = c - lo
                vals[a] = vals[k]
                a += 1
            else:
                oc[b] = c
                ov[b] = vals[k]
                b += 1
        dp[i + 1] = a
        op_[i + 1] = b
    return dp, cols[:a], vals[:a], op_, oc, ov


@numba.njit(cache=True)
def rows_of(indptr, indices, keep):
    """The CSR list with only the rows i where keep[i] (the other rows left empty)."""
    n = indptr.shape[0] - 1
    ptr = np.zeros(n + 1, np.int64)
    for i in range(n):
        ptr[i + 1] = ptr[i] + (indptr[i + 1] - indptr[i] if keep[i] else 0)
    out = np.empty(ptr[n], indices.dtype)
    for i in range(n):
        if keep[i]:
            out[ptr[i]:ptr[i + 1]] = indices[indptr[i]:indptr[i + 1]]
    return ptr, out


@numba.njit(cache=True)
def weak_dropped(indptr, cols, vals, first_row, theta):
    """The preconditioning matrix's rows: each row of (indptr, cols, vals) (global columns, row i
    is global row first_row + i) keeps its diagonal and the entries with |a_ij| >= theta
    max_k!=i |a_ik|; the dropped entries are added to the diagonal, so every row sum (the
    strength of the row's free-surface coupling, zero for an interior Laplacian row) stays.

    Why: the re = 4 l0 Laplacian has about 45 entries a row, most of them weak (with the c1
    kernel W(2 l0) is 0.28 of W(l0)); BoomerAMG built on the short-range part is several times
    cheaper to set up and to apply, and as a preconditioner for the full matrix it costs a few
    more Krylov iterations but none of the accuracy (the residual is the full matrix's)."""
    n = indptr.shape[0] - 1
    ptr = np.zeros(n + 1, np.int32)
    cuts = np.empty(n)
    # a counting pass first, so that the output (a fifth of the matrix) is allocated at its
    # size: a buffer as large as the matrix beside it was the step's memory peak
    for i in range(n):
        me = first_row + i
        big = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            if cols[k] != me and abs(vals[k]) > big:
                big = abs(vals[k])
        cut = theta * big
        cuts[i] = cut
        kept = 0
        for k in range(indptr[i], indptr[i + 1]):
            if cols[k] == me or not abs(vals[k]) < cut:
                kept += 1
        ptr[i + 1] = ptr[i] + kept
    out_c = np.empty(ptr[n], np.int32)
    out_v = np.empty(ptr[n])
    a = 0
    for i in range(n):
        me = first_row + i
        cut = cuts[i]
        lump = 0.0
        d = -1
        for k in range(indptr[i], indptr[i + 1]):
            if cols[k] == me:
                d = a
            elif abs(vals[k]) < cut:
                lump += vals[k]
                continue
            out_c[a] = cols[k]
            out_v[a] = vals[k]
            a += 1
        if d >= 0:
            out_v[d] += lump
    return ptr, out_c, out_v
