"""The tank's side walls as mirrors in the pressure gradient ([mps] tank_wall_gradient =
"mirror", parmps.mirror): the images complete a wall row's support, and the top corner of a
small standing wave follows linear theory where the wall particles' air rule does not."""
import numpy as np
from scipy.spatial import cKDTree
from test_water_line import _corner_error

from parmps.mirror import mirrored_support

L0 = 0.01


def _lattice_by_a_wall():
    """Fluid in 0 < x < 0.2 m, 0 < y < 0.2 m on the lattice, walls and dummies at x < 0; its
    neighbour lists within 2.1 l0 and a hydrostatic pressure."""
    xs, ys = np.arange(-3.5, 20) * L0, np.arange(0.5, 20) * L0
    gx, gy = np.meshgrid(xs, ys)
    x = np.c_[gx.ravel(), gy.ravel()]
    fluid = x[:, 0] > 0.0
    re = 2.1 * L0
    lists = [[j for j in nb if j != i] for i, nb in enumerate(cKDTree(x).query_ball_point(x, re))]
    indptr = np.r_[0, np.cumsum([len(nb) for nb in lists])].astype(np.int64)
    indices = np.concatenate([np.array(nb, np.int64) for nb in lists])
    p = 1000.0 * 9.81 * (0.3 - x[:, 1])
    return x, fluid, re, indptr, indices, p


def test_images_complete_a_wall_rows_support_and_leave_the_rest():
    """A fluid row next to the wall (x = l0 / 2) lists its fluid neighbours and the images
    across x = 0 in place of the walls: the offsets of a full lattice support, each image with
    its source's pressure.  Rows whose support reaches the floor, rows beyond re of the wall
    and the solids keep their lists."""
    x, fluid, re, indptr, indices, p = _lattice_by_a_wall()
    xa, pa, ptr, idx = mirrored_support(x, p, fluid, ~fluid, indptr, indices, re, 1.0, len(x))
    full = sorted((a, b) for a in range(-2, 3) for b in range(-2, 3) if 0 < a * a + b * b <= 4.41)
    for y in (0.055, 0.105, 0.155):
        for xr in (0.005, 0.015):
            i = int(np.flatnonzero(np.hypot(x[:, 0] - xr, x[:, 1] - y) < 1e-9)[0])
            nb = idx[ptr[i]:ptr[i + 1]]
            off = sorted(map(tuple, np.rint((xa[nb] - x[i]) / L0).astype(int)))
            assert off == full
            img = nb[nb >= len(x)]
            assert len(img) > 0
            mirror = np.c_[-xa[img, 0], xa[img, 1]]         # back across x = 0
            src = cKDTree(x).query(mirror)[1]
            np.testing.assert_allclose(mirror, x[src], atol=1e-12)
            np.testing.assert_array_equal(pa[img], p[src])
    same = (~fluid) | (x[:, 1] <= re) | (x[:, 0] >= re)
    for i in np.flatnonzero(same):
        np.testing.assert_array_equal(idx[ptr[i]:ptr[i + 1]], indices[indptr[i]:indptr[i + 1]])


def test_mirror_walls_carry_the_standing_waves_corner(comm_self):
    """The 0.4 m tank's first sloshing mode at 0.5 l0 with the default scheme: the two top corner
    particles' vertical acceleration against the linear mode's, RMS over the first 0.2 s
    relative to omega^2 a.  With the wall particles (the air rule switching the next one in as
    the water climbs) it reads 1.65; with the mirror 0.064 (thirty-third session)."""
    particles = _corner_error(comm_self, "air", mps={})
    mirror = _corner_error(comm_self, "air", mps={"tank_wall_gradient": "mirror"})
    assert mirror <= 0.15
    assert particles >= 5 * mirror
