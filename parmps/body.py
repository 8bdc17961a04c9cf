"""The rigid body: its state (reference point, velocity, acceleration) and its motion.

One ``RigidBody`` owns the state and advances it; the time step asks it for the velocity its
particles carry and hands it the fluid force at the end of the step.  The body translates
without rotating (a heel, ``[wedge] heel_deg``, is a fixed angle of the outline, set when the
particles are built).
Motions, by ``[wedge] motion``:

- ``prescribed``: constant velocity, the case's V downward and its horizontal_velocity;
- ``prescribed_table``: downward speed (and optionally horizontal velocity) against time from a
  CSV file, interpolated linearly; the step from t to t + dt uses the table at t + dt / 2, so
  the position is exact for a velocity linear in time;
- ``free_heave``: vertical motion under gravity and the fluid force, from the case's V; the
  horizontal velocity stays as given.  Coupling: the force of step n (pressures solved with the
  body at its step-n velocity) sets the velocity of step n + 1,
      v^{n+1} = v^n + dt (F_y^n / m - g)        (explicit, first order).
  Such a staggered coupling is stable only for a body heavier than about the fluid's added mass
  (Causin, Gerbeau & Nobile 2005, Comput. Methods Appl. Mech. Engrg. 194), so ``config`` rejects
  a mass below the added mass of the wedge wetted up to its knuckles (``added_mass_bound``).

Velocities are (vx, vy) in m/s with y up: the case's downward speed V is vy = -V.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import CaseError

MOTIONS = ("prescribed", "prescribed_table", "free_heave")


@dataclass
class VelocityTable:
    """Downward speed V(t) and horizontal velocity u(t) (m/s) at increasing times t (s)."""

    t: np.ndarray
    speed: np.ndarray
    horizontal: np.ndarray

    def at(self, t: float) -> np.ndarray:
        """(vx, vy) at t, linear between the rows, the end rows' values outside them."""
        return np.array([float(np.interp(t, self.t, self.horizontal)),
                         -float(np.interp(t, self.t, self.speed))])

    def excursion(self, t_end: float) -> tuple[float, float, float, float]:
        """(least, greatest) horizontal displacement and (least, greatest) downward one
        (m) reached over 0 <= t <= t_end: the exact integrals of the piecewise-linear rows."""
        out = []
        for col in (self.horizontal, self.speed):
            # the rows, and where a column changes sign between two (its integral's extremes)
            a, b, ta, tb = col[:-1], col[1:], self.t[:-1], self.t[1:]
            cross = (a * b < 0.0)
            roots = ta[cross] - a[cross] * (tb[cross] - ta[cross]) / (b[cross] - a[cross])
            inner = np.r_[self.t, roots]
            knots = np.unique(np.r_[0.0, inner[(inner > 0.0) & (inner < t_end)], t_end])
            v = np.interp(knots, self.t, col)
            x = np.r_[0.0, np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(knots))]
            out += [float(x.min()), float(x.max())]
        return out[0], out[1], out[2], out[3]


def read_velocity_table(path: str | Path) -> VelocityTable:
    """A CSV file with a header row naming the columns ``t`` and ``velocity`` (downward speed,
    m/s) and optionally ``horizontal_velocity``; at least two rows, t strictly increasing.
    Raises CaseError with one line naming the file and what is wrong."""
    p = Path(path)
    where = f"[wedge] velocity_table = {str(path)!r}"
    if not p.is_file():
        raise CaseError(f"{where}: no such file")
    try:
        with p.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise CaseError(f"{where}: not a readable CSV file ({exc})") from None
    cols = set(rows[0]) if rows else set()
    if not {"t", "velocity"} <= cols:
        raise CaseError(f"{where}: the header must name the columns t and velocity (and "
                        f"optionally horizontal_velocity); found {sorted(cols) or 'none'}")
    try:
        t = np.array([float(r["t"]) for r in rows])
        v = np.array([float(r["velocity"]) for r in rows])
        u = np.array([float(r.get("horizontal_velocity") or 0.0) for r in rows])
    except (TypeError, ValueError):
        raise CaseError(f"{where}: every row needs numbers in t and velocity") from None
    if len(t) < 2 or not np.all(np.diff(t) > 0) or not np.isfinite(np.r_[t, v, u]).all():
        raise CaseError(f"{where}: needs at least two rows with t strictly increasing and "
                        "finite values")
    return VelocityTable(t, v, u)


def added_mass_bound(rho: float, half_width: float) -> float:
    """rho pi c^2 / 2 with c the wedge's half-width at the knuckles (kg/m): the 2-D added mass
    of a flat plate of that half-width (Wagner), the largest the wedge reaches before the flow
    separates."""
    return rho * math.pi * half_width ** 2 / 2.0


def sinking_bound(mass: float, rho: float, g: float, v0: float,
                  area_at: Callable[[float], float], limit: float, step: float) -> float:
    """The farthest a free-heave body can sink (m) from its start: the least travel s <= limit at
    which the buoyancy's work exceeds the energy the body can give,
        rho g int_0^s A(s') ds'  >  m g s + m v0^2 / 2,
    A(s) the area below the calm level with the body lowered by s (``area_at``, m^2), v0 the
    initial downward speed; limit if it never does.  Why it bounds: the fluid starts at rest
    with a level surface, and for a given body position a level surface is the fluid's least
    potential energy, so the energy balance (kinetic energies >= 0, viscosity only removes
    energy) forbids any travel where the inequality holds; in a closed tank the level rises as
    the body sinks, which only adds buoyancy.  Trapezoidal integral on a grid of ``step``."""
    if g <= 0:
        return limit
    work, a_prev = 0.0, area_at(0.0)
    for s in np.arange(step, limit + step, step):
        a = area_at(float(s))
        work += 0.5 * (a_prev + a) * step
        a_prev = a
        if rho * g * work > mass * g * s + 0.5 * mass * v0 * v0:
            return float(s)
    return limit


@dataclass
class RigidBody:
    """State of a translating rigid body and the rule that advances its velocity."""

    position: np.ndarray                  # reference point (the apex), m
    velocity: np.ndarray                  # velocity over the current step, m/s
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(2))
    _next: Callable[[float, float, np.ndarray, tuple[float, float]], np.ndarray] | None = None
    free: bool = False                    # moved by the fluid force (free heave)

    def wall_acceleration(self) -> np.ndarray:
        """The acceleration the walls' Neumann condition q = rho (g - a) takes: the last step's
        for a prescribed motion (known ahead), none for a free body, whose acceleration is the
        force's own answer: fed back a step late it adds to the added mass the explicit
        coupling sees (a hull floating at its draft rang step to step between 0 and 170 N/m),
        while leaving it out errs by rho a l0 / 2 at the wall."""
        return np.zeros(2) if self.free else self.acceleration

    def advance(self, t: float, dt: float, force: tuple[float, float]) -> None:
        """End of the step that ran from t to t + dt under ``force`` (Fx, Fy, N/m): move the
        reference point with this step's velocity, then set the next step's velocity."""
        self.position = self.position + dt * self.velocity
        if self._next is None:                    # constant: the same array, bit for bit
            return
        new = self._next(t + dt, dt, self.velocity, force)
        self.acceleration = (new - self.velocity) / dt
        self.velocity = new


def make_body(case, case_dir: str | Path | None = None) -> RigidBody | None:
    """The case's body at t = 0 (None without a [wedge]); ``case_dir`` resolves a relative
    velocity table path (the current directory when None)."""
    w = case.wedge
    if w is None:
        return None
    v0 = np.array([w.horizontal_velocity, -w.velocity])
    body = RigidBody(np.array(w.apex, float), v0)
    if w.motion == "prescribed_table":
        table = read_velocity_table(resolve(w.velocity_table, case_dir))
        body.velocity = table.at(0.5 * case.time.dt)

        def from_table(t, dt, v, force):
            return table.at(t + 0.5 * dt)
        body._next = from_table
    elif w.motion == "free_heave":
        m, g = w.mass, case.fluid.gravity

        def heave(t, dt, v, force):
            return np.array([v[0], v[1] + dt * (force[1] / m - g)])
        body._next, body.free = heave, True
    return body


def resolve(path: str, case_dir: str | Path | None) -> Path:
    """A case-file path: absolute as given, else relative to the case file's directory."""
    p = Path(path)
    return p if p.is_absolute() or case_dir is None else Path(case_dir) / p
