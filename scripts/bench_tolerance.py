#!/usr/bin/env python3
"""KSP tolerance study: the same wedge run at several relative (or absolute) tolerances.

    python scripts/bench_tolerance.py [CASE] [--rtol 1e-10,1e-8,1e-6,1e-4] [--atol-scale 0,...]
                                      [--position-rtol 1e-6,1e-4] [--spacing S] [--t-end T]
                                      [--gravity G] [--json PATH]

Each run goes serially through the same ``Simulation`` as ``python -m parmps``, from the same
initial particles.  Printed per tolerance: F / (rho V^3 t) fitted over the default window
(``parmps.results.fit_force``), its difference from the tightest run, the largest difference
of the body Cp over s / (Vt) at t = 0.04 / 0.06 / 0.08 s after contact (binned profile,
``parmps.flowfeatures``; relative to the tightest run's Cp maximum), the first step at which
the force differs from the tightest run's by more than 1 %, mean KSP iterations and the time
in the PPE per step.  ``--atol-scale k`` runs with rtol 1e-12 and an absolute tolerance
k rho V^2 (on the rows' scaled residual), to compare a physical floor with a relative one.
``--position-rtol`` adds runs at the case's rtol with another tolerance for the position
correction's solve ([solver] position_rtol; its iterations are printed after the first
solve's); the reference is the tightest rtol run.  Not a test: it prints figures.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

TIMES = (0.04, 0.06, 0.08)


def run(case, rtol: float, atol: float, prtol: float) -> dict:
    from mpi4py import MPI

    from parmps import flowfeatures as ff
    from parmps.config import replace_case
    from parmps.solver import Simulation
    case = replace_case(case, solver={"rtol": rtol, "position_rtol": prtol})
    sim = Simulation(case, MPI.COMM_SELF)
    sim.ppe.atol = atol
    sim.initialise()
    tc = case.contact_time()
    n = round(case.time.t_end / case.time.dt)
    t, fy, its, pits, ppe_s = [], [], [], [], 0.0
    profiles = {}
    want = {round((tc + tt) / case.time.dt): tt for tt in TIMES}
    t0 = time.perf_counter()
    for _ in range(n):
        info = sim.step()
        t.append(info.t)
        fy.append(info.fy)
        its.append(info.iterations)
        pits.append(info.ppe.position_iterations)
        ppe_s += info.phases["amg_setup"] + info.phases["ksp_solve"]
        if info.step + 1 in want:
            P = sim.parts
            w = case.wedge
            prof = ff.wall_pressure_profile(
                P["x"][:, 0], P["x"][:, 1], P["p"], P["kind"], sim.body_ref[0],
                sim.body_ref[1], case.wedge_height(), case.domain.spacing, ff.calm_level(case),
                case.fluid.density, case.fluid.gravity, w.velocity, w.deadrise_deg,
                info.t - tc)
            profiles[want[info.step + 1]] = ff.similarity_frame(prof, w.deadrise_deg)
    wall = time.perf_counter() - t0
    sim.destroy()
    from parmps.results import fit_force
    fit = fit_force(np.array(t), np.array(fy), case, tc)
    return {"rtol": rtol, "atol": atol, "prtol": prtol, "t": np.array(t), "fy": np.array(fy),
            "coefficient": fit.coefficient, "iterations": float(np.mean(its)),
            "position_iterations": float(np.mean(pits)),
            "ppe_s": ppe_s / n, "step_s": wall / n, "profiles": profiles}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", nargs="?", default=os.path.join(ROOT, "cases", "wedge45_10mm.toml"))
    ap.add_argument("--rtol", default="1e-10,1e-8,1e-6,1e-4")
    ap.add_argument("--atol-scale", default="", help="absolute tolerances in rho V^2")
    ap.add_argument("--position-rtol", default="",
                    help="position-correction solve tolerances, at the case's rtol")
    ap.add_argument("--spacing", type=float, default=0.0)
    ap.add_argument("--t-end", type=float, default=0.11)
    ap.add_argument("--gravity", type=float, default=None)
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    from parmps.config import load_case, replace_case
    case = load_case(a.case)
    changes = {"time": {"t_end": a.t_end}}
    if a.spacing:
        changes["domain"] = {"spacing": a.spacing}
        changes["time"]["dt"] = case.time.dt * a.spacing / case.domain.spacing
    if a.gravity is not None:
        changes["fluid"] = {"gravity": a.gravity}
    case = replace_case(case, **changes)
    rho_v2 = case.fluid.density * case.wedge.velocity ** 2
    rtols = [float(r) for r in a.rtol.split(",") if r]
    prtols = [float(r) for r in a.position_rtol.split(",") if r]
    runs = [(r, 0.0, r) for r in rtols]
    runs += [(1e-12, float(k) * rho_v2, 1e-12) for k in a.atol_scale.split(",") if k]
    runs += [(case.solver.rtol, 0.0, r) for r in prtols if r != case.solver.rtol]
    res = []
    for rtol, atol, prtol in runs:
        res.append(run(case, rtol, atol, prtol))
        r = res[-1]
        print(f"  ran rtol {rtol:.0e} atol {atol:.3g} position_rtol {prtol:.0e}: "
              f"C = {r['coefficient']:.5f}, {r['iterations']:.1f} its, "
              f"{r['step_s']:.3f} s/step", flush=True)
    ref = min(res, key=lambda r: (r["rtol"] if r["atol"] == 0 else 1.0, r["prtol"]))
    print(f"\n{case.case.name}: {case.domain.spacing * 1e3:g} mm, dt {case.time.dt * 1e3:g} ms, "
          f"g = {case.fluid.gravity:g}, to {a.t_end:g} s; reference rtol {ref['rtol']:.0e}")
    print("| tolerance | F/(rho V^3 t) | vs ref | max dCp / Cp_max (0.04/0.06/0.08 s) | "
          "first step with \\|dFy\\| > 1 % | KSP its (+ position correction's) | "
          "PPE s/step |")
    print("|---|---|---|---|---|---|---|")
    out = []
    for r in res:
        dc = r["coefficient"] / ref["coefficient"] - 1
        dcp = []
        for tt in TIMES:
            a_, b_ = r["profiles"].get(tt), ref["profiles"].get(tt)
            if a_ is None or b_ is None:
                dcp.append(float("nan"))
                continue
            top = np.nanmax(b_["cp_mean"])
            dcp.append(float(np.nanmax(np.abs(a_["cp_mean"] - b_["cp_mean"])) / top))
        big = np.abs(r["fy"] - ref["fy"]) > 0.01 * np.maximum(np.abs(ref["fy"]), 1.0)
        first = int(np.argmax(big)) if big.any() else -1
        tol = (f"rtol {r['rtol']:.0e}" if r["atol"] == 0
               else f"atol {r['atol'] / rho_v2:.0e} rho V^2")
        if r["prtol"] != r["rtol"] and r["atol"] == 0:
            tol += f", position_rtol {r['prtol']:.0e}"
        print(f"| {tol} | {r['coefficient']:.4f} | {dc:+.3%} | "
              + " / ".join(f"{d:.3f}" for d in dcp)
              + f" | {first if first >= 0 else 'never'} | {r['iterations']:.1f}"
              + (f" + {r['position_iterations']:.1f}" if r["position_iterations"] else "")
              + " | "
              f"{r['ppe_s']:.3f} |")
        out.append({"tolerance": tol, "coefficient": r["coefficient"], "vs_ref": dc,
                    "dcp": dcp, "first_1pc_step": first, "iterations": r["iterations"],
                    "position_iterations": r["position_iterations"],
                    "ppe_s": r["ppe_s"], "step_s": r["step_s"]})
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
