"""Issue #17's bodies in the validation report, for scripts/report.py.

- ``cases/floating_hull.toml`` releases a hull at rest at its hydrostatic draft after the
  water settled round it; the check is that its apex stays within one spacing of the draft
  for 2 s (``cases/settling_hull.toml``, released three spacings higher: report_settling.py).
  Tabled: the largest excursion up to 0.5 / 1 / 1.5 / 2 s and the mean over 0.5-2 s
  (in spacings), the force over the weight; plotted against time.
- ``cases/bowflare.toml`` and ``bowflare_7p5mm.toml``, a ship section with concave corners at
  10 and 7.5 mm: the flare's slam (peak of the 10 ms running mean of Fy after 0.1 s, its
  time, the mean over 0.1-0.2 s) at both spacings, and the deepest fluid particle inside the
  outline over every snapshot (none may be inside).
- ``cases/wedge45_g0_fall.toml``, the 45 deg wedge entering freely from 1 m/s without gravity:
  its speed against its penetration beside Wagner's form with the exact added mass
  (``theory.added_mass_fall``: (m + C rho h^2 / 2) v = m V0), the velocity lost by
  0.8 of the constant-speed separation depth 2 H / pi judged within 10 % of the model's.
- ``cases/wedge30_heel10_g0.toml``, the 30 deg wedge heeled by 10 deg (sides at 20 and 40 deg):
  Fy and Fx fitted as F / (rho V^3 t) over the symmetric wedge's window, beside the exact
  symmetric coefficients of its two sides' deadrises (orientation only: each side carrying
  half its symmetric wedge's force is an approximation, not the asymmetric solution).
"""
from __future__ import annotations

import os

import numpy as np
import report_drop
import report_settling
import report_tveitnes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from parmps.analysis import fit_force_coefficient, running_mean
from parmps.geometry import FLUID, polygon_depth
from parmps.results import OutputError, Run

FLOAT = "floating_hull"
FLOAT_TOL = 1.0          # spacings: "stays within one spacing of its draft for 2 s"
FLOAT_SPAN = 2.0         # s after the release
TIMES = (0.5, 1.0, 1.5, 2.0)
FLARE = ("bowflare", "bowflare_7p5mm")
FLARE_FROM, FLARE_TO, FLARE_MEAN = 0.1, 0.2, 0.01   # s: the flare's slam window, running mean
PEAK_TOL, MEAN_TOL = 0.10, 0.05                     # the two spacings' agreement
HEEL = "wedge30_heel10_g0"
FALL = "wedge45_g0_fall"
FALL_TOL = 0.10                      # velocity lost: run against the added-mass model
#: the runs this module reads
NAMES = (FLOAT, *FLARE, HEEL, FALL, *report_drop.NAMES, *report_tveitnes.NAMES,
         *report_settling.NAMES)


def floating(path: str) -> dict:
    """Time after the release, the apex's excursion from its release height in spacings, Fy
    over the weight; {'error': ...} if the file is unusable."""
    try:
        with Run(path) as run:
            w, l0 = run.case.wedge, run.case.domain.spacing
            t = run.series("/force/time") - float(run.attr("t_contact", 0.0) or 0.0)
            y = run.series("/body/position")[:, 1]
            fy = run.series("/force/fy")
            weight = w.mass * run.case.fluid.gravity
            return {"t": t, "dy": (y - w.apex[1]) / l0, "f_over_w": fy / weight,
                    "completed": run.completed, "spacing": l0, "dt": run.case.time.dt}
    except (OutputError, KeyError, OSError, ValueError) as exc:
        return {"error": " ".join(str(exc).split())}


def flare(path: str) -> dict:
    """The bow flare's slam and leak figures of one run; {'error': ...} if unusable."""
    try:
        with Run(path) as run:
            t, fy = run.force()
            tau, fy, fm = running_mean(t - run.t_contact, fy, FLARE_MEAN)
            w = (tau >= FLARE_FROM) & (tau <= FLARE_TO) & np.isfinite(fm)
            k = int(np.argmax(np.where(w, fm, -np.inf))) if w.any() else None
            deepest = -np.inf
            for s in run.snapshots():
                d = run.snapshot(s, fields=("x", "y", "kind"))
                f = d["kind"] == FLUID
                pts = np.stack([d["x"][f], d["y"][f]], axis=1).astype(float)
                if len(pts):
                    depth = polygon_depth(pts, run.body_outline(s.time))
                    deepest = max(deepest, float(depth.max()))
            return {"spacing": run.case.domain.spacing, "dt": run.case.time.dt,
                    "peak": float(fm[k]) if k is not None else None,
                    "t_peak": float(tau[k]) if k is not None else None,
                    "mean": float(fy[w].mean()) if w.any() else None,
                    "deepest_l0": deepest / run.case.domain.spacing, "tau": tau, "fm": fm,
                    "snapshots": len(run.snapshots())}
    except (OutputError, KeyError, OSError, ValueError) as exc:
        return {"error": " ".join(str(exc).split())}


def heeled(path: str) -> dict:
    """Fy and Fx of a heeled wedge fitted as F / (rho V^3 t), the sides' deadrise angles and
    their exact symmetric coefficients; {'error': ...} if unusable."""
    from parmps.similarity import exact_or_none

    try:
        with Run(path) as run:
            w, rho = run.case.wedge, run.case.fluid.density
            fit = run.fit()
            t, fy = run.force()
            fx = run.series("/force/fx")[:len(t)]
            cx, _ = fit_force_coefficient(t, fx, run.t_contact, fit.window, rho, w.velocity)
            sides = (w.deadrise_deg - w.heel_deg, w.deadrise_deg + w.heel_deg)
            ex = [exact_or_none(b) for b in sides]
            return {"cy": fit.coefficient, "cx": cx, "sides": sides, "heel": w.heel_deg,
                    "exact_sides": [e.force_coefficient if e else None for e in ex],
                    "spacing": run.case.domain.spacing, "window": fit.window,
                    "tau": t - run.t_contact, "fx": fx, "fy": fy}
    except (OutputError, KeyError, OSError, ValueError, AttributeError) as exc:
        return {"error": " ".join(str(exc).split())}


def fall(path: str) -> dict:
    """A free entry's speed and force against penetration, with the added-mass model's at
    the same times; {'error': ...} if unusable."""
    from parmps.similarity import exact_or_none
    from parmps.theory import added_mass_fall

    try:
        with Run(path) as run:
            w, l0 = run.case.wedge, run.case.domain.spacing
            t, fy = run.force()
            tau = t - run.t_contact
            pos = run.series("/body/position")[:len(t)]
            speed = -run.series("/body/velocity")[:len(t), 1]
            ex = exact_or_none(w.deadrise_deg)
            h_m, v_m, f_m = added_mass_fall(tau, ex.force_coefficient, w.mass, w.velocity,
                                            run.case.fluid.density)
            return {"tau": tau, "h": w.apex[1] - pos[:, 1], "v": speed, "fy": fy,
                    "h_model": h_m, "v_model": v_m, "f_model": f_m, "v0": w.velocity,
                    "mass": w.mass, "coefficient": ex.force_coefficient, "spacing": l0,
                    "h_end": 0.8 * 2.0 * run.case.keel_height() / np.pi}
    except (OutputError, KeyError, OSError, ValueError, AttributeError) as exc:
        return {"error": " ".join(str(exc).split())}


def _fall_lines(bodies: dict) -> list[str]:
    r = bodies.get(FALL)
    if r is None or "error" in r:
        why = "not run" if r is None else r["error"]
        return [f"- **n/a**: free entry without gravity against the added-mass model: {why}"]
    if r["h"].max() < r["h_end"]:
        return [f"- **n/a**: free entry: the run stopped at h = {r['h'].max():.3f} m, before "
                f"{r['h_end']:.3f} m"]
    lost = r["v0"] - float(np.interp(r["h_end"], r["h"], r["v"]))
    lost_m = r["v0"] - float(np.interp(r["h_end"], r["h_model"], r["v_model"]))
    d = lost / lost_m - 1
    return [f"- **{'PASS' if abs(d) <= FALL_TOL else 'MISS'}**: free entry without gravity "
            f"(`cases/{FALL}.toml`, {r['mass']:g} kg/m from {r['v0']:g} m/s): speed lost by "
            f"h = {r['h_end']:.3f} m {lost:.4f} m/s against {lost_m:.4f} m/s in Wagner's form "
            f"with the exact added mass, (m + C rho h^2 / 2) v = m V0, C = "
            f"{r['coefficient']:.3f} ({100 * d:+.1f} %, within {FALL_TOL:.0%}; a model, exact "
            "only for a body much heavier than its added mass)"]


def _heel_lines(bodies: dict) -> list[str]:
    r = bodies.get(HEEL)
    if r is None or "error" in r:
        return [] if r is None else [f"Heeled wedge: {r['error']}\n"]
    e1, e2 = r["exact_sides"]
    half = 0.5 * (e1 + e2) if e1 and e2 else None
    return [f"Heeled wedge (`cases/{HEEL}.toml`: 30 deg deadrise heeled {r['heel']:g} deg, sides "
            f"at {r['sides'][0]:g} and {r['sides'][1]:g} deg, g = 0, "
            f"{r['spacing'] * 1e3:g} mm), fitted over {r['window'][0]:.3f}-{r['window'][1]:.3f} s: "
            f"Fy / (rho V^3 t) = {r['cy']:.2f}, Fx / (rho V^3 t) = {r['cx']:+.2f} (Fx / Fy "
            f"{r['cx'] / r['cy']:+.3f}).  For orientation only, the exact symmetric coefficients "
            f"of the sides' deadrises are {e1:.2f} and {e2:.2f}, their mean "
            f"{half:.2f} (each side carrying half its symmetric wedge's force: an approximation, "
            "not the asymmetric solution).\n" if half else ""]


def load(runs_dir: str) -> dict:
    """{name: floating(...), flare(...) or heeled(...)} for the bodies' runs found in the runs
    folder."""
    out = {}
    for name, fn in ((FLOAT, floating), *((n, flare) for n in FLARE), (HEEL, heeled),
                     (FALL, fall)):
        if os.path.isfile(p := os.path.join(runs_dir, f"{name}.h5")):
            out[name] = fn(p)
    return {**out, **report_drop.load(runs_dir), **report_tveitnes.load(runs_dir),
            **report_settling.load(runs_dir)}


def _flare_lines(bodies: dict) -> list[str]:
    runs = [bodies.get(n) for n in FLARE]
    ok_runs = [r for r in runs if r is not None and "error" not in r]
    if len(ok_runs) < len(FLARE) or None in [r["peak"] for r in ok_runs]:
        return [f"- **n/a**: bow flare at {' and '.join(FLARE)}: not run (or no slam window)"]
    a, b = ok_runs
    dp, dm = b["peak"] / a["peak"] - 1, b["mean"] / a["mean"] - 1
    deep = max(r["deepest_l0"] for r in ok_runs)
    return [f"- **{'PASS' if abs(dp) <= PEAK_TOL and abs(dm) <= MEAN_TOL else 'MISS'}**: bow "
            f"flare, 10 and 7.5 mm agree: flare slam peak {a['peak']:.0f} / {b['peak']:.0f} N/m "
            f"({100 * dp:+.1f} %, within {PEAK_TOL:.0%}), mean over {FLARE_FROM:g}-{FLARE_TO:g} s "
            f"{a['mean']:.0f} / {b['mean']:.0f} N/m ({100 * dm:+.1f} %, within {MEAN_TOL:.0%})",
            f"- **{'PASS' if deep < 0 else 'MISS'}**: bow flare, no fluid particle inside the "
            f"outline in any snapshot: deepest {deep:+.2f} spacings (negative: outside)"]


def _max_to(r: dict, t_end: float) -> float | None:
    k = r["t"] <= t_end + 1e-9
    return float(np.abs(r["dy"][k]).max()) if k.any() else None


def lines(bodies: dict) -> list[str]:
    """The PASS / MISS line of the floating check (n/a when not run)."""
    r = bodies.get(FLOAT)
    if r is None or "error" in r:
        why = "not run" if r is None else r["error"]
        return [f"- **n/a**: floating hull within {FLOAT_TOL:g} spacing of its draft for "
                f"{FLOAT_SPAN:g} s: {why}"]
    reached = float(r["t"][-1]) if r["t"].size else 0.0
    m = _max_to(r, FLOAT_SPAN)
    ok = reached >= FLOAT_SPAN - 1e-9 and m is not None and m <= FLOAT_TOL
    return [f"- **{'PASS' if ok else 'MISS'}**: floating hull (`cases/{FLOAT}.toml`) within "
            f"{FLOAT_TOL:g} spacing of its draft for {FLOAT_SPAN:g} s: largest excursion "
            f"{'n/a' if m is None else f'{m:.2f}'} spacings (run to {reached:.2f} s)"]


def section(bodies: dict, out: str, dpi: int = 100) -> list[str]:
    """The bodies section (and bodies.png) of the report."""
    L = ["## Bodies (issue #17)\n", *lines(bodies), *report_settling.section(bodies, out, dpi),
         *_flare_lines(bodies),
         *_fall_lines(bodies),
         *report_drop.section({n: bodies[n] for n in report_drop.NAMES if n in bodies}, out,
                              dpi),
         *report_tveitnes.section({n: bodies[n] for n in report_tveitnes.NAMES
                                   if n in bodies}, out, dpi)]
    rows = [[n, f"{r['spacing'] * 1e3:g}", f"{r['dt'] * 1e3:g}", f"{r['peak']:.0f}",
             f"{r['t_peak']:.3f}", f"{r['mean']:.0f}", f"{r['deepest_l0']:+.2f}"]
            for n in FLARE if (r := bodies.get(n)) and "error" not in r and r["peak"]]
    if rows:
        L += [f"Bow flare (`cases/bowflare.toml`: a 60 deg keel flaring out at 30 deg, two "
              f"concave corners, 1 m/s, g = 9.81): the flare's slam, the peak of the "
              f"{FLARE_MEAN * 1e3:g} ms running mean of Fy over {FLARE_FROM:g}-{FLARE_TO:g} s "
              "after contact:\n",
              "| run | spacing (mm) | dt (ms) | slam peak (N/m) | at t (s) | mean (N/m) | "
              "deepest fluid inside the outline (l0) |", "|---|---|---|---|---|---|---|",
              *["| " + " | ".join(r) + " |" for r in rows], ""]
    L += _heel_lines(bodies)
    r = bodies.get(FLOAT)
    if r is None or "error" in r:
        return L
    late = (r["t"] >= 0.5) & (r["t"] <= FLOAT_SPAN)
    cells = [f"{_max_to(r, t):.2f}" if _max_to(r, t) is not None else "n/a" for t in TIMES]
    L += ["Floating hull: a 45 deg V keel with vertical sides, 0.1 m wide, 7.5 kg/m, released at "
          f"rest at its draft (0.1 m) in a 0.6 m pool after the water settled round it; "
          f"{r['spacing'] * 1e3:g} mm, dt {r['dt'] * 1e3:g} ms.  Apex excursion from the draft "
          "in spacings (positive up):\n",
          "| largest to " + " | ".join(f"{t:g} s" for t in TIMES) + " | mean 0.5-2 s | "
          "mean Fy / weight 0.5-2 s |",
          "|" + "---|" * (len(TIMES) + 2),
          "| " + " | ".join(cells) + f" | {r['dy'][late].mean():+.2f} | "
          f"{r['f_over_w'][late].mean():.3f} |" if late.any() else "| n/a |", "",
          "![](bodies.png)\n"]
    fig = Figure(figsize=(18, 3.2))
    FigureCanvasAgg(fig)
    a, b, c, d = fig.subplots(1, 4)
    if (fa := bodies.get(FALL)) and "error" not in fa:
        d.plot(fa["h"], fa["v"], lw=0.8, label=f"parmps ({fa['spacing'] * 1e3:g} mm)")
        d.plot(fa["h_model"], fa["v_model"], "k--", lw=1.0,
               label="(m + C rho h^2 / 2) v = m V0 (model)")
        d.axvline(fa["h_end"], color="k", ls=":", lw=0.8)
        d.legend(fontsize=7)
    d.set(xlabel="penetration h (m)", ylabel="downward speed (m/s)",
          title="free entry, g = 0: speed")
    for n in FLARE:
        if (fr := bodies.get(n)) and "error" not in fr:
            c.plot(fr["tau"], fr["fm"], lw=0.8, label=f"{n} ({fr['spacing'] * 1e3:g} mm)")
    c.set(xlabel="t after contact (s)", ylabel=f"Fy, {FLARE_MEAN * 1e3:g} ms mean (N/m)",
          title="bow flare: force")
    c.legend(fontsize=7)
    a.plot(r["t"], r["dy"], lw=0.8)
    for s in (-FLOAT_TOL, FLOAT_TOL):
        a.axhline(s, color="k", ls=":", lw=0.8)
    a.set(xlabel="t after release (s)", ylabel="apex - draft (spacings)",
          title="floating hull: heave")
    b.plot(r["t"], r["f_over_w"], lw=0.6)
    b.axhline(1.0, color="k", ls=":", lw=0.8)
    b.set(xlabel="t after release (s)", ylabel="Fy / weight", title="force on the hull")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "bodies.png"), dpi=dpi)
    return L
