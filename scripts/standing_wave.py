#!/usr/bin/env python3
"""Does the free surface carry a small wave without feeding it?  A linear standing wave in the
still-water tank, its energy and amplitude printed against time.

    python scripts/standing_wave.py [--amplitude 0.5] [--t-end 3] [--every 0.125] [--dt 5e-4]
        [--case cases/still_water.toml] [--mps key=value ...]

The water of the case (one block filling the tank's width L, depth h) settles for 0.2 s with
its velocity relaxed (``Simulation.settle``, tau 20 ms), then gets the velocity of the first
sloshing mode at the phase where its surface is flat (linear potential flow, free-slip walls):

    u = -B sin(k x) cosh(k y),  v = B cos(k x) sinh(k y),  B = omega a / sinh(k h),
    k = pi / L,  omega^2 = g k tanh(k h)                 (y above the floor)

whose energy is all kinetic, E0 = rho g a^2 L / 4 per unit span.  Linear theory (viscosity
1e-6 m^2/s: decay nu k^2 t, 2e-4 over 3 s at L = 0.4 m) keeps the kinetic energy's peaks at E0
every half period and the surface's first-mode amplitude A1 = (2 / N) sum_s (y_s - mean)
cos(k x_s) over the surface particles between +-a.  Printed every --every s: KE / E0, the
surface particles' mean level (in spacings above its start), A1 / a, the fastest fluid
particle's speed (the wave's largest orbital speed is omega a coth(k h)) and where it is.
Not a test: it prints figures (a scheme that passes stays near KE peaks 1, A1 within +-1).
``--mps gradient='"consistent"'`` etc. change [mps] keys (values parsed as TOML).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tomllib

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def main(argv: list[str] | None = None) -> int:
    from mpi4py import MPI

    from parmps.config import load_case, replace_case
    from parmps.geometry import FLUID
    from parmps.solver import Simulation
    from parmps.theory import sloshing_mode

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default=os.path.join(ROOT, "cases", "still_water.toml"))
    ap.add_argument("--amplitude", type=float, default=0.5, help="a in spacings (default 0.5)")
    ap.add_argument("--t-end", type=float, default=3.0)
    ap.add_argument("--every", type=float, default=0.125)
    ap.add_argument("--dt", type=float, default=None)
    ap.add_argument("--mps", nargs="*", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    mps = tomllib.loads("\n".join(a.mps))
    case = load_case(a.case)
    time = {"t_end": 1e3} | ({"dt": a.dt} if a.dt else {})
    case = replace_case(case, mps=mps, time=time)
    if len(case.water) != 1 or case.wedge is not None:
        ap.error("--case: one water block and no body")
    l0, g, rho = case.domain.spacing, case.fluid.gravity, case.fluid.density
    width = case.domain.width
    depth = case.water[0].y[1] - case.water[0].y[0]
    amp = a.amplitude * l0
    k = math.pi / width
    sim = Simulation(case, MPI.COMM_SELF)
    try:
        sim.initialise()
        sim.settle(0.2, damping=0.02)
        P = sim.parts
        fl = P["kind"] == FLUID
        P["u"][fl], omega = sloshing_mode(P["x"][fl], width, depth, amp, g)
        m = rho * l0 * l0
        e0 = 0.25 * rho * g * amp * amp * width

        def measure() -> tuple[float, float, float, float, np.ndarray, bool]:
            P = sim.parts
            fl = P["kind"] == FLUID
            speed = np.hypot(*P["u"][fl].T)
            top = fl & P["surface"]
            ys = P["x"][top, 1]
            level = float(ys.mean())
            a1 = float(2.0 * ((ys - level) * np.cos(k * P["x"][top, 0])).mean())
            j = int(np.argmax(speed))
            return (0.5 * m * float((speed ** 2).sum()), level, a1, float(speed[j]),
                    P["x"][fl][j], bool(P["surface"][fl][j]))

        _, level0, _, _, _, _ = measure()
        print(f"standing wave: {width:g} m x {depth:g} m water, l0 {l0:g} m, dt "
              f"{case.time.dt:g} s, a {a.amplitude:g} l0, period {2 * math.pi / omega:.3f} s, "
              f"largest orbital speed {omega * amp / math.tanh(k * depth):.4f} m/s; "
              f"[mps] {mps or 'the case file'}")
        print(f"{'t s':>6} {'KE/E0':>7} {'level/l0':>8} {'A1/a':>6} {'u_max m/s':>9}  fastest at")
        n = int(round(a.t_end / case.time.dt))
        every = max(1, int(round(a.every / case.time.dt)))
        for s in range(1, n + 1):
            sim.step()
            if s % every == 0:
                ke, level, a1, umax, where, surf = measure()
                print(f"{sim.t:6.3f} {ke / e0:7.3f} {(level - level0) / l0:8.3f} "
                      f"{a1 / amp:6.2f} {umax:9.4f}  ({where[0]:.3f}, {where[1]:.3f})"
                      f"{' surface' if surf else ''}", flush=True)
    finally:
        sim.destroy()
    return 0


if __name__ == "__main__":
    sys.exit(main())
