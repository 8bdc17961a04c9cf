"""Wall models of issue #14 behind [mps] options: the Neumann wall (wall_pressure =
"extrapolated", parmps.operators.wall_pressure) and the free-slip wall velocity in the PPE
source (wall_slip = "free", parmps.operators.slip_velocity)."""
import math

import numpy as np
import pytest

from parmps.geometry import BODY, DUMMY, FLUID, WALL
from parmps.kernel import lattice_constants
from parmps.neighbors import neighbor_lists
from parmps.operators import slip_velocity, wall_pressure

L0 = 0.01
LC = lattice_constants(L0)
RHO, G, H = 1000.0, 9.81, 0.3
IS_WALL = np.array([k in (WALL, BODY) for k in range(5)])


def _floor(nx=24, fluid_rows=8, solid_rows=4, wall_kind=WALL):
    """A flat floor: fluid rows at y = l0, 2 l0, ..., the wall row at y = 0, dummies below."""
    ii, jj = np.meshgrid(np.arange(nx), np.arange(-solid_rows + 1, fluid_rows + 1),
                         indexing="ij")
    x = np.stack([ii.ravel() * L0, jj.ravel() * L0], axis=1).astype(float)
    kind = np.where(x[:, 1] > 0.5 * L0, FLUID,
                    np.where(x[:, 1] > -0.5 * L0, wall_kind, DUMMY)).astype(np.int64)
    return x, kind


def _middle(x, margin=5 * L0):
    return (x[:, 0] > x[:, 0].min() + margin) & (x[:, 0] < x[:, 0].max() - margin)


@pytest.mark.parametrize("wall_kind", [WALL, BODY])
def test_neumann_wall_extrapolates_a_hydrostatic_field_exactly(wall_kind):
    """p_w = sum_f W (p_f + rho g . (r_w - r_f)) / sum_f W is exact for p = rho g (H - y)."""
    x, kind = _floor(wall_kind=wall_kind)
    p = np.where(kind == FLUID, RHO * G * (H - x[:, 1]), 0.0)
    ip, ind = neighbor_lists(x, len(x), LC.re_n, L0)
    out = wall_pressure(x, p, kind, FLUID, IS_WALL, ip, ind, LC.re_n, 0.0, -RHO * G, len(x))
    rows = (kind == wall_kind) & _middle(x)
    assert rows.sum() > 10
    np.testing.assert_allclose(out[rows], RHO * G * (H - x[rows, 1]), rtol=1e-12)
    # fluid and dummy rows keep their values; a wall with no fluid within re reads 0
    np.testing.assert_array_equal(out[kind == FLUID], p[kind == FLUID])
    np.testing.assert_array_equal(out[kind == DUMMY], p[kind == DUMMY])
    dry = kind != FLUID
    out_dry = wall_pressure(x[dry], np.full(dry.sum(), 5.0), kind[dry], FLUID, IS_WALL,
                            *neighbor_lists(x[dry], dry.sum(), LC.re_n, L0), LC.re_n, 0.0,
                            -RHO * G, dry.sum())
    assert np.all(out_dry[kind[dry] == wall_kind] == 0.0)


@pytest.mark.parametrize("angle_deg", [0.0, 30.0])
def test_free_slip_wall_keeps_its_normal_and_takes_the_fluid_tangential_velocity(angle_deg):
    """A floor (rotated by angle_deg) moving at (0.3, -1) under fluid moving at (2, 0.5): the
    wall and dummy rows read the fluid's tangential velocity with their own normal one."""
    x, kind = _floor(solid_rows=6)
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    rot = np.array([[c, -s], [s, c]])
    u = np.where((kind == FLUID)[:, None], [2.0, 0.5], [0.3, -1.0])
    xr, ur = x @ rot.T, u @ rot.T
    ip, ind = neighbor_lists(xr, len(xr), LC.re_lap, L0)
    out = slip_velocity(xr, ur, kind, FLUID, ip, ind, LC.re_lap, len(xr)) @ rot  # back
    wall = (kind == WALL) & _middle(x)
    np.testing.assert_allclose(out[wall], np.tile([2.0, -1.0], (wall.sum(), 1)), atol=1e-12)
    near_dummy = (kind == DUMMY) & _middle(x) & (x[:, 1] > -2.5 * L0)   # fluid within re_lap
    np.testing.assert_allclose(out[near_dummy], np.tile([2.0, -1.0], (near_dummy.sum(), 1)),
                               atol=1e-12)
    np.testing.assert_array_equal(out[kind == FLUID] @ rot.T, ur[kind == FLUID])
    deep = (kind == DUMMY) & (x[:, 1] < -3.5 * L0)      # no fluid within re_lap: unchanged
    assert deep.sum() > 10
    np.testing.assert_allclose(out[deep], u[deep], atol=1e-12)


def test_corrected_gradient_is_the_kernel_one_on_the_lattice_and_exact_at_a_flat_surface():
    """Hydrostatic column p = rho g (y_top - y): the renormalised gradient reads (0, -rho g)
    inside and on the surface row (the kernel gradient reads half of it there), and equals the
    kernel gradient wherever the support is full."""
    from parmps.operators import gradient_corrected, gradient_kernel
    ii, jj = np.meshgrid(np.arange(20), np.arange(12), indexing="ij")
    x = np.stack([ii.ravel() * L0, -jj.ravel() * L0], axis=1).astype(float)   # top row y = 0
    p = RHO * G * (0.0 - x[:, 1])
    ip, ind = neighbor_lists(x, len(x), LC.re_n, L0)
    gc = gradient_corrected(x, p, ip, ind, LC.re_n, LC.m0, len(x))
    gk = gradient_kernel(x, p, ip, ind, LC.re_n, LC.m0, len(x))
    mid = _middle(x)
    inside = mid & (x[:, 1] < -3.5 * L0) & (x[:, 1] > -7.5 * L0)
    surface = mid & (x[:, 1] > -0.5 * L0)
    for rows in (inside, surface):
        np.testing.assert_allclose(gc[rows], np.tile([0.0, -RHO * G], (rows.sum(), 1)),
                                   atol=1e-9 * RHO * G)
    np.testing.assert_allclose(gk[inside], gc[inside], atol=1e-9 * RHO * G)
    np.testing.assert_allclose(gk[surface, 1], -0.5 * RHO * G, rtol=0.05)
