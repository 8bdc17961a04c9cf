"""Shared helpers for the tests: case builders, the parmps command (serial or under mpirun)
and collective assertions.  Tests import the installed parmps (``make test`` installs it
editable into .venv); this folder is on the path through pyproject's ``pythonpath``."""
from __future__ import annotations

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = os.path.join(ROOT, "cases")
#: Environment of every parmps subprocess (Open MPI as root, one thread per rank).
ENV = dict(os.environ, OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1",
           OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def script_module(name: str):
    """scripts/NAME.py as a module (the scripts are not a package)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        name, os.path.join(ROOT, "scripts", f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def parmps_command(args: list[str], mpi: int = 0) -> list[str]:
    """``python -m parmps ARGS``, under ``mpirun -n MPI`` if mpi > 0."""
    cmd = [sys.executable, "-m", "parmps"] + list(args)
    return ["mpirun", "--oversubscribe", "-n", str(mpi)] + cmd if mpi else cmd


def run_parmps(args: list[str], cwd, mpi: int = 0, timeout: float = 120):
    """Run the command to its end; CompletedProcess with text stdout / stderr."""
    return subprocess.run(parmps_command(args, mpi), cwd=cwd, env=ENV, capture_output=True,
                          text=True, timeout=timeout)


def spawn_parmps(args: list[str], cwd, mpi: int = 0):
    """Start the command; Popen with text pipes."""
    return subprocess.Popen(parmps_command(args, mpi), cwd=cwd, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def assert_all(cond, msg: str = "") -> None:
    """Assert on every rank of COMM_WORLD together: a failure on one rank must not leave the
    others waiting in the next collective."""
    from mpi4py import MPI

    bad = MPI.COMM_WORLD.allgather(not bool(cond))
    assert not any(bad), f"{msg} (failed on ranks {[r for r, b in enumerate(bad) if b]})"


def small_wedge_toml(deadrise: float = 45.0, spacing: float = 0.01, t_end: float = 0.06,
                     arrangement: str = "uniform", gravity: float = 9.81,
                     extra: str = "", width: float = 1.2, depth: float = 0.5) -> str:
    """A coarse wedge in a 1.2 m x 0.8 m tank with 0.5 m of water (a few seconds per run);
    width / depth narrow the tank and lower its water (the tank stays 0.3 m above it), the
    apex on the calm surface at mid-width."""
    return f"""
[case]
name = "small_wedge"
[domain]
width = {width}
height = {depth + 0.3:.12g}
spacing = {spacing}
[fluid]
gravity = {gravity}
[[water]]
x = [0.0, {width}]
y = [0.0, {depth}]
[wedge]
deadrise_deg = {deadrise}
height = 0.15
apex = [{width / 2:.12g}, {depth}]
arrangement = "{arrangement}"
[time]
dt = {0.04 * spacing}
t_end = {t_end}
[output]
snapshot_every = 50
progress_every = 100000
{extra}
"""
