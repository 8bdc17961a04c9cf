"""Closed-form, approximate slamming theory for a symmetric 2D wedge entering calm water at
constant speed.

All theories are gravity-free and, before flow separation, give a vertical force per unit span
F = C(beta) * rho * V^3 * t, with t = 0 when the apex touches the calm surface. References:
Wagner (1932), flat-plate approximation; Korobkin (2004), Eur. J. Appl. Math. 15, 821-838,
Modified Logvinovich Model (MLM). Notation follows shared/reference/wedge_entry_theory.md.

Both are APPROXIMATE: Wagner over-predicts the force a lot, MLM lies 8 % (30 deg) to 34 %
(60 deg) above the exact value.  The EXACT gravity-free answer is the self-similar
potential-flow solution in ``parmps.similarity`` (Dobrovol'skaya 1969; Zhao & Faltinsen 1993);
hold runs against that one.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

#: Seed paper, Table 1: F / (rho V^3 t) from its MPS runs (with gravity) and its quoted MLM values.
PAPER_TABLE1: dict[int, dict[str, float]] = {
    30: {"mps": 15.40, "mlm": 15.1},
    45: {"mps": 4.17, "mlm": 4.2},
    60: {"mps": 1.17, "mlm": 1.08},
}


def _beta(deadrise_deg: float) -> float:
    """Validate a deadrise angle in degrees (open interval (0, 90)) and return it in radians."""
    d = float(deadrise_deg)
    if not (math.isfinite(d) and 0.0 < d < 90.0):
        raise ValueError(
            f"deadrise angle must be in (0, 90) degrees exclusive, got {deadrise_deg!r}"
        )
    return math.radians(d)


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return v


def wetting_factor(deadrise_deg: float) -> float:
    """Wagner wetting factor gamma = pi / (2 tan beta): half wetted width c(t) = gamma V t."""
    return math.pi / (2.0 * math.tan(_beta(deadrise_deg)))


def wagner_coefficient(deadrise_deg: float) -> float:
    """Wagner (1932), approximate (flat plate): F / (rho V^3 t) = pi gamma^2
    = pi^3 / (4 tan^2 beta)."""
    return math.pi ** 3 / (4.0 * math.tan(_beta(deadrise_deg)) ** 2)


def mlm_root(deadrise_deg: float) -> float:
    """Root s* of the MLM pressure (Korobkin 2004): s* = sqrt(1 - u^2), with
    u = (gamma - sqrt(gamma^2 - sin^2 beta cos^2 beta)) / sin^2 beta.

    u is evaluated in the algebraically equal, cancellation-free form
    u = cos^2 beta / (gamma + sqrt(gamma^2 - sin^2 beta cos^2 beta)).
    """
    b = _beta(deadrise_deg)
    g = wetting_factor(deadrise_deg)
    s2, c2 = math.sin(b) ** 2, math.cos(b) ** 2
    u = c2 / (g + math.sqrt(g * g - s2 * c2))
    return math.sqrt(1.0 - u * u)


def mlm_coefficient(deadrise_deg: float) -> float:
    """Modified Logvinovich Model (Korobkin 2004), approximate, constant speed:
    F / (rho V^3 t) = gamma [2 gamma asin(s*) - s* sin^2 beta - cos^2 beta atanh(s*)],
    i.e. gamma times the integral of p / (rho V^2) over |s| < s* (see mlm_root)."""
    b = _beta(deadrise_deg)
    g = wetting_factor(deadrise_deg)
    s = mlm_root(deadrise_deg)
    return g * (2.0 * g * math.asin(s) - s * math.sin(b) ** 2 - math.cos(b) ** 2 * math.atanh(s))


def mlm_pressure(s: ArrayLike, deadrise_deg: float) -> np.ndarray:
    """MLM pressure (Korobkin 2004) on the wetted part, s = x / c(t):
    p / (rho V^2) = gamma / sqrt(1 - s^2) - 1/2 - (1/2) cos^2 beta s^2 / (1 - s^2).

    The formula is returned as is (negative for s* < |s| < 1; the force counts only |s| < s*);
    NaN where |s| >= 1.
    """
    b = _beta(deadrise_deg)
    g = wetting_factor(deadrise_deg)
    s = np.asarray(s, dtype=float)
    q = 1.0 - s * s
    with np.errstate(divide="ignore", invalid="ignore"):
        p = g / np.sqrt(q) - 0.5 - 0.5 * math.cos(b) ** 2 * s * s / q
    return np.where(q > 0.0, p, np.nan)


def separation_time(height: float, speed: float) -> float:
    """Wagner time at which the wetted half-width reaches the knuckle:
    t_sep = B tan(beta) / (pi V) = 2 H / (pi V) (H = wedge height, V = entry speed)."""
    return 2.0 * _positive("height", height) / (math.pi * _positive("speed", speed))


def _as_output(value: np.ndarray, like: ArrayLike) -> np.ndarray | float:
    return float(value) if np.ndim(like) == 0 else value


def submerged_area(penetration: ArrayLike, deadrise_deg: float) -> np.ndarray | float:
    """Wedge area below the calm surface (per unit span): A = h^2 / tan beta, 0 for h <= 0.
    Hydrostatic buoyancy is rho g A. Float for scalar input, array otherwise."""
    tb = math.tan(_beta(deadrise_deg))
    h = np.clip(np.asarray(penetration, dtype=float), 0.0, None)
    return _as_output(h * h / tb, penetration)


def submerged_area_truncated(
    penetration: ArrayLike, deadrise_deg: float, height: float
) -> np.ndarray | float:
    """Submerged area of a wedge of finite height H (vertical walls above the knuckle):
    h^2 / tan beta for 0 < h <= H, H^2 / tan beta + (h - H) 2 H / tan beta for h > H,
    and 0 for h <= 0. Float for scalar input, array otherwise."""
    tb = math.tan(_beta(deadrise_deg))
    big_h = _positive("height", height)
    h = np.clip(np.asarray(penetration, dtype=float), 0.0, None)
    hc = np.minimum(h, big_h)
    area = hc * hc / tb + (h - hc) * 2.0 * big_h / tb
    return _as_output(area, penetration)


def paper_mps_coefficient(deadrise_deg: float) -> float | None:
    """The seed paper's MPS F / (rho V^3 t) (Table 1, with gravity) or None if not tabulated."""
    _beta(deadrise_deg)
    d = float(deadrise_deg)
    for angle, row in PAPER_TABLE1.items():
        if abs(d - angle) < 1e-9:
            return row["mps"]
    return None


def added_mass_fall(t: ArrayLike, coefficient: float, mass: float, v0: float,
                    rho: float = 1000.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h, v, F) of a wedge entering freely without gravity, in Wagner's form of the force.

    Wagner's force is the rate of change of the added mass's momentum, F = d(m_a v)/dt; with
    m_a(h) = (C / 2) rho h^2 (h the penetration, C the constant-speed F / (rho V^3 t), e.g.
    the exact ``parmps.similarity`` value) it reproduces F = C rho V^3 t at constant speed.
    Without gravity the body (``mass`` per unit span) and the added mass share the momentum:
    (m + m_a(h)) v = m v0, so dt/dh = 1 / v gives t(h) = h / v0 + C rho h^3 / (6 m v0) (solved
    for h by Newton's method) and F = -m dv/dt = C rho h v^3 / v0.  A model: the decelerating
    entry is not self-similar, so it is exact only as m / m_a -> infinity."""
    t = np.asarray(t, dtype=float)
    c, m, v0 = (_positive(n, v) for n, v in (("coefficient", coefficient), ("mass", mass),
                                               ("v0", v0)))
    k = c * float(rho) / (6.0 * m * v0)
    h = np.maximum(v0 * t, 0.0)
    for _ in range(60):                       # t(h) is increasing and convex: Newton from above
        step = (h / v0 + k * h**3 - np.maximum(t, 0.0)) / (1.0 / v0 + 3.0 * k * h**2)
        h = h - step
        if np.all(np.abs(step) <= 1e-15 * np.maximum(h, 1e-300)):
            break
    v = m * v0 / (m + 0.5 * c * float(rho) * h**2)
    return h, v, c * float(rho) * h * v**3 / v0


def sloshing_mode(x: np.ndarray, width: float, depth: float, amplitude: float,
                  g: float) -> tuple[np.ndarray, float]:
    """(u of shape (N, 2), omega): the first sloshing mode of a rectangular tank (linear
    potential flow, free-slip walls at x = 0 and width, floor at y = 0, still depth ``depth``)
    at the phase where its surface is flat and all its energy is kinetic,

        u = -B sin(k x) cosh(k y),  v = B cos(k x) sinh(k y),  B = omega a / sinh(k h),
        k = pi / L,  omega^2 = g k tanh(k h),

    so the surface elevation is a sin(omega t) cos(k x) and a particle's acceleration is
    -omega^2 (velocity amplitude) sin(omega t) (Lamb 1932, art. 227)."""
    k = math.pi / _positive("width", width)
    depth = _positive("depth", depth)
    omega = math.sqrt(g * k * math.tanh(k * depth))
    b = omega * amplitude / math.sinh(k * depth)
    x = np.asarray(x, float)
    u = np.empty_like(x)
    u[:, 0] = -b * np.sin(k * x[:, 0]) * np.cosh(k * x[:, 1])
    u[:, 1] = b * np.cos(k * x[:, 0]) * np.sinh(k * x[:, 1])
    return u, omega
