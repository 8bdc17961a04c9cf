"""The water line on a tank wall under a small standing wave (issue #14, target 5): the wall
particles above the water left out as air ([mps] solids_above_water = "air") or kept with the
linear continuation of the fluid's pressure ("continued")."""
import numpy as np

from parmps.config import load_case, replace_case
from parmps.geometry import FLUID
from parmps.solver import Simulation
from parmps.theory import sloshing_mode
from tests_helpers import CASES

WIDTH, DEPTH, L0 = 0.4, 0.3, 0.01            # cases/still_water.toml


def _corner_error(comm, above: str, amplitude: float = 0.5 * L0, span: float = 0.2) -> float:
    """RMS over the first ``span`` seconds of the two top corner particles' vertical acceleration
    less the linear sloshing mode's (``theory.sloshing_mode``), relative to omega^2 a."""
    case = load_case(f"{CASES}/still_water.toml")
    case = replace_case(case, mps={"solids_above_water": above, "surface_normal": "renormalised"},
                        time={"t_end": 10.0})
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
    first 0.2 s, 1.2 after the switch), while with the linear continuation it follows it (0.12;
    twenty-third session, projection_candidates.md).  The renormalised surface normal keeps the
    top row's own sliding mode out of the comparison."""
    continued = _corner_error(comm_self, "continued")
    air = _corner_error(comm_self, "air")
    assert continued < 0.2
    assert air > 0.4
