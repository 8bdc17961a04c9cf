"""Command line: ``python -m parmps CASE.toml``, ``python -m parmps info|plot OUT.h5``.

Input is validated on every rank before the first collective call, so a bad case gives one line
(from rank 0) and exit code 2 on all ranks, never a hang.  Options that start with a single dash
(``-ppe_ksp_monitor``, ``-log_view``) are handed to PETSc.
"""
from __future__ import annotations

import argparse
import os
import sys
import traceback

from .console import ArgError, ArgParser, error_line, warning_line
from .errors import (
    EXIT_FAILURE,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_OUTPUT,
    CaseError,
)
from .output import check_existing_output
from .results import one_line
from .tools import TOOLS, tool_main


def _run_parser() -> argparse.ArgumentParser:
    p = ArgParser(prog="parmps", description=(
        "Run an MPS case. Serial: python -m parmps CASE.toml; parallel: mpirun -n 2 python -m "
        "parmps CASE.toml. Other commands: 'parmps info OUT.h5', 'parmps plot OUT.h5'. "
        "PETSc options (single dash) pass through, e.g. -ppe_ksp_monitor, -log_view."),
        epilog=f"Exit codes: {EXIT_OK} done, {EXIT_INPUT} bad input, {EXIT_FAILURE} solver "
               f"failure or blow-up, {EXIT_OUTPUT} output not writable, {EXIT_INTERRUPTED} "
               f"interrupted (checkpoint written), {EXIT_INTERNAL} unexpected error (a bug).")
    p.add_argument("case", help="case file (TOML), see README 'Case file reference'")
    p.add_argument("--output", "-o", help="HDF5 output path (default from [output] path or "
                                          "results/<case name>.h5)")
    p.add_argument("--t-end", type=float, help="override [time] t_end (s), for a quick look")
    p.add_argument("--restart", metavar="CHECKPOINT",
                   help="continue from a checkpoint (<output>.ckpt.h5); appends to the output "
                        "file if it exists, dropping anything after the checkpoint's step")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an output file that holds a completed run (kept otherwise)")
    p.add_argument("--quiet", "-q", action="store_true", help="only errors and the summary")
    p.add_argument("--verbose", "-v", action="store_true", help="also per-phase timings")
    return p


def _split_petsc(argv: list[str]) -> tuple[list[str], list[str]]:
    """Separate PETSc options (-name [value]) from ours (--name, positionals)."""
    ours, petsc = [], []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a.startswith("-") and not a.startswith("--") and len(a) > 2 and a[1].isalpha() \
                and a not in ("-o", "-q", "-v", "-h"):
            petsc.append(a)
            if i + 1 < len(argv) and not argv[i + 1].startswith("-"):
                nxt = argv[i + 1]
                if not nxt.endswith(".toml"):
                    petsc.append(nxt)
                    i += 1
        else:
            ours.append(a)
        i += 1
    return ours, petsc


#: How long the ranks of a failed start wait for each other (s) before ending the job anyway.
FAIL_WAIT = 20.0


def _fail(msg: str, rank: int) -> int:
    """Rank 0 prints the one line; under mpirun every rank then meets the others before it
    exits: a rank that exits with code 2 first makes mpirun kill rank 0, sometimes before its
    line is out.  The meeting is a non-blocking barrier with a deadline, so a rank that did not
    fail (which the same checks on the same files rule out) cannot make the others hang."""
    if rank == 0:
        error_line(msg)
    if _world_size() > 1:
        import time

        from mpi4py import MPI
        req = MPI.COMM_WORLD.Ibarrier()
        deadline = time.monotonic() + FAIL_WAIT
        while not req.Test():
            if time.monotonic() > deadline:
                MPI.COMM_WORLD.Abort(EXIT_INPUT)
            time.sleep(0.005)
    return EXIT_INPUT


def _world_size() -> int:
    for var in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"):
        if var in os.environ:
            return int(os.environ[var])
    return 1


def _world_rank() -> int:
    for var in ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"):
        if var in os.environ:
            return int(os.environ[var])
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in TOOLS:
        return tool_main(argv)
    if argv and argv[0] == "run":
        argv = argv[1:]
    ours, petsc = _split_petsc(argv)
    rank = _world_rank()     # known before MPI starts: errors print once, no collective yet
    try:
        args = _run_parser().parse_args(ours)
    except ArgError as exc:
        return _fail(f"{exc} (see --help)", rank)
    from .config import case_warnings, load_case, ppe_options, replace_case

    try:
        case = load_case(args.case)
        if args.t_end is not None:
            if not args.t_end > 0:
                raise CaseError(f"--t-end {args.t_end:g}: must be > 0 s")
            case = replace_case(case, time={"t_end": args.t_end})
        output = args.output or case.output_path
        _check_output(output)
        check_existing_output(output, overwrite=args.overwrite, appending=bool(args.restart))
        restart = None
        if args.restart:
            from .checkpoint import read_checkpoint
            restart = read_checkpoint(args.restart)
            _check_restart(case, restart, args.restart)
    except CaseError as exc:
        return _fail(str(exc), rank)
    if rank == 0:
        for msg in case_warnings(case):
            warning_line(msg)
    from mpi4py import MPI

    from .console import Log
    from .ppe import check_options, init_petsc, set_options
    from .runner import run_case
    init_petsc(petsc)
    set_options(ppe_options(case))
    problem = check_options()        # every rank alone, same options: no collective yet
    if problem:
        return _fail(problem, rank)
    comm = MPI.COMM_WORLD
    log = Log(comm.Get_rank(), 0 if args.quiet else (2 if args.verbose else 1))
    try:
        return run_case(case, comm, output, log, restart=restart)
    except Exception as exc:   # a bug or an unforeseen failure on this rank: end the whole job
        error_line(f"rank {comm.Get_rank()}: unexpected {type(exc).__name__}: {one_line(exc)}"
                   + ("" if args.verbose else " (traceback with --verbose)"))
        if args.verbose:
            traceback.print_exc()
        sys.stdout.flush()
        sys.stderr.flush()
        if comm.Get_size() > 1:
            comm.Abort(EXIT_INTERNAL)    # the other ranks may wait in a collective
        return EXIT_INTERNAL


def _check_output(path: str) -> None:
    """The output folder must exist or be creatable, and accept a file (probed, then removed)."""
    if os.path.isdir(path):
        raise CaseError(f"--output {path}: is a directory, expected a file name")
    folder = os.path.dirname(os.path.abspath(path))
    probe = os.path.join(folder, f".parmps-probe-{os.getpid()}")
    try:
        os.makedirs(folder, exist_ok=True)
        with open(probe, "w"):
            pass
        os.remove(probe)
    except OSError as exc:
        raise CaseError(f"--output {path}: folder {folder} is not writable "
                        f"({exc.strerror})") from None


def _check_restart(case, state: dict, path: str) -> None:
    """The checkpoint must come from the same set-up (t_end and output settings may differ)."""
    from .config import stored_case

    old = stored_case(state["case_toml"], path, state.get("mps_settings"))
    if not state.get("mps_settings") and old.mps != case.mps:
        raise CaseError(f"--restart {path}: checkpoint was written before [mps] scheme "
                        f"existed, when the defaults were the classic scheme's; add [mps] "
                        f"scheme = \"classic\" to {case.source} to continue it")
    for table in ("domain", "fluid", "water", "wedge", "mps"):
        if getattr(old, table) != getattr(case, table):
            raise CaseError(f"--restart {path}: checkpoint was written for a different "
                            f"[{table}] table than {case.source}")
    if abs(old.time.dt - case.time.dt) > 1e-15:
        raise CaseError(f"--restart {path}: checkpoint dt {old.time.dt:g} s differs from "
                        f"[time] dt = {case.time.dt:g} s")
    if state["step"] >= round(case.time.t_end / case.time.dt):
        raise CaseError(f"--restart {path}: checkpoint is at t = {state['time']:g} s, not "
                        f"before t_end = {case.time.t_end:g} s (raise --t-end)")
