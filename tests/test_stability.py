"""Linear stability of the projection step (von Neumann, square lattice) and still water."""
import numpy as np
import pytest

from parmps.config import load_case, replace_case
from parmps.geometry import FLUID
from parmps.schemes import DIVERGENCES, GRADIENTS
from parmps.solver import Simulation
from parmps.stability import max_amplification, step_matrix, symbols
from tests_helpers import CASES


def test_long_waves_are_projected_out():
    """A long compression wave under the kernel pair: with kappa = m0 / (D n0) (the number
    density's response to a unit divergence), the step leaves gamma (kappa - 1) of the velocity
    divergence and 1 - gamma kappa of the density error; shear (eigenvalue 1, twice) is not
    touched."""
    from parmps.kernel import lattice_constants
    c = lattice_constants(1.0)
    gamma, kappa = 0.05, c.m0 / (2 * c.n0)
    ev = np.sort(np.abs(np.linalg.eigvals(step_matrix(np.array([0.01, 0.0]), gamma))))
    expected = np.sort([gamma * (kappa - 1), 1 - gamma * kappa, 1.0, 1.0])
    np.testing.assert_allclose(ev, expected, atol=2e-3)


@pytest.mark.parametrize("gamma", [0.01, 0.05, 0.2])
def test_kernel_pair_never_amplifies(gamma):
    amp, _ = max_amplification(gamma)
    assert amp <= 1.0 + 1e-6


def test_mps_weight_pair_amplifies_short_waves():
    """The W / r^2 gradient with the 4 l0 divergence: neutral without the density term, a
    growth per step near the lattice's Nyquist corner with it (the dt non-convergence)."""
    ops = dict(gradient="min", divergence="laplacian")
    assert max_amplification(0.0, **ops)[0] <= 1.0 + 1e-9
    amp, k = max_amplification(0.05, **ops)
    assert amp > 1.02 and min(k) > 0.75 * np.pi


@pytest.mark.parametrize("ops, limit", [
    ({"scheme": "classic", "gradient": "kernel", "divergence": "kernel"}, 5e-3),
    ({"scheme": "classic"}, None), ({}, 2e-4)])
def test_still_water_stays_still_at_small_dt(comm_self, ops, limit):
    """0.4 m x 0.3 m of water at 10 mm, dt 0.1 ms, 600 steps: with the kernel pair the velocity
    noise stays below 5 mm/s; the classic W / r^2 pair lets it grow past 2 cm/s; the default
    (consistent) scheme stays below 0.2 mm/s: 1.05e-4 m/s measured, the tail of a transient
    from its density relaxation, which moves the rows next to the walls towards n0 (the
    lattice there is not at n0): 2.9e-4 m/s at 0.03 s, 3.4e-5 from 0.2 s on; without the
    density term 2.5e-8."""
    case = replace_case(load_case(f"{CASES}/still_water.toml"), time={"dt": 1.0e-4},
                        mps=ops)
    sim = Simulation(case, comm_self)
    sim.initialise()
    for _ in range(600):
        sim.step()
    u = sim.parts["u"][sim.parts["kind"] == FLUID]
    rms = float(np.sqrt((u ** 2).sum(axis=1).mean()))
    sim.destroy()
    if limit is not None:
        assert rms < limit
    else:
        assert rms > 2e-2


def test_still_water_stays_still_for_seconds(comm_self):
    """Issue #14 target 5 in small: 0.2 m x 0.15 m of water at 10 mm, dt 0.5 ms, 2 s (4000
    steps) with the default (the ghosts along the layer normal): rms |u| below 4e-5 m/s
    (1.3e-5 measured at 2 s, at most 2.7e-5 on the way, the density relaxation's start-up at
    the walls; along -S_i, the default before, the top row slides: 2.7e-4 m/s at 2 s, 6e-3 at
    3 s, growing about 4.5 1/s) and the floor row's pressure within 1 % of rho g (H - y)
    (2e-5 measured)."""
    import dataclasses

    from parmps.config import Water
    case = load_case(f"{CASES}/still_water.toml")
    case = replace_case(dataclasses.replace(case, water=(Water(x=[0.0, 0.2], y=[0.0, 0.15]),)),
                        domain={"width": 0.2, "height": 0.25}, time={"dt": 5.0e-4})
    sim = Simulation(case, comm_self)
    sim.initialise()
    for _ in range(4000):
        sim.step()
    fluid = sim.parts["kind"] == FLUID
    u, x, p = sim.parts["u"][fluid], sim.parts["x"][fluid], sim.parts["p"][fluid]
    rms = float(np.sqrt((u ** 2).sum(axis=1).mean()))
    sim.destroy()
    floor = x[:, 1] < 0.01
    assert rms < 4e-5, rms
    np.testing.assert_allclose(p[floor], 1000.0 * 9.81 * (0.15 - x[floor, 1]), rtol=0.01)


@pytest.mark.parametrize("gradient", list(GRADIENTS))
@pytest.mark.parametrize("divergence", list(DIVERGENCES))
def test_every_registered_operator_is_consistent_for_long_waves(gradient, divergence):
    """Every registered gradient and divergence, looked up by name, has the symbol i k of the
    exact derivative for a long wave (lattice-normalised weights are exact for linear fields),
    and the Laplacian's is -|k|^2."""
    k = np.array([0.02, 0.01])
    lap, grad, div, _ = symbols(k, gradient=gradient, divergence=divergence)
    np.testing.assert_allclose(grad, 1j * k, rtol=2e-3)
    np.testing.assert_allclose(div, 1j * k, rtol=2e-3)
    assert lap.real == pytest.approx(-(k @ k), rel=2e-3)


def test_kernel_laplacian_answers_short_waves_harder_and_keeps_the_kernel_pair_neutral():
    """[mps] laplacian = "kernel" at 2.1 l0: the same long-wave symbol -|k|^2 as the MPS
    Laplacian, 2.5-3 times its magnitude at the lattice's Nyquist corner (so a particle-scale
    source makes that much less pressure), and with the kernel pair still no growth."""
    from parmps.stability import laplacian_symbol
    k_long = np.array([0.02, 0.01])
    for lap in ("mps", "kernel"):
        assert laplacian_symbol(k_long, 2.1, lap).real == pytest.approx(-(k_long @ k_long),
                                                                        rel=1e-3)
    for k in ([np.pi, 0.0], [np.pi, np.pi]):
        ratio = (laplacian_symbol(np.array(k), 2.1, "kernel")
                 / laplacian_symbol(np.array(k), 4.0, "mps")).real
        assert 2.5 < ratio < 3.1
    for gamma in (0.0, 0.02, 0.2):
        amp, _ = max_amplification(gamma, 20, re_lap=2.1, laplacian="kernel")
        assert amp <= 1.0 + 1e-6


@pytest.mark.parametrize("gamma", [0.0, 0.02, 0.2])
def test_c1_kernel_keeps_the_kernel_pair_neutral(gamma):
    """With [mps] kernel = "c1" the number density, the gradient and the divergence use the same
    kernel, so the pairing that makes the kernel pair neutral holds (shifting W' alone by its
    value at re, without W, grows short waves by about 1 % per step at gamma 0.02)."""
    from parmps.kernel import KERNEL_TANGENT
    amp, _ = max_amplification(gamma, 20, kc=KERNEL_TANGENT["c1"])
    assert amp <= 1.0 + 1e-6
