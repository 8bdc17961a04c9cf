"""The default KSP tolerances are loose enough to be cheap and tight enough not to matter: the
force and the body pressure of a short wedge entry stay within 0.1 % of solves to 1e-10
(scripts/bench_tolerance.py measured the same on the 45 deg case at 10 and 5 mm), with the
position correction's solve ([solver] position_rtol) looser than the pressure's."""
import numpy as np
import pytest
from mpi4py import MPI

from parmps.config import Solver, parse_case, replace_case
from parmps.geometry import BODY
from parmps.solver import Simulation
from tests_helpers import small_wedge_toml


def _run(case, steps):
    """Per-step force, KSP iterations (both solves) and preconditioner set-ups; the body
    pressure at the end (by gid)."""
    sim = Simulation(case, MPI.COMM_SELF)
    sim.initialise()
    fy, its, built = [], [], []
    for _ in range(steps):
        info = sim.step()
        fy.append(info.fy)
        its.append(info.iterations + info.ppe.position_iterations)
        built.append(info.ppe.rebuilt)
    P = sim.parts
    body = P["kind"] == BODY
    order = np.argsort(P["gid"][body])
    p_body = P["p"][body][order]
    sim.destroy()
    return np.array(fy), p_body, np.array(its, float), np.array(built)


def _case():
    return parse_case(small_wedge_toml(45.0, t_end=0.05))


@pytest.fixture(scope="module")
def tight():
    """The wedge solved to 1e-10 with the default amg_reuse = 1 (a new hierarchy every step),
    125 steps: the reference of both tests (the second reads its first 75 steps)."""
    case = _case()
    assert case.solver.amg_reuse == 1
    assert case.mps.position_correction > 0
    return _run(replace_case(case, solver={"rtol": 1e-10, "position_rtol": 1e-10}),
                round(case.time.t_end / case.time.dt))


@pytest.mark.parametrize("rtol,position_rtol", [(Solver().rtol, Solver().position_rtol)])
def test_default_tolerance_matches_a_tight_solve(rtol, position_rtol, tight):
    case = _case()
    steps = round(case.time.t_end / case.time.dt)
    fy_ref, p_ref, its_ref, _ = tight
    fy, p, its, _ = _run(replace_case(case, solver={"rtol": rtol,
                                                    "position_rtol": position_rtol}), steps)
    assert len(fy_ref) == steps
    assert fy_ref[-1] > 0 and p_ref.max() > 0
    assert np.abs(fy - fy_ref).max() <= 1e-3 * np.abs(fy_ref).max()
    assert np.abs(p - p_ref).max() <= 1e-3 * p_ref.max()
    assert its.mean() < its_ref.mean()                 # and it is cheaper


def test_reused_preconditioner_gives_the_same_solution_with_fewer_setups(tight):
    """[solver] amg_reuse = 4: the hierarchy of an earlier step, applied through the particles'
    row permutation, preconditions later steps; at a tight tolerance the force is the same
    (over the first 75 steps, 0.03 s, against the amg_reuse = 1 run)."""
    steps = 75
    case = replace_case(_case(), solver={"rtol": 1e-10, "position_rtol": 1e-10,
                                         "amg_reuse": 4})
    fy4, _, _, built = _run(case, steps)
    fy1, built1 = tight[0][:steps], tight[3][:steps]
    built4 = built.sum()
    assert built1.sum() == steps
    assert steps / 4 <= built4 < steps / 2          # at most every 4th step, sooner if needed
    assert np.abs(fy4 - fy1).max() <= 1e-6 * np.abs(fy1).max()


def test_hierarchy_on_the_short_range_matrix_gives_the_same_solution(tight):
    """[solver] amg_drop (default 0.35): BoomerAMG built on the PPE matrix without its weak
    entries preconditions the full matrix, whose residual the KSP still drives to rtol; at a
    tight tolerance the force over the first 75 steps is that of the hierarchy built on the
    full matrix (amg_drop = 0), and the cheaper hierarchy needs more iterations (it is a
    poorer approximation of the full operator's inverse)."""
    steps = 75
    case = _case()
    assert case.solver.amg_drop > 0
    fy0, _, its0, _ = _run(replace_case(case, solver={"rtol": 1e-10, "position_rtol": 1e-10,
                                                      "amg_drop": 0.0}), steps)
    fy, its = tight[0][:steps], tight[2][:steps]
    assert np.abs(fy0 - fy).max() <= 1e-6 * np.abs(fy).max()
    assert its.mean() > its0.mean()
