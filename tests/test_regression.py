"""Physics regression: the paper's 45 deg set-up at 10 mm, to just before separation, in a
1.6 m x 0.9 m tank with 0.6 m of water (the paper's is 3 m x 1.5 m with 1 m of water).

F/(rho V^3 t) fitted over 0.2-0.8 t_sep must lie within 10 % of 4.17 (the paper's MPS value
for this set-up).  The default (consistent scheme with the renormalised divergence, density
relaxation over 2 spacings and the layer normal, twenty-eighth session) reads 4.409 in this
smaller tank at 10 mm (4.363 at half the dt) with the pressure carried to the outline and
the body's air rule measured from its surface (thirtieth session; 4.336 / 4.721 before; the
default before it, with the kernel divergence and -S normal, 4.498, 4.424 in the paper's
tank).  10 % and not the 5 % of issue #14's target 6 because 10 mm is
not converged in space: g = 0, 45 deg, the 10 mm runs of the shifting study moved by 5-15 %
with A and dt (projection_candidates.md, fifteenth and sixteenth sessions).  The classic
scheme read 5.35 at 10 mm and 4.62 at 5 mm (gamma 0.05), the (p_i + p_j) gradient 7.0, the
consistent scheme without shifting 4.18, so a regression of the PPE, the wall treatment, the
gradient, the shifting or the force formula moves it outside or across most of the band.

The smaller tank (a third of the particles) raises the coefficient by 1.7 % at 10 mm; it does
not hide a regression: the classic scheme reads 5.44 in it (5.35 in the paper's tank), 30 %
above the paper's value.
"""
import math

import h5py
import pytest

from parmps.analysis import default_fit_window, fit_force_coefficient
from parmps.config import parse_case, replace_case
from parmps.console import Log
from parmps.runner import run_case
from parmps.theory import PAPER_TABLE1
from tests_helpers import CASES


def _paper_45_small_tank():
    text = open(f"{CASES}/wedge45.toml").read()
    for old, new in (("width = 3.0", "width = 1.6"), ("height = 1.5", "height = 0.9"),
                     ("x = [0.0, 3.0]", "x = [0.0, 1.6]"), ("y = [0.0, 1.0]", "y = [0.0, 0.6]"),
                     ("apex = [1.5, 1.0]", "apex = [0.8, 0.6]")):
        assert old in text, old
        text = text.replace(old, new)
    case = parse_case(text)
    assert case.wedge.deadrise_deg == 45.0 and case.wedge.velocity == 1.0
    assert case.fluid.gravity == 9.81 and case.wedge_height() == 0.2
    return case


def _coefficient(tmp_path, comm, dt: float) -> tuple[float, float]:
    """(F / (rho V^3 t), RMS residual) of the small-tank case at 10 mm and ``dt``."""
    case = replace_case(_paper_45_small_tank(), domain={"spacing": 0.01},
                        time={"dt": dt, "t_end": 0.104}, output={"snapshot_every": 0})
    out = tmp_path / f"w45_10mm_{dt:g}.h5"
    assert run_case(case, comm, str(out), Log(0, 0)) == 0
    with h5py.File(out) as f:
        t, fy = f["force/time"][:], f["force/fy"][:]
    win = default_fit_window(45.0, case.wedge_height(), 1.0)
    assert math.isclose(win[1], 0.8 * 2 * 0.2 / math.pi)
    return fit_force_coefficient(t, fy, case.contact_time(), win, 1000.0, 1.0)


@pytest.fixture(scope="module")
def at_dt_04ms(tmp_path_factory, comm_self):
    return _coefficient(tmp_path_factory.mktemp("regression"), comm_self, 4.0e-4)


def test_paper_45deg_at_10mm_force_coefficient(at_dt_04ms):
    c, rms = at_dt_04ms
    paper = PAPER_TABLE1[45]["mps"]
    assert 0.9 * paper < c < 1.1 * paper, c
    assert rms < 0.35 * c          # noise: RMS residual well below the signal


def test_10mm_force_coefficient_moves_little_when_dt_halves(at_dt_04ms, tmp_path, comm_self):
    """Issue #14 target 1 at the suite's resolution: the same case at dt 0.2 ms.  The default
    reads 4.336 / 4.617 at dt 0.4 / 0.2 ms (+6.5 %; the default before it 4.498 / 4.924,
    +9.5 %; the consistent scheme without shifting 4.285 / 5.143, +20 %).  At 5 mm, g = 0 the
    default reads 3.524 / 3.585 (1.7 %): 10 mm is coarse for the jet root, where a single-step
    swing of the force still moves a fit by several per cent, so the band is 13 %."""
    c_coarse, _ = at_dt_04ms
    c_fine, _ = _coefficient(tmp_path, comm_self, 2.0e-4)
    assert abs(c_fine / c_coarse - 1.0) < 0.13, (c_coarse, c_fine)
