#!/usr/bin/env python3
"""How much of the divergence the projection removes: the PPE's target against its effect.

    python scripts/projection_gain.py CASE [--from 0.05] [--to 0.055] [--spacing S] [--dt DT]
                                           [--gravity G] [--mps key=value ...]

Runs CASE serially through ``Simulation`` to ``--to`` (s) and, for every step after ``--from``,
splits the fluid rows into those next to the body (within 1.5 l0 of a body wall particle) and
interior rows (5-15 l0 from it), free-surface rows left out.  Per group, averaged over the
steps, it prints the mean and RMS of

- ``div*``: the source's divergence of u* at x* (the PPE source's own value);
- ``T``: what the PPE asks the correction to remove, source * dt / rho
  ((1 - gamma) div* - gamma (n* - n0) / (n0 dt) for the mixed source);
- ``D(du)``: the divergence of the correction du = u^{n+1} - u* at x*, same operator and the
  same wall velocity treatment as the source (for an exact projection D(du) = -T);
- ``after``: the divergence of u^{n+1} at x*;
- ``eps``: (n* - n0) / n0;

and the correlation of D(du) with -T row by row.  A projection that acts on what it is asked
to remove has D(du) close to -T (ratio of RMS near 1, correlation near 1).  Not a test: it
prints figures.  ``--mps gamma=0.0`` etc. change [mps] keys (values parsed as TOML).

``--body-noise`` prints instead where along the body the step-to-step force noise comes from:
per band of s / (V t) (distance from the apex over V t, at the middle step), the body wall
particles' share of the mean Fy, their share of the variance of the force's first difference
(sum over bands = 1: cov(dF_band, dF) / var(dF)) and the RMS step-to-step change of their
pressure over rho V^2.
"""
from __future__ import annotations

import argparse
import os
import sys
import tomllib

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

FIELDS = ("div", "target", "ddu", "after", "eps")


def measure(case, t_from: float, t_to: float) -> dict[str, np.ndarray]:
    """Per group ("near", "inner"): rows of [mean of FIELDS, RMS of FIELDS, correlation]."""
    from mpi4py import MPI
    from scipy.spatial import cKDTree

    from parmps import operators as op
    from parmps.geometry import BODY, FLUID
    from parmps.neighbors import neighbor_lists
    from parmps.solver import Simulation

    sim = Simulation(case, MPI.COMM_SELF)
    sim.initialise()
    cap: dict[str, np.ndarray] = {}
    source, correct = sim.source, sim._correct

    def hooked_source(div, nd, n0, gamma, rho, dt):
        s = source(div, nd, n0, gamma, rho, dt)
        cap.update(div=div.copy(), target=s * dt / rho, eps=(nd - n0) / n0)
        return s

    def hooked_correct(loc, p_rows, us, xs, surf_own):
        correct(loc, p_rows, us, xs, surf_own)
        if sim.t < t_from:
            return
        lc = sim.lc
        # the step keeps only the dummies' rows of its long list after the assembly
        ip, ix = neighbor_lists(loc.x, loc.n_own, sim.cutoff, sim.l0, sim.origin)

        def seen(u):     # the velocity as the source's divergence sees it (free slip or not)
            if not sim.free_slip:
                return u
            return op.slip_velocity(loc.x, u, loc.kind, FLUID, ip, ix, lc.re_lap, loc.n_own)

        def div(u):
            if case.mps.divergence == "laplacian":     # the PPE pairs' MPS form at re_lap
                return op.divergence(loc.x, seen(u), ip, ix, lc.re_lap, lc.n0_lap, loc.n_own)
            return sim.divergence(loc.x, seen(u), loc.sp, loc.si, lc, loc.n_own, None)

        u_new = sim.parts["u"]
        cap["ddu"] = div(u_new - us)
        cap["after"] = div(u_new)

    sim.source = hooked_source
    sim._correct = hooked_correct
    groups: dict[str, list] = {"near": [], "inner": []}
    l0 = case.domain.spacing
    for _ in range(round(t_to / case.time.dt)):
        info = sim.step()
        if info.t < t_from + 1e-12:
            continue
        P = sim.parts
        d, _ = cKDTree(P["x"][P["kind"] == BODY]).query(P["x"])
        fluid = (P["kind"] == FLUID) & ~P["surface"]
        for name, sel in (("near", fluid & (d < 1.5 * l0)),
                          ("inner", fluid & (d > 5 * l0) & (d < 15 * l0))):
            v = [cap[k][sel] for k in FIELDS]
            groups[name].append([x.mean() for x in v] + [np.sqrt((x ** 2).mean()) for x in v]
                                + [np.corrcoef(v[2], -v[1])[0, 1]])
    sim.destroy()
    return {k: np.array(v).mean(axis=0) for k, v in groups.items()}


def body_noise(case, t_from: float, t_to: float) -> list[tuple]:
    """Rows (s0, s1, particles, share of mean Fy, share of var(dFy), RMS dp / rho V^2) per
    band of s / (V t) over the steps in [t_from, t_to], and the scatter RMS(dF) / (sqrt 2 F)."""
    from mpi4py import MPI

    from parmps.geometry import BODY
    from parmps.solver import Simulation

    sim = Simulation(case, MPI.COMM_SELF)
    sim.initialise()
    rec = []
    while sim.t < t_to - 1e-12:
        fy = sim.step().fy
        if sim.t >= t_from:
            P = sim.parts
            b = (P["kind"] == BODY) & (P["an"][:, 1] != 0)
            o = np.argsort(P["gid"][b])
            rec.append((P["gid"][b][o], P["x"][b][o], P["p"][b][o], P["an"][b][o, 1], fy,
                        sim.body_ref.copy(), sim.t))
    sim.destroy()
    assert all(np.array_equal(r[0], rec[0][0]) for r in rec), "body particles changed"
    fy = np.array([r[4] for r in rec])
    p = np.array([r[2] for r in rec])
    part = -p * np.array([r[3] for r in rec])          # each particle's share of Fy (N/m)
    mid = rec[len(rec) // 2]
    v = float(np.hypot(*sim.body_vel)) or 1.0
    s = np.hypot(*(mid[1] - mid[5]).T) / (v * mid[6])
    dF, dpart = np.diff(fy), np.diff(part, axis=0)
    share_var = (dpart * dF[:, None]).sum(axis=0) / (dF ** 2).sum()
    rho_v2 = case.fluid.density * v ** 2
    rows = []
    edges = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, np.inf)
    for a, b in zip(edges[:-1], edges[1:]):
        m = (s >= a) & (s < b) & (part.mean(axis=0) != 0)
        if m.any():
            rows.append((a, b, int(m.sum()), part.mean(axis=0)[m].sum() / fy.mean(),
                         share_var[m].sum(), np.sqrt((np.diff(p[:, m], axis=0) ** 2).mean())
                         / rho_v2))
    return rows, float(np.sqrt((dF ** 2).mean() / 2) / fy.mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--from", dest="t_from", type=float, default=0.05)
    ap.add_argument("--to", dest="t_to", type=float, default=0.055)
    ap.add_argument("--spacing", type=float, default=0.0)
    ap.add_argument("--dt", type=float, default=0.0)
    ap.add_argument("--gravity", type=float, default=None)
    ap.add_argument("--mps", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--body-noise", action="store_true",
                    help="where along the body the step-to-step force noise comes from")
    a = ap.parse_args()
    from parmps.config import load_case, replace_case
    case = load_case(a.case)
    if a.spacing:
        case = replace_case(case, domain={"spacing": a.spacing})
    if a.dt:
        case = replace_case(case, time={"dt": a.dt})
    if a.gravity is not None:
        case = replace_case(case, fluid={"gravity": a.gravity})
    if a.mps:
        case = replace_case(case, mps=tomllib.loads("\n".join(a.mps)))
    if a.body_noise:
        rows, scatter = body_noise(case, a.t_from, a.t_to)
        print(f"{a.case}: steps {a.t_from:g}-{a.t_to:g} s; step-to-step scatter "
              f"RMS(dF) / (sqrt 2 mean F) = {100 * scatter:.0f} %")
        print("s/(Vt) band   particles  share of mean Fy  share of var(dFy)  RMS dp/(rho V^2)")
        for r in rows:
            print(f"{r[0]:4.2f}-{r[1]:4.2f}  {r[2]:9d}  {r[3]:16.2f}  {r[4]:17.2f}  {r[5]:16.2f}")
        return
    res = measure(case, a.t_from, a.t_to)
    print(f"{a.case}: steps {a.t_from:g}-{a.t_to:g} s, per 1/s")
    print(f"{'rows':6s} " + " ".join(f"{k:>8s}" for k in FIELDS) + " | "
          + " ".join(f"{k:>8s}" for k in FIELDS) + " | corr(D(du), -T)")
    for name, r in res.items():
        print(f"{name:6s} " + " ".join(f"{x:8.3f}" for x in r[:5]) + " | "
              + " ".join(f"{x:8.3f}" for x in r[5:10]) + f" | {r[10]:.3f}")
    print("(first block: means; second: RMS)")


if __name__ == "__main__":
    main()
