"""The rigid body (parmps.body): motions, heel and oblique entry, checked against their exact
kinematics; the velocity table file's errors."""
import json
import math

import numpy as np
import pytest

from parmps.body import added_mass_bound, read_velocity_table
from parmps.config import CaseError, parse_case, replace_case
from parmps.geometry import BODY, build_particles, heeled_wedge_outline
from parmps.solver import Simulation
from tests_helpers import script_module, small_wedge_toml

G = 9.81


def _wedge(extra: str, apex_y: float = 0.3, t_end: float = 0.02):
    """The coarse 45 deg wedge, apex at x = 0.3 m, in a 0.6 m wide tank with 0.3 m of water
    (symmetric about the apex's vertical; the kinematics and the mirror images checked here
    do not depend on the tank's size)."""
    text = small_wedge_toml(45.0, t_end=t_end, width=0.6, depth=0.3).replace(
        "apex = [0.3, 0.3]", f"apex = [0.3, {apex_y}]")
    return parse_case(text.replace('arrangement = "uniform"', 'arrangement = "uniform"\n' + extra))


def _steps(case, n: int, comm_self):
    sim = Simulation(case, comm_self)
    sim.initialise()
    out = []
    for _ in range(n):
        info = sim.step()
        out.append((info.t, *sim.body_ref, *sim.body_vel, *sim.body.acceleration, info.fy))
    sim.destroy()
    return np.array(out)


def test_free_heave_above_the_water_falls_freely(comm_self):
    """No water touches the apex (0.1 m above the surface): v^n = -V - g t^n and the explicit
    position sum y^n = y0 - V t - g dt^2 n (n - 1) / 2, acceleration -g."""
    mass = 2 * added_mass_bound(1000.0, 0.15)
    case = _wedge(f'motion = "free_heave"\nmass = {mass}', apex_y=0.4)
    dt, n = case.time.dt, 25
    r = _steps(case, n, comm_self)
    k = np.arange(1, n + 1)
    assert np.all(r[:, 7] == 0.0)                                   # no fluid force
    assert np.allclose(r[:, 4], -1.0 - G * dt * k, rtol=0, atol=1e-12)
    assert np.allclose(r[:, 2], 0.4 - dt * k - G * dt * dt * k * (k - 1) / 2, rtol=0,
                       atol=1e-12)
    assert np.allclose(r[:, 6], -G, rtol=1e-9)
    assert np.all(r[:, 3] == 0.0) and np.all(r[:, 1] == 0.3)      # no horizontal motion


def test_free_heave_is_slowed_by_the_water(comm_self):
    """In the water the fluid force decelerates the body against free fall: the velocity
    change is dt (Fy / m - g) every step, with the step's own force."""
    mass = 1.5 * added_mass_bound(1000.0, 0.15)
    case = _wedge(f'motion = "free_heave"\nmass = {mass}')
    dt = case.time.dt
    r = _steps(case, 60, comm_self)
    dv = np.diff(np.r_[-1.0, r[:, 4]])
    assert np.allclose(dv, dt * (r[:, 7] / mass - G), rtol=0, atol=1e-12)
    impulse = dt * r[:, 7].sum() / mass                        # the water's, per unit mass
    assert impulse > 0.0
    assert math.isclose(r[-1, 4] - (-1.0 - G * r[-1, 0]), impulse, rel_tol=1e-9)


def test_velocity_table_is_integrated_exactly(tmp_path, comm_self):
    """V(t) = 1 + 20 t (linear): the midpoint rule gives y = y0 - t - 10 t^2 to round-off, and
    a horizontal column moves x by its integral."""
    table = tmp_path / "v.csv"
    table.write_text("t,velocity,horizontal_velocity\n0,1,0\n0.1,3,0.5\n")
    case = _wedge(f'motion = "prescribed_table"\nvelocity_table = "{table}"')
    r = _steps(case, 30, comm_self)
    t = r[:, 0]
    assert np.allclose(r[:, 2], 0.3 - t - 10 * t * t, rtol=0, atol=1e-12)
    assert np.allclose(r[:, 1], 0.3 + 2.5 * t * t, rtol=0, atol=1e-12)


def test_table_excursion_is_the_exact_integral_and_bounds_the_case(tmp_path):
    """The tank checks read a table's own travel, not [wedge] velocity: a body held at rest
    (V = 0) runs as long as asked, a table that goes down then back up is bounded by its
    deepest point, and the horizontal column's travel is checked against the side walls."""
    table = tmp_path / "v.csv"
    table.write_text("t,velocity,horizontal_velocity\n0,2,0\n0.1,-2,1\n0.2,-2,-1\n")
    t = read_velocity_table(table)
    # V = 2 - 40 t: down to its root at t = 0.05 (0.05 m), back up to 0 at 0.1 s, then
    # up at 2 m/s: the highest point 0.2 m above the start at the end.
    x_lo, x_hi, d_lo, d_hi = t.excursion(0.2)
    assert math.isclose(d_hi, 0.05, rel_tol=1e-12) and math.isclose(d_lo, -0.2, rel_tol=1e-12)
    # u = 10 t to 0.1 s (0.05 m), then 1 - 20 (t - 0.1): its root at 0.15 s, 0.025 m on.
    assert math.isclose(x_hi, 0.075, rel_tol=1e-12) and x_lo == 0.0
    still = tmp_path / "still.csv"
    still.write_text("t,velocity\n0,0\n1,0\n")
    ok = _wedge(f'motion = "prescribed_table"\nvelocity_table = "{still}"', t_end=5.0)
    assert ok.time.t_end == 5.0
    deep = tmp_path / "deep.csv"
    deep.write_text("t,velocity\n0,0\n0.1,10\n0.2,0\n")         # 1 m down, then stops
    with pytest.raises(CaseError, match="closer than 4 spacings to the bottom"):
        _wedge(f'motion = "prescribed_table"\nvelocity_table = "{deep}"', t_end=0.3)
    wide = tmp_path / "wide.csv"
    wide.write_text("t,velocity,horizontal_velocity\n0,0,5\n1,0,5\n")
    with pytest.raises(CaseError, match="would reach x ="):
        _wedge(f'motion = "prescribed_table"\nvelocity_table = "{wide}"', t_end=0.1)


@pytest.mark.parametrize("text, fragment", [
    ("t,speed\n0,1\n1,2\n", "must name the columns t and velocity"),
    ("t,velocity\n0,1\n", "at least two rows"),
    ("t,velocity\n0,1\n0,2\n", "strictly increasing"),
    ("t,velocity\n0,x\n1,2\n", "numbers"),
])
def test_velocity_table_errors_are_one_line(tmp_path, text, fragment):
    p = tmp_path / "v.csv"
    p.write_text(text)
    with pytest.raises(CaseError, match=fragment):
        read_velocity_table(p)


def test_heeled_outline_is_the_rotated_wedge():
    up = heeled_wedge_outline((1.0, 0.5), 30.0, 0.2, 0.0)
    turned = heeled_wedge_outline((1.0, 0.5), 30.0, 0.2, 10.0)
    assert np.array_equal(turned[0], up[0])                           # about the apex
    a = math.radians(10.0)
    right = up[1] - up[0]
    want = [right[0] * math.cos(a) - right[1] * math.sin(a),
            right[0] * math.sin(a) + right[1] * math.cos(a)]
    assert np.allclose(turned[1] - turned[0], want, atol=1e-15)
    # the right side now makes deadrise + heel with the horizontal
    assert math.isclose(math.degrees(math.atan2(*(turned[1] - turned[0])[::-1])), 40.0)


def test_mirrored_heel_mirrors_the_body_particles():
    """Heel -h is the mirror image of heel +h about the apex's vertical: same particles of
    every kind (walls and dummies), mirrored force weights."""
    def parts(heel):
        init = build_particles(_wedge(f"heel_deg = {heel}"))
        return init.x, init.kind, init.area_normal
    (xp, kp, ap), (xm, km, am) = parts(10.0), parts(-10.0)
    xm = np.c_[0.6 - xm[:, 0], xm[:, 1]]
    for kind in np.unique(kp):
        a, b = xp[kp == kind], xm[km == kind]
        oa, ob = np.lexsort(a.T[::-1].round(9)), np.lexsort(b.T[::-1].round(9))
        assert len(a) == len(b) and np.allclose(a[oa], b[ob], atol=1e-12), kind
        if kind == BODY:
            assert np.allclose(ap[kp == kind][oa], am[km == kind][ob] * [-1, 1], atol=1e-12)


def test_mirrored_heel_gives_mirrored_force(comm_self):
    """Heel +10 and -10 deg at 45 deg deadrise (section centred in the tank): Fx opposite, Fy
    equal, step by step within the KSP tolerance (rtol 1e-12) over the first 30 steps."""
    runs = []
    for heel in (10.0, -10.0):
        c = replace_case(_wedge(f"heel_deg = {heel}"), solver={"rtol": 1e-12,
                                                            "position_rtol": 1e-12,
                                                            "max_it": 2000})
        sim = Simulation(c, comm_self)
        sim.initialise()
        runs.append(np.array([(i.fx, i.fy) for i in (sim.step() for _ in range(30))]))
        sim.destroy()
    (p, m) = runs
    scale = np.abs(p[:, 1]).max()
    assert scale > 10.0 and np.abs(p[:, 0]).max() > 0.1 * scale     # heeled: a real side force
    assert np.abs(p[:, 0] + m[:, 0]).max() < 1e-9 * scale
    assert np.abs(p[:, 1] - m[:, 1]).max() < 1e-9 * scale


def test_upright_defaults_unchanged():
    """No heel, no horizontal speed, prescribed motion: the keys' defaults."""
    c = _wedge("")
    assert (c.wedge.motion, c.wedge.heel_deg, c.wedge.horizontal_velocity) == (
        "prescribed", 0.0, 0.0)
    c2 = replace_case(c, wedge={"heel_deg": 0.0})
    assert np.array_equal(build_particles(c).x, build_particles(c2).x)


def test_area_below_is_the_submerged_wedge_and_clips_any_polygon():
    """The outline's area below a level: the wedge's d^2 / tan(beta) at penetration d (theory's
    submerged_area), a box's width x depth, and 0 / the whole area below / above it."""
    from parmps.geometry import area_below
    from parmps.theory import submerged_area
    wedge = heeled_wedge_outline((0.3, 0.2), 30.0, 0.1, 0.0)
    for d in (0.01, 0.05, 0.1):
        assert math.isclose(area_below(wedge, 0.2 + d), submerged_area(d, 30.0), rel_tol=1e-12)
    assert area_below(wedge, 0.2) == 0.0
    assert math.isclose(area_below(wedge, 1.0), 0.1 ** 2 / math.tan(math.radians(30.0)),
                        rel_tol=1e-12)
    hull = np.array([[0.0, 0.0], [0.05, 0.05], [0.05, 0.2], [-0.05, 0.2], [-0.05, 0.05]])
    assert math.isclose(area_below(hull, 0.12), 0.05 ** 2 + 0.1 * 0.07, rel_tol=1e-12)


def test_sinking_bound_is_the_energy_balance_of_a_wall_sided_float():
    """A wall-sided body of waterline width B floating at rest (m = rho A0): the buoyancy's
    work rho g (A0 s + B s^2 / 2) exceeds m g s + m V0^2 / 2 beyond s = V0 sqrt(m / (rho g B)),
    the amplitude of its heave oscillation; released at rest it cannot sink at all."""
    from parmps.body import sinking_bound
    rho, b, a0 = 1000.0, 0.1, 0.0075
    m = rho * a0
    for v0 in (0.1, 0.3):
        s = sinking_bound(m, rho, G, v0, lambda s: a0 + b * s, 1.0, 1e-5)
        assert math.isclose(s, v0 * math.sqrt(m / (rho * G * b)), rel_tol=1e-3)
    assert sinking_bound(m, rho, G, 0.0, lambda s: a0 + b * s, 1.0, 1e-3) == 1e-3
    # heavier than the water it can displace: only the limit stops it; no gravity, no bound
    assert sinking_bound(m, rho, G, 0.1, lambda s: 0.5 * a0, 1.0, 1e-3) == 1.0
    assert sinking_bound(m, rho, 0.0, 0.1, lambda s: a0 + b * s, 2.0, 1e-3) == 2.0


HULL = "[[0.0, 0.0], [0.05, 0.05], [0.05, 0.2], [-0.05, 0.2], [-0.05, 0.05]]"


def _floating_hull(t_end: float = 2.0, extra: str = ""):
    """A 45 deg V keel with vertical sides, 0.1 m wide, at its hydrostatic draft 0.1 m (apex
    0.1 m below the calm surface, mass rho A_sub = 7.5 kg/m), released at rest (free heave)."""
    text = small_wedge_toml(45.0, t_end=t_end, width=0.6, depth=0.3)
    text = text.replace("deadrise_deg = 45.0", f"outline = {HULL}").replace(
        "height = 0.15\n", "").replace("apex = [0.3, 0.3]", "apex = [0.3, 0.2]")
    return parse_case(text.replace('arrangement = "uniform"',
                                   'arrangement = "uniform"\nvelocity = 0.0\n'
                                   'motion = "free_heave"\nmass = 7.5\n' + extra))


def test_damped_settle_leaves_an_immersed_hull_in_still_water_at_rest(comm_self):
    """The lattice leaves gaps along the slanted keel that the surface ghosts read as missing
    water, so the water round an immersed hull starts far from hydrostatic and flows: undamped,
    0.05 m/s within 0.025 s.  Settled for 0.6 s with the velocity relaxed over 20 ms it is at
    rest (below 1 cm/s) and the hull's force is its buoyancy rho g A_sub (73.6 N/m) within
    10 %; released, its force changes by less than 20 N/m per step (with its last
    acceleration in the body's wall condition it rang by 170 N/m per step)."""
    case = _floating_hull()
    sim = Simulation(case, comm_self)
    sim.initialise()
    sim.settle(0.025)
    fluid = sim.parts["kind"] == 0
    assert np.hypot(*sim.parts["u"][fluid].T).max() > 0.05
    sim.destroy()
    sim = Simulation(case, comm_self)
    sim.initialise()
    sim.settle(0.6, damping=0.02)
    fluid = sim.parts["kind"] == 0
    assert np.hypot(*sim.parts["u"][fluid].T).max() < 0.01
    info = sim.step()
    assert info.fy == pytest.approx(1000.0 * G * 0.0075, rel=0.10)
    # released, it sinks to its discrete draft without the force ringing step to step
    fy = [sim.step().fy for _ in range(500)]
    assert np.abs(np.diff(fy)).max() < 20.0
    sim.destroy()


def test_free_body_released_at_rest_is_checked_by_its_energy_not_free_fall():
    """velocity = 0 is a free body released at rest: a 2 s float whose free fall would reach
    the floor (g t^2 / 2 = 19.6 m) is accepted, contact at t = 0; a constant-speed wedge at
    V = 0 is refused with one line."""
    assert _floating_hull().contact_time() == 0.0
    with pytest.raises(CaseError, match=r"\[wedge\] velocity = 0 m/s: must be > 0"):
        parse_case(small_wedge_toml(45.0).replace('arrangement = "uniform"',
                                                   'arrangement = "uniform"\nvelocity = 0.0'))


def test_settling_hulls_equilibrium_and_release_level_are_the_wall_sided_closed_forms():
    """The floating hull (V keel of 0.0025 m^2 below its knuckles 0.05 m above the apex, then
    0.1 m wide) in a 0.6 m pool holding 0.1755 m^2 of water: at equilibrium it displaces its
    7.5 kg/m, so 0.6 level = 0.1755 + 0.0075 and the apex is the 0.1 m draft below it; held
    with its apex at 0.23 m, the level solves 0.6 level = 0.1755 + 0.0025 + 0.1 (level - 0.28)."""
    rs = script_module("report_settling")
    hull = np.array(json.loads(HULL))                # apex at the origin
    level, apex = rs.equilibrium(hull + [0.3, 0.2], 0.1755, 0.6, 0.0075)
    assert level == pytest.approx(0.183 / 0.6, rel=1e-12)
    assert apex == pytest.approx(level - 0.1, abs=1e-9)
    held = rs.release_level(hull + [0.3, 0.23], 0.1755, 0.6)
    assert held == pytest.approx((0.1755 + 0.0025 - 0.028) / 0.5, rel=1e-9)
