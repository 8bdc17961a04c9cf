"""The body is impermeable: fluid that has passed its wall layer is put back on its outline.

Why: the original (lattice-selected) arrangement of a slanted side is a staircase whose
columns stand one spacing apart; a fluid particle midway between two columns is 0.5 l0 from
each, where the collision guard does not act, and with no density term in the PPE source
(the consistent scheme's gamma = 0) nothing pushes it out.  The body then slides past it:
the paper's 30 deg set-up with the lattice arrangement carried fluid into the wedge's empty
interior from t = 0.02-0.04 s and blew up there at 0.067 s (a particle at 15 m/s).

Rule, after the correction and with the body at its new place: a fluid particle deeper inside
the outline than the wall layer's line (``TRIGGER`` l0: the uniform arrangement's wall layer
lies 0.5 l0 inside the outline, the lattice's occupies depths 0 .. 1 l0) is moved back onto
the outline's nearest point (along its nearest edge's outward normal, or to the vertex of a
concave corner), and its velocity relative to the body loses the part pointing into it (a
perfectly inelastic contact; the tangential part is kept).  Fluid never gets that deep in
the uniform arrangement (the collision guard keeps it 0.5 l0 from the wall particles), so
its runs are unchanged bit for bit.

The lattice arrangement returns fluid from ``TRIGGER_LATTICE`` l0 instead.  Its staircase has
notches between the columns, each reaching about 1 l0 into the outline.  With the renormalised
divergence and the density relaxation, a fluid particle pressed into one (the paper's 30 deg
set-up: 0.4 l0 deep, 0.68 l0 from a wall point, 348 kPa) blew up at step 44.  The outline
itself (trigger 0) is too tight: a particle put back there can land next to a wall point at
depth ~0, and one was thrown off at 8.2 m/s.  A trigger of 0.2 l0 ran without either.
"""
from __future__ import annotations

import numpy as np

from .geometry import inside_polygon, is_convex, nearest_on_outline, polygon_edges

#: Depth inside the outline, in l0, past which a fluid particle is returned to it.
TRIGGER = 0.5
#: The same for the lattice (staircase) arrangement, whose notches reach 1 l0 inside.
TRIGGER_LATTICE = 0.2


def trigger_depth(arrangement: str) -> float:
    """The return depth, in l0, of a body with this [wedge] arrangement."""
    return TRIGGER_LATTICE if arrangement == "lattice" else TRIGGER


def keep_out(x: np.ndarray, u: np.ndarray, fluid: np.ndarray, outline: np.ndarray,
             v_body: np.ndarray, l0: float, trigger: float = TRIGGER
             ) -> tuple[np.ndarray, np.ndarray, int]:
    """(x, u, count): positions and velocities with the fluid rows deeper than ``trigger`` l0
    inside the counter-clockwise ``outline`` put back on it (module docstring); the arrays
    are new only when something moved."""
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    near = fluid & np.all((x > lo) & (x < hi), axis=1)      # cheap pre-selection by box
    if not near.any():
        return x, u, 0
    if not is_convex(outline):
        return _keep_out_general(x, u, near, outline, v_body, trigger * l0)
    a, _, n_out, _ = polygon_edges(outline)
    idx = np.flatnonzero(near)
    dist = -((x[idx, None, :] - a[None]) * n_out[None]).sum(axis=2)   # inward distance per edge
    depth = dist.min(axis=1)
    deep = depth > trigger * l0
    if not deep.any():
        return x, u, 0
    rows = idx[deep]
    n = n_out[dist[deep].argmin(axis=1)]
    return _put_back(x, u, rows, x[rows] + depth[deep, None] * n, n, v_body)


def _put_back(x, u, rows, onto, n, v_body):
    """New arrays with x[rows] moved onto ``onto`` and the part of u[rows] relative to the
    body along -n (into it) removed; the count moved."""
    x, u = x.copy(), u.copy()
    x[rows] = onto
    un = ((u[rows] - v_body) * n).sum(axis=1)
    u[rows] -= np.minimum(un, 0.0)[:, None] * n
    return x, u, len(rows)


def _keep_out_general(x, u, near, outline, v_body, reach):
    """``keep_out`` for a non-convex outline: the nearest point of the outline (on an edge or
    at a concave corner's vertex) is where a deep particle goes, the direction to it the
    normal."""
    idx = np.flatnonzero(near)
    idx = idx[inside_polygon(x[idx], outline)]
    q, depth = nearest_on_outline(x[idx], outline)
    deep = depth > reach
    if not deep.any():
        return x, u, 0
    rows = idx[deep]
    return _put_back(x, u, rows, q[deep], (q[deep] - x[rows]) / depth[deep, None], v_body)
