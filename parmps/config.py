"""Case files: TOML parsed into frozen dataclasses, every key checked before any computation.

Each table of the case file maps to one dataclass below; a field's metadata gives its unit,
allowed range or choices and its README description.  ``load_case`` raises ``CaseError`` with a
single line naming table, key, value and what is allowed; the CLI turns it into exit code 2.
"""
from __future__ import annotations

import difflib
import math
import os
import tomllib
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any

import numpy as np

from .body import MOTIONS, added_mass_bound, read_velocity_table, resolve, sinking_bound
from .consistent import NORMALS
from .errors import CaseError
from .schemes import DIVERGENCES, GRADIENTS, SOURCES
from .shifting import DIFFUSION

__all__ = ["Case", "CaseError", "MPS", "SCHEMES", "case_warnings", "load_case", "mps_scheme",
           "mps_json", "parse_case", "replace_case", "stored_case"]


def _f(default: Any = MISSING, *, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, hi_open: bool = False, choices: tuple | None = None,
       unit: str = "", doc: str = "", kind: type | None = None) -> Any:
    meta = dict(lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, choices=choices, unit=unit,
                doc=doc, kind=kind)
    if default is MISSING:
        return field(metadata=meta)
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class CaseInfo:
    name: str = _f(doc="short case name, used for default output names")
    description: str = _f("", doc="free text")


@dataclass(frozen=True)
class Domain:
    width: float = _f(lo=0.0, lo_open=True, unit="m", doc="inner width of the tank")
    height: float = _f(lo=0.0, lo_open=True, unit="m", doc="inner height of the tank")
    spacing: float = _f(lo=0.0, lo_open=True, hi=0.1, unit="m",
                        doc="particle spacing l0 (initial lattice distance)")
    wall_layers: int = _f(1, lo=1, hi=2, doc="wall particle layers (solved in the PPE)")
    dummy_layers: int = _f(3, lo=1, hi=6, doc="dummy layers behind the wall (number density only)")


@dataclass(frozen=True)
class Fluid:
    density: float = _f(1000.0, lo=0.0, lo_open=True, unit="kg/m^3", doc="rho")
    viscosity: float = _f(1.0e-6, lo=0.0, hi=1.0, unit="m^2/s", doc="kinematic viscosity nu")
    gravity: float = _f(9.81, lo=0.0, hi=100.0, unit="m/s^2",
                        doc="magnitude of gravity, acting in -y (0 switches it off)")


@dataclass(frozen=True)
class Water:
    x: list = _f(unit="m", kind=list, doc="[x0, x1] extent of a water block")
    y: list = _f(unit="m", kind=list, doc="[y0, y1] extent of a water block")


@dataclass(frozen=True)
class Sensor:
    name: str = _f(doc="gauge name: the dataset /sensors/NAME (letters, digits, _ and -)")
    point: list = _f([], unit="m", kind=list,
                     doc="[x, y] of a gauge fixed in the tank (give point, or side and distance)")
    side: str = _f("", choices=("", "left", "right"),
                   doc="a gauge on the body: the side it sits on (moves with the body)")
    distance: float = _f(0.0, lo=0.0, unit="m",
                         doc="on the body: distance from the apex along the side's outline "
                             "(up to the side's highest vertex)")


@dataclass(frozen=True)
class Wedge:
    apex: list = _f(unit="m", kind=list, doc="[x, y] of the apex at t = 0")
    deadrise_deg: float = _f(0.0, lo=5.0, hi=85.0, unit="deg",
                             doc="deadrise angle beta (the wedge; required without outline, "
                                 "derived from the keel's two edges with one)")
    outline: list = _f([], unit="m", kind="points",
                       doc="any section instead of the wedge: [[x, y], ...] vertices relative "
                           "to the apex, counter-clockwise, the first [0, 0] (the apex, its "
                           "lowest point), convex or not; replaces height and width")
    height: float = _f(0.0, lo=0.0, unit="m",
                       doc="apex-to-knuckle height H (give height or width)")
    width: float = _f(0.0, lo=0.0, unit="m", doc="knuckle-to-knuckle width B = 2 H / tan(beta)")
    velocity: float = _f(1.0, lo=0.0, hi=50.0, unit="m/s",
                         doc="constant downward entry speed V (> 0; with motion = "
                             "\"free_heave\" the initial one, 0: released at rest)")
    arrangement: str = _f("uniform", choices=("uniform", "lattice"),
                          doc="boundary particles: evenly spaced along the sides (paper's improved "
                              "layout) or lattice points selected inside the outline (original)")
    wall_offset: float = _f(0.5, lo=0.0, hi=1.0, unit="l0",
                            doc="uniform arrangement: wall layer this far inside the outline "
                                "(0.5: particle volumes end at the outline, as at tank walls)")
    motion: str = _f("prescribed", choices=MOTIONS,
                     doc="constant velocity; velocity against time from velocity_table; or "
                         "free heave: vertical motion under gravity and the fluid force from "
                         "the initial speed velocity (needs mass)")
    velocity_table: str = _f("", doc="CSV file for motion = \"prescribed_table\" (header t, "
                                     "velocity[, horizontal_velocity]; downward speed, m/s), "
                                     "relative to the case file")
    mass: float = _f(0.0, lo=0.0, unit="kg/m",
                     doc="mass per unit span for motion = \"free_heave\" (at least the added "
                         "mass rho pi (B/2)^2 / 2 of the wedge wetted to its knuckles)")
    heel_deg: float = _f(0.0, lo=-80.0, hi=80.0, unit="deg",
                         doc="fixed heel, counter-clockwise about the apex (|heel| below the "
                             "deadrise, or an outline's keel edges: the apex stays the lowest "
                             "point)")
    horizontal_velocity: float = _f(0.0, lo=-50.0, hi=50.0, unit="m/s",
                                    doc="constant horizontal velocity (oblique entry; with a "
                                        "table, its horizontal_velocity column instead)")


@dataclass(frozen=True)
class Time:
    dt: float = _f(lo=0.0, lo_open=True, hi=0.01, unit="s", doc="time step")
    t_end: float = _f(lo=0.0, lo_open=True, unit="s", doc="end time")
    settle: float = _f(0.0, lo=0.0, hi=10.0, unit="s",
                       doc="settling time before t = 0: water under gravity, body held still")
    settle_damping: float = _f(0.0, lo=0.0, hi=10.0, unit="s",
                               doc="relaxation time tau of the fluid's velocity while it settles "
                                   "(u <- u exp(-dt / tau) each step; 0: undamped), so that the "
                                   "water starts at rest")


@dataclass(frozen=True)
class MPS:
    re_density: float = _f(2.1, lo=1.5, hi=4.5, unit="l0",
                           doc="radius of number density, gradient, divergence, surface test")
    re_laplacian: float = _f(4.0, lo=1.5, hi=5.0, unit="l0", doc="radius of the Laplacian")
    scheme: str = _f("consistent", choices=("consistent", "paper", "classic"),
                     doc="operator set the other [mps] keys default to (keys given in the "
                         "case override it): \"consistent\" (the consistent gradient, "
                         "Neumann walls and the linear ghost surface in the PPE, kernel "
                         "divergence, gamma 0, no compressibility, c1 kernel, Courant "
                         "shifting at A = 2 with the velocity kept; README Method), "
                         "\"paper\" (the seed paper as printed: (p_i + p_j) gradient, eq. 4, "
                         "and mixed source, eq. 7, at gamma 0.05, solved walls, Dirichlet "
                         "surface, no shifting), \"classic\" (parmps before the consistent "
                         "gradient: p_min gradient, divergence at re_laplacian, alpha 1e-9, "
                         "no shifting)")
    kernel: str = _f("c1", choices=("paper", "c1"),
                     doc="weight function of every operator: the paper's W = re / (0.85 r + "
                         "0.15 re) - 1, or that less its tangent at re, 0.85 (1 - r / re), so "
                         "that W' also vanishes there (\"c1\": no jump in the kernel-derivative "
                         "sums when a neighbour crosses re)")
    laplacian: str = _f("mps", choices=("mps", "kernel"),
                        doc="PPE operator: the MPS Laplacian with W weights (Koshizuka & Oka, "
                            "seed eq. 5) or the kernel Laplacian with |W'| / r weights, both "
                            "at re_laplacian (the viscous term keeps the MPS form)")
    gradient: str = _f("consistent", choices=GRADIENTS.choices(),
                       doc="pressure gradient: (p_j - p_min) with W / r^2 weights (Koshizuka & "
                           "Oka), the paper's (p_i + p_j) form (eq. 4), or (p_j - p_min) with "
                           "kernel-derivative weights |W'| (with divergence = \"kernel\": "
                           "stable at any dt, noisier force), or that renormalised "
                           "(\"corrected\": exact for hydrostatics up to a flat surface), or "
                           "with the linear ghosts of free_surface = \"linear\" (\"ghost\"), "
                           "or renormalised with the self reference, the ghosts at the "
                           "surface and the p_min repulsion of the pressure less its linear "
                           "part (\"consistent\": exact for linear fields, still water's "
                           "position stiffness gone; parmps.consistent)")
    gamma: float = _f(0.0, lo=0.0, hi=1.0,
                      doc="weight of the density term in the mixed PPE source (Lee et al. "
                          "2011: 0.01-0.05)")
    divergence: str = _f("kernel", choices=DIVERGENCES.choices(),
                         doc="div u* in the PPE source: the MPS form at re_laplacian (same "
                             "support as the PPE operator; halves the force noise) or "
                             "re_density, or kernel-derivative weights at re_density (the rate "
                             "of change of n, paired with the kernel gradient)")
    compressibility: float = _f(0.0, lo=0.0, hi=1.0e-5, unit="1/Pa",
                                doc="quasi-compressibility alpha: rho alpha / dt^2 on the PPE "
                                    "diagonal (no p^n term), which screens the pressure over "
                                    "dt / sqrt(rho alpha), 0.2 m at dt 0.2 ms, and halves the "
                                    "force noise; 0 is the paper's eq. 7")
    source: str = _f("mixed", choices=SOURCES.choices(),
                     doc="PPE source: the mixed one of Lee et al. 2011 (seed eq. 7), or that "
                         "plus the error-compensating terms of Khayyer & Gotoh 2011 (weights "
                         "grown by the instantaneous density error and divergence)")
    density_stiffness_spacings: float = _f(0.0, lo=0.0, hi=100.0, unit="l0 / V_ref",
                                           doc="if > 0, gamma = min(1, (dt / tau)^2) with tau "
                                               "= this times l0 / V_ref (V_ref the wedge's "
                                               "speed, else sqrt(g h)): the density term's "
                                               "stiffness rho / tau^2 then does not change "
                                               "with dt")
    density_relaxation_time: float = _f(0.0, lo=0.0, hi=1.0, unit="s",
                                        doc="if > 0, the density term's weight is gamma = "
                                            "min(1, dt / this) instead of [mps] gamma: the "
                                            "density error then decays over a fixed physical "
                                            "time, not a fixed number of steps")
    wall_density_term: float = _f(1.0, lo=0.0, hi=1.0,
                                  doc="factor on gamma in the rows of tank and body wall "
                                      "particles (1: as for fluid; 0: divergence source only "
                                      "there, so a wall particle's number-density error does "
                                      "not set its pressure)")
    wall_pressure: str = _f("neumann", choices=("solved", "extrapolated", "neumann"),
                            doc="tank and body wall particles: rows of the PPE with their own "
                                "source (Koshizuka & Oka), or outside it, their pressure "
                                "extrapolated from the fluid after the solve with the "
                                "hydrostatic term (Adami et al. 2012: a Neumann wall; the wall "
                                "velocity still enters the fluid's divergence), or "
                                "\"neumann\": that extrapolation (and the dummies') as rows of "
                                "the PPE, so the fluid rows see the walls' pressure as the "
                                "gradient does (free-slip divergence; FGMRES; parmps.neumann)")
    dry_solids: str = _f("zero", choices=("zero", "air"),
                         doc="Neumann walls and dummies with no wet source near them (a wall "
                             "with no fluid within re_density, a dummy with no wet wall within "
                             "re_laplacian): p = 0 and present in the fluid's Laplacian, or "
                             "left out of it as air (the free-surface ghosts cover them)")
    wall_slip: str = _f("none", choices=("none", "free"),
                        doc="wall velocity in the PPE source's divergence: the wall's own, or "
                            "its normal part with the fluid's tangential one (a free-slip "
                            "wall: sliding past wall particles is not compression)")
    shifting: float = _f(2.0, lo=0.0, hi=5.0,
                         doc="particle shifting coefficient A after the correction (Lind et al. "
                             "2012; 0: off): fluid moved by -D grad C (C a Wendland-kernel "
                             "concentration), tangential only at the free surface, none at a "
                             "tank wall's water line")
    position_correction: float = _f(0.0, lo=0.0, hi=1.0,
                                    doc="fraction f of the number-density error removed per "
                                        "step by moving the fluid (a second solve with the "
                                        "PPE's matrix, velocities unchanged; 0: off; "
                                        "parmps.position)")
    exact_projection: float = _f(0.0, lo=0.0, hi=1.0,
                                 doc="weight w of the exact projection's operator in the PPE: "
                                     "(1 - w) L + w D G on the fluid rows, D the source's "
                                     "divergence and G the correction's gradient (its linear "
                                     "part), so the correction removes the divergence the "
                                     "source asks for (0: the Laplacian alone; needs "
                                     "wall_pressure \"neumann\", divergence \"kernel\", gradient "
                                     "\"consistent\" or \"linear\"; parmps.exact)")
    shifting_form: str = _f("courant", choices=tuple(DIFFUSION),
                            doc="shifting diffusion D: A l0^2 (Lind et al. 2012) or the "
                                "Courant-limited A l0 |u| dt (Skillen et al. 2013)")
    shifting_speed: str = _f("particle", choices=("particle", "neighbourhood"),
                             doc="speed in the Courant shift's D = A l0 |u| dt: the particle's "
                                 "own, or its neighbourhood's (the mean fluid velocity "
                                 "within re_density), which particle-scale "
                                 "velocity noise does not drive (parmps.shifting)")
    shifting_velocity: str = _f("kept", choices=("taylor", "kept"),
                                doc="velocity of a shifted particle: carried to the new "
                                    "position by the clipped Taylor step (Lind et al. 2012), "
                                    "or kept, so that the shift conserves momentum and "
                                    "kinetic energy exactly (parmps.shifting)")
    surface_normal: str = _f("kernel", choices=NORMALS,
                             doc="outward normal along which the consistent gradient's linear "
                                 "ghosts lie: -S, the kernel sum's, or -M^-1 S, the "
                                 "renormalised one (Marrone et al. 2010), which keeps still "
                                 "water still (a top row sliding along itself tilts -S and is "
                                 "pushed on, 4.3 1/s) but moves the wedge force with dt "
                                 "(README Method; parmps.consistent.surface_normal)")
    free_surface: str = _f("linear", choices=("dirichlet", "ghost", "linear"),
                           doc="free-surface condition: p = 0 on the flagged surface particles "
                               "(the Zhang-Wan test), or every fluid particle solved with the "
                               "neighbours missing from its Laplacian's support taken as "
                               "ghosts at p = 0, weighted so that a flat surface's p = 0 line "
                               "lies l0 / 2 beyond its last row, and the density term faded "
                               "out between surface_n_high and surface_n_low (continuous in "
                               "the positions; the flags stay for output and shifting); "
                               "\"linear\": as \"ghost\" with the ghosts' pressure the linear "
                               "extrapolation to 0 at the water's edge, so that a hydrostatic "
                               "field solves the rows below the surface")
    surface_n_low: float = _f(0.8, lo=0.0, hi=1.0,
                              doc="n* below this fraction of n0: free surface")
    surface_n_high: float = _f(0.97, lo=0.0, hi=1.0,
                               doc="n* below this fraction of n0: candidate, checked by |F|")
    surface_asymmetry: float = _f(0.9, lo=0.0, hi=2.0,
                                  doc="candidate is surface when |F| > this times |F|0")
    collision_distance: float = _f(0.5, lo=0.0, hi=1.0, unit="l0",
                                   doc="collision guard distance (0 disables)")
    collision_restitution: float = _f(0.2, lo=0.0, hi=1.0, doc="collision restitution")
    skin: float = _f(1.0, lo=0.1, hi=2.0, unit="l0", doc="neighbour list and halo skin")


#: [mps] scheme presets: the values their keys take unless the case gives them ("consistent"
#: is the dataclass's own defaults).
SCHEMES: dict[str, dict[str, Any]] = {
    "consistent": {},
    "paper": {"kernel": "paper", "gradient": "sum", "divergence": "density", "gamma": 0.05,
              "compressibility": 0.0, "wall_pressure": "solved", "free_surface": "dirichlet",
              "shifting": 0.0},
    "classic": {"kernel": "paper", "gradient": "min", "divergence": "laplacian", "gamma": 0.05,
                "compressibility": 1.0e-9, "wall_pressure": "solved",
                "free_surface": "dirichlet", "shifting": 0.0},
}


def mps_scheme(scheme: str, **given: Any) -> MPS:
    """The [mps] table of a scheme preset with the keys ``given`` set over it."""
    return MPS(**{**SCHEMES[scheme], **given, "scheme": scheme})


@dataclass(frozen=True)
class Solver:
    rtol: float = _f(1.0e-8, lo=0.0, lo_open=True, hi=0.1, doc="KSP relative tolerance")
    max_it: int = _f(500, lo=1, hi=100000, doc="KSP iteration limit")
    amg_reuse: int = _f(1, lo=1, hi=1000,
                        doc="steps a preconditioner (BoomerAMG hierarchy) is reused for, rows "
                            "mapped by particle; rebuilt sooner when the KSP needs 2 more "
                            "iterations than with a fresh one (1: rebuilt every step)")
    petsc_options: dict = _f({}, kind=dict,
                             doc="extra PETSc options under the ppe_ prefix, e.g. "
                                 "{ pc_hypre_boomeramg_strong_threshold = \"0.5\" }")


@dataclass(frozen=True)
class Output:
    path: str = _f("", doc="HDF5 output file (default results/<name>.h5)")
    force_every: int = _f(1, lo=1, doc="steps between force samples")
    snapshot_every: int = _f(250, lo=0, doc="steps between snapshots (0: first and last only)")
    progress_every: int = _f(50, lo=1, doc="steps between progress lines")
    flush_every: int = _f(10, lo=1, doc="force samples buffered before an HDF5 flush")
    checkpoint_every: int = _f(0, lo=0, doc="steps between checkpoints (<output>.ckpt.h5, "
                                            "written atomically; 0: only on SIGINT/SIGTERM)")
    snapshot_interval: float = _f(0.0, lo=0.0, unit="s",
                                  doc="simulated time between snapshots, instead of "
                                      "snapshot_every (rounded to whole steps; 0: use the steps)")
    progress_interval: float = _f(0.0, lo=0.0, unit="s",
                                  doc="simulated time between progress lines, instead of "
                                      "progress_every (0: use the steps)")
    checkpoint_interval: float = _f(0.0, lo=0.0, unit="s",
                                    doc="simulated time between checkpoints, instead of "
                                        "checkpoint_every (0: use the steps)")

    def steps(self, what: str, dt: float) -> int:
        """Steps between snapshots / progress lines / checkpoints (what = "snapshot", ...):
        the interval in s rounded to whole steps (at least 1) where one is given, else the
        step count."""
        interval = getattr(self, f"{what}_interval")
        if interval > 0:
            return max(1, round(interval / dt))
        return getattr(self, f"{what}_every")


@dataclass(frozen=True)
class Parallel:
    strips: str = _f("balanced", choices=("balanced", "equal"),
                     doc="strip bounds: equal PPE particle counts per rank (moved when "
                         "imbalanced) or equal widths of the tank, fixed")
    rebalance_threshold: float = _f(1.1, lo=1.0, lo_open=True, hi=10.0,
                                    doc="rebalance when max/mean PPE particles per rank exceeds it")
    rebalance_check_every: int = _f(20, lo=1, doc="steps between imbalance checks")


@dataclass(frozen=True)
class Case:
    case: CaseInfo
    domain: Domain
    fluid: Fluid
    time: Time
    water: tuple
    wedge: Wedge | None = None
    sensors: tuple = ()
    mps: MPS = field(default_factory=MPS)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)
    parallel: Parallel = field(default_factory=Parallel)
    text: str = ""
    source: str = ""

    @property
    def output_path(self) -> str:
        return self.output.path or os.path.join("results", f"{self.case.name}.h5")

    def wedge_height(self) -> float:
        w = self.wedge
        if w is None:
            return 0.0
        if w.outline:
            return max(v[1] for v in w.outline)
        return w.height if w.height > 0 else 0.5 * w.width * math.tan(math.radians(w.deadrise_deg))

    def keel_height(self) -> float:
        """Height of the keel's V: the wedge's height, or up to the lower of an outline's
        first vertices either side of the apex (where the wedge theory's force fit, the
        buoyancy and the knuckle frame of the analysis stop applying)."""
        w = self.wedge
        if w is None or not w.outline:
            return self.wedge_height()
        return min(w.outline[1][1], w.outline[-1][1])

    def surface_level(self) -> float:
        """Calm-water level under the apex: top of the highest water block containing apex x."""
        if self.wedge is None:
            return max(b.y[1] for b in self.water)
        ax = self.wedge.apex[0]
        tops = [b.y[1] for b in self.water if b.x[0] <= ax <= b.x[1]]
        return max(tops) if tops else max(b.y[1] for b in self.water)

    def contact_time(self) -> float:
        """Time at which the apex touches the calm surface (t counted from it in the theory)."""
        if self.wedge is None:
            return 0.0
        w, drop = self.wedge, self.wedge.apex[1] - self.surface_level()
        if w.velocity > 0:
            return drop / w.velocity
        # a free body released at rest: in contact from the start, or after falling freely
        g = self.fluid.gravity
        return math.sqrt(2.0 * drop / g) if drop > 0 and g > 0 else 0.0


TABLES = {"case": CaseInfo, "domain": Domain, "fluid": Fluid, "time": Time, "wedge": Wedge,
           "mps": MPS, "solver": Solver, "output": Output, "parallel": Parallel}
REQUIRED = ("case", "domain", "time", "water")


def _suggest(key: str, allowed: list[str]) -> str:
    near = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
    hint = f" (did you mean '{near[0]}'?)" if near else ""
    return f"{hint}; allowed: {', '.join(sorted(allowed))}"


def _range_text(m: dict) -> str:
    lo, hi = m["lo"], m["hi"]
    if lo is not None and hi is not None:
        return f"{'(' if m['lo_open'] else '['}{lo:g}, {hi:g}{')' if m['hi_open'] else ']'}"
    if lo is not None:
        return f"{'>' if m['lo_open'] else '>='} {lo:g}"
    return f"{'<' if m['hi_open'] else '<='} {hi:g}"


#: Largest integer any key takes (counts of steps, layers, iterations).
MAX_INTEGER = 10**12


def _check_value(where: str, key: str, value: Any, f) -> Any:
    m = f.metadata
    unit = f" {m['unit']}" if m["unit"] else ""
    kind = m["kind"] or f.type
    kind = {"float": float, "int": int, "str": str, "list": list, "dict": dict}.get(kind, kind)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CaseError(f"[{where}] {key} = {value!r}: expected a number{unit}")
        value = float(value)
        if not math.isfinite(value):
            raise CaseError(f"[{where}] {key} = {value!r}: expected a finite number{unit}")
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(f"[{where}] {key} = {value!r}: expected an integer")
        if abs(value) > MAX_INTEGER:
            raise CaseError(f"[{where}] {key} = {value}: too large (at most {MAX_INTEGER:.0e})")
    elif kind is str:
        if not isinstance(value, str):
            raise CaseError(f"[{where}] {key} = {value!r}: expected a string")
    elif kind is list:
        if (not isinstance(value, list) or len(value) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           and math.isfinite(v) for v in value)):
            raise CaseError(f"[{where}] {key} = {value!r}: expected two numbers [a, b]{unit}")
        value = [float(v) for v in value]
    elif kind == "points":
        if (not isinstance(value, list) or not all(
                isinstance(v, list) and len(v) == 2 and all(
                    isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                    for c in v) for v in value)):
            raise CaseError(f"[{where}] {key}: expected a list of [x, y] pairs{unit}")
        value = [[float(a), float(b)] for a, b in value]
    elif kind is dict:
        if not isinstance(value, dict) or not all(
                isinstance(v, (str, int, float)) and not isinstance(v, bool)
                for v in value.values()):
            raise CaseError(f"[{where}] {key}: expected a table of option = \"value\" strings")
    if m["choices"] is not None and value not in m["choices"]:
        raise CaseError(f"[{where}] {key} = {value!r}: allowed values are "
                        + ", ".join(repr(c) for c in m["choices"]))
    if kind in (float, int) and (m["lo"] is not None or m["hi"] is not None):
        lo, hi = m["lo"], m["hi"]
        bad = ((lo is not None and (value < lo or (m["lo_open"] and value == lo)))
               or (hi is not None and (value > hi or (m["hi_open"] and value == hi))))
        if bad:
            raise CaseError(f"[{where}] {key} = {value!r}: allowed range {_range_text(m)}{unit}")
    return value


def _build(cls, where: str, raw: Any):
    if not isinstance(raw, dict):
        raise CaseError(f"[{where}] must be a table, got {type(raw).__name__}")
    allowed = [f.name for f in fields(cls)]
    for key in raw:
        if key not in allowed:
            raise CaseError(f"[{where}] unknown key '{key}'{_suggest(key, allowed)}")
    values = {}
    if cls is MPS:      # the scheme's preset first, then the keys the case gives
        scheme = _check_value(where, "scheme", raw.get("scheme", "consistent"),
                              next(f for f in fields(cls) if f.name == "scheme"))
        values.update(SCHEMES[scheme])
    for f in fields(cls):
        if f.name in raw:
            values[f.name] = _check_value(where, f.name, raw[f.name], f)
        elif f.default is MISSING and f.default_factory is MISSING:
            raise CaseError(f"[{where}] missing required key '{f.name}' ({f.metadata['doc']})")
    return cls(**values)


#: Most vertices an outline may have (the particle builder's depth arrays grow with it).
MAX_OUTLINE_VERTICES = 200


def _body_shape(w: Wedge) -> Wedge:
    """The wedge preset needs deadrise_deg; an outline must be a simple CCW polygon from the
    apex [0, 0], its lowest point, and gives the deadrise (the mean of its keel edges')."""
    from .geometry import simple_polygon_problem
    if not w.outline:
        if not w.deadrise_deg:
            raise CaseError("[wedge] missing required key 'deadrise_deg' (deadrise angle beta; "
                            "or give the section as outline = [[x, y], ...])")
        return w
    poly = np.asarray(w.outline)
    if w.height or w.width or w.deadrise_deg:
        raise CaseError("[wedge] outline: give it instead of deadrise_deg, height and width "
                        "(the outline defines them)")
    why = simple_polygon_problem(poly) if len(poly) >= 3 else "needs at least 3 vertices"
    if why:
        raise CaseError(f"[wedge] outline = {w.outline}: {why}")
    if len(poly) > MAX_OUTLINE_VERTICES:
        raise CaseError(f"[wedge] outline: {len(poly)} vertices, at most "
                        f"{MAX_OUTLINE_VERTICES}")
    if np.any(poly[0] != 0.0) or np.any(poly[1:, 1] <= 0.0):
        raise CaseError(f"[wedge] outline = {w.outline}: the first vertex must be the apex "
                        "[0, 0] and every other vertex above it (y > 0)")
    right = math.degrees(math.atan2(poly[1, 1], poly[1, 0]))
    left = math.degrees(math.atan2(poly[-1, 1], -poly[-1, 0]))
    if not (0.0 < right < 90.0 and 0.0 < left < 90.0):
        raise CaseError(f"[wedge] outline = {w.outline}: the edges from the apex must rise to "
                        f"the right (second vertex) and to the left (last vertex); they rise "
                        f"at {right:.3g} and {left:.3g} deg")
    beta = 0.5 * (right + left)
    if not 5.0 <= beta <= 85.0:
        raise CaseError(f"[wedge] outline: the keel's deadrise (the mean of its two edges' "
                        f"rise) is {beta:.3g} deg; allowed range [5, 85] deg")
    return replace(w, deadrise_deg=beta)


def parse_case(text: str, source: str = "<string>", check: bool = True) -> Case:
    """Parse and validate case text; raise CaseError with a one-line message.  ``check``
    False skips ``check_geometry`` (a stored case, read back: its bounds were those of the
    version that ran it)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{source}: not valid TOML: {exc}") from None
    if not raw:
        raise CaseError(f"{source}: empty case file; required tables: {', '.join(REQUIRED)}")
    allowed = list(TABLES) + ["water", "sensor"]
    for key in raw:
        if key not in allowed:
            raise CaseError(f"unknown table [{key}]{_suggest(key, allowed)}")
    for key in REQUIRED:
        if key not in raw:
            raise CaseError(f"missing required table [{key}]")
    blocks = raw["water"]
    if isinstance(blocks, dict):
        raise CaseError("[water] is written as a plain table: write each block as [[water]] "
                        "(an array of tables), with x = [x0, x1], y = [y0, y1]")
    if not isinstance(blocks, list) or not blocks:
        raise CaseError("[[water]] must be one or more tables with x = [x0, x1], y = [y0, y1]")
    water = tuple(_build(Water, f"water.{i}", b) for i, b in enumerate(blocks))
    parts = {name: _build(cls, name, raw[name]) for name, cls in TABLES.items() if name in raw}
    parts.setdefault("fluid", Fluid())
    gauges = raw.get("sensor", [])
    if not isinstance(gauges, list):
        raise CaseError("[sensor] is written as a plain table: write each gauge as [[sensor]] "
                        "(an array of tables) with name and point = [x, y] or side, distance")
    sensors = tuple(_build(Sensor, f"sensor.{i}", g) for i, g in enumerate(gauges))
    if "wedge" in parts:
        parts["wedge"] = _body_shape(parts["wedge"])
    case = Case(water=water, sensors=sensors, text=text, source=source, **parts)
    if check:
        check_geometry(case)
    return case


#: Factor on the estimated top speed in the dt bound (see check_geometry).
SPEED_MARGIN = 1.75


def case_dir(c: Case) -> str | None:
    """Directory of the case file (relative paths in it are read from there), None for text."""
    return os.path.dirname(os.path.abspath(c.source)) if os.path.isfile(c.source) else None


def _check_motion(c: Case, h: float, half: float) -> float:
    """[wedge] motion, table, mass, heel and horizontal travel (after the upright checks);
    returns the greatest downward travel of the apex by t_end (m)."""
    w, d, l0 = c.wedge, c.domain, c.domain.spacing
    if not w.outline and abs(w.heel_deg) >= w.deadrise_deg:
        raise CaseError(f"[wedge] heel_deg = {w.heel_deg:g}: must be within +-{w.deadrise_deg:g}"
                        " (the deadrise), so that the apex stays the lowest point")
    if w.outline and w.heel_deg:
        from .geometry import body_outline
        if np.any(body_outline(c)[1:, 1] <= w.apex[1]):
            raise CaseError(f"[wedge] heel_deg = {w.heel_deg:g}: the outline's apex would no "
                            "longer be its lowest point")
    if w.motion == "prescribed_table":
        if not w.velocity_table:
            raise CaseError('[wedge] motion = "prescribed_table" needs velocity_table = '
                            '"FILE.csv" (columns t, velocity[, horizontal_velocity])')
        table = read_velocity_table(resolve(w.velocity_table, case_dir(c)))
    elif w.velocity_table:
        raise CaseError(f"[wedge] velocity_table = {w.velocity_table!r}: only read with "
                        'motion = "prescribed_table"')
    if w.velocity == 0 and w.motion != "free_heave":
        raise CaseError(f"[wedge] velocity = 0 m/s: must be > 0 with motion = \"{w.motion}\" "
                        "(0 only for motion = \"free_heave\", a body released at rest)")
    if w.motion == "free_heave":
        bound = added_mass_bound(c.fluid.density, half)
        if w.mass < bound:
            raise CaseError(f"[wedge] mass = {w.mass:g} kg/m: free_heave needs at least the "
                            f"added mass rho pi (B/2)^2 / 2 = {bound:.4g} kg/m (the explicit "
                            "coupling is unstable for lighter bodies)")
    elif w.mass:
        raise CaseError(f"[wedge] mass = {w.mass:g}: only used with motion = \"free_heave\"")
    t_end = c.time.t_end
    if w.motion == "prescribed_table":
        x_lo, x_hi, _, drop = table.excursion(t_end)
    else:
        x_lo, x_hi = sorted((0.0, w.horizontal_velocity * t_end))
        drop = w.velocity * t_end
        if w.motion == "free_heave":    # free fall, or less: the buoyancy's work bounds it
            drop += 0.5 * c.fluid.gravity * t_end ** 2
            from .geometry import area_below, body_outline
            outline, calm = body_outline(c), c.surface_level()
            drop = sinking_bound(w.mass, c.fluid.density, c.fluid.gravity, w.velocity,
                                 lambda s: area_below(outline, calm + s),
                                 min(drop, w.apex[1]), 0.25 * l0)
    if w.heel_deg or x_lo or x_hi:
        from .geometry import body_outline
        xs = body_outline(c)[:, 0]
        lo, hi = xs.min() + x_lo, xs.max() + x_hi
        if lo < l0 or hi > d.width - l0:
            travel = (f"velocity_table = {w.velocity_table!r}" if w.motion == "prescribed_table"
                      else f"horizontal_velocity = {w.horizontal_velocity:g}")
            raise CaseError(f"[wedge] apex = {w.apex}, heel_deg = {w.heel_deg:g}, {travel}: "
                            f"the section would reach x = {lo:.4g} .. {hi:.4g} m by t_end, "
                            f"outside [{l0:g}, {d.width - l0:g}] m")
    return drop


def _check_sensors(c: Case) -> None:
    """Gauge names unique and usable as dataset names; one position each, inside the tank or
    on a side of the wedge."""
    import re
    seen = set()
    for i, s in enumerate(c.sensors):
        where = f"[sensor.{i}]"
        if not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", s.name) or s.name in seen:
            raise CaseError(f"{where} name = {s.name!r}: must be unique, 1-64 letters, digits, "
                            "_ or -")
        seen.add(s.name)
        if bool(s.point) == bool(s.side):
            raise CaseError(f"{where} {s.name}: give either point = [x, y] or side = "
                            '"left" / "right" with distance')
        if s.side:
            if c.wedge is None:
                raise CaseError(f"{where} {s.name}: side needs a [wedge]")
            from .geometry import body_outline, side_path
            path = side_path(c, body_outline(c), s.side)
            length = float(np.hypot(*np.diff(path, axis=0).T).sum())
            if not 0.0 <= s.distance <= length:
                raise CaseError(f"{where} {s.name}: distance = {s.distance:g} m: allowed range "
                                f"0 .. {length:.4g} m (the side's length)")
        elif not (0.0 <= s.point[0] <= c.domain.width and 0.0 <= s.point[1] <= c.domain.height):
            raise CaseError(f"{where} {s.name}: point = {s.point}: must lie inside the tank "
                            f"(0 .. {c.domain.width:g} m, 0 .. {c.domain.height:g} m)")


def _check_outline_resolved(c: Case) -> None:
    """Every edge of an outline at least a spacing long, and the outline moved inward by its
    wall and dummy layers' depth keeping every edge's direction (a part of the body thinner
    than its layers, or a corner too sharp for them, reverses one)."""
    from .geometry import body_outline, inset_polygon, polygon_edges
    d, l0 = c.domain, c.domain.spacing
    poly = body_outline(c)
    _, t, _, length = polygon_edges(poly)
    k = int(np.argmin(length))
    if length[k] < l0:
        raise CaseError(f"[wedge] outline: edge {k} (from vertex {k}) is {length[k]:.3g} m "
                        f"long, shorter than the spacing {l0:g} m: leave out a vertex")
    for depth in (0.5 * l0, (d.wall_layers + d.dummy_layers) * l0):
        _, t_in, _, _ = polygon_edges(inset_polygon(poly, depth))
        bad = np.flatnonzero((t_in * t).sum(axis=1) <= 0.0)
        if bad.size:
            raise CaseError(f"[wedge] outline: edge {int(bad[0])} vanishes {depth / l0:g} "
                            "spacings inside the outline (the body is thinner than its "
                            "wall and dummy layers there): widen it or use a finer spacing")


def _least_deadrise(c: Case) -> float:
    """The wedge's deadrise, or the least inclination (deg, at least 5, the wedge's lower
    bound) of an outline's edges up either side as placed (heeled; ``geometry.side_path``):
    the flattest part the water meets, whose jet is the fastest (a bow flare's flare, not its
    keel)."""
    w = c.wedge
    if not w.outline:
        return w.deadrise_deg
    from .geometry import body_outline, side_path
    poly = body_outline(c)
    least = 90.0
    for side in ("right", "left"):
        seg = np.diff(side_path(c, poly, side), axis=0)
        rise = np.degrees(np.arctan2(seg[:, 1], np.abs(seg[:, 0])))
        least = min(least, float(rise[rise >= 0].min()) if np.any(rise >= 0) else 90.0)
    return max(least, 5.0)


def _round_down(x: float, digits: int = 4) -> str:
    """x to `digits` significant digits, rounded down (a bound never printed above itself)."""
    e = math.floor(math.log10(x)) - digits + 1
    return f"{math.floor(x / 10.0 ** e) * 10.0 ** e:.{max(-e, 0)}f}"


def check_geometry(c: Case) -> None:
    """Consistency between tables: everything inside the tank, resolvable, dt within bounds."""
    d, l0 = c.domain, c.domain.spacing
    if not c.case.name or not all(ch.isalnum() or ch in "-_." for ch in c.case.name):
        raise CaseError(f"[case] name = {c.case.name!r}: use letters, digits, '-', '_', '.'")
    for key, size in (("width", d.width), ("height", d.height)):
        n = round(size / l0)
        if abs(n * l0 - size) > 1e-6 * size:
            raise CaseError(f"[domain] {key} = {size:g} m: must be a whole number of spacings "
                            f"({l0:g} m), e.g. {n * l0:g}")
    if d.width < 8 * l0 or d.height < 8 * l0:
        raise CaseError(f"[domain] spacing = {l0:g} m: tank {d.width:g} x {d.height:g} m needs "
                        f"spacing <= {min(d.width, d.height) / 8:g} m")
    for i, b in enumerate(c.water):
        for key, (a0, a1), top in (("x", b.x, d.width), ("y", b.y, d.height)):
            if not (0.0 <= a0 < a1 <= top + 1e-12):
                raise CaseError(f"[water.{i}] {key} = {[a0, a1]}: need 0 <= {key}0 < {key}1 <= "
                                f"{top:g} (inside the tank)")
            if a1 - a0 < l0:
                raise CaseError(f"[water.{i}] {key} = {[a0, a1]}: block thinner than one spacing")
    for i, a in enumerate(c.water):
        for j in range(i):
            b = c.water[j]
            if min(a.x[1], b.x[1]) > max(a.x[0], b.x[0]) and \
                    min(a.y[1], b.y[1]) > max(a.y[0], b.y[0]):
                raise CaseError(f"[water.{j}] (x = {b.x}, y = {b.y}) and [water.{i}] (x = {a.x}, "
                                f"y = {a.y}) overlap: water blocks must not overlap (split them "
                                "into blocks that only touch)")
    if c.wedge is not None:
        w = c.wedge
        if not w.outline and (w.height > 0) == (w.width > 0):
            raise CaseError("[wedge] give exactly one of height or width (> 0 m)")
        h = c.wedge_height()
        ax, ay = w.apex
        if w.outline:
            xs = [v[0] for v in w.outline]
            left, right = -min(xs), max(xs)
            half = 0.5 * (left + right)
            if min(h, half) < 4 * l0:
                raise CaseError(f"[wedge] outline: height {h:g} m / half-width {half:g} m: "
                                f"must be at least 4 spacings ({4 * l0:g} m) to be resolved")
            _check_outline_resolved(c)
        else:
            half = left = right = h / math.tan(math.radians(w.deadrise_deg))
            if min(h, half) < 4 * l0:
                raise CaseError(f"[wedge] height {h:g} m / half-width {half:g} m: must be at "
                                f"least 4 spacings ({4 * l0:g} m) to be resolved")
        if not (left + l0 <= ax <= d.width - right - l0):
            raise CaseError(f"[wedge] apex = {w.apex}: x must be in [{left + l0:g}, "
                            f"{d.width - right - l0:g}] m so the body stays inside the tank")
        if not (l0 <= ay and ay + h <= d.height):
            raise CaseError(f"[wedge] apex = {w.apex}: y must be in [{l0:g}, {d.height - h:g}] m "
                            "(above the bottom, wedge top inside the tank)")
        drop = _check_motion(c, h, half)
        bottom_at_end = ay - drop
        if bottom_at_end < 4 * l0:
            raise CaseError(f"[time] t_end = {c.time.t_end:g} s: the apex would reach y = "
                            f"{bottom_at_end:g} m, closer than 4 spacings to the bottom")
    _check_sensors(c)
    if c.time.settle_damping > 0 and c.time.settle <= 0:
        raise CaseError(f"[time] settle_damping = {c.time.settle_damping:g} s: only used with "
                        "settle > 0 (the damping acts while the water settles)")
    # Courant and viscous bounds.  The step stops when a particle moves more than half the
    # neighbour skin in one step (0.5 skin l0), so dt must keep u_max dt below that: u_max is
    # estimated as SPEED_MARGIN times the larger of the free-fall speed over the tank height
    # and the wedge's jet speed 2 gamma V (wetting speed gamma V, Wagner; jet about twice
    # that).  The margin covers impact jets: a 1 m x 2 m dam break in a 4 m tank reaches
    # 12.9 m/s at the far wall, 1.46 times sqrt(2 g H), and at 40 mm single particles of the
    # consistent scheme's jet 13.4 m/s for a step (1.51 times).
    u_fall = math.sqrt(2.0 * c.fluid.gravity * d.height)
    u_max, what = u_fall, f"sqrt(2 g H_tank) = {u_fall:.4g} m/s"
    if c.wedge is not None:
        gam = math.pi / (2.0 * math.tan(math.radians(_least_deadrise(c))))
        jet = 2.0 * gam * c.wedge.velocity
        if jet > u_max:
            u_max, what = jet, f"wedge jet 2 gamma V = {jet:.4g} m/s"
    u_max *= SPEED_MARGIN
    dt_cfl = 0.5 * c.mps.skin * l0 / max(u_max, 1e-12)
    if c.time.dt > dt_cfl:
        raise CaseError(f"[time] dt = {c.time.dt:g} s: allowed <= {_round_down(dt_cfl)} s "
                        f"(half the neighbour skin, 0.5 x {c.mps.skin:g} l0, per step at "
                        f"u_max = {SPEED_MARGIN:g} x {what} = {u_max:.4g} m/s)")
    if c.fluid.viscosity > 0:
        dt_visc = 0.2 * l0 * l0 / c.fluid.viscosity
        if c.time.dt > dt_visc:
            raise CaseError(f"[time] dt = {c.time.dt:g} s: allowed <= {_round_down(dt_visc)} "
                            "s (viscous bound 0.2 l0^2 / nu)")
    n_steps = c.time.t_end / c.time.dt
    if n_steps > MAX_STEPS:
        raise CaseError(f"[time] t_end = {c.time.t_end:g} s: {n_steps:.3g} steps of dt = "
                        f"{c.time.dt:g} s, at most {MAX_STEPS:.0e}")
    if c.mps.density_stiffness_spacings > 0 and not reference_speed(c) > 0:
        raise CaseError(f"[mps] density_stiffness_spacings = "
                        f"{c.mps.density_stiffness_spacings:g}: needs a reference speed > 0 "
                        f"(the wedge's velocity, else gravity and water depth)")
    if c.mps.position_correction > 0 and c.mps.wall_pressure == "extrapolated":
        raise CaseError(f"[mps] position_correction = {c.mps.position_correction:g}: needs "
                        "wall_pressure = \"neumann\" or \"solved\" (walls in the PPE), not "
                        "\"extrapolated\"")
    if c.mps.exact_projection > 0:
        mp = c.mps
        for key, value, allowed in (("wall_pressure", mp.wall_pressure, ("neumann",)),
                                    ("divergence", mp.divergence, ("kernel",)),
                                    ("gradient", mp.gradient, ("consistent", "linear"))):
            if value not in allowed:
                raise CaseError(f"[mps] exact_projection = {mp.exact_projection:g}: needs "
                                f"{key} = " + " or ".join(f'"{a}"' for a in allowed)
                                + f", not \"{value}\"")
    if c.mps.surface_n_low > c.mps.surface_n_high:
        raise CaseError(f"[mps] surface_n_low = {c.mps.surface_n_low:g}: must not exceed "
                        f"surface_n_high = {c.mps.surface_n_high:g}")
    if c.mps.re_laplacian > d.wall_layers + d.dummy_layers:
        raise CaseError(f"[domain] dummy_layers = {d.dummy_layers}: wall + dummy layers must cover "
                        f"re_laplacian = {c.mps.re_laplacian:g} l0 (need >= "
                        f"{math.ceil(c.mps.re_laplacian) - d.wall_layers})")


# With the MPS-weight gradient or divergence (the classic scheme) the mixed-source step amplifies
# short waves per step (parmps/stability.py), so below this step, in spacings travelled by the
# flow's reference speed per step (V dt / l0 for a wedge, sqrt(g h) dt / l0 without one), the
# wedge force was seen to grow with 1/dt (5 mm, 45 deg, V = 1 m/s: dt 0.2 ms 4.62, 0.1 ms
# 7.00).  The kernel pair reads 4.78 and 4.63 there.
STEP_PER_SPACING_CHECKED = 0.03
# 2 / max eigenvalue of the shift's lattice symbol, per unit A (tests/test_projection_candidates)
FIXED_SHIFT_BOUND = 0.29


def reference_speed(c: Case) -> float:
    """The flow's speed scale: the wedge's entry speed, else sqrt(g h) of the deepest water."""
    if c.wedge is not None and c.wedge.velocity > 0:
        return c.wedge.velocity
    return math.sqrt(c.fluid.gravity * max(b.y[1] - b.y[0] for b in c.water))


def ppe_options(c: Case) -> dict:
    """The PETSc options the case gives the PPE: [solver] petsc_options over the scheme's
    needs (FGMRES for the non-symmetric matrix of Neumann walls, ``parmps.neumann``)."""
    base = {"ksp_type": "fgmres"} if c.mps.wall_pressure == "neumann" else {}
    return {**base, **c.solver.petsc_options}


def case_warnings(c: Case) -> list[str]:
    """Valid but risky settings, one line each (the run goes ahead)."""
    out = []
    mp = c.mps
    u = reference_speed(c)
    step = u * c.time.dt / c.domain.spacing
    if (mp.gamma > 0 and (mp.gradient, mp.divergence) != ("kernel", "kernel") and u > 0
            and step < STEP_PER_SPACING_CHECKED):
        out.append(f"[time] dt = {c.time.dt:g} s moves the flow {step:.3g} spacings per step "
                   f"at {u:.3g} m/s, below the {STEP_PER_SPACING_CHECKED:g} at which it was "
                   f"checked, with [mps] gradient = \"{mp.gradient}\" and divergence = "
                   f"\"{mp.divergence}\": this pair amplifies short waves every step "
                   "(parmps/stability.py), so the force grows as dt shrinks; gradient = "
                   "divergence = \"kernel\" does not (its force is noisier)")
    if mp.shifting_form == "fixed" and mp.shifting >= FIXED_SHIFT_BOUND:
        out.append(f"[mps] shifting = {mp.shifting:g}: at or above {FIXED_SHIFT_BOUND:g}, the "
                   "bound where the fixed-form shift makes the lattice's row-sliding mode "
                   "overshoot (von Neumann, parmps/stability.py); expect growth")
    return out


#: Case files are a few kB; anything this large is not one.
MAX_CASE_BYTES = 1_000_000
#: Steps one run may take (t_end / dt).
MAX_STEPS = 100_000_000


def load_case(path: str) -> Case:
    """Read and validate a case file; CaseError for any unusable file."""
    if os.path.isdir(path):
        raise CaseError(f"{path}: is a directory, expected a .toml case file")
    try:
        if os.path.getsize(path) > MAX_CASE_BYTES:
            raise CaseError(f"{path}: {os.path.getsize(path) / 1e6:.1f} MB is not a case file "
                            f"(at most {MAX_CASE_BYTES // 1000} kB)")
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise CaseError(f"{path}: case file not found") from None
    except OSError as exc:
        raise CaseError(f"{path}: cannot read case file ({exc.strerror})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise CaseError(f"{path}: not a text (UTF-8) file") from None
    return parse_case(text, source=path)


def mps_json(mps: MPS) -> str:
    """The [mps] table as resolved, as JSON (the ``mps_settings`` of outputs and checkpoints)."""
    import dataclasses
    import json
    return json.dumps(dataclasses.asdict(mps))


#: [mps] keys whose default changed after mps_settings was first written, with what a file
#: that does not list them ran with (the shifting default came in the sixteenth session).
_BEFORE_THE_KEY = {"shifting": 0.0, "shifting_form": "fixed", "shifting_velocity": "taylor"}


def stored_case(text: str, source: str, mps_settings: str | None) -> Case:
    """A case as a file written it, unchecked against this version's bounds: its text with
    the [mps] table as resolved then, from the JSON of its ``mps_settings`` attribute (keys
    this version does not know dropped, the rest checked as a case's), or, for files written
    before [mps] scheme existed (no such attribute), the "classic" preset under the keys the
    text gives (the defaults of that time)."""
    import dataclasses
    import json
    case = parse_case(text, source, check=False)
    if mps_settings:
        try:
            given = json.loads(mps_settings)
        except ValueError:
            given = None
        if not isinstance(given, dict):
            raise CaseError(f"{source}: mps_settings is not a JSON table of [mps] keys")
        known = {f.name for f in fields(MPS)}
        given = {**_BEFORE_THE_KEY, **given}
        return dataclasses.replace(case, mps=_build(MPS, "mps_settings", {
            k: v for k, v in given.items() if k in known}))
    raw = tomllib.loads(text).get("mps", {})
    if "scheme" in raw:
        return case
    return dataclasses.replace(case, mps=mps_scheme("classic", **{
        f.name: getattr(case.mps, f.name) for f in fields(MPS) if f.name in raw}))


def replace_case(case: Case, **changes: Any) -> Case:
    """Return the case with table fields changed, e.g. replace_case(c, time={'t_end': 0.1});
    mps={'scheme': S, ...} with another scheme S starts from S's preset (the case's other
    [mps] keys drop)."""
    import dataclasses
    parts = {}
    for table, vals in changes.items():
        if table == "mps" and vals.get("scheme", case.mps.scheme) != case.mps.scheme:
            if vals["scheme"] not in SCHEMES:
                raise CaseError(f"[mps] scheme = {vals['scheme']!r}: allowed values are "
                                + ", ".join(repr(s) for s in SCHEMES))
            parts[table] = mps_scheme(**vals)           # a new scheme: its preset, then vals
        else:
            parts[table] = dataclasses.replace(getattr(case, table), **vals)
    new = dataclasses.replace(case, **parts)
    check_geometry(new)
    return new
