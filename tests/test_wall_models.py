"""Wall models of issue #14 behind [mps] options: the Neumann wall (wall_pressure =
"extrapolated", parmps.operators.wall_pressure) and the free-slip wall velocity in the PPE
source (wall_slip = "free", parmps.operators.slip_velocity)."""
import math

import numpy as np
import pytest

from parmps.geometry import BODY, BODY_DUMMY, DUMMY, FLUID, WALL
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


@pytest.mark.parametrize("wall_kind", [WALL, BODY])
def test_neumann_rows_hold_for_a_linear_pressure_field(wall_kind):
    """Walls and dummies in the PPE ([mps] wall_pressure = "neumann"): the extrapolation rows
    hold exactly for p = rho g (H - y) + c x with q = rho g, scaled, columns sorted; and the
    source's divergence sees the wall's normal velocity less dt g . n (the part q accounts for)
    with the fluid's tangential one."""
    from parmps.neumann import EXTRAPOLATED, SOURCE_OF, extrapolation_rows, radius_of_kind
    x, kind = _floor(wall_kind=wall_kind)
    if wall_kind == BODY:
        kind[kind == DUMMY] = BODY_DUMMY
    re_of = radius_of_kind(LC.re_n, LC.re_lap)
    ip, ind = neighbor_lists(x, len(x), LC.re_lap, L0)
    q_of = np.tile([0.0, -RHO * G], (5, 1))
    grow = np.arange(len(x), dtype=np.int64)
    solved = np.where(SOURCE_OF[kind] >= 0, EXTRAPOLATED, 1).astype(np.int8)
    scale = 7.0
    rp, rc, rv, b, take = extrapolation_rows(x, kind, grow, solved, ip, ind, re_of, q_of,
                                             scale, len(x))
    np.testing.assert_array_equal(take, kind != FLUID)
    p = RHO * G * (H - x[:, 1]) + 300.0 * x[:, 0]
    rows = np.flatnonzero(kind != FLUID)
    lhs = np.array([rv[rp[r]:rp[r + 1]] @ p[rc[rp[r]:rp[r + 1]]] for r in range(len(rows))])
    mid = _middle(x)
    # a dummy's walls within re_lap carry fluid (the wall row), the rows away from the ends
    check = mid[rows] & (x[rows, 1] > -3.5 * L0)
    assert check.sum() > 40
    np.testing.assert_allclose(lhs[check], b[check], atol=1e-9 * scale * RHO * G * H)
    diag = np.array([rv[rp[r]:rp[r + 1]][rc[rp[r]:rp[r + 1]] == rows[r]].sum()
                     for r in range(len(rows))])
    np.testing.assert_allclose(diag, scale)
    assert all(np.all(np.diff(rc[rp[r]:rp[r + 1]]) > 0) for r in range(len(rows)))
    dt = 4e-4
    u = np.where((kind == FLUID)[:, None], [2.0, -G * dt], [0.0, -1.0])
    out = slip_velocity(x, u, kind, FLUID, ip, ind, LC.re_lap, len(x), 0.0, 0.0, -G * dt)
    wall = (kind == wall_kind) & mid
    np.testing.assert_allclose(out[wall], np.tile([2.0, -1.0 - G * dt], (wall.sum(), 1)),
                               atol=1e-12)


@pytest.mark.parametrize("wall_pressure,kept", [("neumann", (0.0, 0.01)),
                                                 ("extrapolated", (0.3, 0.7))])
def test_neumann_walls_in_the_ppe_stop_still_water_in_one_step(comm_self, wall_pressure, kept):
    """Still water released from rest: one step of g dt is taken back by the projection when the
    walls' extrapolation is part of the PPE; with the extrapolation after the solve the fluid
    rows see a homogeneous Neumann floor and keep a fraction of g dt of their fall."""
    from parmps.config import load_case, replace_case
    from parmps.solver import Simulation
    from tests_helpers import CASES
    mps = {"gamma": 0.0, "gradient": "kernel", "divergence": "kernel", "compressibility": 0.0,
           "free_surface": "ghost", "kernel": "c1", "wall_pressure": wall_pressure,
           "wall_slip": "free"}
    case = replace_case(load_case(f"{CASES}/still_water.toml"), mps=mps)
    sim = Simulation(case, comm_self)
    sim.initialise()
    sim.step()
    P = sim.parts
    f = P["kind"] == FLUID
    xf, vf, pf = P["x"][f], P["u"][f, 1], P["p"][f]
    inner = (xf[:, 0] > 0.05) & (xf[:, 0] < 0.35) & (xf[:, 1] > 0.05) & (xf[:, 1] < 0.25)
    fall = -vf[inner].mean() / (case.fluid.gravity * case.time.dt)
    assert kept[0] <= abs(fall) <= kept[1]
    if wall_pressure == "neumann":
        slope = np.polyfit(xf[inner, 1], pf[inner], 1)[0]
        assert slope == pytest.approx(-RHO * G, rel=0.01)
    sim.destroy()


def test_solids_above_the_water_are_left_out():
    """``neumann.air_solids``: with q = rho g the side wall's particles (and dummies) more than
    half a spacing above the highest fluid within re are above the water; those level with it
    or below are not, nor is anything with q = 0."""
    from parmps.neumann import AIR_DEPTH, air_solids
    ii, jj = np.meshgrid(np.arange(-4, 12), np.arange(0, 16), indexing="ij")
    x = np.stack([ii.ravel() * L0, jj.ravel() * L0], axis=1).astype(float)
    kind = np.where(ii.ravel() >= 0, FLUID, np.where(ii.ravel() == -1, WALL, DUMMY))
    water = (kind != FLUID) | (jj.ravel() <= 7)                  # fluid up to row 7
    x, kind = x[water], kind[water].astype(np.int64)
    ip, ind = neighbor_lists(x, len(x), LC.re_lap, L0)
    q_of = np.tile([0.0, -RHO * G], (5, 1))
    air = air_solids(x, kind, ip, ind, LC.re_lap, q_of, AIR_DEPTH * L0, len(x),
                     np.zeros((len(x), 2)))
    solid = kind != FLUID
    dist = np.linalg.norm(x[:, None, :] - x[None, kind == FLUID, :], axis=2).min(axis=1)
    near = solid & (dist < LC.re_lap)                              # fluid within re_lap
    assert near.sum() > 30
    np.testing.assert_array_equal(air[near], x[near, 1] > 7.5 * L0)
    assert not air[kind == FLUID].any()
    assert not air_solids(x, kind, ip, ind, LC.re_lap, 0.0 * q_of, AIR_DEPTH * L0,
                          len(x), np.zeros((len(x), 2))).any()


def test_dry_solids_are_the_walls_without_fluid_and_the_dummies_without_wet_walls():
    """``neumann.dry_solids`` ([mps] dry_solids = "air"), with or without gravity: a side
    wall's particles with no fluid within re_n are dry, then the dummies with no wet wall of
    their own within re_lap; the fluid never is, nor a solid already above the water."""
    from parmps.neumann import AIR, dry_solids, radius_of_kind
    ii, jj = np.meshgrid(np.arange(-4, 12), np.arange(0, 16), indexing="ij")
    x = np.stack([ii.ravel() * L0, jj.ravel() * L0], axis=1).astype(float)
    kind = np.where(ii.ravel() >= 0, FLUID, np.where(ii.ravel() == -1, WALL, DUMMY))
    water = (kind != FLUID) | (jj.ravel() <= 7)                  # fluid up to row 7
    x, kind = x[water], kind[water].astype(np.int64)
    n = len(x)
    ip, ind = neighbor_lists(x, n, LC.re_lap, L0)
    re_of = radius_of_kind(LC.re_n, LC.re_lap)
    solved = np.where(kind == FLUID, 1, 2).astype(np.int8)
    wall = kind == WALL
    dry_w = dry_solids(x, kind, solved, ip, ind, re_of, n) & wall
    solved[dry_w] = AIR
    dry_d = dry_solids(x, kind, solved, ip, ind, re_of, n) & (kind == DUMMY)

    def dist(a, b):
        return np.linalg.norm(x[a][:, None, :] - x[b][None, :, :], axis=2).min(axis=1)
    wet_wall = dist(wall, kind == FLUID) < LC.re_n
    np.testing.assert_array_equal(dry_w[wall], ~wet_wall)
    assert wet_wall.sum() == 9 and dry_w.sum() == 7   # row 9 is sqrt(5) l0 from row 7
    dummy = kind == DUMMY
    np.testing.assert_array_equal(dry_d[dummy],
                                  dist(dummy, np.flatnonzero(wall)[wet_wall]) >= LC.re_lap)
    assert 0 < dry_d.sum() < dummy.sum()
    assert not dry_solids(x, kind, solved, ip, ind, re_of, n)[kind == FLUID].any()
    assert not dry_solids(x, kind, solved, ip, ind, re_of, n)[dry_w].any()   # already AIR


def test_still_water_with_neumann_walls_and_the_linear_surface_stays_still(comm_self):
    """Still water released from rest with walls in the PPE, the linear ghost surface, the
    ghost gradient and gamma 0: after 400 steps (0.2 s) it moves at well under 1 mm/s (rms
    0.04 mm/s; the kappa ghost with the kernel gradient: 22 mm/s, its top corners 141)."""
    from parmps.config import load_case, replace_case
    from parmps.solver import Simulation
    from tests_helpers import CASES
    mps = {"gamma": 0.0, "gradient": "ghost", "divergence": "kernel",
           "compressibility": 0.0, "free_surface": "linear", "kernel": "c1",
           "wall_pressure": "neumann"}
    case = replace_case(load_case(f"{CASES}/still_water.toml"), mps=mps)
    sim = Simulation(case, comm_self)
    sim.initialise()
    for _ in range(400):
        sim.step()
    P = sim.parts
    f = P["kind"] == FLUID
    speed = np.hypot(*P["u"][f].T)
    top = P["x"][f, 1] > 0.3 - 1.5 * case.domain.spacing
    assert np.sqrt((speed ** 2).mean()) < 2e-4
    assert speed[top].max() < 1e-3
    sim.destroy()
