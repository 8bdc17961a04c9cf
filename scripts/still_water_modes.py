#!/usr/bin/env python3
"""Growth rates of still water's linearised step (``parmps.linearise``): is the scheme at rest
stable, and where do its fastest modes live?

    python scripts/still_water_modes.py [--width 0.1] [--depth 0.08] [--spacing 0.01]
        [--dt 5e-4] [--gravity 9.81] [--settle 0.01] [--mps key=value ...] [--plot modes.png]
        [--central]

A water block width x depth in a tank of that width (cases/still_water.toml otherwise) settles
for --settle s, then every fluid coordinate and velocity is perturbed in turn (4 N steps of the
real solver) and the eigenvalues of the one-step map are printed as growth rates ln|mu| / dt
(1/s) with their angular frequencies and where each mode's amplitude sits (centroid, as a
fraction of width and in m above the floor).  --plot draws the four fastest modes' position
parts.  Not a test: it prints figures.  ``--mps gradient='"consistent"'`` etc. change [mps]
keys (values parsed as TOML); the defaults are NLG, the quiet start of the ninth session.
--central takes the mean of the +eps and -eps maps (``linearise.step_map``): symmetric modes
where the lattice sits on a kink of the step.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tomllib

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

NLG = {"gamma": 0.0, "gradient": "ghost", "divergence": "kernel", "compressibility": 0.0,
       "free_surface": "linear", "kernel": "c1", "wall_pressure": "neumann",
       # the default's one-signed position correction, max(eps, 0), has no linearisation
       "position_correction": 0.0}


def build(width: float, depth: float, spacing: float, dt: float, gravity: float,
          mps: dict):
    """The still-water case with these changes (PPE tolerance 1e-13 for the differences)."""
    from parmps.config import Water, check_geometry, load_case, replace_case
    case = load_case(os.path.join(ROOT, "cases", "still_water.toml"))
    case = dataclasses.replace(case, water=(Water(x=[0.0, width], y=[0.0, depth]),))
    case = replace_case(case, domain={"width": width, "spacing": spacing},
                        fluid={"gravity": gravity}, mps={**NLG, **mps},
                        time={"dt": dt, "t_end": 10.0},
                        solver={"rtol": 1e-13, "position_rtol": 1e-13, "max_it": 2000})
    check_geometry(case)
    return case


def rates(case, settle: float,
          central: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(rate, frequency, vectors, x) of the linearised step after settling."""
    from mpi4py import MPI

    from parmps.linearise import growth_rates, step_map
    from parmps.solver import Simulation
    sim = Simulation(case, MPI.COMM_SELF)
    try:
        sim.initialise()
        for _ in range(int(round(settle / case.time.dt))):
            sim.step()
        m, x = step_map(sim, central=central)
    finally:
        sim.destroy()
    return (*growth_rates(m, case.time.dt), x)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=float, default=0.1)
    ap.add_argument("--depth", type=float, default=0.08)
    ap.add_argument("--spacing", type=float, default=0.01)
    ap.add_argument("--dt", type=float, default=5e-4)
    ap.add_argument("--gravity", type=float, default=9.81)
    ap.add_argument("--settle", type=float, default=0.01)
    ap.add_argument("--mps", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--plot", default=None)
    ap.add_argument("--modes", type=int, default=8)
    ap.add_argument("--central", action="store_true")
    a = ap.parse_args(argv)
    mps = tomllib.loads("\n".join(a.mps))
    case = build(a.width, a.depth, a.spacing, a.dt, a.gravity, mps)
    rate, freq, vec, x = rates(case, a.settle, a.central)
    n = len(x)
    print(f"{n} fluid particles, dt {a.dt:g} s, g {a.gravity:g} m/s2, [mps] {mps or 'NLG'}")
    print(f"{'rate 1/s':>9} {'freq rad/s':>10} {'x / width':>9} {'y m':>6}")
    shown = []
    for k in range(len(rate)):
        if len(shown) == a.modes:
            break
        if k and np.isclose(rate[k], rate[k - 1]) and np.isclose(freq[k], freq[k - 1]):
            continue                                # the conjugate of the last one
        amp = np.abs(vec[:2 * n, k]).reshape(n, 2).sum(1)
        amp /= amp.sum()
        shown.append(k)
        print(f"{rate[k]:9.2f} {freq[k]:10.1f} {(amp * x[:, 0]).sum() / a.width:9.2f} "
              f"{(amp * x[:, 1]).sum():6.3f}")
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, 4, figsize=(16, 4), squeeze=False)
        for ax, k in zip(axes[0], shown):
            v = vec[:2 * n, k].real.reshape(n, 2)
            v /= max(np.abs(v).max(), 1e-300)
            ax.scatter(x[:, 0], x[:, 1], c=np.hypot(*v.T), s=12, cmap="viridis")
            ax.quiver(x[:, 0], x[:, 1], v[:, 0], v[:, 1], scale=15)
            ax.set_title(f"{rate[k]:.1f} 1/s, {freq[k]:.1f} rad/s")
            ax.set_aspect("equal")
        fig.suptitle("still water: fastest modes of the linearised step (displacement)")
        fig.savefig(a.plot, dpi=80)
        print("wrote", a.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
