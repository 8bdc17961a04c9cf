#!/usr/bin/env python3
"""Benchmark: time per step by phase for a case, at one or more rank counts.

    python scripts/bench.py [CASE] [--steps N] [--warmup W] [--ranks 1,2] [--spacing 0.005,0.0025]
                            [--petsc="-ppe_pc_type gamg"] [--scheme consistent,classic]
                            [--vary SECTION.KEY=V1,V2] [--json PATH]

For each rank count the case runs W warm-up steps (numba compilation, first AMG set-up) and then
N timed steps under mpirun; rank 0 prints particles, seconds per step split by phase (maximum
over ranks), KSP iterations, the ratio step / (AMG setup + KSP solve), peak memory, and the
projected wall time to the case's t_end.  ``--petsc`` passes PETSc options to the runs (as
PETSC_OPTIONS), e.g. another preconditioner for the same matrices; ``--scheme`` runs the case
with each named [mps] preset in turn (issue #14's cost target: the default's step against the
classic scheme's, measured in one run); ``--vary`` runs it with each value of one case key in
turn (e.g. ``--vary solver.amg_drop=0,0.35``).  Not a test: it prints figures.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: mpirun options of a 1-rank job: unbound (Open MPI would bind it to core 0)
UNBOUND = ["--bind-to", "none"]


def worker(case_path: str, steps: int, warmup: int, out_json: str, spacing: float,
           scheme: str = "", setting: str = "") -> None:
    sys.path.insert(0, ROOT)
    from mpi4py import MPI

    from parmps.config import load_case, replace_case
    from parmps.solver import Simulation
    from parmps.stepinfo import PHASES
    comm = MPI.COMM_WORLD
    case = load_case(case_path)
    if spacing:       # same case at another resolution, dt scaled with the spacing
        scale = spacing / case.domain.spacing
        case = replace_case(case, domain={"spacing": spacing}, time={"dt": case.time.dt * scale})
    if scheme:        # the same case with another [mps] scheme preset (its other keys drop)
        case = replace_case(case, mps={"scheme": scheme})
    if setting:       # one key of the case changed: section.key=value (a TOML value)
        import tomllib
        key, val = setting.split("=", 1)
        section, name = key.split(".", 1)
        case = replace_case(case, **{section: {name: tomllib.loads(f"v = {val}")["v"]}})
    sim = Simulation(case, comm)
    sim.initialise()
    counts = sim.global_counts()
    for _ in range(warmup):
        sim.step()
    totals = dict.fromkeys(PHASES, 0.0)
    its = its_position = 0
    traffic0 = dict(sim.decomp.traffic)
    comm.Barrier()
    t0 = time.perf_counter()
    for _ in range(steps):
        info = sim.step()
        its += info.iterations
        its_position += info.ppe.position_iterations
        for k, v in info.phases.items():
            totals[k] += v
    comm.Barrier()
    wall = (time.perf_counter() - t0) / steps
    per = {k: comm.allreduce(v / steps, op=MPI.MAX) for k, v in totals.items()}
    # the least over ranks too: a phase that waits at a collective carries the others'
    # imbalance (max - min), not its own cost
    per_min = {k: comm.allreduce(v / steps, op=MPI.MIN) for k, v in totals.items()}
    owned = comm.allgather(len(sim.parts["gid"]))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0     # MiB on Linux
    rss_all = comm.allreduce(rss, op=MPI.SUM)
    halo = comm.allreduce(sim.decomp.halo_count(), op=MPI.SUM)
    # point-to-point messages and bytes sent per rank per step (max over ranks), collectives
    traffic = {k: comm.allreduce((v - traffic0[k]) / steps, op=MPI.MAX)
               for k, v in sim.decomp.traffic.items()}
    if comm.rank == 0:
        ppe = per["amg_setup"] + per["ksp_solve"]
        n_steps = round(case.time.t_end / case.time.dt)
        res = {"ranks": comm.size, "spacing": case.domain.spacing, "scheme": case.mps.scheme,
               "particles": counts["particles"], "ppe_rows": counts["ppe"],
               "step_s": wall, "ppe_s": ppe, "ratio": wall / ppe if ppe else float("nan"),
               "phases_s": per, "phases_min_s": per_min, "owned_per_rank": owned,
               "ksp_iterations": its / steps,
               "position_ksp_iterations": its_position / steps,
               "peak_rss_mib": rss_all, "kib_per_particle": rss_all * 1024 / counts["particles"],
               "halo_particles": halo, "traffic_per_step": traffic,
               "us_per_particle_step": wall / counts["particles"] * 1e6,
               "projected_run_s": wall * n_steps, "t_end": case.time.t_end}
        with open(out_json, "w") as fh:
            json.dump(res, fh)
    sim.destroy()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case", nargs="?", default=os.path.join(ROOT, "cases", "wedge30.toml"))
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--ranks", default="1", help="comma-separated rank counts, e.g. 1,2")
    ap.add_argument("--spacing", default="", help="comma-separated spacings (m) to run the case "
                                                   "at, dt scaled alike; default: the case's")
    ap.add_argument("--petsc", default="", help="PETSc options for the runs, e.g. "
                                                "\"-ppe_pc_type gamg\"")
    ap.add_argument("--scheme", default="", help="comma-separated [mps] scheme presets to run "
                                                  "the case with, e.g. consistent,classic "
                                                  "(the cost of one against the other in one "
                                                  "run); default: the case's own")
    ap.add_argument("--vary", default="", help="one case key and the values to run it with, "
                                               "e.g. solver.amg_drop=0,0.35")
    ap.add_argument("--set", default="", help=argparse.SUPPRESS)
    ap.add_argument("--json", help="also write the figures as JSON here")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        worker(a.case, a.steps, a.warmup, a.worker, float(a.spacing or 0), a.scheme, a.set)
        return 0
    env = dict(os.environ, OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", NUMBA_NUM_THREADS="1")
    if a.petsc:
        env["PETSC_OPTIONS"] = (env.get("PETSC_OPTIONS", "") + " " + a.petsc).strip()
    results: dict[str, dict] = {}
    key, _, vals = a.vary.partition("=")
    settings = [f"{key}={v}" for v in vals.split(",")] if a.vary else [""]
    runs = [(float(v) if v else 0.0, sc, st)
            for v in (a.spacing.split(",") if a.spacing else [""])
            for sc in (a.scheme.split(",") if a.scheme else [""]) for st in settings]
    for sp, scheme, setting in runs:
        base = None
        for n in [int(r) for r in a.ranks.split(",")]:
            tmp = f"/tmp/parmps-bench-{os.getpid()}-{n}.json"
            # one rank unbound: Open MPI binds every 1-rank job to core 0, so two at once
            # would share it
            cmd = ["mpirun", "--oversubscribe", "-n", str(n)] + UNBOUND * (n == 1) + [
                sys.executable, __file__, a.case,
                "--steps", str(a.steps), "--warmup", str(a.warmup), "--worker", tmp]
            if sp:
                cmd += ["--spacing", str(sp)]
            if scheme:
                cmd += ["--scheme", scheme]
            if setting:
                cmd += ["--set", setting]
            subprocess.run(cmd, check=True, env=env)
            with open(tmp) as fh:
                r = json.load(fh)
            os.remove(tmp)
            base = base or (r if n == 1 else None)
            r["speedup"] = base["step_s"] / r["step_s"] if base else None
            r["petsc_options"] = a.petsc
            r["setting"] = setting
            results[f"{r['spacing']:g}m/{n}" + (f"/{scheme}" if scheme else "")
                    + (f"/{setting}" if setting else "")] = r
            ph = "  ".join(f"{k} {v * 1e3:.1f}" for k, v in r["phases_s"].items())
            print(f"{os.path.relpath(a.case, ROOT)} ({r['scheme']}"
                  + (f", {setting}" if setting else "") + f") at {r['spacing'] * 1e3:g} mm, "
                  f"{r['particles']} particles, ranks {n}: step {r['step_s']:.3f} s, AMG setup "
                  f"+ KSP solve {r['ppe_s']:.3f} s, ratio {r['ratio']:.2f}, KSP its "
                  f"{r['ksp_iterations']:.1f}"
                  + (f" (+ {r['position_ksp_iterations']:.1f} position correction)"
                     if r.get("position_ksp_iterations") else "")
                  + f", peak RSS {r['peak_rss_mib']:.0f} MiB "
                  f"({r['kib_per_particle']:.2f} KiB/particle), halo {r['halo_particles']}, "
                  f"projected to t_end {r['projected_run_s'] / 60:.1f} min"
                  + (f", speedup {r['speedup']:.2f}" if r["speedup"] else ""), flush=True)
            print(f"  phases (ms/step, max over ranks, {a.steps} steps after {a.warmup} "
                  f"warm-up): {ph}", flush=True)
            if n > 1:
                lo = "  ".join(f"{k} {v * 1e3:.1f}" for k, v in r["phases_min_s"].items())
                print(f"  phases, least over ranks: {lo}; owned particles per rank "
                      f"{' / '.join(str(c) for c in r['owned_per_rank'])}", flush=True)
            tr = r["traffic_per_step"]
            print(f"  {r['us_per_particle_step']:.2f} us per particle-step; per rank per step "
                  f"(max): {tr['messages']:.0f} messages, {tr['bytes'] / 1024:.0f} KiB, "
                  f"{tr['collectives']:.0f} parmps collectives (PETSc's own not counted)",
                  flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
