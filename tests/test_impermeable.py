"""parmps.impermeable: fluid that has passed the body's wall layer goes back onto its outline,
losing only the part of its velocity (relative to the body) that points into the body."""
import numpy as np

from parmps.geometry import polygon_depth, wedge_outline
from parmps.impermeable import TRIGGER, TRIGGER_LATTICE, keep_out, trigger_depth

L0 = 0.01


def test_fluid_past_the_wall_layer_is_put_back_on_the_outline():
    poly = wedge_outline((1.0, 0.5), 45.0, 0.2)
    n = np.array([np.sin(np.pi / 4), -np.cos(np.pi / 4)])     # the right side's outward normal
    t = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])      # and its tangent (up the side)
    foot = np.array([1.0, 0.5]) + 0.1 * np.sqrt(2) * t        # a point on the right side
    v_body = np.array([0.0, -1.0])
    x = np.array([foot - 0.7 * L0 * n,          # past the wall layer, moving into the body
                  foot - 0.3 * L0 * n,          # inside the outline, not past the wall layer
                  foot + 0.5 * L0 * n,          # outside
                  foot - 0.9 * L0 * n,          # past it, moving out of the body
                  foot - 0.8 * L0 * n])         # past it, but a body particle
    rel_in = v_body - 0.4 * n + 0.3 * t         # relative velocity 0.4 m/s into the body
    rel_out = v_body + 0.2 * n - 0.1 * t
    u = np.array([rel_in, rel_in, rel_in, rel_out, rel_in])
    fluid = np.array([True, True, True, True, False])
    x1, u1, count = keep_out(x, u, fluid, poly, v_body, L0)
    assert count == 2
    assert np.abs(polygon_depth(x1[[0, 3]], poly)).max() < 1e-12        # on the outline
    np.testing.assert_allclose(x1[[0, 3]], [foot, foot], atol=1e-12)   # along the normal
    assert np.array_equal(x1[[1, 2, 4]], x[[1, 2, 4]])
    rel = u1[0] - v_body
    assert abs(rel @ n) < 1e-12 and abs(rel @ t - 0.3) < 1e-12   # tangential part kept
    assert np.array_equal(u1[1:], u[1:])                          # moving out: untouched
    assert TRIGGER == 0.5           # the uniform arrangement's wall layer: 0.5 l0 inside


def test_nothing_moves_when_no_fluid_is_that_deep():
    poly = wedge_outline((1.0, 0.5), 30.0, 0.2)
    rng = np.random.default_rng(5)
    x = rng.uniform([0.6, 0.3], [1.4, 0.8], (400, 2))
    x = x[polygon_depth(x, poly) < 0.49 * L0]
    u = rng.normal(size=x.shape)
    x1, u1, count = keep_out(x, u, np.ones(len(x), bool), poly, np.array([0.0, -1.0]), L0)
    assert count == 0 and x1 is x and u1 is u


def test_the_lattice_staircase_returns_fluid_from_its_own_depth():
    """A lattice body's notches reach 1 l0 into the outline: fluid deeper than TRIGGER_LATTICE
    goes back, the uniform arrangements keep their wall layer's 0.5 l0."""
    assert trigger_depth("lattice") == TRIGGER_LATTICE < TRIGGER
    assert trigger_depth("uniform") == trigger_depth("mirrored") == TRIGGER
    poly = wedge_outline((1.0, 0.5), 30.0, 0.2)
    n = np.array([np.sin(np.pi / 6), -np.cos(np.pi / 6)])     # right side's outward normal
    foot = np.array([1.0, 0.5]) + 0.1 * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
    depths = np.array([0.1, 0.3, 0.45])
    x = foot - depths[:, None] * L0 * n
    u = np.zeros_like(x)
    fluid = np.ones(3, bool)
    v_body = np.array([0.0, -1.0])
    assert keep_out(x, u, fluid, poly, v_body, L0, trigger_depth("uniform"))[2] == 0
    x1, _, count = keep_out(x, u, fluid, poly, v_body, L0, trigger_depth("lattice"))
    assert count == 2
    assert np.array_equal(x1[0], x[0])
    np.testing.assert_allclose(x1[1:], [foot, foot], atol=1e-12)
