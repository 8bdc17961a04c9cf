"""The case file's tables as frozen dataclasses: every key with its default, unit, allowed
range or choices and README description (field metadata, read by ``config`` to check a value and
by ``scripts/case_reference.py`` to write the README's case reference).

The parsing and checking live in ``config`` (one key at a time) and ``casecheck`` (the keys
together: geometry, motion, dt bounds); this module holds only what a case is.
"""
from __future__ import annotations

import math
import os
from dataclasses import MISSING, dataclass, field
from typing import Any

from .body import MOTIONS
from .consistent import NORMALS
from .schemes import DIVERGENCES, GRADIENTS, SOURCES
from .shifting import DIFFUSION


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
    arrangement: str = _f("uniform", choices=("uniform", "lattice", "mirrored"),
                          doc="boundary particles: evenly spaced along the sides (paper's improved "
                              "layout), lattice points selected inside the outline (original), "
                              "or the uniform layout's half right of the apex and its mirror "
                              "image (a section symmetric about the apex's vertical only)")
    wall_offset: float = _f(0.5, lo=0.0, hi=1.0, unit="l0",
                            doc="uniform and mirrored arrangements: wall layer this far "
                                "inside the outline (0.5: particle volumes end at the outline, "
                                "as at tank walls)")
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
    force_pressure: str = _f("outline", choices=("outline", "particles"),
                             doc="pressure the body force integrates: each wet wall "
                                 "particle's carried to its nearest point of the outline "
                                 "along the wall condition's gradient rho (g - a), the "
                                 "pressure on the body's surface, or read at the wall "
                                 "particle itself, which sits inside the outline (0.5 l0 for "
                                 "the uniform arrangement: the buoyancy short by rho g l0 / 2 "
                                 "per unit of waterplane width, 5 % for a 10 cm hull at 1 cm)")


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
                         "Neumann walls and the linear ghost surface in the PPE with the "
                         "layer normal, the renormalised divergence, the density error "
                         "relaxed over 2 spacings of travel, no compressibility, c1 kernel, "
                         "Courant shifting at A = 2 with the velocity kept; README Method), "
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
    divergence: str = _f("renormalised", choices=DIVERGENCES.choices(),
                         doc="div u* in the PPE source: the MPS form at re_laplacian (same "
                             "support as the PPE operator; halves the force noise) or "
                             "re_density, or kernel-derivative weights at re_density (the rate "
                             "of change of n, paired with the kernel gradient), or those "
                             "renormalised by the corrective matrix (exact for linear u on any "
                             "arrangement, so its error does not grow as 1 / dt in the source; "
                             "the kernel form where a thin jet leaves the matrix near "
                             "singular)")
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
    density_relaxation_spacings: float = _f(0.0, lo=0.0, hi=100.0, unit="l0 / V_ref",
                                            doc="if > 0, gamma = min(1, dt / tau) with tau = "
                                                "this times l0 / V_ref (V_ref the wedge's "
                                                "speed, else sqrt(g h)): the density error "
                                                "decays while the flow travels this many "
                                                "spacings, at any dt and any speed (0 with "
                                                "neither: off; a case giving another gamma "
                                                "key replaces it)")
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
    solids_above_water: str = _f("air", choices=("air", "continued", "blended"),
                                 doc="Neumann walls and dummies above the water line (more "
                                     "than half a spacing above the highest fluid near them): "
                                     "left out of the fluid's rows and gradient as air (the "
                                     "free-surface ghosts cover them), or, for the tank's (a "
                                     "body keeps the air rule), kept with the "
                                     "extrapolation's linear continuation of the fluid's "
                                     "pressure, negative above the water and read unclipped "
                                     "by the gradient (no switch as the water line passes a "
                                     "wall particle, but settled still water sits up to 0.06 "
                                     "l0 off the lattice at its top corners), or \"blended\": "
                                     "present in proportion to how far below the water they "
                                     "are (1 level with it, 0 a spacing above; "
                                     "neumann.presence), as air on a lattice at rest, "
                                     "continuously in between; output and force keep p >= 0")
    wall_slip: str = _f("none", choices=("none", "free"),
                        doc="wall velocity in the PPE source's divergence: the wall's own, or "
                            "its normal part with the fluid's tangential one (a free-slip "
                            "wall: sliding past wall particles is not compression)")
    tank_wall_gradient: str = _f("particles", choices=("particles", "mirror"),
                                 doc="what the pressure gradient of a fluid row next to a "
                                     "side wall of the tank (its support short of the floor) "
                                     "reads beyond that wall: the wall and dummy particles, or "
                                     "the mirror images of the fluid across the wall line with "
                                     "their pressures (ghost fluid: the free surface continues "
                                     "beyond the wall; parmps.mirror)")
    body_gradient: str = _f("particles", choices=("particles", "mirror"),
                            doc="the same for a fluid row next to a straight edge of the body "
                                "(its support short of the edge's vertices): the body's wall "
                                "and dummy particles, or the mirror images of the fluid across "
                                "the edge, their pressures continued by the wall condition "
                                "rho (g - a) . n (parmps.mirror)")
    shifting: float = _f(2.0, lo=0.0, hi=5.0,
                         doc="particle shifting coefficient A after the correction (Lind et al. "
                             "2012; 0: off): fluid moved by -D grad C (C a Wendland-kernel "
                             "concentration), tangential only at the free surface, none at a "
                             "tank wall's water line")
    position_correction: float = _f(1.0, lo=0.0, hi=1.0,
                                    doc="fraction f of the number-density error removed per "
                                        "step by moving the fluid (a second solve with the "
                                        "PPE's matrix, velocities unchanged; 0: off; "
                                        "parmps.position)")
    position_correction_of: str = _f("compression", choices=("both", "compression"),
                                     doc="position_correction: which number-density error "
                                         "it removes, both signs or only n > n0 (particles "
                                         "crowding; a sparser support may be a wall's or the "
                                         "surface's cut)")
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
    shifting_travel_limit: float = _f(0.0, lo=0.0, hi=10.0, unit="|u| dt",
                                      doc="if > 0, a particle's shift per step is at most "
                                          "this times its own travel |u_i| dt (besides the "
                                          "0.2 l0 cap), so the shift is no faster than "
                                          "this multiple of the flow at any dt: the 0.2 l0 "
                                          "cap binds above 0.1 l0 / dt, in most of the jet "
                                          "at dt 0.4 ms (5 mm) and nowhere at 0.1 ms")
    shifting_velocity: str = _f("kept", choices=("taylor", "kept"),
                                doc="velocity of a shifted particle: carried to the new "
                                    "position by the clipped Taylor step (Lind et al. 2012), "
                                    "or kept, so that the shift conserves momentum and "
                                    "kinetic energy exactly (parmps.shifting)")
    surface_normal: str = _f("layer", choices=NORMALS,
                             doc="outward normal along which the consistent gradient's linear "
                                 "ghosts lie: -S, the kernel sum's, or -M^-1 S, the "
                                 "renormalised one (Marrone et al. 2010), which keeps still "
                                 "water still (a top row sliding along itself tilts -S and is "
                                 "pushed on, 4.3 1/s) but moves the wedge force with dt, or "
                                 "hybrid: -M^-1 S where the support misses up to 0.35 of "
                                 "its kernel sum (a flat surface's top row: 0.305), -S from "
                                 "0.45 (thin sheets, the jet), blended between, or layer: "
                                 "normal to the line of the row's own surface layer (the "
                                 "neighbours within l0 / 2 of it across -S), tilted by that "
                                 "layer's part of -S only, so the rows below sliding do not "
                                 "tilt it (README Method; parmps.consistent.layer_normal)")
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
    surface_fade: str = _f("sparse", choices=("density", "sparse"),
                           doc="free_surface \"ghost\" / \"linear\": what fades out of the PPE "
                               "source where the surface cuts a particle's support: the density "
                               "term (from surface_n_high down to surface_n_low n0), or that and "
                               "the divergence term of particles sparser than a flat surface's "
                               "top row (from sparse_n_high down to sparse_n_low n0), whose "
                               "velocity differences span air, not water: a drop a spacing above "
                               "the surface then falls in instead of being held up "
                               "(projection_candidates.md, thirty-fourth session)")
    sparse_n_low: float = _f(0.45, lo=0.0, hi=1.0,
                             doc="surface_fade = \"sparse\": n* / n0 at and below which the "
                                 "divergence term is gone")
    sparse_n_high: float = _f(0.65, lo=0.0, hi=1.0,
                              doc="surface_fade = \"sparse\": n* / n0 from which the divergence "
                                  "term is whole (a flat surface's top row: 0.695 at re 2.1 l0)")
    collision_distance: float = _f(0.5, lo=0.0, hi=1.0, unit="l0",
                                   doc="collision guard distance (0 disables)")
    collision_restitution: float = _f(0.2, lo=0.0, hi=1.0, doc="collision restitution")
    skin: float = _f(1.0, lo=0.1, hi=2.0, unit="l0", doc="neighbour list and halo skin")


#: [mps] scheme presets: the values their keys take unless the case gives them ("consistent"
#: is the dataclass's own defaults).
SCHEMES: dict[str, dict[str, Any]] = {
    "consistent": {},
    "paper": {"kernel": "paper", "gradient": "sum", "divergence": "density", "gamma": 0.05,
              "density_relaxation_spacings": 0.0, "surface_normal": "kernel",
              "compressibility": 0.0, "wall_pressure": "solved", "free_surface": "dirichlet",
              "shifting": 0.0, "position_correction": 0.0},
    "classic": {"kernel": "paper", "gradient": "min", "divergence": "laplacian", "gamma": 0.05,
                "density_relaxation_spacings": 0.0, "surface_normal": "kernel",
                "compressibility": 1.0e-9, "wall_pressure": "solved",
                "free_surface": "dirichlet", "shifting": 0.0,
                "position_correction": 0.0},
}

#: The [mps] keys that set the density term's weight gamma: a case that gives one of them
#: replaces the preset's choice (its other gamma keys drop to 0), not adds to it.
GAMMA_KEYS = ("gamma", "density_relaxation_time", "density_relaxation_spacings",
              "density_stiffness_spacings")


def with_given(values: dict[str, Any], given: dict[str, Any]) -> dict[str, Any]:
    """``values`` (a preset under the case's keys ``given``) with what the given keys rule
    out: the preset's gamma keys zeroed where the case chose its own (``gamma = 0.02`` in a
    "consistent" case means a fixed 0.02, not that as well as the preset's density
    relaxation), and the position correction, which needs the walls in the PPE, off where the
    case takes them out of it (wall_pressure = "extrapolated") without asking for it."""
    if any(k in given for k in GAMMA_KEYS):
        values = {**values, **{k: 0.0 for k in GAMMA_KEYS if k not in given}}
    if values.get("wall_pressure") == "extrapolated" and "position_correction" not in given:
        values = {**values, "position_correction": 0.0}     # it needs the walls in the PPE
    return values


def mps_scheme(scheme: str, **given: Any) -> MPS:
    """The [mps] table of a scheme preset with the keys ``given`` set over it."""
    return MPS(**with_given({**SCHEMES[scheme], **given, "scheme": scheme}, given))


@dataclass(frozen=True)
class Solver:
    rtol: float = _f(1.0e-8, lo=0.0, lo_open=True, hi=0.1, doc="KSP relative tolerance")
    position_rtol: float = _f(1.0e-6, lo=0.0, lo_open=True, hi=0.1,
                              doc="KSP relative tolerance of the position correction's solve "
                                  "([mps] position_correction; from the last step's potential)")
    max_it: int = _f(500, lo=1, hi=100000, doc="KSP iteration limit")
    amg_reuse: int = _f(1, lo=1, hi=1000,
                        doc="steps a preconditioner (BoomerAMG hierarchy) is reused for, rows "
                            "mapped by particle; rebuilt sooner when the KSP needs 2 more "
                            "iterations than with a fresh one (1: rebuilt every step)")
    amg_drop: float = _f(0.35, lo=0.0, hi=1.0, hi_open=True,
                         doc="BoomerAMG is built on the PPE matrix without its weak entries: "
                             "each row keeps those of at least amg_drop x its largest "
                             "off-diagonal magnitude, the rest added to the diagonal; the "
                             "Krylov solve still uses the full matrix (0: built on the full "
                             "matrix; with CG, whose rows are symmetric, always on the full "
                             "matrix)")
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

