"""A Neumann wall inside the PPE ([mps] wall_pressure = "neumann").

Tank walls, body walls and their dummies are unknowns of the PPE whose rows state the wall
extrapolation of Adami, Hu & Adams (2012, eq. 27) instead of a Laplacian:

    wall w:   p_w - sum_f a_wf p_f = sum_f a_wf q . (r_w - r_f),   a_wf = W_wf / sum_f W_wf
    dummy d:  p_d - sum_w a_dw p_w = sum_w a_dw q . (r_d - r_w)
    q = rho (g - a_wall)

(f the fluid neighbours within re_n, w the walls of the dummy's own boundary within re_lap, as
in ``operators.wall_pressure`` and ``operators.dummy_pressure``; a wall with no fluid near it
is dry, p = 0; a_wall = 0 for the tank, a body at constant velocity and a free body, whose
acceleration, a step late, would act as extra added mass on the explicit coupling). The fluid
rows then see the same wall and dummy pressures in their Laplacian as the correction's gradient
does afterwards. With the extrapolation done after the solve ("extrapolated") the fluid rows
leave the walls out, a homogeneous Neumann condition, while the gradient sees the hydrostatic
wall pressure: the two disagree by rho g . n, and still water next to a floor keeps half of g
dt of its fall every step.

The wall's velocity enters through the source's divergence (free slip: the wall's normal
velocity, the fluid's tangential one, ``operators.slip_velocity``), less the normal velocity
dt q / rho . n n the condition above already accounts for: counted in both, still water
released from rest is pushed up by 1.6 rho g in its first step.  (Imposing the projection's
own condition dp/dn = rho / dt (u* - u_w) . n instead turns the O(l0) error of a fluid velocity
read near the wall into a pressure of order rho u l0 / dt: +260 % on the 45 deg wedge.)

The matrix is no longer symmetric (the extrapolation rows are not the transpose of the fluid
rows' wall columns), so the solver runs FGMRES with BoomerAMG.  Rows are scaled by the fluid
rows' full diagonal so that the residual weighs both kinds alike.  Every neighbour needed is
in the step's list (re_n and re_lap are within its radius), so the halo is unchanged.

Above the water line ([mps] solids_above_water) a wall or dummy is left out as air
(``air_solids``), kept with the extrapolation's linear continuation ("continued"), or weighed
by its ``presence`` between the two ("blended"), so that the corner where the surface meets a
wall does not switch as the water line passes a wall particle.
"""
from __future__ import annotations

import numba
import numpy as np

from .geometry import BODY, BODY_DUMMY, DUMMY, FLUID, WALL
from .kernel import w as _w
from .pperows import sort_row

#: For each kind code, the kind its extrapolation row reads (-1: a Laplacian row).
SOURCE_OF = np.array([-1 if k == FLUID else FLUID if k in (WALL, BODY)
                      else WALL if k == DUMMY else BODY for k in range(5)], np.int64)
assert SOURCE_OF[BODY_DUMMY] == BODY

#: ``solved`` code of ``pperows.ppe_rows`` for a row that is not a Laplacian but is an
#: unknown (its column stays in the neighbours' rows).
EXTRAPOLATED = 2
#: ``solved`` code of a wall or dummy above the water: left out of every row (``air_solids``).
AIR = 3
#: A solid whose fluid neighbours all lie more than this many spacings below it (along q) is
#: above the water.
AIR_DEPTH = 0.5


def radius_of_kind(re_n: float, re_lap: float) -> np.ndarray:
    """Radius of each kind's extrapolation: re_n for walls (from the fluid), re_lap for dummies
    (from their walls, as ``operators.dummy_pressure``)."""
    return np.array([0.0 if s < 0 else re_n if s == FLUID else re_lap for s in SOURCE_OF])


@numba.njit(cache=True)
def extrapolation_rows(x, kind, grow, solved, indptr, indices, re_of, q_of, scale, n_rows,
                       kc=0.0, presence=None):
    """CSR (global columns, sorted) of the extrapolation rows of the owned PPE particles with
    SOURCE_OF[kind] >= 0, in row order, times ``scale``, their right-hand sides b, and for
    every owned PPE row whether it is one of them.

    q_of[k] is the pressure gradient rho (g - a) the boundary of wall kind k imposes (a dummy
    row takes its walls').  A neighbour j of the source kind within re_of[kind_i] enters the
    weights; it is a column only if solved[j] (a free-surface neighbour has p = 0).
    """
    n_ppe = 0
    n_ext = 0
    cap = 0             # these rows' neighbours bound their entries: not the whole list's
    for i in range(n_rows):
        if grow[i] >= 0:
            n_ppe += 1
            if SOURCE_OF[kind[i]] >= 0:
                n_ext += 1
                cap += indptr[i + 1] - indptr[i] + 1
    take = np.zeros(n_ppe, np.bool_)
    ip = np.zeros(n_ext + 1, np.int32)
    cols = np.empty(cap, np.int32)
    vals = np.empty(cap)
    b = np.zeros(n_ext)
    r = 0
    e = 0
    pos = 0
    for i in range(n_rows):
        if grow[i] < 0:
            continue
        src = SOURCE_OF[kind[i]]
        if src < 0:
            r += 1
            continue
        take[r] = True
        r += 1
        if solved[i] == AIR:           # a solid above the water (``air_solids``): p = 0
            cols[pos] = grow[i]
            vals[pos] = scale
            pos += 1
            e += 1
            ip[e] = pos
            continue
        re = re_of[kind[i]]
        wk = kind[i] if src == FLUID else src             # the wall kind whose q applies
        qx = q_of[wk, 0]
        qy = q_of[wk, 1]
        start = pos
        cols[pos] = grow[i]
        vals[pos] = scale
        pos += 1
        sw = 0.0
        sb = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != src or solved[j] == AIR:
                continue
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            w = _w(np.sqrt(dx * dx + dy * dy), re, kc)
            if presence is not None and src != FLUID:
                w *= presence[j]
            if w <= 0.0:
                continue
            sw += w
            sb -= w * (qx * dx + qy * dy)          # q . (r_i - r_j)
            if solved[j] and grow[j] >= 0:
                cols[pos] = grow[j]
                vals[pos] = -w
                pos += 1
        if sw > 0.0:
            for a in range(start + 1, pos):
                vals[a] *= scale / sw
            b[e] = scale * sb / sw
        sort_row(cols, vals, start, pos)
        e += 1
        ip[e] = pos
    return ip, cols[:pos].copy(), vals[:pos].copy(), b, take


@numba.njit(cache=True, inline="always")
def height_above_fluid(x, kind, indptr, indices, i, re, qx, qy, qn, r1, pen, lx=0.0, ly=0.0):
    """min over the fluid f within re of solid i of q^ . (r_f - r_i - l) + pen max(0, (r_if -
    r1) / (re - r1))^2 (q^ = q / qn, down; l = (lx, ly) moves the reference point from r_i to
    where fluid touching the solid's surface would sit): i's height above the highest fluid
    near it, the fluid from r1 on counting with a penalty rising to ``pen`` at re (none with
    pen = 0); inf if no fluid lies within re."""
    h = np.inf
    for k in range(indptr[i], indptr[i + 1]):
        j = indices[k]
        if kind[j] != FLUID:
            continue
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        r2 = dx * dx + dy * dy
        if r2 >= re * re:
            continue
        up = (qx * (dx - lx) + qy * (dy - ly)) / qn
        if pen > 0.0:
            ramp = max(0.0, (np.sqrt(r2) - r1) / (re - r1))
            up += pen * ramp * ramp
        h = min(h, up)
    return h


@numba.njit(cache=True)
def air_solids(x, kind, indptr, indices, re, q_of, depth, n_rows, lift):
    """Owned walls and dummies above the water: some fluid lies within re, all of it more
    than ``depth`` below them along q = rho (g - a) of their boundary (none with q = 0),
    measured from r_i + lift_i: for a body's solids the point half a spacing outside the
    outline straight out from them, where the fluid touching it sits, so that a flat bottom
    with fluid only below it is wet (0 for the tank's: their water line is the question).

    The fluid rows, the dummies' rows and the correction's gradient leave them out, so that a
    fluid particle at the waterline sees the air above it as missing on both sides of the wall
    (the free-surface ghosts of ``pperows.ppe_rows`` then cover it as on a flat surface).
    Kept, the wall column above the water counts as present with the extrapolation's linear
    continuation (a negative pressure, clipped to 0 for the gradient): the corner row is then
    neither a flat-surface row nor consistent with the gradient."""
    out = np.zeros(n_rows, np.bool_)
    for i in range(n_rows):
        src = SOURCE_OF[kind[i]]
        if src < 0:
            continue
        wk = kind[i] if src == FLUID else src
        qx = q_of[wk, 0]
        qy = q_of[wk, 1]
        qn = np.hypot(qx, qy)
        if qn <= 0.0:
            continue
        h = height_above_fluid(x, kind, indptr, indices, i, re, qx, qy, qn, re, 0.0,
                               lift[i, 0], lift[i, 1])
        out[i] = h < np.inf and h > depth
    return out


#: [mps] solids_above_water = "blended": a wall's presence falls from 1 to 0 as its height
#: above the water goes from 0 to this many spacings.
BLEND_SPACINGS = 1.0
#: Fluid this many spacings or more from a wall counts for its height with a penalty (up to
#: 4 l0 at the radius), so that a fluid particle entering the radius changes nothing at once.
#: Nearer fluid counts in full, as for ``air_solids``: a wall facing down (a keel, a flat
#: bottom) is wet through the fluid beside it at its own height, not only the fluid below.
BLEND_NEAR = 3.0


@numba.njit(cache=True)
def presence(x, kind, indptr, indices, re, q_of, l0, n_rows):
    """Each owned tank wall's presence in its fluid neighbours' rows ([mps] solids_above_water
    = "blended"; 1 for every other row, dummies get theirs from ``dummy_presence``, a body's
    walls keep the "air" rule: a free hull released above its draft lost its whole pressure
    within 0.23 s with them blended, twenty-third session): 1 for walls
    with q = 0 or no fluid within re, else clip(1 - h / (BLEND_SPACINGS l0), 0, 1) with h the
    wall's height above the water,

        h_i = min_f [q^ . (r_f - r_i) + 4 l0 max(0, (r_if - r1) / (re - r1))^2],  r1 = BLEND_NEAR l0

    over the fluid within re (q^ = q / |q|, down): 0 level with the fluid beside it.  On a
    lattice at rest this is 1 or 0 exactly where ``air_solids`` says present or air (a wall
    level with the top fluid row, and one a spacing above it with the top row at 1.41 l0), so
    still water is the same; as the water line climbs a wall the next particle comes in
    continuously instead of at once."""
    out = np.ones(n_rows)
    for i in range(n_rows):
        if kind[i] != WALL:            # tank walls only: a body keeps ``air_solids``
            continue
        qx = q_of[kind[i], 0]
        qy = q_of[kind[i], 1]
        qn = np.hypot(qx, qy)
        if qn <= 0.0:
            continue
        h = height_above_fluid(x, kind, indptr, indices, i, re, qx, qy, qn,
                               BLEND_NEAR * l0, 4.0 * l0)
        if h < np.inf:
            f = 1.0 - h / (BLEND_SPACINGS * l0)
            out[i] = 0.0 if f < 1e-9 else 1.0 if f > 1.0 - 1e-9 else f   # (round-off at rest)
    return out


@numba.njit(cache=True)
def dummy_presence(x, kind, phi, indptr, indices, n_rows):
    """``presence`` of the owned dummies: that of the nearest wall of their own boundary in
    their neighbour list (the wall row in front of them; walls and dummies do not move
    relative to each other, so the choice never switches); phi of the walls covers rows and
    halo, the other rows keep theirs."""
    out = phi[:n_rows].copy()
    for i in range(n_rows):
        src = SOURCE_OF[kind[i]]
        if src < 0 or src == FLUID:
            continue
        best = np.inf
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != src:
                continue
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            r2 = dx * dx + dy * dy
            if r2 < best:
                best = r2
                out[i] = phi[j]
    return out


@numba.njit(cache=True)
def dry_solids(x, kind, solved, indptr, indices, re_of, n_rows):
    """Owned walls and dummies that are dry but seen by the fluid ([mps] dry_solids = "air"):
    a wall with no fluid within re_n that is not already AIR, a dummy none of whose own walls
    within re_lap is wet (``solved`` of the walls, owned and halo, already says AIR for the dry
    ones).  Kept, a dry solid is a present neighbour at p = 0 in the fluid's Laplacian (its
    extrapolation row has no weights): a Dirichlet point on the body above the spray root."""
    out = np.zeros(n_rows, np.bool_)
    for i in range(n_rows):
        src = SOURCE_OF[kind[i]]
        if src < 0 or solved[i] == AIR:
            continue
        re = re_of[kind[i]]
        wet = False
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != src or solved[j] == AIR:
                continue
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            if dx * dx + dy * dy < re * re:
                wet = True
                break
        out[i] = not wet
    return out


@numba.njit(cache=True)
def without(indptr, indices, drop, n_rows):
    """The CSR neighbour list of rows i < n_rows with the neighbours j where drop[j] removed."""
    ptr = np.zeros(n_rows + 1, np.int64)
    out = np.empty(indptr[n_rows], indices.dtype)
    pos = 0
    for i in range(n_rows):
        for k in range(indptr[i], indptr[i + 1]):
            if not drop[indices[k]]:
                out[pos] = indices[k]
                pos += 1
        ptr[i + 1] = pos
    return ptr, out[:pos].copy()
