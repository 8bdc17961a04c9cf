"""The commands that only read files or compute theory (no MPI): ``parmps info OUT.h5``,
``parmps plot OUT.h5`` and ``parmps similarity DEADRISE``.  A bad argument or a file that is
not a readable parmps output gives one ``parmps: error:`` line and exit code 2."""
from __future__ import annotations

import math
import os
import sys

from .console import ArgError, ArgParser, error_line
from .errors import EXIT_INPUT, EXIT_OK, CaseError, OutputError
from .results import Run, one_line

#: Commands other than running a case.
TOOLS = ("info", "plot", "similarity")


def _tool_parser() -> ArgParser:
    p = ArgParser(prog="parmps", description="Inspect a parmps HDF5 output file.")
    sub = p.add_subparsers(dest="command", metavar="{" + ",".join(TOOLS) + "}")
    sub.required = True
    pi = sub.add_parser("info", help="summary of a run: state, sizes, fitted F/(rho V^3 t)")
    pi.add_argument("h5", help="parmps output file (.h5)")
    pp = sub.add_parser("plot", help="write <stem>_force.png and <stem>_snapshots.png")
    pp.add_argument("h5", help="parmps output file (.h5)")
    pp.add_argument("--out-dir", help="folder for the PNG files (default: next to the .h5)")
    pp.add_argument("--times", help="snapshot times in s, comma-separated (default: nearest to "
                                    "0.02, 0.08, 0.18 s, else the last snapshots)")
    ps = sub.add_parser("similarity", help="the exact self-similar wedge-entry solution (g = 0) "
                                           "beside MLM and Wagner")
    ps.add_argument("deadrise", type=float, help="deadrise angle in degrees (10-65)")
    ps.add_argument("--csv", help="write the body Cp against s/(Vt) to this CSV file")
    return p


def tool_main(argv: list[str]) -> int:
    """Run ``info``, ``plot`` or ``similarity`` (argv[0]); returns the exit code (0, or 2 for
    bad input)."""
    path = "file"
    try:
        args = _tool_parser().parse_args(argv)
        if args.command == "similarity":
            return _similarity(args.deadrise, args.csv)
        path = args.h5
        if args.command == "info":
            return _while_written(path, lambda: _info(path))
        return _while_written(path, lambda: _plot(path, args.out_dir, args.times))
    except ArgError as exc:
        cmd = f"parmps {argv[0]}" if argv and argv[0] in TOOLS else "parmps"
        error_line(f"{exc} (see '{cmd} --help')")
    except BrokenPipeError:                     # output piped into head and the like
        sys.stderr.close()                      # nothing more to say, and no traceback
        return EXIT_OK
    except (OutputError, CaseError) as exc:
        error_line(str(exc))
    except (KeyError, OSError) as exc:          # a damaged file (e.g. killed mid-write)
        error_line(f"{path}: cannot read ({one_line(exc)})")
    return EXIT_INPUT


#: Reads of an output that a running job is writing: attempts, and the pause between them (s).
READ_ATTEMPTS, READ_PAUSE = 10, 0.3


def _while_written(path: str, action):
    """Run ``action`` (a read of ``path``); while a job holds the file (its lock file exists)
    a read can meet a half-flushed block, so a failed read is retried a few times before it
    counts as a damaged file."""
    import time

    from .output import lock_path
    for attempt in range(READ_ATTEMPTS):
        try:
            return action()
        except (KeyError, OSError, OutputError):
            if attempt == READ_ATTEMPTS - 1 or not os.path.exists(lock_path(path)):
                raise
            time.sleep(READ_PAUSE)


def _info(path: str) -> int:
    from .summary import info_lines

    with Run(path) as run:
        lines = info_lines(run)
    print("\n".join(lines))
    return EXIT_OK


def _parse_times(text: str) -> list[float]:
    try:
        times = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ArgError(f"--times {text!r}: expected comma-separated times in s, "
                       "e.g. 0.02,0.08") from None
    if not times or not all(math.isfinite(x) for x in times):
        raise ArgError(f"--times {text!r}: expected comma-separated finite times in s")
    return times


def _plot(path: str, out_dir: str | None, times_text: str | None) -> int:
    times = _parse_times(times_text) if times_text is not None else None
    Run(path).close()                          # validate before importing matplotlib
    folder = out_dir if out_dir is not None else os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out-dir {folder}: cannot create ({exc.strerror})") from None
    if not os.access(folder, os.W_OK):
        raise OutputError(f"--out-dir {folder}: not writable")
    from .plotting import plot_force, plot_snapshots

    stem = os.path.splitext(os.path.basename(path))[0]
    force_png = os.path.join(folder, f"{stem}_force.png")
    snap_png = os.path.join(folder, f"{stem}_snapshots.png")
    plot_force(path, force_png)
    print(force_png)
    plot_snapshots(path, snap_png, times)
    print(snap_png)
    return EXIT_OK


def _similarity(deadrise: float, csv_path: str | None) -> int:
    import time

    from . import similarity, theory

    lo, hi = similarity.SUPPORTED_RANGE_DEG
    if not (math.isfinite(deadrise) and lo <= deadrise <= hi):
        raise CaseError(f"similarity {deadrise:g}: deadrise must be in [{lo:g}, {hi:g}] deg "
                        "(where the self-similar solver converges)")
    if csv_path is not None:
        folder = os.path.dirname(os.path.abspath(csv_path))
        if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            raise CaseError(f"--csv {csv_path}: folder {folder} is missing or not writable")
    t0 = time.perf_counter()
    sol = similarity.exact(deadrise)
    wall = time.perf_counter() - t0
    mlm, wagner = theory.mlm_coefficient(deadrise), theory.wagner_coefficient(deadrise)
    c = sol.force_coefficient
    row = "{:<15} {}".format
    peak = ("at the keel" if sol.s_at_cp_max < 1e-9 else
            f"at s/(Vt) = {sol.s_at_cp_max:.4f}, z/(Vt) = {sol.z_at_cp_max_calm:.4f} above the "
            "calm level")
    xi, eta = sol.spray_root
    lines = [f"parmps similarity: {deadrise:g} deg wedge at constant speed, g = 0, exact "
             f"self-similar potential flow ({sol.panels} panels, {wall:.1f} s)",
             row("F/(rho V^3 t)", f"{c:.4f} exact (pressure integral; energy balance "
                 f"{sol.energy_force_coefficient:.4f})"),
             row("Cp_max", f"{sol.cp_max:.4f} {peak}  (Cp = p / (rho V^2 / 2))"),
             row("spray root", f"s/(Vt) = {sol.spray_root_s:.4f} along the side: x/(Vt) = "
                 f"{xi:.4f} from the centreline, {eta:.4f} above the calm level"),
             row("MLM", f"{mlm:.4f} (approximate, Korobkin 2004; MLM/exact = {mlm / c:.3f})"),
             row("Wagner", f"{wagner:.4f} (approximate, flat plate; Wagner/exact = "
                 f"{wagner / c:.3f})")]
    if csv_path is not None:
        similarity.write_csv(sol, csv_path)
        lines.append(row("csv", f"{csv_path} (s_over_Vt, z_over_Vt, cp)"))
    print("\n".join(lines))
    return EXIT_OK
