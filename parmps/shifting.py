"""Particle shifting after the correction (Xu, Stansby & Laurence 2009; Lind, Xu, Stansby &
Rogers 2012, J. Comput. Phys. 231, 1499) for the MPS step.

Each fluid particle is moved down the gradient of the particle concentration C,

    dr_i = -D_i grad C_i,     grad C_i = (1 / c0) sum_j |phi'(r_ij)| (r_j - r_i) / r_ij,
    phi(r) = (1 - r / re)^4 (1 + 4 r / re)   (Wendland C2, support re = re_n),

c0 = sum_j phi(r_j) on the lattice (C = 1 there), over every neighbour within re_n (fluid,
walls, body walls and dummies, so a particle that is too close to a wall is pushed off it).
The concentration uses the Wendland kernel, as SPH shifting does, not the MPS kernel: with
the MPS kernel's |W'| (large at r = 0, 0.85 / re at the cut-off) the shift is not restoring
for the square lattice's row-sliding mode (rows displaced alternately along themselves; the
symbol's smallest eigenvalue is -0.44 of its largest, so any A > 0 grows it), with phi it is
neutral (-0.0005), and phi' vanishes at re (no step when a neighbour crosses it).  The
diffusion coefficient D_i is, by ``[mps] shifting_form``:

    "fixed":    D = A l0^2                 (Lind et al. 2012, D = A h^2 with h -> l0),
    "courant":  D = A l0 |u_i| dt          (Skillen et al. 2013, the Courant-limited form:
                                            the shift per unit physical time does not depend
                                            on dt, and particles at rest are not shifted),

with A = ``[mps] shifting`` (0: no shifting).  On a perfect lattice an isolated displaced
particle relaxes by the factor 1 - K D / l0^2 per step (K = ``isolated_rate``, 2.23 at
re_n = 2.1 l0), and the lattice symbol of the shift is ``stability.shift_symbol``.

Free surface (Lind et al. 2012, sec. 3.2): for a particle on the free surface or with a surface
particle within re_n, the component of dr along the surface normal is removed and only the
tangential part is kept, so the surface is not diffused outward.  The normal must not be
grad C itself (dr would then vanish altogether): on the surface it is the direction away from
the particles below it, sum_j W(r_ij) (r_i - r_j) / r_ij over its neighbours j that are not
on the surface; next to the surface the direction to the surface particles within re_n,
sum_j W(r_ij) (r_j - r_i) / r_ij over those.  At the water line on a tank wall (a particle on
or next to the surface with a tank wall or dummy particle within re_n) there is no shift at
all: the wall standing above the water is present where the air beside it is missing, so at
rest the corner particle's shift is not zero, and it grows any small motion of a still tank's
corner (with the Courant form, a corner mode of still water growing at about 17 1/s).  The
body's water line, the jet root, is shifted: there the rule takes away most of what shifting
does for the force (45 deg, 10 mm, g = 0: a coefficient swing of 37 % with it, 21 % without;
projection_candidates.md, fifteenth session).  Wall, body and dummy particles are never
shifted.  The shift is capped at ``MAX_SHIFT`` l0 (and, with ``[mps] shifting_travel_limit``
= k, at k |u_i| dt).

The hydrodynamic fields are carried to the new position by a first-order Taylor step,

    u_i <- u_i + (grad u)_i . dr_i,    (grad u)_i = B_i M_i^{-1},
    M_i = sum_j w_ij r_ij (x) r_ij,     B_i = sum_j w_ij (u_j - u_i) (x) r_ij,   w = |W'| / r,

the renormalised (matrix-corrected) gradient, exact for a linear velocity field on any
arrangement where M_i is invertible (left out where it is near singular).  Each component of
the new u_i is clipped to the range of that component over i and its neighbours: where u is
not linear across the support (a thin jet, its tip), the Taylor step extrapolates, and a jet
particle shifted forward every step was sped up from 3 to 17 m/s within 15 steps (45 deg,
10 mm, A = 4).  A linear field's step never leaves that range while the shifted position
stays inside the neighbours' hull.  The pressure is not
carried: it is solved afresh every step.

With ``[mps] shifting_velocity = "kept"`` the Taylor step is left out: a shifted particle
keeps its velocity, so the shift conserves the momentum and the kinetic energy exactly.  In a
stretching jet the concentration falls towards the tip, every shift points there, and the
Taylor step hands each shifted particle the faster fluid's velocity: about 2e-4 of the jet's
kinetic energy per step (tests/test_projection_candidates.py), and at 45 deg, 5 mm, A = 2 the
fluid ended with 15 % more kinetic energy than the work the body did on it; with the velocity
kept the two agree within 2 % (projection_candidates.md, sixteenth session).
"""
from __future__ import annotations

import numba
import numpy as np

from .kernel import dw as _dw
from .kernel import w as _w

#: Largest shift per step, in l0.
MAX_SHIFT = 0.2


@numba.njit(cache=True, inline="always")
def dphi(r, re):
    """-dphi/dr = 20 r (1 - r / re)^3 / re^2 for r < re, else 0 (Wendland C2 of support re)."""
    s = r / re
    return 20.0 * s * (1.0 - s) ** 3 / re if s < 1.0 else 0.0


def phi_lattice(re_over_l0: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Lattice offsets (l0 = 1), their distances and c0 = sum phi over them."""
    from .kernel import lattice_offsets
    o = lattice_offsets(1.0, re_over_l0)
    r = np.linalg.norm(o, axis=1)
    s = r / re_over_l0
    return o, r, float(((1 - s) ** 4 * (1 + 4 * s)).sum())


def concentration_norm(l0: float, re: float) -> float:
    """c0 = sum_j phi(r_j) over the lattice of spacing l0 within re."""
    return phi_lattice(re / l0)[2]


def isolated_rate(re_over_l0: float = 2.1) -> float:
    """K of an isolated displaced particle on the lattice: grad C = K xi / l0^2."""
    o, r, c0 = phi_lattice(re_over_l0)
    s = r / re_over_l0
    g = 20 * s * (1 - s) ** 3 / re_over_l0
    dg = 20 * ((1 - s) ** 3 - 3 * s * (1 - s) ** 2) / re_over_l0 ** 2
    return float(-(dg + g / r).sum() / 2 / c0)


@numba.njit(cache=True)
def neighbourhood_velocity(x, u, fluid, indptr, indices, re, n_rows):
    """The mean fluid velocity in each row's neighbourhood, (n_rows, 2): the plain average of
    u_j over j = i and its fluid neighbours within re.  The speed |u~_i| drives the Courant
    shift with ``[mps] shifting_speed = "neighbourhood"``: a uniform or linear flow keeps it
    (exact on a symmetric neighbourhood), velocity noise at the particle scale averages out
    (the square lattice's rows sliding alternately along themselves keep 1/13 of their speed,
    a random velocity about 1/sqrt(13) of its RMS)."""
    out = np.zeros((n_rows, 2))
    re2 = re * re
    for i in range(n_rows):
        m = 1.0
        ux = u[i, 0]
        uy = u[i, 1]
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if not fluid[j] or j == i:
                continue
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            if dx * dx + dy * dy >= re2:
                continue
            m += 1.0
            ux += u[j, 0]
            uy += u[j, 1]
        out[i, 0] = ux / m
        out[i, 1] = uy / m
    return out


def _fixed(a: float, l0: float, u: np.ndarray, dt: float) -> np.ndarray:
    """D = A l0^2 (Lind et al. 2012)."""
    return np.full(len(u), a * l0 * l0)


def _courant(a: float, l0: float, u: np.ndarray, dt: float) -> np.ndarray:
    """D = A l0 |u_i| dt (Skillen et al. 2013)."""
    return a * l0 * dt * np.hypot(u[:, 0], u[:, 1])


#: The shifting forms by name: fn(A, l0, u of the owned rows, dt) -> D per row (m^2).
DIFFUSION = {"fixed": _fixed, "courant": _courant}


@numba.njit(cache=True)
def shift(x, u, movable, surface, tank, indptr, indices, re, c0, diff, cap, n_rows,
          taylor=True):
    """(dr, du) of rows i < n_rows: the shift dr_i = -D_i grad C_i (tangential only on and next
    to the free surface, its length capped at ``cap[i]``) and the Taylor correction
    du_i = (grad u)_i . dr_i (module docstring; du = 0 without ``taylor``).  ``movable``
    (fluid), ``surface`` and ``tank`` (tank wall and dummy particles) cover rows and halo;
    ``diff`` and ``cap`` the rows."""
    dr = np.zeros((n_rows, 2))
    du = np.zeros((n_rows, 2))
    for i in range(n_rows):
        if not movable[i]:
            continue
        near = surface[i]
        wet_line = False    # a tank wall or dummy within re_n
        ax = 0.0            # outward normal: away from the interior (on the surface) ...
        ay = 0.0
        tx = 0.0            # ... or toward the surface particles (next to it)
        ty = 0.0
        gx = 0.0
        gy = 0.0
        mxx = 0.0
        mxy = 0.0
        myy = 0.0
        ulo = u[i, 0]       # the neighbourhood's range of u: the Taylor step stays inside it
        uhi = u[i, 0]
        vlo = u[i, 1]
        vhi = u[i, 1]
        bxx = 0.0
        bxy = 0.0
        byx = 0.0
        byy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            r = np.sqrt(dx * dx + dy * dy)
            if r >= re or r == 0.0:
                continue
            c = dphi(r, re) / r
            gx += c * dx
            gy += c * dy
            w = _w(r, re)
            if tank[j]:
                wet_line = True
            if surface[j]:
                near = True
                tx += w * dx / r
                ty += w * dy / r
            else:
                ax -= w * dx / r
                ay -= w * dy / r
            if not taylor:
                continue    # the sums below only feed the Taylor step
            a = _dw(r, re) / r
            mxx += a * dx * dx
            mxy += a * dx * dy
            myy += a * dy * dy
            ulo = min(ulo, u[j, 0])
            uhi = max(uhi, u[j, 0])
            vlo = min(vlo, u[j, 1])
            vhi = max(vhi, u[j, 1])
            ux = u[j, 0] - u[i, 0]
            uy = u[j, 1] - u[i, 1]
            bxx += a * ux * dx
            bxy += a * ux * dy
            byx += a * uy * dx
            byy += a * uy * dy
        gx /= c0
        gy /= c0
        sx = -diff[i] * gx
        sy = -diff[i] * gy
        if near and wet_line:
            continue        # the water line on a tank wall: no shift (module docstring)
        if not surface[i]:
            ax = tx
            ay = ty
        g = np.hypot(ax, ay)
        if near and g > 0.0:
            nx = ax / g
            ny = ay / g
            sn = sx * nx + sy * ny
            sx -= sn * nx
            sy -= sn * ny
        mag = np.hypot(sx, sy)
        if mag > cap[i]:
            sx *= cap[i] / mag
            sy *= cap[i] / mag
        dr[i, 0] = sx
        dr[i, 1] = sy
        det = mxx * myy - mxy * mxy
        if taylor and det > 1e-6 * (mxx + myy) ** 2:
            # grad u = B M^-1, M^-1 = [[myy, -mxy], [-mxy, mxx]] / det
            g00 = (bxx * myy - bxy * mxy) / det
            g01 = (bxy * mxx - bxx * mxy) / det
            g10 = (byx * myy - byy * mxy) / det
            g11 = (byy * mxx - byx * mxy) / det
            du[i, 0] = min(max(u[i, 0] + g00 * sx + g01 * sy, ulo), uhi) - u[i, 0]
            du[i, 1] = min(max(u[i, 1] + g10 * sx + g11 * sy, vlo), vhi) - u[i, 1]
    return dr, du
