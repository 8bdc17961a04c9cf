"""Checks of a parsed case as a whole (``check_geometry``), before any computation: the water in
the tank, the body above its surface and inside the tank over the run, its motion and mass,
sensors on its outline, dt against the flow's speed and the viscous bound; and the warnings for
settings that are valid but risky (``case_warnings``).  Each raises ``CaseError`` with one line
naming the key, its value and what is allowed.
"""
from __future__ import annotations

import math
import os

import numpy as np

from .body import added_mass_bound, read_velocity_table, resolve, sinking_bound
from .caseschema import Case
from .errors import CaseError

#: Steps one run may take (t_end / dt).
MAX_STEPS = 100_000_000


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


def _check_mirrored(c: Case) -> None:
    """arrangement = "mirrored" needs a section that is its own mirror image about the
    vertical through its apex."""
    from .geometry import body_outline, mirror_axis
    if c.wedge.arrangement == "mirrored" and mirror_axis(body_outline(c)) is None:
        why = (f"heeled {c.wedge.heel_deg:g} deg" if c.wedge.heel_deg
               else "its outline is not symmetric about the vertical through vertex 0")
        raise CaseError(f'[wedge] arrangement = "mirrored": the section is not mirror-symmetric '
                        f'({why}); allowed: "uniform" or "lattice"')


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
        _check_mirrored(c)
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
    if sum(x > 0 for x in (c.mps.gamma, c.mps.density_relaxation_time,
                           c.mps.density_relaxation_spacings,
                           c.mps.density_stiffness_spacings)) > 1:
        raise CaseError("[mps] gamma, density_relaxation_time, density_relaxation_spacings and "
                        "density_stiffness_spacings each set gamma: allowed is one of them")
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
    if c.mps.sparse_n_low > c.mps.sparse_n_high:
        raise CaseError(f"[mps] sparse_n_low = {c.mps.sparse_n_low:g}: must not exceed "
                        f"sparse_n_high = {c.mps.sparse_n_high:g}")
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
    if mp.density_relaxation_spacings > 0 and not u > 0:
        out.append(f"[mps] density_relaxation_spacings = {mp.density_relaxation_spacings:g}: "
                   "no reference speed (no wedge velocity, no gravity), so no time scale: "
                   "the density term is off (gamma 0)")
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

