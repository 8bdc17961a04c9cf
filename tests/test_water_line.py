"""The water line on a tank wall under a small standing wave (issue #14, target 5): the wall
particles above the water left out as air ([mps] solids_above_water = "air"), kept with the
linear continuation of the fluid's pressure ("continued"), or present in proportion to their
depth below the water ("blended")."""
import numpy as np

from parmps.config import load_case, replace_case
from parmps.geometry import FLUID
from parmps.solver import Simulation
from parmps.theory import sloshing_mode
from tests_helpers import CASES

WIDTH, DEPTH, L0 = 0.4, 0.3, 0.01            # cases/still_water.toml


def _corner_error(comm, above: str, amplitude: float = 0.5 * L0, span: float = 0.2,
                  mps: dict | None = None) -> float:
    """RMS over the first ``span`` seconds of the two top corner particles' vertical acceleration
    less the linear sloshing mode's (``theory.sloshing_mode``), relative to omega^2 a; ``mps``
    (default: the renormalised normal) the [mps] keys besides solids_above_water."""
    case = load_case(f"{CASES}/still_water.toml")
    mps = {"surface_normal": "renormalised"} if mps is None else mps
    case = replace_case(case, mps={"solids_above_water": above} | mps, time={"t_end": 10.0})
    sim = Simulation(case, comm)
    try:
        sim.initialise()
        sim.settle(0.1, damping=0.02)
        P = sim.parts
        fl = P["kind"] == FLUID
        P["u"][fl], omega = sloshing_mode(P["x"][fl], WIDTH, DEPTH, amplitude, case.fluid.gravity)
        xf = P["x"][fl]
        top = np.flatnonzero(fl)[xf[:, 1] > xf[:, 1].max() - 0.5 * L0]
        corners = P["gid"][top[[np.argmin(P["x"][top, 0]), np.argmax(P["x"][top, 0])]]]
        shape = sloshing_mode(P["x"][np.isin(P["gid"], corners)], WIDTH, DEPTH, amplitude,
                              case.fluid.gravity)[0][:, 1]
        order = np.argsort(P["gid"][np.isin(P["gid"], corners)])
        shape = shape[order]                # the corners' vertical velocity amplitudes by gid
        dt, t0 = case.time.dt, sim.t
        err = []
        v_old = None
        for _ in range(int(round(span / dt))):
            sim.step()
            P = sim.parts
            pick = np.isin(P["gid"], corners)
            v = P["u"][pick, 1][np.argsort(P["gid"][pick])]
            if v_old is not None:
                expected = -omega * shape * np.sin(omega * (sim.t - 0.5 * dt - t0))
                err.append((v - v_old) / dt - expected)
            v_old = v
    finally:
        sim.destroy()
    return float(np.sqrt(np.mean(np.square(err))) / (omega ** 2 * amplitude))


def test_continued_walls_carry_the_corner_through_the_water_line(comm_self):
    """A standing wave of amplitude 0.5 l0 (the 0.4 m tank's first mode) lifts the water at the
    walls half a spacing, to where the "air" rule takes in the next wall particle (0.13 s): the
    corner's acceleration jumps there and stays off the linear one (RMS 0.7 omega^2 a over the
    first 0.2 s, 1.2 after the switch), while with the linear continuation, or with the wall
    particle taken in over a spacing ("blended"), it follows it (0.12 / 0.11; twenty-third
    session, projection_candidates.md).  The renormalised surface normal keeps the top row's
    own sliding mode out of the comparison."""
    air = _corner_error(comm_self, "air")
    assert air > 0.4
    for above in ("continued", "blended"):
        assert _corner_error(comm_self, above) < 0.2, above


def _side_wall(lift: float = 0.0):
    """A side wall (x = -l0) with three dummy columns behind it and fluid beside it up to row 7,
    the fluid lifted by ``lift`` (m) along the wall."""
    from parmps.geometry import DUMMY, WALL
    ii, jj = np.meshgrid(np.arange(-4, 12), np.arange(0, 16), indexing="ij")
    x = np.stack([ii.ravel() * L0, jj.ravel() * L0], axis=1).astype(float)
    kind = np.where(ii.ravel() >= 0, FLUID, np.where(ii.ravel() == -1, WALL, DUMMY))
    keep = (kind != FLUID) | (jj.ravel() <= 7)
    x, kind = x[keep], kind[keep].astype(np.int64)
    x[kind == FLUID, 1] += lift
    return x, kind


def test_blended_presence_is_the_air_rule_at_rest_and_continuous_as_the_water_climbs():
    """``neumann.presence`` / ``dummy_presence`` ([mps] solids_above_water = "blended"): on the
    lattice at rest 1 where ``air_solids`` keeps a solid and 0 where it is air; with the water
    lifted by d along the wall, the wall particle a spacing above the old top row (and its
    dummies) is present by d / l0, the air rule's switch at d = 0.5 l0 spread over a spacing."""
    from parmps.kernel import lattice_constants
    from parmps.neighbors import neighbor_lists
    from parmps.neumann import AIR_DEPTH, air_solids, dummy_presence, presence
    lc = lattice_constants(L0)
    q_of = np.tile([0.0, -1000.0 * 9.81], (5, 1))

    def phi(lift):
        x, kind = _side_wall(lift)
        ip, ind = neighbor_lists(x, len(x), lc.re_lap, L0)
        walls = presence(x, kind, ip, ind, lc.re_lap, q_of, L0, len(x))
        return x, kind, dummy_presence(x, kind, walls, ip, ind, len(x)), (ip, ind)

    x, kind, at_rest, (ip, ind) = phi(0.0)
    air = air_solids(x, kind, ip, ind, lc.re_lap, q_of, AIR_DEPTH * L0, len(x),
                     np.zeros((len(x), 2)))
    seen = (kind != FLUID) & (np.linalg.norm(x[:, None] - x[None, kind == FLUID], axis=2).min(1)
                             < lc.re_lap)
    assert seen.sum() > 30 and air[seen].sum() >= 8
    np.testing.assert_array_equal(at_rest[seen], np.where(air[seen], 0.0, 1.0))
    row8 = (kind != FLUID) & np.isclose(x[:, 1], 8 * L0) & (x[:, 0] > -3.5 * L0)
    assert row8.sum() == 3                      # the wall and the two dummies seen by the fluid
    for d in (0.2, 0.5, 0.8):
        _, _, lifted, _ = phi(d * L0)
        np.testing.assert_allclose(lifted[row8], d, atol=1e-12)
        assert np.all(lifted[(kind != FLUID) & (x[:, 1] < 7.5 * L0)] == 1.0)
