"""Tests for parmps.theory and parmps.analysis against shared/reference/wedge_entry_theory.md."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from parmps import analysis, theory

# Reference note, table "Numbers, F / (rho V^3 t)": deadrise -> (Wagner, MLM closed form).
REFERENCE = {
    10: (249.32, 209.27),
    15: (107.97, 84.47),
    20: (58.51, 42.87),
    25: (35.65, 24.55),
    30: (23.25, 15.086),
    35: (15.81, 9.675),
    40: (11.01, 6.352),
    45: (7.75, 4.205),
    50: (5.46, 2.764),
    60: (2.58, 1.078),
}
ANGLES = sorted(REFERENCE)


@pytest.mark.parametrize("deg", ANGLES)
def test_mlm_matches_reference_table(deg: int) -> None:
    assert theory.mlm_coefficient(deg) == pytest.approx(REFERENCE[deg][1], rel=3e-3)


@pytest.mark.parametrize("deg", ANGLES)
def test_wagner_matches_reference_table(deg: int) -> None:
    assert theory.wagner_coefficient(deg) == pytest.approx(REFERENCE[deg][0], rel=3e-3)


def test_mlm_below_wagner_and_paper_mlm_column() -> None:
    for deg, row in theory.PAPER_TABLE1.items():
        assert theory.mlm_coefficient(deg) < theory.wagner_coefficient(deg)
        # The paper quotes MLM to 2-3 significant figures.
        assert theory.mlm_coefficient(deg) == pytest.approx(row["mlm"], rel=1e-2)


def test_wetting_factor() -> None:
    assert theory.wetting_factor(45) == pytest.approx(math.pi / 2, rel=1e-12)
    assert theory.wetting_factor(30) == pytest.approx(math.pi / (2 * math.tan(math.pi / 6)))
    assert theory.wagner_coefficient(30) == pytest.approx(math.pi * theory.wetting_factor(30) ** 2)


@pytest.mark.parametrize("deg", [5, 10, 20, 30, 45, 60, 75, 85])
def test_closed_form_equals_integral_of_pressure(deg: float) -> None:
    # F / (rho V^3 t) = gamma * int_{-s*}^{s*} p / (rho V^2) ds.  Substituting s = sin(theta)
    # removes the gamma / sqrt(1 - s^2) behaviour, which is steep near s* for small deadrise.
    s_star = theory.mlm_root(deg)
    gamma = theory.wetting_factor(deg)

    def integrand(theta: float) -> float:
        return float(theory.mlm_pressure(math.sin(theta), deg)) * math.cos(theta)

    half, _ = quad(integrand, 0.0, math.asin(s_star), epsabs=0.0, epsrel=1e-12, limit=200)
    assert theory.mlm_coefficient(deg) == pytest.approx(gamma * 2.0 * half, rel=1e-6)


@pytest.mark.parametrize("deg", [5, 10, 30, 45, 60, 85])
def test_pressure_vanishes_at_root_and_changes_sign(deg: float) -> None:
    s_star = theory.mlm_root(deg)
    assert 0.0 < s_star < 1.0
    gamma = theory.wetting_factor(deg)
    assert abs(float(theory.mlm_pressure(s_star, deg))) <= 1e-9 * max(gamma, 1.0)
    assert abs(float(theory.mlm_pressure(-s_star, deg))) <= 1e-9 * max(gamma, 1.0)
    eps = 1e-3 * (1.0 - s_star)
    assert theory.mlm_pressure(s_star - eps, deg) > 0.0
    assert theory.mlm_pressure(s_star + eps, deg) < 0.0


def test_pressure_array_shape_and_outside_wetted_region() -> None:
    s = np.linspace(-0.9, 0.9, 7)
    p = theory.mlm_pressure(s, 30)
    assert isinstance(p, np.ndarray) and p.shape == s.shape
    np.testing.assert_allclose(p, p[::-1], rtol=1e-14)  # symmetric in s
    assert p[3] == pytest.approx(theory.wetting_factor(30) - 0.5)  # s = 0
    assert np.all(np.isnan(theory.mlm_pressure([-1.0, 1.0, 1.5], 30)))


def test_separation_time() -> None:
    height = 0.3 * math.tan(math.radians(30.0))
    assert height == pytest.approx(0.1732, abs=1e-4)
    assert round(theory.separation_time(height, 1.0), 3) == 0.110
    assert round(theory.separation_time(0.2, 1.0), 3) == 0.127
    assert theory.separation_time(0.2, 2.0) == pytest.approx(0.5 * theory.separation_time(0.2, 1.0))
    with pytest.raises(ValueError):
        theory.separation_time(0.0, 1.0)
    with pytest.raises(ValueError):
        theory.separation_time(0.2, -1.0)


def test_submerged_area() -> None:
    tb = math.tan(math.radians(30.0))
    assert theory.submerged_area(0.05, 30) == pytest.approx(0.05 ** 2 / tb)
    assert theory.submerged_area(0.0, 30) == 0.0
    assert theory.submerged_area(-0.1, 30) == 0.0
    a = theory.submerged_area(np.array([-1.0, 0.0, 0.1]), 45)
    np.testing.assert_allclose(a, [0.0, 0.0, 0.01], atol=1e-15)


def test_submerged_area_truncated() -> None:
    deg, big_h = 45.0, 0.2
    tb = math.tan(math.radians(deg))
    h = np.array([-0.1, 0.0, 0.1, 0.2, 0.3])
    a = theory.submerged_area_truncated(h, deg, big_h)
    expected = [0.0, 0.0, 0.01 / tb, 0.04 / tb, 0.04 / tb + 0.1 * 0.4 / tb]
    np.testing.assert_allclose(a, expected, rtol=1e-12, atol=1e-15)
    below = np.linspace(0.0, big_h, 11)
    np.testing.assert_allclose(theory.submerged_area_truncated(below, deg, big_h),
                               theory.submerged_area(below, deg), rtol=1e-12)
    above = theory.submerged_area_truncated(0.25, deg, big_h)
    assert above == pytest.approx((0.04 + 0.05 * 0.4) / tb)


def test_paper_table() -> None:
    assert theory.paper_mps_coefficient(30) == 15.40
    assert theory.paper_mps_coefficient(45.0) == 4.17
    assert theory.paper_mps_coefficient(60) == 1.17
    assert theory.paper_mps_coefficient(35) is None


INVALID = [0.0, 90.0, -10.0, 120.0, float("nan"), float("inf")]


@pytest.mark.parametrize("deg", INVALID)
def test_invalid_angle_raises(deg: float) -> None:
    funcs = [theory.wagner_coefficient, theory.mlm_coefficient, theory.wetting_factor,
             theory.mlm_root, theory.paper_mps_coefficient]
    for func in funcs:
        with pytest.raises(ValueError, match="deadrise"):
            func(deg)
    with pytest.raises(ValueError, match="deadrise"):
        theory.mlm_pressure(np.zeros(3), deg)
    with pytest.raises(ValueError, match="deadrise"):
        theory.submerged_area(0.1, deg)
    with pytest.raises(ValueError, match="deadrise"):
        theory.submerged_area_truncated(0.1, deg, 0.2)
    with pytest.raises(ValueError, match="deadrise"):
        analysis.default_fit_window(deg, 0.2, 1.0)


# ----------------------------------------------------------------------------- analysis


def _synthetic(c: float, sigma: float, seed: int = 1234):
    rho, speed, t_contact = 1000.0, 1.0, 0.01
    t = np.arange(0.0, 0.2, 2e-4)
    tau = t - t_contact
    fy = np.where(tau > 0.0, c * rho * speed ** 3 * tau, 0.0)
    fy = fy + np.random.default_rng(seed).normal(0.0, sigma, t.size)
    return t, fy, t_contact, rho, speed


def test_fit_force_coefficient_exact() -> None:
    c = theory.mlm_coefficient(30)
    t, fy, t0, rho, speed = _synthetic(c, sigma=0.0)
    window = analysis.default_fit_window(30, 0.2, speed)
    c_fit, rms = analysis.fit_force_coefficient(t, fy, t0, window, rho, speed)
    assert c_fit == pytest.approx(c, rel=1e-12)
    assert rms < 1e-12


def test_fit_force_coefficient_noisy() -> None:
    # Noise sigma = 50 N/m on ~330 samples: the standard error of C is ~0.05, so 1.5 % (~0.23)
    # is a ~5-sigma tolerance; the relative RMS must be sigma / (rho V^3 window[1]) within 15 %.
    c, sigma = theory.mlm_coefficient(30), 50.0
    t, fy, t0, rho, speed = _synthetic(c, sigma)
    window = analysis.default_fit_window(30, 0.2, speed)
    # Garbage outside the window must be ignored.
    tau = t - t0
    fy[tau > window[1] * 1.05] = -1e6
    fy[tau < window[0] * 0.95] = 1e6
    c_fit, rms_rel = analysis.fit_force_coefficient(t, fy, t0, window, rho, speed)
    assert c_fit == pytest.approx(c, rel=1.5e-2)
    assert rms_rel == pytest.approx(sigma / (rho * speed ** 3 * window[1]), rel=0.15)


def test_fit_force_coefficient_too_few_samples() -> None:
    t = np.array([0.0, 0.01, 0.02, 0.03, 0.04])
    fy = 1000.0 * t
    with pytest.raises(ValueError, match="samples"):
        analysis.fit_force_coefficient(t, fy, 0.0, (0.015, 0.035), 1000.0, 1.0)  # 2 samples
    with pytest.raises(ValueError, match="samples"):
        analysis.fit_force_coefficient(t, fy, 1.0, (0.0, 0.1), 1000.0, 1.0)  # none
    c, _ = analysis.fit_force_coefficient(t, fy, 0.0, (0.005, 0.04), 1000.0, 1.0)  # 4 samples
    assert c == pytest.approx(1.0)
    with pytest.raises(ValueError):
        analysis.fit_force_coefficient(t, fy[:-1], 0.0, (0.0, 0.04), 1000.0, 1.0)


def test_default_fit_window() -> None:
    t_sep = theory.separation_time(0.2, 1.0)
    lo, hi = analysis.default_fit_window(45, 0.2, 1.0)
    assert lo == pytest.approx(0.2 * t_sep) and hi == pytest.approx(0.8 * t_sep)


def test_fit_line_residual_rms() -> None:
    t = np.linspace(0.0, 1.0, 2001)
    y = 3.0 + 2.0 * t
    assert analysis.fit_line_residual_rms(t, y, (0.1, 0.9)) < 1e-12
    noise = np.random.default_rng(7).normal(0.0, 0.1, t.size)
    rms = analysis.fit_line_residual_rms(t, y + noise, (0.1, 0.9))
    assert rms == pytest.approx(0.1, rel=0.1)
    with pytest.raises(ValueError, match="samples"):
        analysis.fit_line_residual_rms(t, y, (0.1, 0.1002))


def test_step_scatter_reads_an_odd_even_oscillation_and_ignores_a_smooth_rise() -> None:
    """A force growing like t (F ~ rho V^3 t) with an odd/even oscillation of amplitude a:
    the scatter about the 5 ms running mean (25 samples, odd: it keeps a / 25 of the
    oscillation) is a (1 - 1/25) / mean, the running mean of a line being the line itself;
    without the oscillation it is zero."""
    t = np.arange(0.0, 0.12, 2e-4)
    smooth = 4.0e3 * t
    window = (0.025, 0.1)
    assert analysis.step_scatter(t, smooth, window) < 1e-12
    a = 20.0
    wavy = smooth + a * (-1.0) ** np.arange(t.size)
    level = smooth[(t >= window[0]) & (t <= window[1])].mean()
    assert analysis.step_scatter(t, wavy, window) == pytest.approx(a * 0.96 / level,
                                                                   rel=1e-6)
    with pytest.raises(ValueError, match="not positive"):
        analysis.step_scatter(t, -smooth, window)


def test_coefficient_swing_reads_a_slow_oscillation_of_the_coefficient() -> None:
    """F = t (C + a sin(w t)), 45 Hz, sampled at 0.2 ms: the 5 ms box (25 samples, k = -12
    .. 12) averages it to t (C + a [D sin(w t) + E cos(w t) / t]), D = mean_k cos(w k dt)
    (the Dirichlet kernel) and E = mean_k k dt sin(w k dt) (the box's first moment);
    the swing is the RMS of that coefficient about its mean over the window, relative.
    An odd/even oscillation keeps 1/25 of itself (step_scatter's part)."""
    dt = 2e-4
    t = np.arange(1, 601) * dt
    window = (0.025, 0.1)
    c0, a, w = 3.4, 1.2, 2 * np.pi * 45.0
    assert analysis.coefficient_swing(t, c0 * t, window) < 1e-12
    _, _, mean = analysis.running_mean(t, c0 * t)        # a line is its own running mean
    assert np.isnan(mean[:12]).all() and np.isnan(mean[-12:]).all()
    short = analysis.running_mean(t[:10], c0 * t[:10])[2]  # shorter than the 25-sample box
    assert short.shape == (10,) and np.isnan(short).all()
    assert np.allclose(mean[12:-12], c0 * t[12:-12], rtol=1e-12)
    tau = np.arange(-12, 13) * dt
    d, e = np.cos(w * tau).mean(), (tau * np.sin(w * tau)).mean()
    m = (t >= window[0]) & (t <= window[1])
    c = c0 + a * (d * np.sin(w * t[m]) + e * np.cos(w * t[m]) / t[m])
    expect = c.std() / c.mean()
    assert expect > 0.2
    got = analysis.coefficient_swing(t, t * (c0 + a * np.sin(w * t)), window)
    assert got == pytest.approx(expect, rel=1e-9)
    odd_even = c0 * t + 0.2 * (-1.0) ** np.arange(t.size)
    assert analysis.step_scatter(t, odd_even, window) > 0.5
    k = np.arange(t.size)[m]          # the box keeps 1/25 of the alternation
    c = c0 + 0.2 / 25 * (-1.0) ** k / t[m]
    assert analysis.coefficient_swing(t, odd_even, window) == pytest.approx(
        c.std() / c.mean(), rel=1e-9)
    with pytest.raises(ValueError, match="t <= 0"):
        analysis.coefficient_swing(t - 0.05, c0 * t, (-0.01, 0.05))


def test_added_mass_fall_shares_the_momentum_and_tends_to_constant_speed() -> None:
    """Free entry without gravity in Wagner's form: (m + C rho h^2 / 2) v = m v0 at every t,
    t(h) = h / v0 + C rho h^3 / (6 m v0), F = -m dv/dt (central differences, 1e-4), and a
    very heavy body keeps its speed with F = C rho v0^3 t."""
    c, m, v0, rho = 3.444, 80.0, 1.0, 1000.0
    t = np.linspace(0.0, 0.14, 701)
    h, v, f = theory.added_mass_fall(t, c, m, v0, rho)
    np.testing.assert_allclose((m + 0.5 * c * rho * h**2) * v, m * v0, rtol=1e-12)
    np.testing.assert_allclose(h / v0 + c * rho * h**3 / (6 * m * v0), t, atol=1e-14)
    dvdt = np.gradient(v, t)
    np.testing.assert_allclose(f[5:-5], -m * dvdt[5:-5], rtol=1e-4)
    assert v[-1] < 0.8 * v0                              # the water takes a fifth of it
    h2, v2, f2 = theory.added_mass_fall(t, c, 1e12, v0, rho)
    np.testing.assert_allclose(v2, v0, rtol=1e-9)
    np.testing.assert_allclose(f2[1:], c * rho * v0**3 * t[1:], rtol=1e-8)


def test_sloshing_mode_is_a_potential_flow_that_meets_its_boundary_conditions():
    """theory.sloshing_mode: divergence- and curl-free (central differences), no normal velocity
    through the walls and the floor, the dispersion relation omega^2 = g k tanh(k h) of the
    linear free-surface condition, and a surface vertical velocity omega a cos(k x) at the
    flat phase (the elevation a sin(omega t) cos(k x))."""
    from parmps.theory import sloshing_mode
    width, depth, a, g = 0.4, 0.3, 0.005, 9.81
    rng = np.random.default_rng(3)
    x = rng.uniform([0.02, 0.02], [0.38, 0.28], (50, 2))
    h = 1e-5

    def u_at(p):
        return sloshing_mode(p, width, depth, a, g)[0]
    dx, dy = np.array([h, 0.0]), np.array([0.0, h])
    dudx = (u_at(x + dx) - u_at(x - dx)) / (2 * h)
    dudy = (u_at(x + dy) - u_at(x - dy)) / (2 * h)
    scale = np.abs(u_at(x)).max() * math.pi / width
    assert np.abs(dudx[:, 0] + dudy[:, 1]).max() < 1e-6 * scale
    assert np.abs(dudx[:, 1] - dudy[:, 0]).max() < 1e-6 * scale
    ys = np.linspace(0.0, depth, 7)
    walls = np.concatenate([np.stack([np.zeros(7), ys], 1), np.stack([np.full(7, width), ys], 1)])
    assert np.abs(u_at(walls)[:, 0]).max() < 1e-15
    xs = np.linspace(0.0, width, 9)
    assert np.abs(u_at(np.stack([xs, np.zeros(9)], 1))[:, 1]).max() == 0.0
    u, omega = sloshing_mode(np.stack([xs, np.full(9, depth)], 1), width, depth, a, g)
    k = math.pi / width
    assert omega ** 2 == pytest.approx(g * k * math.tanh(k * depth), rel=1e-12)
    np.testing.assert_allclose(u[:, 1], omega * a * np.cos(k * xs), rtol=1e-12, atol=1e-15)
