"""The exact projection's operator ([mps] exact_projection, parmps.exact): its coefficients
are the operators they stand for, and with w = 1 the correction leaves no divergence."""
import numpy as np
import pytest

from parmps import exact
from parmps.config import parse_case
from parmps.consistent import NORMALS, consistent_rows
from parmps.errors import CaseError
from parmps.kernel import KERNEL_TANGENT, lattice_constants
from parmps.neighbors import neighbor_lists
from parmps.operators import divergence_kernel

L0 = 0.01
LC = lattice_constants(L0, kc=KERNEL_TANGENT["c1"])


def _cloud(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 20 x 12 lattice displaced at random by 0.1 l0 (its edges cut the supports like a free
    surface) and its neighbour list at re_n + l0 / 4."""
    g = np.mgrid[0:20, 0:12].reshape(2, -1).T * L0
    x = g + np.random.default_rng(seed).normal(0.0, 0.1 * L0, g.shape)
    ip, ind = neighbor_lists(x, len(x), LC.re_n + 0.25 * L0, L0)
    return x, ip, ind


def _apply(ptr, cols, coef, f):
    rows = np.repeat(np.arange(len(ptr) - 1), np.diff(ptr))
    out = np.zeros((len(ptr) - 1,) + coef.shape[1:])
    np.add.at(out, rows, coef * (f[cols][:, None] if coef.ndim == 2 else f[cols]))
    return out


@pytest.mark.parametrize("normal", NORMALS)
def test_gradient_rows_are_the_consistent_gradient_without_repulsion(normal):
    x, ip, ind = _cloud(1)
    n = len(x)
    p = np.random.default_rng(2).normal(size=n)
    on = np.random.default_rng(3).random(n) < 0.8
    ptr, cols, coef = exact.gradient_rows(x, ip, ind, LC, n, on, normal)
    ref = consistent_rows(x, p, ip, ind, LC, n, repulsion=False, normal=normal)[0]
    got = _apply(ptr, cols, coef, p)
    assert np.abs(got[on] - ref[on]).max() < 1e-12 * np.abs(ref).max()
    assert not got[~on].any()
    # interleaved: rows 2 i and 2 i + 1 are the x and y components
    p2, c2, v2 = exact.interleaved(ptr, cols, coef)
    assert np.allclose(_apply(p2, c2, v2, p).reshape(n, 2), got, rtol=0, atol=1e-12)


def test_divergence_rows_are_the_kernel_divergence_of_the_moving_particles():
    x, ip, ind = _cloud(4)
    n = len(x)
    rng = np.random.default_rng(5)
    u, moves = rng.normal(size=(n, 2)), rng.random(n) < 0.7
    factor = rng.random(n)
    ptr, cols, vals = exact.divergence_rows(x, ip, ind, LC, n, np.ones(n, bool), moves,
                                            factor)
    ref = factor * divergence_kernel(x, np.where(moves[:, None], u, 0.0), ip, ind, LC.re_n,
                                     LC.m0, n, LC.kc)
    got = _apply(ptr, cols, vals, u.reshape(-1))
    assert np.abs(got - ref).max() < 1e-12 * np.abs(ref).max()


CASE = """
[case]
name = "t"
[domain]
width = 0.3
height = 0.2
spacing = 0.01
[fluid]
viscosity = 0.0
[time]
dt = 0.0004
t_end = 0.01
[[water]]
x = [0.0, 0.3]
y = [0.0, 0.15]
[mps]
collision_distance = 0.0
gradient = "linear"
divergence = "kernel"             # what the exact projection needs, and no density
density_relaxation_spacings = 0.0   # term: the source is the divergence alone
{mps}
"""


def _divergence_left(mps: str) -> float:
    """One step of still water (gravity on) given a random velocity of 1e-4 m/s: RMS of the
    kernel divergence at x* after the correction over before it, on the fluid 4 l0 or more
    from the walls and 5 l0 or more below the surface (where p > 0: nothing clipped, and the
    walls' slip velocity does not enter)."""
    from mpi4py import MPI

    from parmps.geometry import FLUID
    from parmps.solver import Simulation
    sim = Simulation(parse_case(CASE.format(mps=mps)), MPI.COMM_SELF)
    seen = {}
    correct = sim._correct

    def spy(loc, p_rows, us, xs, surf):
        correct(loc, p_rows, us, xs, surf)
        seen.update(x=loc.x.copy(), kind=loc.kind.copy(), sp=loc.sp, si=loc.si,
                    before=us.copy(), after=sim.parts["u"].copy())
    sim._correct = spy
    try:
        sim.initialise()
        fluid = sim.parts["kind"] == FLUID
        rng = np.random.default_rng(7)
        sim.parts["u"][fluid] = rng.normal(0.0, 1e-4, (int(fluid.sum()), 2))
        sim.step()
    finally:
        sim.destroy()
    x, n = seen["x"], len(seen["x"])
    inner = ((seen["kind"] == FLUID) & (x[:, 0] > 4 * L0) & (x[:, 0] < 0.3 - 4 * L0)
             & (x[:, 1] > 4 * L0) & (x[:, 1] < 0.15 - 5 * L0))
    moving = (seen["kind"] == FLUID)[:, None]

    def div(u):
        return divergence_kernel(x, np.where(moving, u, 0.0), seen["sp"], seen["si"], LC.re_n,
                                 LC.m0, n, LC.kc)[inner]
    return float(np.sqrt(np.mean(div(seen["after"]) ** 2) / np.mean(div(seen["before"]) ** 2)))


def test_exact_projection_leaves_no_divergence_where_the_laplacian_leaves_most():
    """With w = 1 the correction's divergence is the source's (to the KSP tolerance); the
    Laplacian alone (w = 0) removes little of a particle-scale divergence (eleventh session:
    4-14 % next to the wedge)."""
    left_lap = _divergence_left("")
    left_exact = _divergence_left("exact_projection = 1.0")
    assert left_lap > 0.5, left_lap
    assert left_exact < 1e-5, left_exact


@pytest.mark.parametrize("key, value", [("wall_pressure", '"solved"'),
                                        ("divergence", '"laplacian"'), ("gradient", '"min"')])
def test_exact_projection_names_what_it_needs(key, value):
    text = CASE.replace('gradient = "linear"\n', "")
    if key == "divergence":
        text = "".join(ln for ln in text.splitlines(True) if not ln.startswith("divergence"))
    with pytest.raises(CaseError, match=f"exact_projection = 0.5: needs {key} = "):
        parse_case(text.format(mps=f"exact_projection = 0.5\n{key} = {value}"))
