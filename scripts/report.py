#!/usr/bin/env python3
"""Validation report from the runs' HDF5 files only (nothing is simulated here).

    python scripts/report.py [--runs results/validation/runs] [--out results/validation]

Writes OUT/report.md, its PNG figures and OUT/summary.json.  Cases whose RUNS/NAME.h5 is
missing or unreadable are reported as "not run"; unfinished files are used and flagged.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import report_bodies
import report_targets
from diagnostics import fig_diagnostics
from parmps.analysis import force_noise, running_mean
from parmps.flowfeatures import FAR_BOX, JET_TEXT, PROFILE_TIMES, SEP_TEXT, jet_angle, separation
from parmps.geometry import BODY, BODY_DUMMY, FLUID
from parmps.plotting import plot_snapshots
from parmps.results import OutputError, Run
from parmps.similarity import exact_or_none
from parmps.theory import PAPER_TABLE1, mlm_coefficient
from report_md import num as _n
from report_md import rel as _rel
from report_md import table as _table
from report_md import verdict

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = ("wedge30", "wedge45", "wedge60")
GRAV0 = ("wedge30_g0", "wedge45_g0", "wedge60_g0")
RESOLUTION = ("wedge45_10mm", "wedge45_7p5mm", "wedge45")
ALL = ("wedge30", "wedge30_lattice", "wedge45", "wedge60", *GRAV0, *RESOLUTION[:2])
SNAP_TIMES = (0.02, 0.08, 0.18)     # s, the paper's figures 9-11
NOISE_RATIO_MIN = 1.5               # "clearly larger": lattice noise / uniform noise above this
DPI = 100
FIT_TEXT = (
    "F/(rho V^3 t): least-squares slope of Fy against rho V^3 t through the origin (t since "
    "the apex touched the calm surface) over 0.2 t_sep <= t <= 0.8 t_sep, t_sep = 2H/(pi V) "
    "the Wagner separation time (0.022-0.088 s at 30 deg, 0.025-0.102 s at 45 and 60 deg).  "
    "The start skips the first steps, where a few particles wet the body and noise dominates; "
    "the end stops before the spray root reaches the knuckle, which ends the F ~ t regime.  "
    "The hydrodynamic coefficient fits Fy - rho g A_sub (A_sub: area below the calm level).\n")
TABLE1_TEXT = (
    "The paper's MPS column is the total force with gravity, so the like-for-like check is "
    "the raw Fy fit.  The paper's MLM: 15.1, 4.2, 1.08 (30, 45, 60 deg).  wedge30 is the "
    "0.6 m wide wedge (H = 0.173 m); the coefficient does not depend on H before separation."
    "\n\n![](forces.png)\n")
G0_TEXT = (
    "The reference is the exact column: the self-similar potential-flow solution computed by "
    "`parmps similarity` (Dobrovol'skaya 1969; Zhao & Faltinsen 1993), which is what a "
    "gravity-free run converges to before separation in an unbounded fluid.  MLM (Korobkin "
    "2004) and Wagner are approximate closed forms, shown for orientation only: MLM lies "
    "8-34 % above the exact value at 30-60 deg, Wagner far above.  The tank is finite "
    "(3 m x 1 m of water), which the exact solution is not.\n")


def load_run(path: str) -> dict:
    """Everything the report needs from one output file; {'error': ...} if unusable."""
    try:
        with Run(path) as run:
            if run.case.wedge is None:
                return {"error": "no wedge in this case"}
            t, fy = run.force()
            tau, fit = t - run.t_contact, run.fit()
            stats = force_noise(tau, fy, fit.window)
            attrs = {k: run.attr(a) for k, a in (
                ("nprocs", "nprocs"), ("nprocs_restart", "nprocs_restart"), ("steps", "steps"),
                ("wall", "wall_time_s"), ("git_commit", "git_commit"), ("status", "status"))}
            sep = separation(run)
            jet = jet_angle(run) if sep["t"] is not None else None
            done = run.completed
            label = os.path.basename(path)[:-3] + ("" if done else " (incomplete)")
            return attrs | {"path": path, "case": run.case, "fit": fit, "tau": tau, "fy": fy,
                            "noise": stats["noise"], "scatter": stats["scatter"],
                            "swing": stats["swing"],
                            "completed": done,
                            "label": label,
                            "sep": sep, "jet": jet if jet and jet["t"] >= sep["t"] else None}
    except (OutputError, KeyError, OSError, ValueError) as exc:
        return {"error": " ".join(str(exc).split())}


def _coef_row(name: str, r: dict | None, paper: bool) -> list[str]:
    """F/(rho V^3 t) against the paper, exact, MLM and Wagner.  With gravity (``paper``) the
    raw fit is held against the paper's MPS and the buoyancy-corrected one against the
    gravity-free theories; without gravity the raw fit against them directly."""
    if r is None:
        return [name, "not run"]
    fit, ang = r["fit"], r["case"].wedge.deadrise_deg
    c, ch, mps = fit.coefficient, fit.buoyancy_corrected, PAPER_TABLE1[round(ang)]["mps"]
    h = ch if paper else c
    return [r["label"], f"{ang:g}", _n(c), *([f"{mps:.2f}", _n(_rel(c, mps), "%"), _n(ch)]
                                             * paper),
            _n(fit.exact), _n(_rel(h, fit.exact), "%"), f"{fit.mlm:.3f}",
            _n(_rel(h, fit.mlm), "%"), f"{fit.wagner:.2f}", _n(_rel(h, fit.wagner), "%")]


def _forces(ax, runs: dict, names, labels, per_scale: bool, angle: int) -> None:
    """Fy (or Fy / (rho V^3)) of the named runs, fit windows shaded, exact, MLM and paper
    lines."""
    tmax, scale = 0.12, 1000.0
    for i, (name, label) in enumerate(zip(names, labels)):
        if (r := runs.get(name)) is not None:
            scale = r["case"].fluid.density * r["case"].wedge.velocity ** 3
            ax.plot(r["tau"], r["fy"] / (scale if per_scale else 1), lw=0.9,
                    ls="-" if i == 0 else "--", label=label)
            tmax = max(tmax, float(r["tau"].max()) if r["tau"].size else 0.0)
            ax.axvspan(*r["fit"].window, color="C2", alpha=0.06)
    tt, k = np.linspace(0, tmax, 50), (1 if per_scale else scale)
    if (exact := exact_or_none(angle)) is not None:
        ax.plot(tt, exact.force_coefficient * k * tt, "-", color="C4", lw=1.2,
                label="exact (g = 0)")
    ax.plot(tt, mlm_coefficient(angle) * k * tt, "k-", lw=0.8, label="MLM")
    ax.plot(tt, PAPER_TABLE1[angle]["mps"] * k * tt, "k:", lw=1, label="paper MPS")
    ax.set(xlabel="t - t_contact (s)",
           ylabel=r"$F_y / (\rho V^3)$ (s)" if per_scale else "$F_y$ (N/m)")
    ax.legend(fontsize=7)


def fig_forces(runs: dict, out: str, noise: tuple) -> None:
    """Fy / (rho V^3) for 30/45/60 deg, gravity on and off, and the Figure 5 analogue."""
    fig = Figure(figsize=(10, 7), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    for i, (angle, pair) in enumerate(zip((30, 45, 60), zip(PAPER, GRAV0))):
        ax = fig.add_subplot(2, 2, i + 1)
        _forces(ax, runs, pair, pair, True, angle)
        ax.set_title(f"{angle} deg, gravity on / off (shaded: fit window)", fontsize=9)
    ax = fig.add_subplot(2, 2, 4)
    _forces(ax, runs, ("wedge30", "wedge30_lattice"), [f"{k} (noise {_n(v, '.0f')} N/m)" for
            k, v in zip(("uniform", "lattice"), noise)], False, 30)
    ax.set_title("Figure 5 analogue: 30 deg, uniform vs lattice boundary", fontsize=9)
    fig.savefig(out)


def fig_coefficient(runs: dict, out: str) -> None:
    """The 5 ms running mean of Fy / (rho V^3 t) against t for 30/45/60 deg, gravity on and
    off, beside the exact, the paper's and the fitted constants: the swing the fit hides."""
    fig = Figure(figsize=(10, 3.4), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    for i, (angle, pair) in enumerate(zip((30, 45, 60), zip(PAPER, GRAV0))):
        ax = fig.add_subplot(1, 3, i + 1)
        shaded = False
        for name in pair:
            if (r := runs.get(name)) is None or r["tau"].size < 2:
                continue
            scale = r["case"].fluid.density * r["case"].wedge.velocity ** 3
            tau, _, mean = running_mean(r["tau"], r["fy"])
            late = tau > 0.005
            line, = ax.plot(tau[late], mean[late] / (scale * tau[late]), lw=0.9,
                            label=f"{name} (swing {_n(r['swing'], '.0%')})")
            if r["fit"].coefficient is not None:    # (None: a run short of its window)
                ax.axhline(r["fit"].coefficient, color=line.get_color(), ls="--", lw=0.8)
            if not shaded:
                ax.axvspan(*r["fit"].window, color="C2", alpha=0.06)
                shaded = True
        if (exact := exact_or_none(angle)) is not None:
            ax.axhline(exact.force_coefficient, color="C4", lw=1.2, label="exact (g = 0)")
        ax.axhline(PAPER_TABLE1[angle]["mps"], color="k", ls=":", lw=1, label="paper MPS")
        ax.set(xlabel="t - t_contact (s)", ylabel=r"5 ms mean of $F_y / (\rho V^3 t)$",
               ylim=(0, 2.5 * PAPER_TABLE1[angle]["mps"]))
        ax.set_title(f"{angle} deg (dashed: the fits; shaded: fit window)", fontsize=9)
        ax.legend(fontsize=7)
    fig.savefig(out)


def fig_jet(r: dict, out: str) -> None:
    """The jet snapshot near the right knuckle with the fitted inner-edge line."""
    jet, height = r["jet"], r["case"].wedge_height()
    with Run(r["path"]) as run:
        g = run.snapshot(jet["snapshot"], fields=("x", "y", "kind", "free_surface"))
    x, y, kind, fs = g["x"], g["y"], g["kind"], g["free_surface"]
    ax0, half, yk = jet["frame"]
    fig = Figure(figsize=(6, 4.5), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    box = (np.abs(x - ax0 - half - 0.3 * height) < 0.9 * height) & (np.abs(y - yk) < 0.7 * height)
    for m, c in (((kind == FLUID) & ~fs, "#6baed6"), ((kind == FLUID) & fs, "k"),
                 ((kind == BODY) | (kind == BODY_DUMMY), "0.6")):
        ax.scatter(x[box & m], y[box & m], s=5, c=c, linewidths=0)
    if side := jet["sides"].get("right"):
        p = np.array(side["points"])
        ax.plot(ax0 + half + np.polyval(side["line"], p[:, 1]), yk + p[:, 1], "r-", lw=1.2,
                label=f"inner edge fit: {side['angle_deg']:.1f} deg")
        ax.plot(ax0 + half + p[:, 0], yk + p[:, 1], "r.", ms=5)
        ax.legend(fontsize=8, loc="lower right")
    ax.set_aspect("equal")
    ax.set(xlabel="x (m)", ylabel="y (m)", title=f"{r['case'].case.name}: jet at t - t_contact "
           f"= {jet['t']:.3f} s")
    fig.savefig(out)


def summary(runs: dict, commit: str | None) -> dict:
    """summary.json content: one object per case (None values for a case not run)."""
    keys = ("deadrise_deg", "spacing", "force_coefficient", "force_coefficient_hydro", "gravity",
            "exact", "mlm", "fit_window", "ranks", "wall_time_s")
    out = {n: dict.fromkeys(keys) | {"run": False, "git_commit": commit} for n in ALL}
    for name, r in runs.items():
        case, fit, sep, jet = r["case"], r["fit"], r["sep"], r["jet"]
        ang = case.wedge.deadrise_deg
        out[name] = {
            "run": True, "completed": r["completed"], "status": r["status"], "deadrise_deg": ang,
            "spacing": case.domain.spacing, "dt": case.time.dt, "gravity": case.fluid.gravity,
            "arrangement": case.wedge.arrangement, "t_reached": float(r["tau"].max())
            if r["tau"].size else None, "force_coefficient": fit.coefficient,
            "force_coefficient_hydro": fit.buoyancy_corrected, "exact": fit.exact,
            "mlm": fit.mlm,
            "wagner": fit.wagner, "paper_mps": PAPER_TABLE1.get(round(ang), {}).get("mps"),
            "fit_window": list(fit.window), "fit_samples": fit.n_samples,
            "noise_rms_N_per_m": r["noise"], "step_scatter": r["scatter"],
            "coefficient_swing": r["swing"],
            "separation_time": sep["t"],
            "separation_bracket": [sep["t_before"], sep["t"]], "separation_time_wagner":
            fit.t_sep, "jet_angle_deg": jet["angle_deg"] if jet else None,
            "ranks": r["nprocs"], "ranks_restart": r["nprocs_restart"],
            "wall_time_s": r["wall"], "steps": r["steps"], "git_commit": r["git_commit"] or commit}
    return out


def _targets(c: dict, noise: tuple) -> list[str]:
    """The PASS / MISS lines (n/a when a case needed is missing or has no fit)."""
    rows = []
    for name, tol in (("wedge30", 0.05), ("wedge45", 0.05), ("wedge60", 0.10)):
        mps = PAPER_TABLE1[int(name[-2:])]["mps"]
        r = _rel(c[name], mps)
        rows.append((None if r is None else abs(r) <= tol, f"{name[-2:]} deg: raw Fy fit "
                     f"{_n(c[name])} within {tol:.0%} of the paper's MPS {mps} ({_n(r, '%')})"))
    nu, nl = noise
    ratio = nl / nu if nu and nl is not None else None
    rows.append((None if ratio is None else ratio > NOISE_RATIO_MIN, f"lattice force noise "
                 f"clearly larger than uniform (ratio > {NOISE_RATIO_MIN}): lattice "
                 f"{_n(nl, '.1f')} N/m, uniform {_n(nu, '.1f')} N/m, ratio {_n(ratio, '.2f')}"))
    r = _rel(c["wedge45_7p5mm"], c["wedge45"])
    rows.append((None if r is None else abs(r) <= 0.05, f"45 deg, 5 mm vs 7.5 mm within 5 %: "
                 f"{_n(c['wedge45'])} vs {_n(c['wedge45_7p5mm'])} (7.5 mm vs 5 mm {_n(r, '%')})"))
    return [verdict(ok, text) for ok, text in rows] + [
        "\n(n/a: a case needed was not run or has no fit.)\n"]


#: Issue #14's tolerances: gravity-free 5 mm coefficient against the exact one, the paper's
#: MPS column with gravity, single-snapshot body pressure, step-to-step scatter, and today's
#: (before the consistent scheme) 30 deg force-fit residual, which the default must not exceed.
EXACT_TOL = {"wedge30_g0": 0.05, "wedge45_g0": 0.05, "wedge60_g0": 0.10}
PAPER_TOL = 0.05
CP_MAD_MAX = 0.15
ROOT_TOL = 0.10             # the spray root within 10 % of the exact one
SCATTER_MAX = 0.10
SWING_TEXT = (
    "the slow oscillation of the force coefficient, RMS of the 5 ms running mean of Fy over "
    "rho V^3 t about its mean, relative, over the fit window "
    "(`parmps.analysis.coefficient_swing`; zero for a force exactly linear in t): ")
NOISE_BEFORE = 314.8        # N/m, wedge30 uniform, classic scheme (report of 2026-12-14)


def _projection_targets(runs: dict, c: dict, noise: tuple, stats: list) -> list[str]:
    """PASS / MISS lines of the projection issue's targets that the validation runs measure
    (dt convergence, still water and V = 2 are in projection_candidates.md)."""
    rows = []
    for name, tol in EXACT_TOL.items():
        r = runs.get(name)
        ex = r["fit"].exact if r else None
        d = _rel(c[name], ex)
        rows.append((None if d is None else abs(d) <= tol, f"2: {name} (5 mm) within "
                     f"{tol:.0%} of the exact {_n(ex)}: {_n(c[name])} ({_n(d, '%')})"))
    for name in PAPER:
        mps = PAPER_TABLE1[int(name[-2:])]["mps"]
        d = _rel(c[name], mps)
        rows.append((None if d is None else abs(d) <= PAPER_TOL, f"6: {name} raw Fy fit "
                     f"within {PAPER_TOL:.0%} of the paper's MPS {mps}: {_n(c[name])} "
                     f"({_n(d, '%')})"))
    for name, t, k, z, m, root in stats:
        if name.endswith("_g0"):
            rows.append((None if m is None or root is None else (
                m <= CP_MAD_MAX and z == 0 and abs(root - 1) <= ROOT_TOL),
                f"3: {name} at t = {t:g} s, single snapshot: mean |Cp - exact| / "
                f"Cp_max {_n(m, '.2f')} (<= {CP_MAD_MAX}), {z} of {k} body particles "
                f"at p <= 0 (none allowed), spray root {_n(root, '.3f')} of the exact one "
                f"(within {ROOT_TOL:.0%})"))
    for name in (*GRAV0, *PAPER):
        s = runs[name]["scatter"] if name in runs else None
        rows.append((None if s is None else s <= SCATTER_MAX, f"3: {name} step-to-step "
                     f"force scatter (RMS about the 5 ms running mean / mean, fit window) "
                     f"{_n(s, '.1%') if s is not None else 'n/a'} (<= {SCATTER_MAX:.0%})"))
    nu, nl = noise
    ratio = nl / nu if nu and nl is not None else None
    rows.append((None if nu is None or ratio is None
                 else nu <= NOISE_BEFORE and ratio > NOISE_RATIO_MIN,
                 f"4: wedge30 force-fit residual {_n(nu, '.1f')} N/m (<= {NOISE_BEFORE} N/m, "
                 f"the classic scheme's), lattice / uniform {_n(ratio, '.2f')} "
                 f"(> {NOISE_RATIO_MIN})"))
    names = dict.fromkeys((*GRAV0, *PAPER, *RESOLUTION))
    swings = ", ".join(f"{n} {_n(runs[n]['swing'], '.0%')}" for n in names
                       if n in runs and runs[n]["swing"] is not None)
    return [verdict(ok, text) for ok, text in rows] + [
        f"\nNot a target, but what the fit hides: {SWING_TEXT}{swings or 'n/a'}.\n",
        "\n![](coefficient.png)\n"]


def _rows(runs: dict, errors: dict) -> tuple[list, list, list]:
    """Rows of the separation, resolution and run-time tables."""
    sep, res, times = [], [], []
    for n in PAPER + GRAV0:
        r = runs.get(n)
        s, ts = (r["sep"], r["fit"].t_sep) if r else ({}, None)
        sep.append([n, "not run"] if r is None else [
            r["label"], _n(s["t"]), f"{_n(s['t_before'])} .. {_n(s['t'])}", f"{ts:.3f}",
            _n(s["t"] / ts if s["t"] else None)])
    for n in RESOLUTION:
        r = runs.get(n)
        c = r["fit"].coefficient if r else None
        res.append([n, "not run"] if r is None else [
            r["label"], f"{r['case'].domain.spacing * 1e3:g}", f"{r['case'].time.dt * 1e3:g}",
            _n(c), _n(_rel(c, PAPER_TABLE1[45]["mps"]), "%"), _n(r["fit"].buoyancy_corrected),
            _n(_rel(r["fit"].buoyancy_corrected, r["fit"].exact), "%")])
    for n in (*ALL, *(m for m in report_targets.EXTRA if m in runs and m not in ALL)):
        if (r := runs.get(n)) is None:
            times.append([n, "not run", "", "", "", errors.get(n, "no output file")])
            continue
        ranks = f"{r['nprocs']}" + ("" if r["nprocs_restart"] is None else
                                    f" (restarted on {r['nprocs_restart']}: last segment)")
        per = (r["wall"] / r["steps"] if r["wall"] is not None and r["steps"]
               and r["nprocs_restart"] is None else None)
        why = "" if r["fit"].coefficient is not None else f"; no force fit: {r['fit'].message}"
        times.append([n, ranks, _n(r["steps"], "d"), _n(r["wall"], ".0f"), _n(per),
                      f"{r['status']}{why}"])
    return sep, res, times


def write_report(runs: dict, errors: dict, out: str, runs_dir: str, still: dict | None = None,
                 cost: dict | None = None, bodies: dict | None = None) -> str:
    """Write report.md, the figures and summary.json into out; return the report path
    (``still``, ``cost``: report_targets.load's still water runs and bench figures;
    ``bodies``: report_bodies.load's)."""
    still, cost, bodies = still or {}, cost or {}, bodies or {}
    os.makedirs(out, exist_ok=True)
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = None
    c = {n: runs[n]["fit"].coefficient if n in runs else None for n in ALL}
    noise = tuple(runs[n]["noise"] if n in runs else None for n in ("wedge30", "wedge30_lattice"))
    ratio = noise[1] / noise[0] if noise[0] and noise[1] is not None else None
    fig_forces(runs, os.path.join(out, "forces.png"), noise)
    fig_coefficient(runs, os.path.join(out, "coefficient.png"))
    snaps = [os.path.basename(plot_snapshots(runs[n]["path"], os.path.join(
        out, f"snapshots_{n}.png"), SNAP_TIMES)) for n in PAPER if n in runs]
    jet = runs["wedge30"]["jet"] if "wedge30" in runs else None
    jet_txt = "no separated jet in the run" if "wedge30" in runs else "not run"
    if jet:
        per = ", ".join(f"{k} {v['angle_deg']:.1f} deg ({len(v['points'])} points)"
                        for k, v in jet["sides"].items()) or "no jet edge found"
        jet_txt = f"{_n(jet['angle_deg'], '.1f')} deg ({per}) at t - t_contact = {jet['t']:.3f} s"
        if jet["sides"]:
            fig_jet(runs["wedge30"], os.path.join(out, "jet_wedge30.png"))
    sep_rows, res_rows, time_rows = _rows(runs, errors)
    diag = (fig_diagnostics(runs, os.path.join(out, "diagnostics.png"), DPI, ALL) if runs
            else None)
    coef, hydro = ["F/(rho V^3 t)"], ["(Fy - rho g A)/(rho V^3 t)"]
    expected = dict.fromkeys((*ALL, *report_targets.EXTRA, *report_targets.STILL,
                              *report_bodies.NAMES))
    n_run = sum(n in runs or n in still or n in bodies for n in expected)
    L = [f"# parmps validation report\n\nGenerated {datetime.datetime.now():%Y-%m-%d %H:%M} "
         f"from `{runs_dir}` (HDF5 files only); git commit `{commit}`; {n_run} of "
         f"{len(expected)} cases run.\n", "## Targets\n", *_targets(c, noise),
         "## Projection targets (issue #14)\n",
         *_projection_targets(runs, c, noise, diag[1] if diag else []),
         *report_targets.target_lines(runs, still, cost),
         "\n(Their tables: the sections on convergence, still water and cost below.)\n",
         "## Force fit\n", FIT_TEXT, "## Table 1 reproduced (gravity on)\n",
         *_table(["case", "deadrise", *coef, "paper MPS", "vs paper", *hydro, "exact",
                  "hydro vs exact", "MLM", "hydro vs MLM", "Wagner", "hydro vs Wagner"],
                 [_coef_row(n, runs.get(n), True) for n in PAPER]), TABLE1_TEXT,
         "## Gravity off\n",
         *_table(["case", "deadrise", *coef, "exact", "vs exact", "MLM", "vs MLM", "Wagner",
                  "vs Wagner"],
                 [_coef_row(n, runs.get(n), False) for n in GRAV0]), G0_TEXT,
         "## Figure 5 analogue: boundary arrangement (30 deg)\n",
         f"Figure above, bottom right.  Noise = RMS of the residual of a least-squares line "
         f"(with intercept) fitted to Fy over the fit window: uniform {_n(noise[0], '.1f')} "
         f"N/m, lattice {_n(noise[1], '.1f')} N/m, ratio lattice/uniform {_n(ratio, '.2f')}.  "
         f"F/(rho V^3 t): uniform {_n(c['wedge30'])}, lattice {_n(c['wedge30_lattice'])}.\n",
         "## Figures 9-11 analogue: pressure at t = 0.02, 0.08, 0.18 s\n",
         *([f"![]({p})\n" for p in snaps] or ["not run\n"]),
         "## Flow separation and jet angle\n", SEP_TEXT,
         *_table(["case", "detected (s)", "bracket (s)", "Wagner t_sep (s)", "detected / Wagner"],
                 sep_rows),
         f"Jet angle after separation, 30 deg (paper: about 50 deg): {jet_txt}.  " + JET_TEXT,
         *(["![](jet_wedge30.png)\n"] if jet and jet["sides"] else []),
         "## Resolution study (45 deg)\n",
         *_table(["case", "spacing (mm)", "dt (ms)", *coef, "vs paper MPS", *hydro,
                  "hydro vs exact"], res_rows),
         "## Diagnostics: wall pressure and far-field pressure\n",
         *_diagnostics(diag),
         *report_targets.section(runs, still, cost),
         *report_bodies.section(bodies, out, DPI),
         "## Run times\n",
         *_table(["case", "ranks", "steps", "wall time (s)", "s/step", "state"], time_rows),
         "Wall times on this 2-core machine; a run that shared it with other work is slower "
         "than `scripts/bench.py` projects.\n"]
    path = os.path.join(out, "report.md")
    with open(path, "w") as fh:
        fh.write("\n".join(L))
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(summary(runs, commit), fh, indent=2)
    return path


def _diagnostics(diag: tuple | None) -> list[str]:
    """The diagnostics section from ``fig_diagnostics``'s (shown, stats), None: not run."""
    if diag is None:
        return ["not run\n"]
    shown, stats = diag
    (x0, x1), (f0, f1) = FAR_BOX
    times = ", ".join(f"{t:g}" for t in PROFILE_TIMES)
    rows = [[n, f"{t:g}", str(k), str(z), _n(m, ".2f"), _n(root, ".3f")]
            for n, t, k, z, m, root in stats]
    return [f"Left{' and middle' if len(shown) > 1 else ''}: body-wall pressure coefficient "
            f"along the sides of {' and '.join(shown) or 'no 45 deg run'} at t = {times} s "
            "after contact, hydrostatic part removed, against s/(Vt) (distance along the side "
            "from the apex), beside the exact self-similar curve (black) and MLM (dashed): "
            "dots are single particles of one snapshot, lines their bin means; a converged "
            "run collapses on one curve at every time.  Right: mean pressure excess over "
            f"hydrostatics in fluid at {x0:g} < x < {x1:g} m, {f0:g}-{f1:g} of the water depth "
            "(over 1.2 m from the wedge), per snapshot.  With gravity it is the impact flow's "
            "own far field (a tank twice as wide shows the same excess near the wedge); "
            "without gravity it keeps growing, a tank-wide mode that inflates the late part "
            "of the gravity-free fits.  What was tried on the missed targets: "
            "[investigation.md](investigation.md).\n",
            "![](diagnostics.png)\n",
            "Single-snapshot body pressure between the apex and the exact spray root "
            "(the exact curve interpolated at each particle; target of the projection issue: "
            "no zero readings, mean deviation at most 0.15 Cp_max):\n",
            *_table(["run", "t (s)", "particles", "Cp <= 0", "mean dev. / Cp_max",
                     "spray root / exact"], rows),
            "Spray root: the farthest s/(Vt) at which Cp (a running mean over 5 particles along "
            "the side) is still half the exact Cp at 0.9 of the exact root, over the same on "
            "the exact curve (`parmps.flowfeatures.spray_root_ratio`).\n"]


def main(argv: list[str] | None = None) -> int:
    """Read every case's output from --runs and write the report into --out."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", default=os.path.join(ROOT, "results", "validation", "runs"))
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "validation"))
    a = ap.parse_args(argv)
    loaded = {n: load_run(p) for n in dict.fromkeys((*ALL, *report_targets.EXTRA))
              if os.path.isfile(p := os.path.join(a.runs, f"{n}.h5"))}
    errors = {n: r["error"] for n, r in loaded.items() if "error" in r}
    for n, e in errors.items():
        print(f"report: {n}: {e}", file=sys.stderr)
    still, cost = report_targets.load(a.runs)
    print(write_report({n: r for n, r in loaded.items() if n not in errors}, errors, a.out,
                       a.runs, still, cost, report_bodies.load(a.runs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
