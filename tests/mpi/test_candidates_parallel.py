"""The issue #14 candidates (particle shifting, ECS source, relaxation time; the Neumann,
free-slip wall, after the solve or inside the PPE; the ghost free surface with the kernel
Laplacian) give the same wedge on 2 ranks as serially: the shift reads halo positions,
velocities and surface flags, the wall models and the consistent gradient halo pressures and
velocities; a reused
preconditioner maps rows across ranks after migration."""
import numpy as np
import pytest
from mpi4py import MPI

from parmps.config import parse_case, replace_case
from parmps.solver import Simulation
from tests_helpers import assert_all, small_wedge_toml

WORLD = MPI.COMM_WORLD
MPS = """[mps]
gradient = "kernel"
divergence = "kernel"
shifting = 1.0
shifting_form = "courant"
source = "ecs"
density_relaxation_time = 0.002
"""


def _run(case, comm, steps):
    sim = Simulation(case, comm)
    sim.initialise()
    fy = np.array([sim.step().fy for _ in range(steps)])
    parts = sim.gather()
    sim.destroy()
    return fy, parts


WALLS = """[mps]
gradient = "kernel"
divergence = "kernel"
gamma = 0.0
wall_pressure = "extrapolated"
wall_slip = "free"
"""


GHOST = WALLS.replace("gamma = 0.0", "gamma = 0.02") + """free_surface = "ghost"
laplacian = "kernel"
re_laplacian = 2.1
"""


# walls and dummies as rows of the PPE (non-symmetric, FGMRES): their rows read halo fluid and
# halo walls, the divergence halo slip velocities
IN_PPE = WALLS.replace('"extrapolated"', '"neumann"') + """free_surface = "ghost"
kernel = "c1"
"""


# the consistent gradient (the default scheme's, here with the kernel at its default): its
# renormalisation and residual repulsion read halo pressures
CONSISTENT = IN_PPE.replace('"ghost"', '"linear"').replace('gradient = "kernel"',
                                                         'gradient = "consistent"')


# the exact projection's operator D M G (parmps.exact): PETSc multiplies rows held on other
# ranks
EXACT = CONSISTENT + "exact_projection = 0.5\n"


# the default scheme with the walls as mirrors in the gradient (parmps.mirror: the images come
# from the rows' neighbours, halo included) and the sparse particles' divergence faded
MIRRORS = """[mps]
tank_wall_gradient = "mirror"
body_gradient = "mirror"
surface_fade = "sparse"
"""


@pytest.mark.parametrize("mps,reuse", [(MPS, 1), (WALLS, 1), (GHOST, 1), (IN_PPE, 1),
                                       (CONSISTENT, 1), (EXACT, 1), ("", 4), (MIRRORS, 1)],
                         ids=["shifting+ecs", "neumann+slip", "ghost+kernel_laplacian",
                              "walls_in_ppe+ghost+c1", "consistent+linear", "exact",
                              "amg_reuse", "mirrors+sparse"])
def test_candidates_match_serial(mps, reuse):
    case = parse_case(small_wedge_toml(45.0, t_end=0.02, extra=mps).replace(
        "[output]", "[solver]\nrtol = 1e-12\nposition_rtol = 1e-12\nmax_it = 2000\n[output]"))
    case = replace_case(case, solver={"amg_reuse": reuse})
    fy_par, parts_par = _run(case, WORLD, 50)
    ref = _run(case, MPI.COMM_SELF, 50) if WORLD.rank == 0 else None
    fy_ser, parts_ser = WORLD.bcast(ref, root=0)
    parts_par = WORLD.bcast(parts_par, root=0)
    assert_all(np.array_equal(parts_par["gid"], parts_ser["gid"]), "gid sets differ")
    scale = max(np.abs(fy_ser).max(), 1.0)
    assert_all(np.abs(fy_par - fy_ser).max() <= 1e-6 * scale, "force differs")
    assert_all(np.abs(parts_par["x"] - parts_ser["x"]).max() <= 1e-9, "positions differ")
    # wetted (within the first spacing of entry some steps read p = 0 on the body)
    assert_all(fy_ser[-10:].mean() > 0, "no force")
