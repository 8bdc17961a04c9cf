#!/usr/bin/env python3
"""Run the validation cases under mpirun, then write the validation report (scripts/report.py).

    python scripts/validate.py [--ranks 2] [--cases a,b,...] [--t-end T] [--results DIR]
                               [--out DIR]

Each case runs as ``mpirun --oversubscribe -n R .venv/bin/python -m parmps cases/NAME.toml
-o DIR/NAME.h5 --t-end T -q`` (output of the run in DIR/NAME.log), one case at a time.
After the cases (all of them, no --cases) the cost benchmark runs once into DIR/cost.json
(scripts/bench.py, the default's serial 5 mm step against the classic scheme's).
Then scripts/report.py writes the report from every run in DIR; without --out only when
every case's run is there (a subset's would replace the complete report with a partial one).
Resumable: a case whose DIR/NAME.h5 is finished (root attr ``completed`` true) and reached the
requested t_end is skipped; an unfinished one with a checkpoint DIR/NAME.ckpt.h5 (written on
Ctrl-C / SIGINT / SIGTERM to this script, which passes SIGTERM to the ranks) is continued from
it with ``--restart``.  Default t_end: 0.25 s for the paper
cases (the 0.18 s snapshot and flow separation exist), 0.12 s for the gravity-free and
resolution cases, which only need the force-fit window (0.8 t_sep <= 0.102 s), 0.07 s for the
20 deg wedge (0.8 t_sep = 0.056 s), 0.06 s at V = 2 m/s, 5 s of still water, 2 s afloat, 0.22 s for
the bow flare.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

from bench import UNBOUND

from parmps.errors import EXIT_INTERRUPTED

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PYTHON = os.path.join(ROOT, ".venv", "bin", "python")
DEFAULT_RESULTS = os.path.join(ROOT, "results", "validation", "runs")
DEFAULT_OUT = os.path.join(ROOT, "results", "validation")
#: Validation cases, cheapest first, with their default t_end (s).
CASES: dict[str, float] = {
    "wedge45_10mm": 0.12, "wedge45_7p5mm": 0.12,
    "wedge30": 0.25, "wedge30_lattice": 0.25, "wedge45": 0.25, "wedge60": 0.25,
    "wedge30_g0": 0.12, "wedge45_g0": 0.12, "wedge60_g0": 0.12,
    # issue #14's convergence, still-water and similarity targets (scripts/report_targets.py)
    "wedge45_g0_10mm": 0.12, "wedge20_g0_10mm": 0.07, "wedge20_g0_7p5mm": 0.07,
    "still_water_5s": 5.0, "wedge45_g0_7p5mm": 0.12, "wedge20_g0": 0.07,
    "wedge45_g0_dt04": 0.12, "wedge45_g0_v2": 0.06, "still_water_5s_dt01": 5.0,
    "wedge45_g0_dt01": 0.12,
    # issue #17: a hull floating at its draft and one released above it (report_bodies.py)
    "floating_hull": 2.0, "settling_hull": 4.0, "bowflare": 0.22, "bowflare_7p5mm": 0.22,
    "wedge30_heel10_g0": 0.1,
    "wedge45_g0_fall": 0.14, "wedge30_drop_10mm": 0.03, "wedge30_drop": 0.03,
    # Tveitnes et al. (2008), constant-velocity entry to twice the chine height (report_tveitnes)
    "wedge30_tveitnes_10mm": 0.39, "wedge30_tveitnes": 0.39, "wedge30_tveitnes_g0_10mm": 0.39,
    "wedge30_tveitnes_v072_10mm": 0.52,
    "wedge45_g0_3p5mm": 0.12,        # about 25 min on 2 ranks: last
}
#: The cost target's benchmark (issue #14, target 8), run once after the cases into RUNS/cost.json.
COST_CMD = ["scripts/bench.py", "cases/wedge30.toml", "--spacing", "0.005", "--scheme",
            "consistent,classic", "--steps", "10", "--warmup", "3"]


def _attrs(path: str) -> dict:
    """Root attributes of an HDF5 file ({} if missing or unreadable)."""
    if not os.path.isfile(path):
        return {}
    import h5py

    try:
        with h5py.File(path, "r", locking=False) as f:
            return dict(f.attrs)
    except (OSError, KeyError, ValueError):
        return {}


def finished(path: str, t_end: float) -> bool:
    """True if ``path`` is a completed parmps output that reached ``t_end``."""
    a = _attrs(path)
    return bool(a.get("completed", False)) and float(a.get("t_end", 0.0)) >= t_end - 1e-9


def _env() -> dict[str, str]:
    return dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                OMP_NUM_THREADS="1")


def _tail(path: str, n: int = 8) -> str:
    try:
        with open(path, errors="replace") as fh:
            return "".join(fh.readlines()[-n:])
    except OSError:
        return ""


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _children(pid: int) -> list[int]:
    """The process ids of pid's children (Linux /proc; [] where it cannot be read)."""
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(c) for c in fh.read().split()]
    except (OSError, ValueError):
        return []


def _run(cmd: list[str], log_path: str, mode: str) -> int:
    """Run cmd with output appended to log_path; on Ctrl-C / SIGINT / SIGTERM let it write
    its checkpoint.

    The run gets a session of its own and the signal is passed to mpirun's children (the
    ranks) alone: a signal to the whole group also reached mpirun, which then killed the
    ranks while they wrote the checkpoint (thirty-sixth session)."""
    with open(log_path, mode) as log:
        log.write("$ " + " ".join(cmd) + "\n")
        log.flush()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=_env(),
                                cwd=ROOT, start_new_session=True)
        try:
            return proc.wait()
        except KeyboardInterrupt:
            print("  interrupted: waiting for the run to write its checkpoint ...", flush=True)
            for rank in _children(proc.pid):
                try:
                    os.kill(rank, signal.SIGTERM)
                except OSError:
                    pass
            try:
                proc.wait(timeout=300)
            except (KeyboardInterrupt, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
            return EXIT_INTERRUPTED


def run_case(name: str, ranks: int, t_end: float, results: str) -> int:
    """Run (or skip, or continue) one case; print one line; return its exit code (0 = ok)."""
    case_path = os.path.join(ROOT, "cases", f"{name}.toml")
    out = os.path.join(results, f"{name}.h5")
    ckpt = os.path.join(results, f"{name}.ckpt.h5")
    log_path = os.path.join(results, f"{name}.log")
    if not os.path.isfile(case_path):
        print(f"{name:15s} failed: no case file {case_path}", flush=True)
        return 2
    if finished(out, t_end):
        print(f"{name:15s} skipped (finished output {out} is there)", flush=True)
        return 0
    # one rank unbound: Open MPI binds every 1-rank job to core 0 (two at once share it)
    base = ["mpirun", "--oversubscribe", "-n", str(ranks)] + UNBOUND * (ranks == 1) + [
        PYTHON, "-m", "parmps", case_path, "-o", out, "--t-end", f"{t_end:g}", "-q"]
    t0 = time.perf_counter()
    code = None
    if os.path.isfile(ckpt) and os.path.isfile(out):
        code = _run(base + ["--restart", ckpt], log_path, "a")
        if code == 2:                    # checkpoint unusable (other set-up, t_end): start over
            code = None
    if code is None:
        for stale in (out, ckpt):
            if os.path.exists(stale):
                os.remove(stale)
        code = _run(base, log_path, "w")
    wall = time.perf_counter() - t0
    status = str(_attrs(out).get("status", ""))
    if code != 0 and status.startswith("interrupted"):   # mpirun reports 1, not the rank's 130
        print(f"{name:15s} {status} after {wall:.0f} s; checkpoint {ckpt}", flush=True)
        return EXIT_INTERRUPTED
    if code == 0:
        if os.path.exists(ckpt):
            os.remove(ckpt)                  # finished: the checkpoint is no longer needed
        print(f"{name:15s} ran in {wall:.0f} s on {ranks} rank(s), t_end {t_end:g} s -> {out}",
              flush=True)
    else:
        print(f"{name:15s} failed with code {code} after {wall:.0f} s (log: {log_path})",
              flush=True)
        tail = _tail(log_path)
        if tail:
            print("    " + tail.rstrip().replace("\n", "\n    "), flush=True)
    return code


def work(name: str, t_end: float) -> float:
    """A case's cost in fluid particle-steps (its water blocks over the spacing squared, times
    its steps with the settling ones), for the remaining time estimate; 0 if unreadable."""
    from parmps.config import load_case

    try:
        c = load_case(os.path.join(ROOT, "cases", f"{name}.toml"))
    except Exception:        # the run itself names what is wrong with the file
        return 0.0
    area = sum((b.x[1] - b.x[0]) * (b.y[1] - b.y[0]) for b in c.water)
    return area / c.domain.spacing ** 2 * (t_end + c.time.settle) / c.time.dt


def _left(rate: float, works: list[float]) -> str:
    """'about 2 h 05 min left' from seconds per unit of work and the remaining cases' work."""
    m = round(rate * sum(works) / 60)
    return f"about {m // 60} h {m % 60:02d} min left" if m >= 60 else f"about {m} min left"


def main(argv: list[str] | None = None) -> int:
    """Run the requested cases, then the report; returns 0 if every case finished."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ranks", type=int, default=2, help="MPI ranks per run (default 2)")
    ap.add_argument("--cases", help="comma-separated case names (default: all): "
                                    + ",".join(CASES))
    ap.add_argument("--t-end", type=float, help="override every case's t_end (s)")
    ap.add_argument("--results", default=DEFAULT_RESULTS,
                    help="folder for the HDF5 outputs and logs (default results/validation/runs)")
    ap.add_argument("--out", help="report folder (default results/validation with the default "
                                  "--results, else RESULTS/report; without --out the report "
                                  "is written only when every case's run is there)")
    a = ap.parse_args(argv)
    # a job started in the background inherits SIGINT ignored: pausing it with kill -INT
    # (or -TERM) must still reach _run
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    names = [s.strip() for s in a.cases.split(",") if s.strip()] if a.cases else list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}; known: {', '.join(CASES)}")
    if a.ranks < 1 or (a.t_end is not None and not a.t_end > 0):
        ap.error("--ranks must be >= 1 and --t-end > 0")
    results = os.path.abspath(a.results)
    os.makedirs(results, exist_ok=True)
    out = a.out or (DEFAULT_OUT if results == os.path.abspath(DEFAULT_RESULTS)
                    else os.path.join(results, "report"))
    print(f"validation: {len(names)} case(s) on {a.ranks} rank(s) -> {results}", flush=True)
    failed = []
    t_ends = {n: a.t_end if a.t_end is not None else CASES[n] for n in names}
    works = {n: work(n, t_ends[n]) for n in names}
    spent = done = 0.0          # wall time and work of the cases run (not skipped) so far
    for k, name in enumerate(names):
        t0 = time.perf_counter()
        code = run_case(name, a.ranks, t_ends[name], results)
        if code == EXIT_INTERRUPTED:
            print("validation interrupted; run again to continue", flush=True)
            return EXIT_INTERRUPTED
        if code:
            failed.append(name)
        wall = time.perf_counter() - t0
        if wall > 5.0:           # it ran (a skipped case takes well under a second)
            spent, done = spent + wall, done + works[name]
        if k + 1 < len(names) and spent > 0 and done > 0:
            print(f"  {k + 1} of {len(names)} cases done, "
                  + _left(spent / done, [works[n] for n in names[k + 1:]])
                  + " at this run's pace"
                  + ("" if a.cases else " (and about 5 min of cost benchmark)"), flush=True)
    cost = os.path.join(results, "cost.json")
    if not a.cases and not os.path.isfile(cost):
        print("cost: scripts/bench.py, the default's and the classic scheme's 5 mm step",
              flush=True)
        if _run([PYTHON, *COST_CMD, "--json", cost], os.path.join(results, "cost.log"), "w"):
            failed.append("cost")
    missing = [n for n in CASES if not os.path.isfile(os.path.join(results, f"{n}.h5"))]
    if missing and not a.out:
        # a subset's runs would overwrite the complete report with a partial one
        print(f"report not written: {len(missing)} of {len(CASES)} validation runs are not in "
              f"{results} ({', '.join(missing[:3])}{', ...' if len(missing) > 3 else ''}); "
              "run them, or give --out DIR for a partial report", flush=True)
    else:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import report

        report.main(["--runs", results, "--out", out])
    if failed:
        print(f"failed: {', '.join(failed)}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
