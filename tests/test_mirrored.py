"""[wedge] arrangement = "mirrored": the uniform layout's right half and its mirror image.

The uniform layout picks its dummies edge by edge, so a symmetric section's layout is not
quite symmetric; the mirrored one is, particle by particle, with its layers as well spaced,
and an upright entry then has no side force beyond round-off while the uniform layout's
seed shows in Fx from the first steps."""
import re

import numpy as np
import pytest
from scipy.spatial import cKDTree

from parmps.config import Case, CaseError, parse_case, replace_case
from parmps.geometry import BODY, BODY_DUMMY, build_particles, mirror_axis, wedge_outline
from parmps.solver import Simulation
from tests_helpers import small_wedge_toml

L0 = 0.01
#: tests/test_polygon.py's bow-flare section (symmetric, two concave knuckles a side).
FLARE = [[0.0, 0.0], [0.06, 0.104], [0.25, 0.214], [0.25, 0.3], [-0.25, 0.3], [-0.25, 0.214],
         [-0.06, 0.104]]


def _case(arrangement: str, shape: str = "deadrise_deg = 45.0\nheight = 0.15",
          extra: str = "") -> Case:
    text = small_wedge_toml(45.0, arrangement=arrangement).replace(
        "deadrise_deg = 45.0\nheight = 0.15", shape)
    return parse_case(text.replace("[time]", extra + "\n[time]"))


def _mismatch(x: np.ndarray, x0: float) -> float:
    """Largest distance (l0) from a particle's mirror image about x = x0 to the nearest
    particle."""
    d, _ = cKDTree(x).query(np.c_[2.0 * x0 - x[:, 0], x[:, 1]])
    return float(d.max()) / L0


def test_mirror_axis_finds_symmetric_outlines_only():
    up = wedge_outline((0.6, 0.5), 45.0, 0.15)
    assert mirror_axis(up) == 0.6
    assert mirror_axis(np.asarray(FLARE) + [0.3, 0.1]) == 0.3
    assert mirror_axis(up + np.array([[0.0, 0.0], [0.01, 0.0], [0.0, 0.0]])) is None
    # a symmetric set of vertices joined in an order that is not
    crossed = np.array([[0, 0], [2, .5], [1, 2], [2, 3], [-1, 2], [-2, 3], [-2, .5]], float)
    assert mirror_axis(crossed) is None


@pytest.mark.parametrize("shape", ["deadrise_deg = 30.0\nheight = 0.15",
                                   "deadrise_deg = 45.0\nheight = 0.15",
                                   "deadrise_deg = 60.0\nheight = 0.15",
                                   # the first walls up the sides within 0.3 l0 of the axis
                                   "deadrise_deg = 79.6\nheight = 0.3",
                                   "deadrise_deg = 46.9\nheight = 0.054\nwall_offset = 0.25",
                                   f"outline = {FLARE}"])
def test_mirrored_layout_is_its_own_mirror_image(shape):
    """Every body wall and dummy has its mirror image in the layout (to 1e-12 l0); the force
    weights still close the outline (they sum to zero, their vertical parts as the uniform
    layout's); no two body particles come closer than the uniform layout's
    closest pair or 0.6 l0; the count stays within a few particles of the uniform one's."""
    mir, uni = (build_particles(_case(a, shape)) for a in ("mirrored", "uniform"))
    x0 = 0.6
    for kind in (BODY, BODY_DUMMY):
        xm = mir.x[mir.kind == kind]
        assert _mismatch(xm, x0) < 1e-12, kind
        assert abs(len(xm) - int((uni.kind == kind).sum())) <= 4, kind
    an, an_u = (s.area_normal[s.kind == BODY] for s in (mir, uni))
    length = np.linalg.norm(an_u, axis=1).sum()
    assert np.abs(an.sum(axis=0)).max() < 1e-12 * length
    # walls merged on the axis keep their vertical weights; their horizontal ones cancel
    assert abs(np.abs(an[:, 1]).sum() - np.abs(an_u[:, 1]).sum()) < 1e-9 * length
    body, body_u = (np.isin(s.kind, (BODY, BODY_DUMMY)) for s in (mir, uni))
    closest = [cKDTree(s.x[b]).query(s.x[b], k=2)[0][:, 1].min()
               for s, b in ((mir, body), (uni, body_u))]
    assert closest[0] >= min(closest[1], 0.6 * L0) - 1e-12
    assert np.array_equal(mir.x[~body], uni.x[~body_u])


def test_uniform_layout_of_the_45_deg_wedge_is_not_quite_symmetric():
    """The seed the mirrored layout removes: dummies at the apex off the axis."""
    uni = build_particles(_case("uniform"))
    assert _mismatch(uni.x[uni.kind == BODY_DUMMY], 0.6) > 1e-3
    assert _mismatch(uni.x[uni.kind == BODY], 0.6) < 1e-9     # the wall layer already is


def test_mirrored_upright_entry_has_no_side_force(comm_self):
    """45 deg, 10 mm, 40 steps at rtol 1e-12: |Fx| stays at round-off of Fy with the mirrored
    layout, while the uniform layout's asymmetric dummies give a side force five orders
    larger."""
    side = {}
    for arrangement in ("mirrored", "uniform"):
        c = replace_case(_case(arrangement), solver={"rtol": 1e-12,
                                                            "position_rtol": 1e-12,
                                                            "max_it": 2000})
        sim = Simulation(c, comm_self)
        sim.initialise()
        f = np.array([(i.fx, i.fy) for i in (sim.step() for _ in range(40))])
        sim.destroy()
        side[arrangement] = np.abs(f[:, 0]).max() / np.abs(f[:, 1]).max()
    assert side["mirrored"] < 1e-9
    assert side["uniform"] > 1e-5


@pytest.mark.parametrize("extra, why", [
    ("heel_deg = 10.0", "heeled 10 deg"),
    ("", "its outline is not symmetric"),
])
def test_mirrored_needs_a_symmetric_section(extra, why):
    shape = ("deadrise_deg = 45.0\nheight = 0.15" if extra
             else "outline = [[0.0, 0.0], [0.15, 0.15], [-0.12, 0.15]]")
    with pytest.raises(CaseError, match=re.escape(why)) as err:
        _case("mirrored", shape, extra)
    assert "\n" not in str(err.value) and '[wedge] arrangement = "mirrored"' in str(err.value)
