"""Initial particle arrangement: tank walls, water blocks and a rigid polygonal body (a wedge, or
any simple polygon given by ``[wedge] outline``, convex or not).

Particle kinds (the ``kind`` field, also written to HDF5):

    0 FLUID       water
    1 WALL        tank wall, pressure solved in the PPE
    2 DUMMY       tank dummy, completes number density / Laplacian support, not in the PPE
    3 BODY        body wall, pressure solved in the PPE, carries the force
    4 BODY_DUMMY  body dummy

All particles sit on the lattice ((i + 1/2) l0, (j + 1/2) l0) with the tank's inner corner at the
origin, except the body in the "uniform" and "mirrored" arrangements, whose layers run parallel
to its sides.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import Case

FLUID, WALL, DUMMY, BODY, BODY_DUMMY = 0, 1, 2, 3, 4
KIND_NAMES = {FLUID: "fluid", WALL: "wall", DUMMY: "dummy", BODY: "body", BODY_DUMMY: "body_dummy"}


def wedge_outline(apex: tuple[float, float], deadrise_deg: float, height: float) -> np.ndarray:
    """Triangle apex -> right knuckle -> left knuckle (counter-clockwise)."""
    ax, ay = apex
    half = height / math.tan(math.radians(deadrise_deg))
    return np.array([[ax, ay], [ax + half, ay + height], [ax - half, ay + height]])


def heeled_wedge_outline(apex: tuple[float, float], deadrise_deg: float, height: float,
                         heel_deg: float) -> np.ndarray:
    """``wedge_outline`` turned by heel_deg counter-clockwise about the apex (the same array
    for no heel, so the upright particles are bit for bit those of before)."""
    poly = wedge_outline(apex, deadrise_deg, height)
    if not heel_deg:
        return poly
    a = math.radians(heel_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return poly[0] + (poly - poly[0]) @ rot.T


def body_outline(case: Case, apex=None) -> np.ndarray:
    """The body's outline (CCW, vertex 0 the apex) with its apex at ``apex`` (the case's own
    position when None): the wedge preset (``heeled_wedge_outline``), or ``[wedge] outline``,
    given relative to the apex, turned by the heel about it."""
    w = case.wedge
    ref = tuple(w.apex) if apex is None else tuple(apex)
    if not w.outline:
        return heeled_wedge_outline(ref, w.deadrise_deg, case.wedge_height(), w.heel_deg)
    poly = np.asarray(w.outline, float)
    if w.heel_deg:
        a = math.radians(w.heel_deg)
        poly = poly @ np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]).T
    return np.asarray(ref, float) + poly


def side_path(case: Case, outline: np.ndarray, side: str) -> np.ndarray:
    """The outline from the apex (vertex 0) up one side: the wedge's apex and knuckle; for an
    ``[wedge] outline``, forward through its vertices for "right" (backward for "left") to the
    first of the greatest height in the case's upright outline, the vertices then taken from
    ``outline`` (the body as placed, heeled or not)."""
    n = len(outline)
    if not case.wedge.outline:
        return outline[[0, 1 if side == "right" else 2]]
    order = np.arange(n) if side == "right" else np.r_[0, np.arange(n - 1, 0, -1)]
    y = np.asarray(case.wedge.outline)[order, 1]
    return outline[order[:int(np.argmax(y >= y.max())) + 1]]


def point_along(path: np.ndarray, s: float) -> np.ndarray:
    """The point at arc length s along a polyline (on its last segment's line beyond it)."""
    seg = np.diff(path, axis=0)
    length = np.linalg.norm(seg, axis=1)
    start = np.r_[0.0, np.cumsum(length)[:-1]]
    k = min(int(np.searchsorted(start, s, side="right")) - 1, len(seg) - 1)
    return path[k] + (s - start[k]) * (seg[k] / np.linalg.norm(seg[k]))


def polygon_edges(poly: np.ndarray):
    """Edge start points, unit tangents, outward unit normals and lengths of a CCW polygon."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    d = b - a
    length = np.linalg.norm(d, axis=1)
    t = d / length[:, None]
    n_out = np.stack([t[:, 1], -t[:, 0]], axis=1)   # right of the tangent for CCW = outward
    return a, t, n_out, length


def area_below(poly: np.ndarray, level: float) -> float:
    """Area (m^2) of the polygon below the line y = level: the polygon clipped to the half-plane
    (Sutherland & Hodgman 1974) and measured by the shoelace formula; any simple polygon."""
    below = poly[:, 1] <= level
    nxt = np.roll(poly, -1, axis=0)
    pts = []
    for a, b, ina, inb in zip(poly, nxt, below, np.roll(below, -1)):
        if ina:
            pts.append(a)
        if ina != inb:      # the edge crosses the line: keep the crossing point
            f = (level - a[1]) / (b[1] - a[1])
            pts.append(a + f * (b - a))
    if len(pts) < 3:
        return 0.0
    q = np.array(pts)
    x, y = q[:, 0], q[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _turns(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(turn, d): the cross product of edge i and edge i + 1 (> 0: a left turn at vertex
    i + 1) and the edge vectors d_i = poly[i + 1] - poly[i]."""
    d = np.roll(poly, -1, axis=0) - poly
    e = np.roll(d, -1, axis=0)
    return d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0], d


def is_convex(poly: np.ndarray) -> bool:
    """True when the CCW polygon turns left (or goes straight) at every vertex."""
    turn, d = _turns(poly)
    return bool(np.all(turn >= -1e-12 * np.einsum("ij,ij->i", d, d)))


def polygon_depth(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Signed depth inside a CCW polygon (negative outside).  Convex: the minimum over edges of
    the inward distance to the edge's line (the distance to the outline inside); otherwise the
    distance to the nearest edge segment, signed by the crossing-number test."""
    if is_convex(poly):
        a, _, n_out, _ = polygon_edges(poly)
        dist = -((points[:, None, :] - a[None, :, :]) * n_out[None, :, :]).sum(axis=2)
        return dist.min(axis=1)
    _, dist = nearest_on_outline(points, poly)
    return np.where(inside_polygon(points, poly), dist, -dist)


def inside_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Crossing-number test: True for points strictly inside the simple polygon."""
    a = poly[None, :, :]
    b = np.roll(poly, -1, axis=0)[None, :, :]
    px, py = points[:, None, 0], points[:, None, 1]
    up = (a[..., 1] <= py) != (b[..., 1] <= py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = a[..., 0] + (py - a[..., 1]) * (b[..., 0] - a[..., 0]) / (b[..., 1] - a[..., 1])
    return (np.count_nonzero(up & (px < xc), axis=1) % 2) == 1


def _edge_feet(points: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(foot, d2): each point's nearest point on each edge segment (N, E, 2) and the squared
    distance to it (N, E)."""
    a, t, _, length = polygon_edges(poly)
    s = np.clip(((points[:, None, :] - a[None]) * t[None]).sum(axis=2), 0.0, length[None])
    foot = a[None] + s[..., None] * t[None]
    return foot, ((points[:, None, :] - foot) ** 2).sum(axis=2)


def nearest_on_outline(points: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, d): each point's nearest point on the polygon's outline (N, 2) and its distance."""
    foot, d2 = _edge_feet(points, poly)
    e = d2.argmin(axis=1)
    rows = np.arange(len(points))
    return foot[rows, e], np.sqrt(d2[rows, e])


def simple_polygon_problem(poly: np.ndarray) -> str:
    """'' for a simple counter-clockwise polygon with edges of non-zero length and no vertex
    on its neighbours' line, else what is wrong with it, in words."""
    n = len(poly)
    if n < 3:
        return "needs at least 3 vertices"
    turn, d = _turns(poly)
    length = np.hypot(d[:, 0], d[:, 1])
    if np.any(length <= 0.0):
        return "has two equal consecutive vertices"
    area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1)
                              - np.roll(poly[:, 0], -1) * poly[:, 1]))
    if area <= 0.0:
        return "must run counter-clockwise (its signed area is not positive)"
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue                       # neighbours through the closing edge
            if _segments_cross(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n]):
                return f"crosses itself (edges {i} and {j})"
    flat = np.flatnonzero(np.abs(turn) <= 1e-9 * length * np.roll(length, -1))
    if flat.size:
        k = (int(flat[0]) + 1) % n
        return f"vertex {k} {poly[k].tolist()} lies on the line of its neighbours: leave it out"
    return ""


def _segments_cross(p1, p2, p3, p4) -> bool:
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    d1, d2 = orient(p3, p4, p1), orient(p3, p4, p2)
    d3, d4 = orient(p1, p2, p3), orient(p1, p2, p4)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and d1 * d2 < 0 and d3 * d4 < 0:
        return True
    def on(a, b, c):                           # c on segment ab (collinear touch)
        return (abs(orient(a, b, c)) <= 1e-14 * max(1.0, np.hypot(*(b - a)) ** 2)
                and min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
                and min(a[1], b[1]) <= c[1] <= max(a[1], b[1]))
    return on(p3, p4, p1) or on(p3, p4, p2) or on(p1, p2, p3) or on(p1, p2, p4)


def inset_polygon(poly: np.ndarray, d: float) -> np.ndarray:
    """The CCW polygon with every edge moved inward by d (same normals), the moved edges
    meeting at their lines' intersections (mitred corners, convex or concave); d small against
    the edges."""
    a, t, n_out, _ = polygon_edges(poly)
    p0 = a - d * n_out                       # a point on each inset edge line
    out = np.empty_like(poly)
    for i in range(len(poly)):
        j = i - 1                            # vertex i joins edges i-1 and i
        if abs(t[j, 0] * t[i, 1] - t[j, 1] * t[i, 0]) < 1e-12:
            out[i] = p0[i]                   # collinear edges: the vertex moves along n
            continue
        m = np.array([t[j], -t[i]]).T
        s = np.linalg.solve(m, p0[i] - p0[j])
        out[i] = p0[j] + s[0] * t[j]
    return out


def _uniform_body(outline: np.ndarray, l0: float, layers: int, wall_layers: int,
                  offset: float = 0.5):
    """Layers parallel to each edge, evenly spaced along it (the paper's improved arrangement).

    The wall layer lies ``offset`` l0 inside the outline, as the tank's wall layer lies half a
    spacing behind the tank face, so the particles' volumes end at the outline.  The force
    weights are the outline's own segment lengths times its outward normals.
    """
    poly = inset_polygon(outline, offset * l0) if offset > 0 else outline
    _, _, _, length_out = polygon_edges(outline)
    a, t, n_out, length = polygon_edges(poly)
    pts, kinds, an = [], [], []
    tree_pts = np.empty((0, 2))
    for k in range(layers):
        for e in range(len(poly)):
            n_seg = max(1, round(length[e] / l0))
            ds = length[e] / n_seg
            ds_out = length_out[e] / n_seg          # outline length per wall particle
            m = np.arange(-layers - 2, n_seg + layers + 3)
            if k == 0:
                m = np.arange(0, n_seg)            # start vertex included, end vertex excluded
            s = m * ds
            cand = a[e] + s[:, None] * t[e] - k * l0 * n_out[e]
            if k > 0:
                depth = polygon_depth(cand, poly)
                cand = cand[np.abs(depth - k * l0) < 0.5 * l0]
            if k > 0 and len(tree_pts) and len(cand):   # the outline itself is kept whole
                from scipy.spatial import cKDTree  # only here: ranks that never build skip it

                dmin, _ = cKDTree(tree_pts).query(cand)
                cand = cand[dmin > 0.6 * l0]
            if len(cand) == 0:
                continue
            w = np.zeros((len(cand), 2))
            if k == 0:
                # Trapezoidal vector area: each outline point carries half of each adjacent segment.
                w[:] = ds_out * n_out[e]
                w[0] = 0.5 * ds_out * n_out[e] + 0.5 * (length_out[e - 1] / max(
                    1, round(length[e - 1] / l0))) * n_out[e - 1]
            pts.append(cand)
            kinds.append(np.full(len(cand), BODY if k < wall_layers else BODY_DUMMY, np.int8))
            an.append(w)
            tree_pts = np.vstack([tree_pts, cand])
    return np.vstack(pts), np.concatenate(kinds), np.vstack(an)


def mirror_axis(poly: np.ndarray) -> float | None:
    """x of the vertical line through vertex 0 (the apex or keel) about which the outline is
    its own mirror image, or None if it is not (to 1e-9 of its size).  Vertex by vertex:
    the mirror image of vertex i of a CCW outline is vertex -i (the mirror reverses the
    order), so a symmetric set of vertices joined in another order does not pass."""
    x0 = poly[0, 0]
    mirrored = np.c_[2.0 * x0 - poly[:, 0], poly[:, 1]]
    tol = 1e-9 * max(1.0, float(np.ptp(poly, axis=0).max()))
    back = mirrored[(-np.arange(len(poly))) % len(poly)]
    return x0 if bool(np.all(np.hypot(*(back - poly).T) <= tol)) else None


def _mirrored(x: np.ndarray, an: np.ndarray, x0: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions and force weights mirrored about the vertical x = x0."""
    return np.c_[2.0 * x0 - x[:, 0], x[:, 1]], an * np.array([-1.0, 1.0])


#: Particles of a mirror-symmetric layout nearer its axis than this many spacings are put on
#: it: their mirror images would lie closer than the layers' 0.6 l0 minimum.
AXIS_SNAP = 0.3


def _mirrored_layout(x: np.ndarray, kind: np.ndarray, an: np.ndarray, x0: float, l0: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The layout's half right of x = x0 and its mirror image, the particles within AXIS_SNAP
    l0 of the axis put on it: one kept where two land within 0.6 l0 of each other (walls
    before dummies; a kept wall carries the force weights of the walls merged into it, so
    they still close the outline), a dummy dropped within 0.6 l0 of a particle off the axis.

    ([wedge] arrangement = "mirrored".)  The edge-by-edge layers pick the dummies where two
    edges meet in edge order, so the uniform layout of a symmetric section is not quite
    symmetric (45 deg, 5 mm: three dummies at the apex up to 0.011 l0 off the axis), a seed
    that the jet root's step-to-step events amplify into a side force of 5-10 % of Fy.
    Mirrored, an upright entry starts symmetric to round-off, which the jet root amplifies
    in turn (45 deg, g = 0: |Fx| / Fy below 3e-8 to 0.09 s at 10 mm, 1.3e-7 to 0.05 s at
    5 mm, then up to 0.08)."""
    from scipy.spatial import cKDTree

    gap = 0.6 * l0
    near = np.abs(x[:, 0] - x0) <= AXIS_SNAP * l0
    right = x[:, 0] > x0 + AXIS_SNAP * l0
    xr = x[right]
    on = np.flatnonzero(near)
    on = on[np.lexsort((x[on, 1], kind[on]))]          # walls (lower codes) first, then by y
    if len(xr) and len(on):       # (the distance to a right particle is that to its image)
        d, _ = cKDTree(xr).query(np.c_[np.full(len(on), x0), x[on, 1]])
        on = on[(d >= gap) | (kind[on] == BODY)]
    kept: list[int] = []
    weight: dict[int, float] = {}
    for i in on:
        host = next((j for j in kept if abs(x[i, 1] - x[j, 1]) < gap), None)
        if host is None:
            kept.append(int(i))
            weight[int(i)] = float(an[i, 1])
        elif kind[i] == BODY:
            weight[host] += float(an[i, 1])
    axis = np.array(sorted(kept), np.int64)
    xa = np.c_[np.full(len(axis), x0), x[axis, 1]]
    ana = np.c_[np.zeros(len(axis)), [weight[int(i)] for i in axis]]
    xl, anl = _mirrored(xr, an[right], x0)
    return (np.vstack([xa, xr, xl]), np.concatenate([kind[axis], kind[right], kind[right]]),
            np.vstack([ana, an[right], anl]))


def _lattice_body(poly: np.ndarray, l0: float, layers: int, wall_layers: int,
                  general: bool = False):
    """Lattice points on or inside the outline (the paper's original, staircase arrangement).
    Each wall point's force weight is its nearest edge's length shared evenly; ``general``
    (an ``[wedge] outline``): nearest by the distance to the edge segment, not its line, and
    an edge no wall point is nearest to given to the wall point nearest its middle."""
    lo = poly.min(axis=0) - l0
    hi = poly.max(axis=0) + l0
    ix = np.arange(math.floor(lo[0] / l0 - 0.5), math.ceil(hi[0] / l0 - 0.5) + 1)
    iy = np.arange(math.floor(lo[1] / l0 - 0.5), math.ceil(hi[1] / l0 - 0.5) + 1)
    gx, gy = np.meshgrid((ix + 0.5) * l0, (iy + 0.5) * l0, indexing="ij")
    cand = np.stack([gx.ravel(), gy.ravel()], axis=1)
    depth = polygon_depth(cand, poly)
    keep = (depth >= -1e-9 * l0) & (depth < layers * l0)
    cand, depth = cand[keep], depth[keep]
    kinds = np.where(depth < wall_layers * l0, BODY, BODY_DUMMY).astype(np.int8)
    # Force weights: each wall point is given to its nearest edge, which shares its length evenly.
    a, t, n_out, length = polygon_edges(poly)
    if not general:
        dist = -((cand[:, None, :] - a[None]) * n_out[None]).sum(axis=2)
    else:                                    # (squared) distance to each edge segment
        dist = _edge_feet(cand, poly)[1]
    nearest = dist.argmin(axis=1)
    an = np.zeros((len(cand), 2))
    outer = kinds == BODY
    for e in range(len(poly)):
        sel = outer & (nearest == e)
        if sel.any():
            an[sel] = length[e] / sel.sum() * n_out[e]
        elif general:      # no wall point nearest this edge: its nearest wall point takes it
            mid = a[e] + 0.5 * length[e] * t[e]
            k = np.flatnonzero(outer)[np.argmin(np.hypot(*(cand[outer] - mid).T))]
            an[k] += length[e] * n_out[e]
    return cand, kinds, an


@dataclass
class InitialState:
    x: np.ndarray
    kind: np.ndarray
    area_normal: np.ndarray     # outward normal times boundary length for BODY particles (m)


def build_particles(case: Case) -> InitialState:
    """All particles of the case at t = 0, ordered by kind groups; gid = index."""
    d = case.domain
    l0 = d.spacing
    nx, ny = round(d.width / l0), round(d.height / l0)    # whole numbers (check_geometry)
    nl = d.wall_layers + d.dummy_layers
    ii, jj = np.meshgrid(np.arange(-nl, nx + nl), np.arange(-nl, ny), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    layer = np.maximum.reduce([-1 - ii, ii - nx, -1 - jj])      # >= 0 outside the tank interior
    pos = np.stack([(ii + 0.5) * l0, (jj + 0.5) * l0], axis=1)
    inside = layer < 0
    in_water = np.zeros(len(pos), bool)
    for b in case.water:
        in_water |= ((pos[:, 0] >= b.x[0]) & (pos[:, 0] < b.x[1])
                     & (pos[:, 1] >= b.y[0]) & (pos[:, 1] < b.y[1]))
    fluid = inside & in_water
    walls = ~inside
    parts_x = []
    parts_k = []
    parts_an = []
    if case.wedge is not None:
        w = case.wedge
        poly = body_outline(case)
        if w.arrangement == "uniform" and w.heel_deg < 0 and not w.outline:
            # the mirror image of the section heeled the other way, so that mirrored heels
            # give mirrored particles (the dummy layers' corner selection follows the edge
            # order, which a mirror reverses)
            up = heeled_wedge_outline(tuple(w.apex), w.deadrise_deg, case.wedge_height(),
                                      -w.heel_deg)
            bx, bk, ban = _uniform_body(up, l0, nl, d.wall_layers, w.wall_offset)
            bx, ban = _mirrored(bx, ban, w.apex[0])
        elif w.arrangement in ("uniform", "mirrored"):
            bx, bk, ban = _uniform_body(poly, l0, nl, d.wall_layers, w.wall_offset)
            if w.arrangement == "mirrored":     # symmetric (casecheck._check_mirrored)
                bx, bk, ban = _mirrored_layout(bx, bk, ban, poly[0, 0], l0)
        else:
            bx, bk, ban = _lattice_body(poly, l0, nl, d.wall_layers, bool(w.outline))
        # Water lattice points inside the body or closer than half a spacing to it give way.
        if not w.outline:
            fluid &= polygon_depth(pos, poly) < -0.5 * l0
        else:       # only near the body: the depth arrays grow with the vertices
            box = np.all((pos > poly.min(axis=0) - l0) & (pos < poly.max(axis=0) + l0), axis=1)
            fluid[box] &= polygon_depth(pos[box], poly) < -0.5 * l0
        parts_x.append(bx)
        parts_k.append(bk)
        parts_an.append(ban)
    wk = np.where(layer[walls] < d.wall_layers, WALL, DUMMY).astype(np.int8)
    x = np.vstack([pos[fluid], pos[walls]] + parts_x)
    kind = np.concatenate([np.full(fluid.sum(), FLUID, np.int8), wk] + parts_k)
    an = np.vstack([np.zeros((fluid.sum() + walls.sum(), 2))] + parts_an)
    return InitialState(x=x, kind=kind, area_normal=an)
