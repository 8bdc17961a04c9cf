"""Command line: ``python -m parmps CASE.toml``, ``python -m parmps info|plot OUT.h5``.

Input is validated on every rank before the first collective call, so a bad case gives one line
(from rank 0) and exit code 2 on all ranks, never a hang.  Options that start with a single dash
(``-ppe_ksp_monitor``, ``-log_view``) are handed to PETSc.
"""
from __future__ import annotations

import argparse
import os
import sys

from .config import CaseError, case_warnings, load_case, replace_case

EXIT_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse prints usage too)
        print(f"parmps: error: {message} (see --help)", file=sys.stderr)
        sys.exit(EXIT_INPUT)


def _run_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="parmps", description=(
        "Run an MPS case. Serial: python -m parmps CASE.toml; parallel: mpirun -n 2 python -m "
        "parmps CASE.toml. Other commands: 'parmps info OUT.h5', 'parmps plot OUT.h5'. "
        "PETSc options (single dash) pass through, e.g. -ppe_ksp_monitor, -log_view."),
        epilog="Exit codes: 0 done, 2 bad input, 3 solver failure or blow-up.")
    p.add_argument("case", help="case file (TOML), see README 'Case file reference'")
    p.add_argument("--output", "-o", help="HDF5 output path (default from [output] path or "
                                          "results/<case name>.h5)")
    p.add_argument("--t-end", type=float, help="override [time] t_end (s), for a quick look")
    p.add_argument("--restart", metavar="CHECKPOINT",
                   help="continue from a checkpoint (<output>.ckpt.h5); appends to the output "
                        "file if it exists, dropping anything after the checkpoint's step")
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


def _fail(msg: str, rank: int) -> int:
    if rank == 0:
        print(f"parmps: error: {msg}", file=sys.stderr, flush=True)
    return EXIT_INPUT


def _world_rank() -> int:
    for var in ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"):
        if var in os.environ:
            return int(os.environ[var])
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("info", "plot"):
        from .inspect import main as inspect_main
        return inspect_main(argv)
    if argv and argv[0] == "run":
        argv = argv[1:]
    ours, petsc = _split_petsc(argv)
    args = _run_parser().parse_args(ours)
    rank = _world_rank()     # known before MPI starts: errors print once, no collective yet
    try:
        case = load_case(args.case)
        if args.t_end is not None:
            if not args.t_end > 0:
                raise CaseError(f"--t-end {args.t_end:g}: must be > 0 s")
            case = replace_case(case, time={"t_end": args.t_end})
        output = args.output or case.output_path
        _check_output(output)
        restart = None
        if args.restart:
            from .checkpoint import read_checkpoint
            restart = read_checkpoint(args.restart)
            _check_restart(case, restart, args.restart)
    except CaseError as exc:
        return _fail(str(exc), rank)
    if rank == 0:
        for msg in case_warnings(case):
            print(f"parmps: warning: {msg}", file=sys.stderr, flush=True)
    from mpi4py import MPI

    from .ppe import init_petsc
    from .runner import Log, run_case
    init_petsc(petsc)
    comm = MPI.COMM_WORLD
    log = Log(comm.Get_rank(), 0 if args.quiet else (2 if args.verbose else 1))
    return run_case(case, comm, output, log, restart=restart)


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
    from .config import parse_case
    old = parse_case(state["case_toml"], source=path)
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
