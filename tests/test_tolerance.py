"""The default KSP tolerance is loose enough to be cheap and tight enough not to matter: the
force and the body pressure of a short wedge entry stay within 0.1 % of a solve to 1e-10
(scripts/bench_tolerance.py measured the same on the 45 deg case at 10 and 5 mm)."""
import numpy as np
import pytest
from mpi4py import MPI

from parmps.config import Solver, parse_case, replace_case
from parmps.geometry import BODY
from parmps.solver import Simulation
from tests_helpers import small_wedge_toml


def _run(case, steps):
    sim = Simulation(case, MPI.COMM_SELF)
    sim.initialise()
    fy, its = [], []
    for _ in range(steps):
        info = sim.step()
        fy.append(info.fy)
        its.append(info.iterations)
    P = sim.parts
    body = P["kind"] == BODY
    order = np.argsort(P["gid"][body])
    p_body = P["p"][body][order]
    sim.destroy()
    return np.array(fy), p_body, float(np.mean(its))


@pytest.mark.parametrize("rtol", [Solver().rtol])
def test_default_tolerance_matches_a_tight_solve(rtol):
    case = parse_case(small_wedge_toml(45.0, t_end=0.05))
    steps = round(case.time.t_end / case.time.dt)
    fy_ref, p_ref, its_ref = _run(replace_case(case, solver={"rtol": 1e-10}), steps)
    fy, p, its = _run(replace_case(case, solver={"rtol": rtol}), steps)
    assert fy_ref[-1] > 0 and p_ref.max() > 0
    assert np.abs(fy - fy_ref).max() <= 1e-3 * np.abs(fy_ref).max()
    assert np.abs(p - p_ref).max() <= 1e-3 * p_ref.max()
    assert its < its_ref                 # and it is cheaper


def test_reused_preconditioner_gives_the_same_solution_with_fewer_setups():
    """[solver] amg_reuse = 4: the hierarchy of an earlier step, applied through the particles'
    row permutation, preconditions later steps; at a tight tolerance the force is the same."""
    case = replace_case(parse_case(small_wedge_toml(45.0, t_end=0.03)),
                        solver={"rtol": 1e-10})
    steps = round(case.time.t_end / case.time.dt)
    runs = {}
    for k in (1, 4):
        sim = Simulation(replace_case(case, solver={"amg_reuse": k}), MPI.COMM_SELF)
        sim.initialise()
        infos = [sim.step() for _ in range(steps)]
        sim.destroy()
        runs[k] = (np.array([i.fy for i in infos]), sum(i.ppe.rebuilt for i in infos))
    (fy1, built1), (fy4, built4) = runs[1], runs[4]
    assert built1 == steps
    assert steps / 4 <= built4 < steps / 2          # at most every 4th step, sooner if needed
    assert np.abs(fy4 - fy1).max() <= 1e-6 * np.abs(fy1).max()
