"""Whole-solver checks against analytic values: hydrostatics and a coarse wedge entry."""
import math

import h5py
import numpy as np
import pytest

from parmps.config import load_case, parse_case, replace_case
from parmps.geometry import BODY, FLUID, WALL, area_below, body_outline
from parmps.solver import Simulation
from tests_helpers import CASES, small_wedge_toml


@pytest.mark.parametrize("mps, tol", [
    ({"scheme": "classic"}, 0.05),
    ({"scheme": "classic", "wall_pressure": "extrapolated", "wall_slip": "free"}, 0.05),
    ({}, 0.01)], ids=["classic: solved walls", "classic: Neumann free-slip walls",
                      "default: Neumann walls in the PPE"])
def test_still_water_is_hydrostatic(comm_self, mps, tol):
    """Bottom pressure within 5 % of rho g H after 0.25 s (1 % with the default scheme, issue
    #14's target), no particle leaves the water; with the classic scheme's solved walls, its
    Neumann free-slip walls, and the default."""
    case = replace_case(load_case(f"{CASES}/still_water.toml"), time={"t_end": 0.25}, mps=mps)
    sim = Simulation(case, comm_self)
    sim.initialise()
    n = round(case.time.t_end / case.time.dt)
    for _ in range(n):
        info = sim.step()
    P = sim.parts
    H = case.water[0].y[1]
    g, rho = case.fluid.gravity, case.fluid.density
    x, k, p = P["x"], P["kind"], P["p"]
    floor = (k == WALL) & (x[:, 1] < 0) & (x[:, 1] > -case.domain.spacing) \
        & (x[:, 0] > 0.1) & (x[:, 0] < 0.3)
    # wall particles sit half a spacing below the floor: rho g (H + l0/2)
    expected = rho * g * (H + 0.5 * case.domain.spacing)
    assert floor.sum() > 10
    assert p[floor].mean() == pytest.approx(expected, rel=tol)
    fluid = k == FLUID
    assert x[fluid, 1].max() < H + case.domain.spacing        # nobody jumps out of the water
    assert info.max_speed < 0.1 * math.sqrt(g * H)            # and the water stays (nearly) still
    # the pressure rises linearly with depth: fit slope ~ -rho g
    sel = fluid & (np.abs(x[:, 0] - 0.2) < 0.1) & (x[:, 1] < H - 3 * case.domain.spacing)
    slope = np.polyfit(x[sel, 1], p[sel], 1)[0]
    assert slope == pytest.approx(-rho * g, rel=0.05)
    sim.destroy()


@pytest.fixture(scope="module")
def wedge_run(wedge45_run):
    """The coarse 45 deg wedge to t = 0.08 s (conftest.py: shared with test_info_plot)."""
    return wedge45_run


def test_coarse_wedge_force_grows_and_is_in_range(wedge_run):
    """45 deg at 10 mm: the force is positive and grows with penetration; F/(rho V^3 t) over
    [0.025, 0.08] s lies within a factor 2 of the paper-set-up MPS value 4.17 (a loose bound: a
    coarse run in a small tank; the validation issue holds the tight comparison)."""
    case, out = wedge_run
    with h5py.File(out) as f:
        t, fy = f["force/time"][:], f["force/fy"][:]
    early = (t > 0.02) & (t < 0.04)
    late = (t > 0.06) & (t < 0.08)
    assert fy[early].mean() > 0 and fy[late].mean() > 1.5 * fy[early].mean()
    win = (t > 0.025) & (t <= 0.08)
    coef = (fy[win] * t[win]).sum() / (t[win] ** 2).sum() / case.fluid.density
    assert 4.17 / 2 < coef < 4.17 * 2


def test_output_file_layout(wedge_run):
    case, out = wedge_run
    with h5py.File(out) as f:
        for key in ("parmps_version", "schema_version", "case_toml", "nprocs", "completed"):
            assert key in f.attrs
        assert f.attrs["completed"] and f.attrs["nprocs"] == 1
        assert parse_case(f.attrs["case_toml"]).wedge.deadrise_deg == 45.0
        n = round(0.08 / case.time.dt)
        for name in ("force/time", "force/fx", "force/fy"):
            assert f[name].shape == (n,)
        assert f["body/position"].shape == (n, 2)
        # the apex moves down at 1 m/s
        np.testing.assert_allclose(f["body/position"][:, 1], 0.5 - f["force/time"][:], atol=1e-9)
        snaps = sorted(f["snapshots"])
        assert snaps[0] == "000000" and snaps[-1] == f"{n:06d}"
        g = f["snapshots"][snaps[-1]]
        assert g.attrs["time"] == pytest.approx(0.08)
        m = len(g["gid"])
        for k in ("p", "kind", "free_surface"):
            assert g[k].shape == (m,)
        assert g["xy"].shape == g["uv"].shape == (m, 2)
        np.testing.assert_array_equal(f["polyvertex"][:], np.arange(m))
        assert (np.diff(g["gid"][:]) > 0).all()
        assert set(np.unique(g["kind"][:])) == {0, 1, 2, 3, 4}
        # symmetric entry: horizontal force small against the vertical one
        fx, fy = f["force/fx"][:], f["force/fy"][:]
        assert abs(fx[-50:].mean()) < 0.1 * fy[-50:].mean()


def test_body_wall_weights_sum_to_the_outline():
    """The force weights (outward normal x boundary length) of the wedge's wall particles close
    the outline: sum n ds = 0, sum |n ds| = perimeter; for every arrangement."""
    from parmps.geometry import build_particles
    for arr in ("uniform", "lattice", "mirrored"):
        case = parse_case(small_wedge_toml(30.0, arrangement=arr))
        st = build_particles(case)
        an = st.area_normal[st.kind == BODY]
        H = case.wedge_height()
        side = H / math.sin(math.radians(30.0))
        perim = 2 * side + 2 * H / math.tan(math.radians(30.0))
        np.testing.assert_allclose(an.sum(axis=0), 0.0, atol=1e-9 * perim)
        assert np.linalg.norm(an, axis=1).sum() == pytest.approx(perim, rel=0.02)
        # unit pressure on the pressed sides (below the knuckles) gives F_y = width
        x = st.x[st.kind == BODY]
        if arr == "lattice":      # every wall point belongs to one edge: exact
            wet, tol = an[:, 1] < 0, 1e-9
        else:                     # knuckle points share top and side: within one segment
            wet, tol = x[:, 1] < case.wedge.apex[1] + H - 0.75 * case.domain.spacing, 0.03
        fy = -an[wet, 1].sum()
        assert fy == pytest.approx(2 * H / math.tan(math.radians(30.0)), rel=tol)



def test_kinetic_energy_series_is_the_fluids(wedge_run):
    """/diagnostics/kinetic_energy is 1/2 rho l0^2 sum |u|^2 over the fluid of the snapshot
    taken at the same step (float32 velocities: 1e-5), and energy_balance's work is the
    trapezoid integral of the body's power -F . v, here Fy V for the wedge moving down at V."""
    from parmps.analysis import energy_balance
    case, out = wedge_run
    rho, l0, speed = case.fluid.density, case.domain.spacing, case.wedge.velocity
    with h5py.File(out) as f:
        t, step, fy = f["force/time"][:], f["force/step"][:], f["force/fy"][:]
        ke = f["diagnostics/kinetic_energy"][:]
        bal = energy_balance(t, f["force/fx"][:], fy, f["body/velocity"][:], ke)
        for name in sorted(f["snapshots"])[1:]:
            s = f["snapshots"][name]
            uv = s["uv"][:].astype(float)[s["kind"][:] == FLUID]
            i = int(np.flatnonzero(step == s.attrs["step"])[0])
            assert ke[i] == pytest.approx(0.5 * rho * l0 ** 2 * (uv ** 2).sum(), rel=1e-5)
    assert bal["work"][-1] == pytest.approx(speed * np.trapz(fy, t), rel=1e-12)
    assert bal["ratio"][-1] == pytest.approx(ke[-1] / bal["work"][-1])


def test_a_held_hull_carries_its_buoyancy(comm_self):
    """The floating hull's section held at its draft in still water: the force on its
    outline is rho g A_sub within 2 % (0.05-0.15 s, the start's slosh averaged out); read at
    the wall particles, half a spacing inside the outline, it falls short by rho g (l0 / 2)
    cos 45 deg across the 0.1 m V bottom, 4.7 % of it ([wedge] force_pressure)."""
    base = load_case(f"{CASES}/floating_hull.toml")
    buoyancy = base.fluid.density * base.fluid.gravity * area_below(body_outline(base), 0.3)
    read = {}
    for where in ("outline", "particles"):
        # held: a prescribed speed of 0.1 um/s moves it 30 nm over the run
        case = replace_case(base, wedge={"motion": "prescribed", "velocity": 1e-7,
                                         "mass": 0.0, "force_pressure": where})
        sim = Simulation(case, comm_self)
        sim.initialise()
        fy = np.array([sim.step().fy for _ in range(300)])
        sim.destroy()
        read[where] = fy[100:].mean() / buoyancy
    assert read["outline"] == pytest.approx(1.0, abs=0.02)
    short = 0.5 * base.domain.spacing * math.cos(math.pi / 4) * 0.1 * base.fluid.density \
        * base.fluid.gravity / buoyancy
    assert read["outline"] - read["particles"] == pytest.approx(short, rel=0.2)


BARGE = """
[case]
name = "barge"
[domain]
width = 0.9
height = 0.4
spacing = 0.01
[fluid]
gravity = 9.81
[[water]]
x = [0.0, 0.9]
y = [0.0, 0.2]
[wedge]
outline = [[0.0, 0.0], [0.15, 0.015], [0.15, 0.1], [-0.15, 0.1], [-0.15, 0.015]]
apex = [0.45, 0.16]
velocity = 1.0e-7     # held: 40 nm over the run
[time]
dt = 5.0e-4
t_end = 1.0
"""


def test_a_flat_bottomed_barge_at_its_draft_is_carried(comm_self):
    """A 0.3 m wide barge of 5.7 deg deadrise held at a 4 cm keel draft (10 mm): the water
    under its bottom touches it from below only.  Its wall particles there count as wet (the
    air rule measures from where touching fluid sits, neumann.air_solids), so the bottom is
    pressed by the water, not a free surface: the force over 0.1-0.2 s is rho g A_sub within
    15 % and the water under it stays still (no particle faster than 0.5 m/s).  Measured from
    the wall particles themselves the bottom was air: 2.5 N/m of 96 at 5 ms, and a particle
    drawn up into it at 15 m/s by 84 ms."""
    case = parse_case(BARGE)
    buoyancy = 1000.0 * 9.81 * area_below(body_outline(case), 0.2)
    sim = Simulation(case, comm_self)
    sim.initialise()
    fy, vmax = [], 0.0
    for _ in range(400):
        info = sim.step()
        fy.append(info.fy)
        vmax = max(vmax, info.max_speed)
    sim.destroy()
    assert np.mean(fy[200:]) == pytest.approx(buoyancy, rel=0.15)
    assert vmax < 0.5
