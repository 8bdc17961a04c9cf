"""Serial-vs-parallel agreement, conservation, halo completeness and empty strips.

Run by `make test` under mpirun -n 2 and -n 3.  The serial reference is computed on rank 0 with
COMM_SELF inside the same test and broadcast, so both runs see identical input.
"""
import numpy as np
import pytest
from mpi4py import MPI

from parmps.config import load_case, parse_case, replace_case
from parmps.geometry import FLUID
from parmps.neighbors import neighbor_lists
from parmps.solver import Simulation
from tests_helpers import ROOT, assert_all, small_wedge_toml

WORLD = MPI.COMM_WORLD



# Tight KSP tolerance: the runs then differ by the partition-dependent round-off of AMG and of
# the reductions only; over N steps this stays far below 1e-6 of the force scale.
TIGHT = {"rtol": 1e-12, "position_rtol": 1e-12, "max_it": 2000}


def _run(case, comm, steps):
    sim = Simulation(case, comm)
    sim.initialise()
    forces = [sim.step() for _ in range(steps)]
    fy = np.array([f.fy for f in forces])
    parts = sim.gather()
    rebal = sim.decomp.rebalances
    sim.destroy()
    return fy, parts, rebal


def _compare(case, steps, rtol_force, atol_x):
    fy_par, parts_par, _ = _run(case, WORLD, steps)
    ref = None
    if WORLD.rank == 0:
        ref = _run(case, MPI.COMM_SELF, steps)
    fy_ser, parts_ser, _ = WORLD.bcast(ref, root=0)
    parts_par = WORLD.bcast(parts_par, root=0)
    assert_all(np.array_equal(parts_par["gid"], parts_ser["gid"]), "gid sets differ")
    scale = max(np.abs(fy_ser).max(), 1.0)
    df = np.abs(fy_par - fy_ser).max()
    dx = np.abs(parts_par["x"] - parts_ser["x"]).max()
    assert_all(df <= rtol_force * scale, f"force differs by {df:.3g} N/m (scale {scale:.3g})")
    assert_all(dx <= atol_x, f"positions differ by {dx:.3g} m")
    return fy_ser


def test_wedge_matches_serial():
    case = parse_case(small_wedge_toml(45.0, t_end=0.02, extra=""))
    case = replace_case(case, solver=TIGHT)
    fy = _compare(case, steps=50, rtol_force=1e-6, atol_x=1e-9)
    assert fy[-10:].mean() > 0      # wetted (in the first spacing of entry, p = 0 steps occur)


def test_still_water_matches_serial():
    case = replace_case(load_case(f"{ROOT}/cases/still_water.toml"), solver=TIGHT)
    _compare(case, steps=30, rtol_force=1e-6, atol_x=1e-9)


def test_conservation_with_migration_and_rebalancing():
    """Dam-break-like flow (a water column collapsing) moves particles across strips; with a
    tiny rebalance threshold the strips move too.  Count, gids and fluid volume stay."""
    text = small_wedge_toml(45.0, t_end=0.08).split("[wedge]")[0].replace(
        "x = [0.0, 1.2]", "x = [0.0, 0.4]") + """
[time]
dt = 0.0004
t_end = 0.08
[parallel]
rebalance_threshold = 1.001
rebalance_check_every = 5
"""
    case = parse_case(text)
    sim = Simulation(case, WORLD)
    sim.initialise()
    gids0 = np.sort(np.concatenate(WORLD.allgather(sim.parts["gid"])))
    fluid0 = sim.decomp.sum(int((sim.parts["kind"] == FLUID).sum()))
    moved = 0
    for _ in range(200):        # the collapse's front crosses the strip bound by 0.08 s
        owner_before = {int(g): WORLD.rank for g in sim.parts["gid"][sim.parts["kind"] == FLUID]}
        sim.step()
        moved += sum(1 for g in sim.parts["gid"] if int(g) not in owner_before)
    gids1 = np.sort(np.concatenate(WORLD.allgather(sim.parts["gid"])))
    fluid1 = sim.decomp.sum(int((sim.parts["kind"] == FLUID).sum()))
    # a step migrates before it moves the particles: after the last one, migrate once more
    own = sim.decomp.owner(sim.decomp.migrate(sim.parts)["x"])
    moved_all = sim.decomp.sum(moved)
    sim.destroy()
    assert_all(np.array_equal(gids0, gids1), "gids changed")
    assert_all(fluid1 == fluid0, "fluid particle count (volume) changed")
    assert_all((own == WORLD.rank).all(), "a particle sits outside its owner's strip")
    if WORLD.size > 1:
        assert_all(moved_all > 0 and sim.decomp.rebalances > 0, "no migration or rebalance")


def test_halo_neighbour_sets_equal_serial():
    """Every owned particle's neighbours (by gid) with owned + halo particles equal those found
    over all particles at once."""
    case = parse_case(small_wedge_toml(30.0))
    sim = Simulation(case, WORLD)
    sim.initialise()
    for _ in range(5):
        sim.step()
    P = sim.parts
    dec = sim.decomp
    halo = dec.build_halo({"gid": P["gid"], "x": P["x"]})
    x = np.concatenate([P["x"], halo["x"]])
    gid = np.concatenate([P["gid"], halo["gid"]])
    ip, ind = neighbor_lists(x, len(P["gid"]), sim.cutoff)
    allx = np.concatenate(WORLD.allgather(P["x"]))
    allg = np.concatenate(WORLD.allgather(P["gid"]))
    ip2, ind2 = neighbor_lists(allx, len(allg), sim.cutoff)
    # Lattice pairs sit exactly at the cutoff (5 l0): whether round-off keeps them depends on
    # the cell grid's origin, and their weight is 0 anyway, so compare strictly inside it.
    inside = sim.cutoff * (1.0 - 1e-9)

    def sets(xs, gs, iptr, idx, n):
        out = {}
        for i in range(n):
            js = idx[iptr[i]:iptr[i + 1]]
            near = np.hypot(*(xs[js] - xs[i]).T) < inside
            out[int(gs[i])] = set(gs[js[near]].tolist())
        return out
    mine = sets(x, gid, ip, ind, len(P["gid"]))
    ref = sets(allx, allg, ip2, ind2, len(allg))
    total = sim.decomp.sum(len(mine))
    sim.destroy()
    assert_all(all(mine[g] == ref[g] for g in mine), "neighbour sets differ from serial")
    assert_all(total == len(ref), "owned particles do not partition the set")


def test_strip_without_fluid():
    """Equal-width strips with the water in the left sixth of the tank: ranks > 0 own walls
    only (with up to 5 ranks; more ranks split the water too), and the run still matches
    serial."""
    text = small_wedge_toml(45.0).split("[wedge]")[0].replace(
        "x = [0.0, 1.2]", "x = [0.0, 0.2]") + """
[time]
dt = 0.0004
t_end = 0.02
[parallel]
strips = "equal"
"""
    case = replace_case(parse_case(text), solver=TIGHT)
    sim = Simulation(case, WORLD)
    sim.initialise()
    n_fluid = (sim.parts["kind"] == FLUID).sum()
    sim.destroy()
    assert_all(WORLD.rank == 0 or n_fluid == 0 or WORLD.size > 5, "rank > 0 owns fluid")
    _compare(case, steps=20, rtol_force=1e-6, atol_x=1e-9)
    if WORLD.size == 1:
        pytest.skip("needs more than one rank to have a strip without fluid")


class _NoPickle:
    """The decomposition's communicator with mpi4py's pickling (lower-case) collectives
    disabled: any call raises.  Everything else goes to the real communicator."""

    PICKLED = ("allreduce", "allgather", "alltoall", "bcast", "gather", "scatter", "exscan",
               "scan", "reduce")

    def __init__(self, comm):
        self._comm = comm

    def __getattr__(self, name):
        if name in self.PICKLED:
            raise AssertionError(f"pickled collective comm.{name} inside the time step")
        return getattr(self._comm, name)


def test_reductions_through_buffers():
    """Sums, extrema, flags and the row offset over ranks: exact values and Python types."""
    from parmps.decomp import Decomposition
    dec = Decomposition(WORLD, halo_width=0.1, bin_width=0.01)
    r, n = WORLD.rank, WORLD.size
    got = (dec.sum(r + 1), dec.sum(0.5 * r), dec.max(float(r)), dec.min(-r), dec.any(r == n - 1),
           dec.any(False), dec.exscan(r + 1))
    want = (n * (n + 1) // 2, 0.25 * n * (n - 1), float(n - 1), -(n - 1), True, False,
            r * (r + 1) // 2)
    assert_all(got == want and type(got[0]) is int and type(got[1]) is float,
               f"reductions {got} != {want}")


def test_time_step_uses_no_pickled_collective():
    """A wedge step, with rebalancing checked every step, and a snapshot's gather through the
    decomposition's buffer-based calls only (#16: no pickled collective inside the time
    loop); the gathered snapshot holds every particle once, in gid order, with its fields."""
    case = parse_case(small_wedge_toml(45.0, t_end=0.01, extra=""))
    case = replace_case(case, parallel={"rebalance_check_every": 1,
                                        "rebalance_threshold": 1.01})
    sim = Simulation(case, WORLD)
    sim.initialise()
    sim.decomp.comm = _NoPickle(WORLD)
    try:
        for _ in range(3):
            sim.step()
        snap = sim.gather()
        n_total = sim.decomp.sum(len(sim.parts["gid"]))
        mine = {int(g): (x[0], x[1], p) for g, x, p in zip(sim.parts["gid"], sim.parts["x"],
                                                           sim.parts["p"])}
    finally:
        sim.decomp.comm = WORLD
        sim.destroy()
    everyone = WORLD.gather(mine, root=0)
    if WORLD.rank == 0:
        want = {g: v for d in everyone for g, v in d.items()}
        ok = (len(snap["gid"]) == n_total == len(want)
              and np.all(np.diff(snap["gid"]) > 0)
              and all(want[int(g)] == (x[0], x[1], p)
                      for g, x, p in zip(snap["gid"], snap["x"], snap["p"])))
    else:
        ok = snap is None
    assert_all(ok, "the gathered snapshot is not every particle once, by gid, with its fields")


def test_free_heave_and_heel_match_serial():
    """A heeled wedge in free heave: the body's velocity comes from the global force, so every
    rank moves it alike and the run matches the serial one."""
    case = parse_case(small_wedge_toml(45.0, t_end=0.012).replace(
        'arrangement = "uniform"',
        'arrangement = "uniform"\nmotion = "free_heave"\nmass = 80.0\nheel_deg = 8.0'))
    case = replace_case(case, solver=TIGHT)
    fy = _compare(case, steps=30, rtol_force=1e-6, atol_x=1e-9)
    assert fy[-1] > 0


def test_polygon_section_matches_serial():
    """The bow-flare section (tests/test_polygon.py), its V already in the water and the
    flare's concave corners at the surface: the general depth and keep-out paths give the
    serial run on every rank count."""
    flare = ("[[0.0, 0.0], [0.06, 0.104], [0.25, 0.214], [0.25, 0.3], [-0.25, 0.3], "
             "[-0.25, 0.214], [-0.06, 0.104]]")
    text = small_wedge_toml(45.0, t_end=0.012).replace(
        "deadrise_deg = 45.0\nheight = 0.15\napex = [0.6, 0.5]",
        f"outline = {flare}\napex = [0.6, 0.42]")
    assert "outline" in text
    case = replace_case(parse_case(text), solver=TIGHT)
    fy = _compare(case, steps=30, rtol_force=1e-6, atol_x=1e-9)
    assert fy[-1] > 0


def test_gauges_match_serial():
    """Gauge readings sum over every rank's fluid: equal to the serial ones."""
    text = open(f"{ROOT}/cases/still_water.toml").read()
    for k, x in enumerate((0.05, 0.2, 0.35)):       # across the strips of 2-8 ranks
        text += f'\n[[sensor]]\nname = "g{k}"\npoint = [{x}, 0.12]\n'
    case = replace_case(parse_case(text), solver=TIGHT)

    def gauges(comm):
        sim = Simulation(case, comm)
        sim.initialise()
        got = np.array([sim.step().sensors for _ in range(10)])
        sim.destroy()
        return got
    par = gauges(WORLD)
    ser = WORLD.bcast(gauges(MPI.COMM_SELF) if WORLD.rank == 0 else None, root=0)
    assert_all(np.allclose(par, ser, rtol=1e-7, atol=1e-6) and np.isfinite(ser).all(),
               f"gauges differ: {np.abs(par - ser).max():.3g} Pa")
