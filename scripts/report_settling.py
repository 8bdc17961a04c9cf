"""The settling hull in the validation report (issue #17), for scripts/report_bodies.py.

``cases/settling_hull.toml`` releases the floating hull (45 deg V keel, vertical sides, 0.1 m
wide, 7.5 kg/m) at rest three spacings above its draft, after the water settled round it.  In
the closed pool the heave rings for long (only viscosity and the particles damp it), so the
checks are the ones energy and volume fix, not a decay rate:

- the apex's mean height over the run's last LAST seconds within SETTLE_TOL spacing of its
  equilibrium: the hull displacing its weight, m / rho = A_sub(level - apex), with the level
  where the water's area (N l0^2 of its N particles) and that displaced area fill the pool's
  width, W level = N l0^2 + m / rho;
- the apex never lower than the energy balance allows (``body.sinking_bound``, from the level
  at the release): a scheme that makes energy sinks the hull below it.
"""
from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy.optimize import brentq

from parmps.body import sinking_bound
from parmps.geometry import FLUID, area_below, body_outline
from parmps.results import OutputError, Run

NAME = "settling_hull"
NAMES = (NAME,)
SETTLE_TOL = 1.0         # spacings
LAST = 1.0               # s: the mean is taken over the run's last second


def equilibrium(outline: np.ndarray, area: float, width: float, displaced: float
                ) -> tuple[float, float]:
    """(level, apex height) of a body of this outline (apex at vertex 0) displacing
    ``displaced`` m^2 in a pool of ``width`` holding ``area`` m^2 of water."""
    level = (area + displaced) / width
    shape = outline - outline[0]

    def excess(apex_y: float) -> float:
        return area_below(shape + [outline[0, 0], apex_y], level) - displaced
    top = float(shape[:, 1].max())
    return level, float(brentq(excess, level - top, level))


def release_level(outline: np.ndarray, area: float, width: float) -> float:
    """The calm level with the body held where it is released: W level = area + A_sub(level)
    (a fixed point; A_sub grows by at most the body's width per metre of level, so it
    contracts for any body narrower than the pool)."""
    level = area / width
    for _ in range(60):
        level = (area + area_below(outline, level)) / width
    return level


def settling(path: str) -> dict:
    """Time after the release, the apex height against its equilibrium in spacings, the energy
    bound's lowest apex in the same units; {'error': ...} if the file is unusable."""
    try:
        with Run(path) as run:
            case, l0 = run.case, run.case.domain.spacing
            w, width, rho = case.wedge, case.domain.width, case.fluid.density
            t = run.series("/force/time") - float(run.attr("t_contact", 0.0) or 0.0)
            y = run.series("/body/position")[:, 1]
            snaps = run.snapshots()
            # the water at the release (the energy bound) and at the end (the equilibrium:
            # spray that left the tank is gone)
            n0, n = (int((run.snapshot(s, fields=("kind",))["kind"] == FLUID).sum())
                     for s in (snaps[0], snaps[-1]))
            completed = run.completed
    except (OutputError, KeyError, OSError, ValueError, IndexError) as exc:
        return {"error": " ".join(str(exc).split())}
    outline = body_outline(case)
    _, y_eq = equilibrium(outline, n * l0 * l0, width, w.mass / rho)
    level0 = release_level(outline, n0 * l0 * l0, width)
    drop = sinking_bound(w.mass, rho, case.fluid.gravity, w.velocity,
                         lambda s: area_below(outline - [0.0, s], level0), 1.0, 0.01 * l0)
    return {"t": t, "dy": (y - y_eq) / l0, "start": (w.apex[1] - y_eq) / l0,
            "bound": (w.apex[1] - drop - y_eq) / l0, "spacing": l0, "dt": case.time.dt,
            "completed": completed, "t_end": case.time.t_end}


def load(runs_dir: str) -> dict:
    p = os.path.join(runs_dir, f"{NAME}.h5")
    return {NAME: settling(p)} if os.path.isfile(p) else {}


def section(bodies: dict, out: str, dpi: int = 100) -> list[str]:
    """The PASS / MISS lines and settling.png (n/a when not run)."""
    r = bodies.get(NAME)
    if r is None or "error" in r:
        why = "not run" if r is None else r["error"]
        return [f"- **n/a**: settling hull (`cases/{NAME}.toml`): {why}"]
    t, dy = r["t"], r["dy"]
    done = bool(r["completed"]) and t.size and t[-1] >= r["t_end"] - 1e-9
    late = t >= t[-1] - LAST if t.size else t
    mean = float(dy[late].mean()) if late.any() else float("nan")
    low = float(dy.min()) if dy.size else float("nan")
    L = [f"- **{'PASS' if done and abs(mean) <= SETTLE_TOL else 'MISS'}**: settling hull "
         f"(`cases/{NAME}.toml`, released {r['start']:+.2f} spacings from its equilibrium): "
         f"mean over the last {LAST:g} s {mean:+.2f} spacings (within {SETTLE_TOL:g}; run to "
         f"{t[-1] if t.size else 0:.2f} s)",
         f"- **{'PASS' if done and low >= r['bound'] else 'MISS'}**: settling hull never below "
         f"the energy bound: lowest {low:+.2f} spacings, bound {r['bound']:+.2f}", "",
         "![](settling.png)\n"]
    fig = Figure(figsize=(8, 3.2))
    FigureCanvasAgg(fig)
    a = fig.subplots()
    a.plot(t, dy, lw=0.8, label=f"apex ({r['spacing'] * 1e3:g} mm, dt {r['dt'] * 1e3:g} ms)")
    a.axhline(0.0, color="k", lw=0.8, label="equilibrium")
    for s in (-SETTLE_TOL, SETTLE_TOL):
        a.axhline(s, color="k", ls=":", lw=0.8)
    a.axhline(r["bound"], color="r", ls="--", lw=0.8, label="energy bound")
    a.set(xlabel="t after release (s)", ylabel="apex - equilibrium (spacings)",
          title="settling hull: heave")
    a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "settling.png"), dpi=dpi)
    return L
