"""MPS particle operators, compiled with numba over CSR neighbour rows.

Every function evaluates rows i < n_rows (the particles a rank owns) from neighbours j in the CSR
list, which may be owned or halo particles, and filters j by its own radius re at the current
positions.  Notation as in the seed paper (Chen, Rao & Wan): D = 2 dimensions, W the kernel of
eq. 3 (``parmps.kernel.w``), n0 the lattice number density for the operator's radius.  Every
neighbour in the list enters a sum, dummies included (they carry their wall's velocity and,
after ``dummy_pressure``, its pressure).  The time step picks its gradient and divergence by
name from ``parmps.schemes``.
"""
from __future__ import annotations

import numba
import numpy as np

from .kernel import dw as _dw
from .kernel import w as _w


@numba.njit(cache=True, inline="always")
def _offset(x, i, j):
    """r_ij = r_j - r_i, the pair offset every sum below is written in."""
    return x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]


@numba.njit(cache=True)
def density_asymmetry(x, indptr, indices, re, n0, n_rows, kc=0.0):
    """Number density and free-surface asymmetry in one pass over the same pairs:

        n_i = sum_{j != i} W(r_ij)                              (Koshizuka & Oka 1996)
        |<F>_i| = |D / n0 sum_j (r_i - r_j) / r_ij W(r_ij)|      (eq. 8, Zhang & Wan)
    """
    n = np.zeros(n_rows)
    fa = np.zeros(n_rows)
    for i in range(n_rows):
        s = 0.0
        fx = 0.0
        fy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = _offset(x, i, j)
            r = np.sqrt(dx * dx + dy * dy)
            w = _w(r, re, kc)
            s += w
            if w > 0.0 and r > 0.0:       # F sums r_i - r_j: the opposite of the offset
                fx -= dx / r * w
                fy -= dy / r * w
        n[i] = s
        fa[i] = 2.0 / n0 * np.hypot(fx, fy)
    return n, fa


@numba.njit(cache=True)
def number_density(x, indptr, indices, re, n_rows, kc=0.0):
    """n_i = sum_{j != i} W(|r_j - r_i|) (eq. 3 summed; Koshizuka & Oka 1996)."""
    return density_asymmetry(x, indptr, indices, re, 1.0, n_rows, kc)[0]


@numba.njit(cache=True)
def laplacian(x, f, indptr, indices, re, n0, lam, n_rows, kc=0.0):
    """<lap f>_i = 2D / (n0 lam) sum_j (f_j - f_i) W(r_ij)  (eq. 5), f of shape (N, m), m <= 2
    (a scalar or the velocity).  The sums stay in registers: accumulated into the output array,
    the compiler reloads x_i and f_i for every pair (40 % slower, the same sums).  The time
    step's viscous term is this sum taken in the neighbour pass
    (``neighbors.neighbor_lists_laplacian``); tests/test_kernel_operators.py keeps the two
    equal bit for bit."""
    m = f.shape[1]
    if m > 2:
        raise ValueError("laplacian: f must have 1 or 2 columns")
    out = np.zeros((n_rows, m))
    c = 2.0 * 2.0 / (n0 * lam)
    re2 = re * re
    last = m - 1                # the second sum reads the first column again when m == 1
    for i in range(n_rows):
        xi, yi, f0, f1 = x[i, 0], x[i, 1], f[i, 0], f[i, last]
        s0 = 0.0
        s1 = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx = x[j, 0] - xi
            dy = x[j, 1] - yi
            r2 = dx * dx + dy * dy
            if r2 < re2:
                w = _w(np.sqrt(r2), re, kc)
                s0 += (f[j, 0] - f0) * w
                s1 += (f[j, last] - f1) * w
        out[i, 0] = s0 * c
        out[i, last] = s1 * c if m == 2 else out[i, 0]
    return out


@numba.njit(cache=True)
def divergence(x, u, indptr, indices, re, n0, n_rows, kc=0.0):
    """<div u>_i = D / n0 sum_j (u_j - u_i) . r_ij / |r_ij|^2 W(r_ij), r_ij = r_j - r_i."""
    return _divergence_weighted(x, u, indptr, indices, re, n0, n_rows, False, kc)


@numba.njit(cache=True)
def divergence_kernel(x, u, indptr, indices, re, m0, n_rows, kc=0.0):
    """<div u>_i = (D / m0) sum_j |W'(r_ij)| (u_j - u_i) . r_ij / |r_ij|,  m0 = sum |W'(r)| r on
    the lattice: exact for linear u there, and -(m0 / D n0) times it is Dn_i/Dt, the rate of
    change of the number density (Khayyer & Gotoh 2009's source), so a field with zero
    divergence leaves n* = n to first order."""
    return _divergence_weighted(x, u, indptr, indices, re, m0, n_rows, True, kc)


@numba.njit(cache=True)
def divergence_renormalised(x, u, indptr, indices, re, m0, n_rows, kc=0.0):
    """<div u>_i = tr(B_i M_i^-1),  B_i = sum_j w_ij (u_j - u_i) (x) r_ij,
    M_i = sum_j w_ij r_ij (x) r_ij,  w = |W'(r)| / r  (the corrective matrix of Randles &
    Libersky 1996 and Khayyer & Gotoh 2011, applied to the velocity gradient).

    Exact for linear u on any arrangement, a cut support included, where ``divergence_kernel``
    errs by O(jitter) |grad u|: the PPE turns that dt-independent error into a pressure that
    grows as 1 / dt.  Equal to the kernel divergence on the full lattice (M = m0 / 2 I), which
    it falls back to where M_i is near singular (``_moment_inverse``: a thin jet, where M^-1
    would amplify the velocity noise across it).  Unlike the kernel divergence it is not the
    number density's rate of change, so it does not hold n* at n0 by itself."""
    out = np.zeros(n_rows)
    for i in range(n_rows):
        ok, a, b, c = _moment_inverse(x, indptr, indices, re, i, kc)
        if not ok:
            a, b, c = 2.0 / m0, 0.0, 2.0 / m0
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = _offset(x, i, j)
            r = np.sqrt(dx * dx + dy * dy)
            if r < re and r > 0.0:
                w = _dw(r, re, kc) / r
                ux = u[j, 0] - u[i, 0]
                uy = u[j, 1] - u[i, 1]
                # tr(B M^-1) with M^-1 = [[a, b], [b, c]]
                s += w * (ux * (a * dx + b * dy) + uy * (b * dx + c * dy))
        out[i] = s
    return out


@numba.njit(cache=True)
def _divergence_weighted(x, u, indptr, indices, re, norm, n_rows, kernel, kc=0.0):
    """D / norm sum_j (u_j - u_i) . r_ij c(r_ij); c = W / r^2 (``divergence``) or |W'| / r with
    ``kernel`` (``divergence_kernel``)."""
    out = np.zeros(n_rows)
    for i in range(n_rows):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = _offset(x, i, j)
            du = (u[j, 0] - u[i, 0]) * dx + (u[j, 1] - u[i, 1]) * dy
            if kernel:
                r = np.sqrt(dx * dx + dy * dy)
                if r < re and r > 0.0:
                    s += _dw(r, re, kc) * du / r
            else:
                r2 = dx * dx + dy * dy
                w = _w(np.sqrt(r2), re, kc)
                if w > 0.0:
                    s += du / r2 * w
        out[i] = 2.0 / norm * s
    return out


@numba.njit(cache=True)
def gradient_kernel(x, p, indptr, indices, re, m0, n_rows, kc=0.0):
    """<grad p>_i = (D / m0) sum_j |W'(r_ij)| (p_j - p^_i) r_ij / |r_ij|, p^_i the minimum of p
    over i and its neighbours within re (as in ``gradient_min``), m0 = sum |W'(r)| r on the
    lattice: exact for linear p there.  Its weights are those of ``divergence_kernel`` and of
    the number density's derivative, so the correction moves particles down the number-density
    gradient the PPE's density term measures: the pairing that keeps the mixed-source step
    from amplifying short waves (``parmps.stability``)."""
    return _gradient(x, p, indptr, indices, re, m0, n_rows, True, _REF_MIN, kc)


@numba.njit(cache=True, inline="always")
def _moment_inverse(x, indptr, indices, re, i, kc=0.0):
    """(ok, a, b, c) with [[a, b], [b, c]] = M_i^-1, M_i = sum_j |W'(r_ij)| / r_ij r_ij (x) r_ij
    over the neighbours within re; ok is false where M_i is near singular (a one-sided support:
    free surface, spray)."""
    mxx = 0.0
    mxy = 0.0
    myy = 0.0
    for k in range(indptr[i], indptr[i + 1]):
        j = indices[k]
        dx, dy = _offset(x, i, j)
        r = np.sqrt(dx * dx + dy * dy)
        if r < re and r > 0.0:
            c = _dw(r, re, kc) / r
            mxx += c * dx * dx
            mxy += c * dx * dy
            myy += c * dy * dy
    det = mxx * myy - mxy * mxy
    if det <= CORRECTION_DET * (mxx + myy) ** 2:
        return False, 0.0, 0.0, 0.0
    return True, myy / det, -mxy / det, mxx / det


@numba.njit(cache=True)
def gradient_corrected(x, p, indptr, indices, re, m0, n_rows, kc=0.0):
    """<grad p>_i = M_i^-1 sum_j |W'| / r (p_j - p^_i) r_ij, p^_i the local minimum (as in
    ``gradient_kernel``), M_i as in ``_moment_inverse``: the kernel gradient renormalised
    (Randles & Libersky 1996; the corrective matrix of Khayyer & Gotoh 2011 with their p^_i).
    Equal to ``gradient_kernel`` on the lattice (M = m0 / D I).  Exact for linear p wherever
    sum_j |W'| / r r_ij = 0 or p_i is the local minimum: inside the fluid, and on a flat free
    surface, where the uncorrected sum over the half support reads half of grad p (so a
    surface particle of a hydrostatic column falls at g / 2).  ``gradient_kernel`` where M_i
    is near singular."""
    g = _gradient(x, p, indptr, indices, re, 2.0, n_rows, True, _REF_MIN, kc)
    for i in range(n_rows):
        ok, a, b, c = _moment_inverse(x, indptr, indices, re, i, kc)
        if not ok:
            a, b, c = 2.0 / m0, 0.0, 2.0 / m0
        gx, gy = g[i, 0], g[i, 1]
        g[i, 0] = a * gx + b * gy
        g[i, 1] = b * gx + c * gy
    return g


@numba.njit(cache=True)
def gradient_sym(x, p, indptr, indices, re, n0, n_rows, kc=0.0):
    """<grad p>_i = D / n0 sum_j (p_j + p_i) r_ij / |r_ij|^2 W(r_ij)  (eq. 4).

    The (p_i + p_j) form is always repulsive, which keeps particles apart (Zhang & Wan).
    """
    return _gradient(x, p, indptr, indices, re, n0, n_rows, False, _REF_MINUS_SELF, kc)


@numba.njit(cache=True)
def gradient_linear(x, f, indptr, indices, re, n0, n_rows, kc=0.0):
    """<grad f>_i = D / n0 sum_j (f_j - f_i) r_ij / |r_ij|^2 W(r_ij) (Koshizuka & Oka 1996).

    Not used in the time step; it is the consistency check of the gradient model in the tests.
    """
    return _gradient(x, f, indptr, indices, re, n0, n_rows, False, _REF_SELF, kc)


@numba.njit(cache=True)
def asymmetry(x, indptr, indices, re, n0, n_rows, kc=0.0):
    """|<F>_i| with <F>_i = D / n0 sum_j (r_i - r_j) / |r_i - r_j| W(r_ij)  (eq. 8, Zhang & Wan)."""
    return density_asymmetry(x, indptr, indices, re, n0, n_rows, kc)[1]


@numba.njit(cache=True)
def collision(x, u, movable, indptr, indices, dist, restitution, n_rows):
    """Collision guard (Koshizuka et al. 1998; Lee et al. 2011): velocity change of rows i.

    For a movable particle i and any j closer than ``dist`` and approaching, the approaching
    normal relative velocity is reduced to ``restitution`` times itself; momentum is shared
    equally with a movable j, and taken entirely by i against a fixed or prescribed j.
    Pairwise and order-independent, so every rank computes the same change for its particles.
    """
    du = np.zeros((n_rows, 2))
    d2 = dist * dist
    for i in range(n_rows):
        if not movable[i]:
            continue
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = _offset(x, i, j)
            r2 = dx * dx + dy * dy
            if r2 >= d2 or r2 == 0.0:
                continue
            r = np.sqrt(r2)
            nx = dx / r
            ny = dy / r
            vn = (u[i, 0] - u[j, 0]) * nx + (u[i, 1] - u[j, 1]) * ny
            if vn <= 0.0:
                continue
            share = 0.5 if movable[j] else 1.0
            dv = share * (1.0 + restitution) * vn
            du[i, 0] -= dv * nx
            du[i, 1] -= dv * ny
    return du


@numba.njit(cache=True)
def surface_flags(n, fabs, is_ppe, n0, f0, n_low, n_high, asym):
    """Free surface (Zhang & Wan 2012, eq. 8-10 with a number-density pre-screen).

    Surface if n < n_low n0, or n < n_high n0 and |F| > asym |F|0.  Only PPE particles
    (fluid, wall, body wall) are tested; the others are never surface.
    """
    out = np.zeros(n.shape[0], np.bool_)
    for i in range(n.shape[0]):
        if not is_ppe[i]:
            continue
        if n[i] < n_low * n0:
            out[i] = True
        elif n[i] < n_high * n0 and fabs[i] > asym * f0:
            out[i] = True
    return out


@numba.njit(cache=True)
def wall_pressure(x, p, kind, fluid, walls, indptr, indices, re, gx, gy, n_rows, kc=0.0):
    """Pressure of wall particles (kind in ``walls``) kept out of the PPE, from the fluid
    around them (Adami, Hu & Adams 2012, eq. 27, body acceleration 0):

        p_w = max(0, sum_f W_wf (p_f + rho g . (r_w - r_f)) / sum_f W_wf),

    (gx, gy) = rho g; f over neighbours of kind ``fluid``; 0 where no fluid is within re (a dry
    wall).  This is a Neumann wall, dp/dn = rho g . n, to first order.
    Returns p for rows i < n_rows (other rows keep p)."""
    out = p[:n_rows].copy()
    for i in range(n_rows):
        if not walls[kind[i]]:
            continue
        sw = 0.0
        sp = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != fluid:
                continue
            dx, dy = _offset(x, i, j)
            w = _w(np.sqrt(dx * dx + dy * dy), re, kc)
            if w > 0.0:
                sw += w
                sp += w * (p[j] - gx * dx - gy * dy)
        out[i] = max(0.0, sp / sw) if sw > 0.0 else 0.0
    return out


@numba.njit(cache=True)
def slip_velocity(x, u, kind, fluid, indptr, indices, re, n_rows, kc=0.0, sx=0.0, sy=0.0):
    """Boundary velocity as the PPE source's divergence sees it: a free-slip wall.

    For a wall, body or dummy particle i (kind != fluid), with n_i the unit normal away from
    the solid, sum_j W (r_i - r_j) over the solid neighbours, and u~ the W-average of the fluid
    velocity within re:

        u_i <- u_i + (I - n_i n_i) (u~ - u_i),

    the wall keeps its own normal velocity and takes the fluid's tangential one.  The wall
    particles' own tangential velocity relative to the fluid is slip, not compression: with it
    the discrete divergence next to a wall the fluid slides along oscillates with the wall
    particles' spacing, and the source turns that into pressure of order rho u_slip l0 / dt.
    (sx, sy) = s adds (s . n_i) n_i: a normal velocity the divergence is not to count as
    compression (``parmps.neumann``).
    Fluid rows, and boundary rows without fluid or without a normal, keep u."""
    out = u[:n_rows].copy()
    for i in range(n_rows):
        if kind[i] == fluid:
            continue
        nx = 0.0
        ny = 0.0
        sw = 0.0
        ux = 0.0
        uy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = _offset(x, i, j)
            w = _w(np.sqrt(dx * dx + dy * dy), re, kc)
            if w <= 0.0:
                continue
            if kind[j] == fluid:
                sw += w
                ux += w * u[j, 0]
                uy += w * u[j, 1]
            else:
                nx -= w * dx
                ny -= w * dy
        nn = np.hypot(nx, ny)
        if sw <= 0.0 or nn <= 0.0:
            continue
        nx /= nn
        ny /= nn
        tx = ux / sw - u[i, 0]
        ty = uy / sw - u[i, 1]
        tn = tx * nx + ty * ny - sx * nx - sy * ny
        out[i, 0] = u[i, 0] + tx - tn * nx
        out[i, 1] = u[i, 1] + ty - tn * ny
    return out


@numba.njit(cache=True)
def dummy_pressure(x, p, kind, wall_of, indptr, indices, re, rho_g, n_rows, kc=0.0):
    """Pressure of dummy particles, extrapolated from the wall particles of their own boundary:

        p_d = max(0, sum_w W_dw (p_w + rho g (y_w - y_d)) / sum_w W_dw),

    w over neighbours with kind == wall_of[kind_d] (tank dummies take tank walls, body dummies
    body walls).  Dummies then enter the pressure gradient like any neighbour: leaving them out
    would bias it wherever the support is cut (a hydrostatic column near the floor loses tens
    of percent).
    Returns p for rows i < n_rows (non-dummy rows keep p).
    """
    out = p[:n_rows].copy()
    for i in range(n_rows):
        wk = wall_of[kind[i]]
        if wk < 0:
            continue
        sw = 0.0
        sp = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != wk:
                continue
            w = _w(np.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2), re, kc)
            if w > 0.0:
                sw += w
                sp += w * (p[j] + rho_g * (x[j, 1] - x[i, 1]))
        out[i] = max(0.0, sp / sw) if sw > 0.0 else 0.0
    return out


@numba.njit(cache=True)
def gradient_min(x, p, indptr, indices, re, n0, n_rows, kc=0.0):
    """<grad p>_i = D / n0 sum_j (p_j - p^_i) r_ij / |r_ij|^2 W(r_ij), p^_i = min of p over i's
    neighbours within re (and p_i) (Koshizuka & Oka 1996): repulsive, consistent for linear p."""
    return _gradient(x, p, indptr, indices, re, n0, n_rows, False, _REF_MIN, kc)


# What the gradients subtract from p_j: the neighbourhood minimum, p_i, or -p_i.
_REF_MIN, _REF_SELF, _REF_MINUS_SELF = 0, 1, 2
# det M / (tr M)^2 below which the renormalisation is left out (1/4 for an isotropic M).
CORRECTION_DET = 0.05


@numba.njit(cache=True)
def _gradient(x, p, indptr, indices, re, norm, n_rows, kernel, ref, kc=0.0):
    """D / norm sum_j (p_j - q_i) r_ij c(r_ij): c = W / r^2, or |W'| / r with ``kernel``;
    q_i = the minimum of p over i and its neighbours within re (_REF_MIN), p_i (_REF_SELF) or
    -p_i (_REF_MINUS_SELF, the (p_i + p_j) form)."""
    out = np.zeros((n_rows, 2))
    for i in range(n_rows):
        if ref == _REF_MIN:
            q = p[i]
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if p[j] < q and np.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2) < re:
                    q = p[j]
        elif ref == _REF_SELF:
            q = p[i]
        else:
            q = -p[i]
        gx = 0.0
        gy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx, dy = _offset(x, i, j)
            r2 = dx * dx + dy * dy
            if kernel:
                r = np.sqrt(r2)
                if r < re and r > 0.0:
                    c = (p[j] - q) * _dw(r, re, kc) / r
                    gx += c * dx
                    gy += c * dy
            else:
                w = _w(np.sqrt(r2), re, kc)
                if w > 0.0:
                    c = (p[j] - q) / r2 * w
                    gx += c * dx
                    gy += c * dy
        out[i, 0] = 2.0 / norm * gx
        out[i, 1] = 2.0 / norm * gy
    return out
