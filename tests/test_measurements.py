"""The measured reference data (parmps.measurements) and the peak reading the drop test's
report uses (analysis.running_peak)."""
import os

import numpy as np
import pytest

from parmps import analysis
from parmps.measurements import ZHAO_DROP, tveitnes_entry
from tests_helpers import script_module


def test_the_drop_test_reading_balances_the_rigs_momentum():
    """The rig's own momentum balance, 241 kg x (g + deceleration) shared by the 0.2 m
    section, gives a force 6-11 % below the digitised section force where the force is large
    (10 and 15 ms, Ryu0523/rowbot_sim's check of its reading): a typo in either series, or a
    force that is not the section's (per metre, whole rig), falls out of that band."""
    t, rig = ZHAO_DROP.rig_force()
    for when in (0.010, 0.015):
        ratio = np.interp(when, t, rig) / np.interp(when, ZHAO_DROP.t_force, ZHAO_DROP.force)
        assert 0.85 < ratio < 0.97, (when, ratio)
    assert ZHAO_DROP.mass_per_metre == pytest.approx(241.0)
    assert ZHAO_DROP.per_metre(5150.0) == pytest.approx(25750.0)
    assert ZHAO_DROP.v0 == ZHAO_DROP.velocity[0]


def test_running_peak_reads_the_smoothed_peak_not_a_spike():
    """A triangle peaking at 14.5 ms with an odd/even oscillation and one spike: the 1 ms
    running mean's peak is the triangle's (less its mean's flattening at the apex), at its
    time, where the raw maximum is the spike's."""
    dt = 5e-5
    t = np.arange(0, 600) * dt
    tri = 5000.0 * np.clip(np.minimum(t / 0.0145, (0.03 - t) / 0.0155), 0.0, None)
    y = tri + 400.0 * (-1.0) ** np.arange(t.size)
    y[200] += 3000.0                                        # a one-step event at 10 ms
    peak, when = analysis.running_peak(t, y, 0.001)
    assert when == pytest.approx(0.0145, abs=2 * dt)
    # the box of 21 samples around the apex averages the triangle to 5000 (1 - 0.5 h / T) and
    # leaves 1/21 of the oscillation
    assert peak == pytest.approx(5000.0 * (1.0 - 0.5 * 0.0005 / 0.015), rel=0.02)
    assert y.max() > 1.1 * peak
    assert np.isnan(analysis.running_peak(t[:5], y[:5], 0.001)).all()


@pytest.mark.parametrize("velocity", [0.94, 0.72])
def test_the_constant_velocity_entry_ends_on_buoyancy_plus_drag(velocity):
    """Tveitnes et al. (2008), 30 deg: deep past chine wetting (z/d 1.8-2.1) the measured force
    is the section's buoyancy rho g A_sub L plus the separated flow's drag, their flow-momentum
    coefficient Cfm = 0.479 times rho c V^2 L (their Fig. 13).  A misread axis, a force per
    metre instead of per section or a wrong chine height falls out of the 10 % band."""
    e = tveitnes_entry(velocity)
    assert e.chine_height == pytest.approx(0.3 * np.tan(np.radians(30.0)))
    k = (e.z_over_d >= 1.8) & (e.z_over_d < 2.1)
    zd = e.z_over_d[k]
    model = 1000.0 * e.section_length * 9.81 * e.submerged_area(zd) + e.drag()
    assert e.drag() == pytest.approx(0.479 * 1000.0 * 0.3 * velocity ** 2 * 0.3)
    assert e.force[k].mean() == pytest.approx(model.mean(), rel=0.10)


def test_the_constant_velocity_entry_scales_with_the_speed_squared():
    """Before chine wetting the hydrodynamic force at a given depth goes as V^2 (F = C rho V^3 t
    with z = V t): the two speeds' measured force less buoyancy over z/d 0.3-0.6 in the ratio
    (0.72 / 0.94)^2 = 0.587, within the records' scatter (10 %)."""
    hydro = []
    for v in (0.94, 0.72):
        e = tveitnes_entry(v)
        k = (e.z_over_d >= 0.3) & (e.z_over_d < 0.6)
        buoy = 1000.0 * 9.81 * e.section_length * e.submerged_area(e.z_over_d[k])
        hydro.append((e.force[k] - buoy).mean())
    assert hydro[1] / hydro[0] == pytest.approx((0.72 / 0.94) ** 2, rel=0.10)
    with pytest.raises(ValueError, match="0.72"):
        tveitnes_entry(1.0)


def test_binned_means_and_the_submerged_area():
    """EntryTest.binned averages the points per bin (NaN where empty); the submerged area is
    the triangle z^2 / tan(deadrise) to the chines, then grows by the beam per metre."""
    e = tveitnes_entry(0.94)
    c, m, n = e.binned(np.array([0.0, 1.0, 2.0, 3.0, 4.0]))
    assert n.sum() == e.z_over_d.size and c[0] == 0.5
    assert m[0] == pytest.approx(e.force[e.z_over_d < 1.0].mean())
    assert np.isnan(m[3]) and n[3] == 0
    d = e.chine_height
    assert e.submerged_area(0.5) == pytest.approx((0.5 * d) ** 2 / np.tan(np.radians(30.0)))
    assert e.submerged_area(2.0) == pytest.approx(0.3 * d + 0.6 * d)


@pytest.mark.parametrize("name, velocity", [
    ("wedge30_tveitnes", 0.94), ("wedge30_tveitnes_10mm", 0.94),
    ("wedge30_tveitnes_g0_10mm", 0.94), ("wedge30_tveitnes_v072_10mm", 0.72)])
def test_the_tveitnes_cases_are_the_measured_section(name, velocity):
    """The shipped cases are the tested section: beam and chine height of the outline, the
    speed, a keel depth at t_end past the record's last (2.1 chine heights), and the
    outline's area below the keel's final depth equal to the submerged area the report's
    buoyancy uses."""
    from parmps.config import load_case
    from parmps.geometry import area_below, body_outline
    case = load_case(os.path.join(os.path.dirname(__file__), "..", "cases", f"{name}.toml"))
    test = tveitnes_entry(velocity)
    out = np.asarray(body_outline(case))
    assert out[:, 0].max() - out[:, 0].min() == pytest.approx(test.beam)
    apex = np.asarray(case.wedge.apex)
    chine = out[np.isclose(out[:, 0], out[:, 0].max()), 1].min() - apex[1]
    assert chine == pytest.approx(test.chine_height, rel=1e-5)
    assert case.wedge.velocity == pytest.approx(test.velocity)
    depth = (case.time.t_end - case.contact_time()) * case.wedge.velocity
    assert test.z_over_d.max() <= depth / test.chine_height < 2.2
    sunk = out - [0.0, depth]
    assert area_below(sunk, apex[1]) == pytest.approx(
        float(test.submerged_area(np.array([depth / test.chine_height]))[0]), rel=1e-6)


def test_the_reports_drag_coefficient_recovers_a_known_one():
    """The report's drag coefficient of a force that is calm-level buoyancy plus Cfm rho c V^2
    L is that Cfm; its range means count only the samples inside the range; the exact force
    before chine wetting is the self-similar coefficient's C rho V^2 z L plus buoyancy."""
    rep, test = script_module("report_tveitnes"), tveitnes_entry(0.94)
    zd = np.linspace(0.0, 2.2, 2201)
    buoy = test.section_length * 1000.0 * 9.81 * test.submerged_area(zd)
    assert rep.drag_coefficient(zd, buoy + test.drag(0.7), test) == pytest.approx(0.7)
    assert rep.range_mean(zd, zd, 1.0, 1.5) == pytest.approx(1.2495, abs=1e-9)
    assert np.isnan(rep.range_mean(zd, zd, 3.0, 4.0))
    ex = rep.exact_or_none(test.deadrise_deg)
    z = np.array([0.3]) * test.chine_height
    expect = (test.section_length * ex.force_coefficient * 1000.0 * test.velocity ** 2 * z
              + test.section_length * 1000.0 * 9.81 * test.submerged_area(np.array([0.3])))
    assert rep.exact_2d(test, np.array([0.3]), 1000.0, 9.81) == pytest.approx(expect)
    # chine wetting: the exact spray root (x / (V t), a little short of Wagner's
    # pi / (2 tan beta) = 2.72 at 30 deg) reaches the half beam
    root = 0.5 * test.beam / (rep.wetting_zd(test) * test.chine_height)
    assert root == pytest.approx(ex.spray_root[0])
    assert 0.95 * np.pi / (2 * np.tan(np.radians(30.0))) < root < np.pi / (2 * np.tan(
        np.radians(30.0)))
