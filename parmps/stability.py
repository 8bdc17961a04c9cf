"""Von Neumann analysis of one MPS projection step on the square lattice.

A Fourier mode of particle displacement xi and velocity u (times dt: w = dt u) on the initial
lattice, without gravity, viscosity or boundaries, goes through the step of ``solver.py``:

    xi* = xi + w                                       (prediction, u* = u)
    L p~ = (1 - gamma) D.w - gamma N.xi*               (mixed source, p~ = dt^2 p / rho)
    w' = w - G p~,   xi' = xi* - G p~                  (correction)

with L, G, D the symbols of the Laplacian, gradient and divergence operators and N that of the
number density, dn/n0 = N.xi.  The map does not contain dt, so an amplification |lambda| > 1
is a growth per step: halving dt doubles the growth rate in physical time.  Any gradient and
divergence registered in ``parmps.schemes`` can be analysed by name.  The MPS-weight operators
(W / r^2 gradient and divergence, the defaults "min" and "laplacian") do it with gamma > 0:
short waves near the lattice's Nyquist corner grow by about 3 % per step at gamma = 0.05.  A
gradient and divergence with the kernel-derivative weights |W'| ("kernel" and "kernel") are
the adjoint of N, so the density term always pushes particles down the number-density gradient
it measures, and the step is neutral (|lambda| = 1) for every mode.  The nonlinear
minimum in the (p_j - p_min) gradients vanishes in this linearisation about uniform pressure.
"""
from __future__ import annotations

import numpy as np

from .kernel import lattice_offsets, weight, weight_derivative
from .schemes import DIVERGENCES, GRADIENTS
from .shifting import phi_lattice


def _lattice(re: float, k: np.ndarray):
    o = lattice_offsets(1.0, re)
    r = np.linalg.norm(o, axis=1)
    return o, r, np.exp(1j * (o @ k)) - 1.0


def _operator_symbol(scheme, k: np.ndarray, radii: dict[str, float],
                     kc: float = 0.0) -> np.ndarray:
    """Symbol of a registered gradient or divergence: 2 / norm sum_j c(r_j) (e^{ik.r_j} - 1) r_j
    with c = W / r^2, norm = n0 ("mps") or c = |W'| / r, norm = m0 ("kernel").  The (p_i + p_j)
    and (p_j - p_min) gradients linearise to the same symbol about a uniform pressure."""
    re = radii[scheme.radius]
    o, r, e = _lattice(re, k)
    if scheme.weights == "kernel":
        c, norm = -weight_derivative(r, re, kc) / r, (-weight_derivative(r, re, kc) * r).sum()
    else:
        c, norm = weight(r, re, kc) / r**2, weight(r, re, kc).sum()
    return 2.0 / norm * ((c * e)[:, None] * o).sum(axis=0)


def laplacian_symbol(k: np.ndarray, re_lap: float = 4.0, laplacian: str = "mps",
                     kc: float = 0.0) -> complex:
    """Symbol of the PPE operator ([mps] laplacian): 2D / (lam n0) sum_j W (e^{ik.r_j} - 1)
    ("mps", seed eq. 5) or 2D / m0 sum_j |W'| / r (e^{ik.r_j} - 1) ("kernel"); both -|k|^2
    for long waves."""
    o_l, r_l, e_l = _lattice(re_lap, k)
    if laplacian == "kernel":
        dw = -weight_derivative(r_l, re_lap, kc)
        return 4.0 / (dw * r_l).sum() * (dw / r_l * e_l).sum()
    w_l = weight(r_l, re_lap, kc)
    lam = (w_l * r_l**2).sum() / w_l.sum()
    return 4.0 / (lam * w_l.sum()) * (w_l * e_l).sum()


def symbols(k: np.ndarray, gradient: str = "kernel", divergence: str = "kernel",
            re_n: float = 2.1, re_lap: float = 4.0,
            laplacian: str = "mps",
            kc: float = 0.0) -> tuple[complex, np.ndarray, np.ndarray, np.ndarray]:
    """(L, G, D, N) at wavenumber k (per l0, shape (2,)) for the gradient and divergence
    registered under these names in ``parmps.schemes`` and the PPE operator ``laplacian``,
    all with the kernel of tangent term kc ([mps] kernel); radii in l0."""
    radii = {"re_n": re_n, "re_lap": re_lap}
    lap = laplacian_symbol(k, re_lap, laplacian, kc)
    o, r, e = _lattice(re_n, k)
    dw = -weight_derivative(r, re_n, kc)
    dens = -((dw / r * e)[:, None] * o).sum(axis=0) / weight(r, re_n, kc).sum()
    grad = _operator_symbol(GRADIENTS[gradient], k, radii, kc)
    div = _operator_symbol(DIVERGENCES[divergence], k, radii, kc)
    return lap, grad, div, dens


def shift_symbol(k: np.ndarray, re_n: float = 2.1) -> np.ndarray:
    """2 x 2 symbol S of the concentration gradient's response to a displacement xi, so that
    the shift of ``parmps.shifting`` (fixed form, l0 = 1) maps xi to (I - A S) xi:

        S = (1 / c0) sum_j J(r_j) (e^{ik.r_j} - 1),  J(r) = g'(r) rr^T + g(r) / r (I - rr^T),

    g = |phi'| of the shift's Wendland kernel, r the unit offset (J is the Jacobian of
    g(r) r / r).  S is real and symmetric on the lattice; an isolated particle (the k-average)
    relaxes by 1 - K A (``shifting.isolated_rate``).  Linearised about rest, the Taylor step
    for u is second order and leaves w unchanged."""
    o, r, c0 = phi_lattice(re_n)
    s = r / re_n
    g = 20 * s * (1 - s) ** 3 / re_n
    dg = 20 * ((1 - s) ** 3 - 3 * s * (1 - s) ** 2) / re_n ** 2
    e = np.exp(1j * (o @ k)) - 1.0
    rr = o[:, :, None] * o[:, None, :] / r[:, None, None] ** 2
    jac = dg[:, None, None] * rr + (g / r)[:, None, None] * (np.eye(2) - rr)
    return ((jac * e[:, None, None]).sum(axis=0) / c0).real


def step_matrix(k: np.ndarray, gamma: float, shifting: float = 0.0, **ops) -> np.ndarray:
    """The 4 x 4 map (w, xi) -> (w', xi') of one step for the mode k; ``shifting`` is the
    coefficient A of a fixed-form particle shift after the correction (0: none)."""
    lap, grad, div, dens = symbols(k, **ops)
    a = ((1.0 - gamma) * div - gamma * dens) / lap       # p~ = a.w + b.xi
    b = -gamma * dens / lap
    m = np.zeros((4, 4), complex)
    m[0:2, 0:2] = np.eye(2) - np.outer(grad, a)
    m[0:2, 2:4] = -np.outer(grad, b)
    m[2:4, 0:2] = np.eye(2) - np.outer(grad, a)
    m[2:4, 2:4] = np.eye(2) - np.outer(grad, b)
    if shifting:
        m[2:4] = (np.eye(2) - shifting * shift_symbol(k, ops.get("re_n", 2.1))) @ m[2:4]
    return m


def max_amplification(gamma: float, n_k: int = 40, shifting: float = 0.0,
                      **ops) -> tuple[float, np.ndarray]:
    """Largest |eigenvalue| of the step over k in (0, pi]^2 (one octant: the lattice's
    symmetry gives the rest), and the k (per l0) where it occurs."""
    best, where = 0.0, np.zeros(2)
    ks = np.linspace(np.pi / n_k, np.pi, n_k)
    for i, kx in enumerate(ks):
        for ky in ks[: i + 1]:
            k = np.array([kx, ky])
            amp = float(np.abs(np.linalg.eigvals(step_matrix(k, gamma, shifting,
                                                                 **ops))).max())
            if amp > best:
                best, where = amp, k
    return best, where
