"""Kernel, lattice constants and MPS operators on a perfect lattice (exact identities)."""
import numpy as np
import pytest

from parmps import operators as op
from parmps import pperows as pr
from parmps.kernel import lattice_constants, lattice_offsets, weight
from parmps.neighbors import brute_force_lists, cell_order, neighbor_lists, neighbor_lists_laplacian

L0 = 0.01


def test_weight_vanishes_at_re_and_is_finite_at_zero():
    re = 2.1 * L0
    assert weight(re, re) == 0.0
    assert weight(re * (1 - 1e-12), re) == pytest.approx(0.0, abs=1e-11)
    assert weight(0.0, re) == pytest.approx(1 / 0.15 - 1)          # re / (0.15 re) - 1
    assert weight(L0, re) == pytest.approx(2.1 / (0.85 + 0.315) - 1)


def test_lattice_constants_match_direct_sums():
    c = lattice_constants(L0)
    # Direct enumeration over every lattice point in a big square, independent of offsets().
    ii, jj = np.meshgrid(np.arange(-10, 11), np.arange(-10, 11))
    r = np.hypot(ii, jj).ravel() * L0
    r = r[r > 0]
    assert c.n0 == pytest.approx(weight(r, 2.1 * L0).sum(), rel=1e-13)
    w4 = weight(r, 4.0 * L0)
    assert c.n0_lap == pytest.approx(w4.sum(), rel=1e-13)
    assert c.lam == pytest.approx((w4 * r**2).sum() / w4.sum(), rel=1e-13)
    # 2.1 l0 reaches the 12 points at distance 1, sqrt 2 and 2 l0.
    assert len(lattice_offsets(L0, 2.1 * L0)) == 12


def _lattice(n=15):
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    x = np.stack([ii.ravel(), jj.ravel()], axis=1) * L0 + 0.123
    centre = np.argmin(np.linalg.norm(x - x.mean(axis=0), axis=1))
    order = np.r_[centre, np.delete(np.arange(len(x)), centre)]
    return x[order]              # row 0 is an interior particle with full support


def test_number_density_and_laplacian_of_quadratic_are_exact_on_lattice():
    c = lattice_constants(L0)
    x = _lattice()
    ip, ind = neighbor_lists(x, 1, c.re_lap + 0.5 * L0)
    nd = op.number_density(x, ip, ind, c.re_n, 1)
    assert nd[0] == pytest.approx(c.n0, rel=1e-12)
    f = (x[:, 0] ** 2 + x[:, 1] ** 2)[:, None]
    lap = op.laplacian(x, f, ip, ind, c.re_lap, c.n0_lap, c.lam, 1)
    # On the lattice sum_j (f_j - f_i) W = sum_j r_ij^2 W (odd terms cancel) = lam n0: exactly 2D.
    assert lap[0, 0] == pytest.approx(4.0, rel=1e-10)


def test_gradient_of_linear_field_is_exact_on_lattice():
    c = lattice_constants(L0)
    x = _lattice()
    ip, ind = neighbor_lists(x, 1, c.re_lap)
    a = np.array([3.0, -7.0])
    f = x @ a + 5.0
    # Square-lattice symmetry gives sum_j W r^_j r^_j^T = (n0 / D) I, so the model is exact.
    for grad in (op.gradient_linear(x, f, ip, ind, c.re_n, c.n0, 1),
                 op.gradient_sym(x, f, ip, ind, c.re_n, c.n0, 1),
                 op.gradient_min(x, f, ip, ind, c.re_n, c.n0, 1),
                 op.gradient_kernel(x, f, ip, ind, c.re_n, c.m0, 1)):
        np.testing.assert_allclose(grad[0], a, rtol=1e-10)
    # Divergence of u = (2x, 3y) is 5 on the lattice, by the same symmetry.
    u = x * np.array([2.0, 3.0])
    assert op.divergence(x, u, ip, ind, c.re_n, c.n0, 1)[0] == pytest.approx(5.0, rel=1e-10)
    assert op.divergence_kernel(x, u, ip, ind, c.re_n, c.m0, 1)[0] == pytest.approx(5.0,
                                                                                 rel=1e-10)


def test_kernel_divergence_is_the_number_density_rate():
    """Dn_i/Dt = sum_j W'(r_ij) r^_ij . u_ij = -(m0 / D) <div u>_kernel, on a jittered lattice
    and a non-linear velocity: the property that pairs it with the PPE's density term."""
    c = lattice_constants(L0)
    rng = np.random.default_rng(3)
    x = _lattice() + rng.uniform(-0.1, 0.1, (225, 2)) * L0
    u = np.c_[np.sin(40 * x[:, 1]) + 3 * x[:, 0] ** 2, np.cos(30 * x[:, 0]) * x[:, 1]]
    ip, ind = neighbor_lists(x, len(x), c.re_lap)
    inner = np.hypot(x[:, 0], x[:, 1]) < 3 * L0
    eps = 1e-7
    n_a = op.number_density(x - eps * u, ip, ind, c.re_n, len(x))
    n_b = op.number_density(x + eps * u, ip, ind, c.re_n, len(x))
    rate = (n_b - n_a) / (2 * eps)
    div = op.divergence_kernel(x, u, ip, ind, c.re_n, c.m0, len(x))
    np.testing.assert_allclose(rate[inner], -c.m0 / 2 * div[inner], rtol=1e-5, atol=1e-6)


def test_renormalised_divergence_is_exact_for_linear_u_on_any_arrangement():
    """tr(B M^-1) of a linear field is its divergence to round-off on a 20 % jittered lattice,
    the edge rows (cut supports) included, where the kernel divergence errs by O(1); on the
    perfect lattice the two are the same operator."""
    c = lattice_constants(L0)
    rng = np.random.default_rng(5)
    x = _lattice() + rng.uniform(-0.2, 0.2, (225, 2)) * L0
    u = np.c_[3 * x[:, 0] + 2 * x[:, 1] - 1, -x[:, 0] + 0.5 * x[:, 1] + 2]     # div 3.5
    ip, ind = neighbor_lists(x, len(x), c.re_n)
    ren = op.divergence_renormalised(x, u, ip, ind, c.re_n, c.m0, len(x))
    ker = op.divergence_kernel(x, u, ip, ind, c.re_n, c.m0, len(x))
    np.testing.assert_allclose(ren, 3.5, rtol=1e-11)
    assert np.abs(ker - 3.5).max() > 0.5
    y = _lattice()
    v = np.c_[np.sin(40 * y[:, 1]) + 3 * y[:, 0] ** 2, np.cos(30 * y[:, 0]) * y[:, 1]]
    ipy, indy = neighbor_lists(y, 1, c.re_n)
    assert op.divergence_renormalised(y, v, ipy, indy, c.re_n, c.m0, 1)[0] == pytest.approx(
        op.divergence_kernel(y, v, ipy, indy, c.re_n, c.m0, 1)[0], rel=1e-12)


def test_renormalised_divergence_falls_back_in_a_one_particle_sheet():
    """A jet one particle thick (the arrangement, at x*, of the particle kicked to 13.8 m/s in
    the 5 mm, dt 0.2 ms run: its two neighbours within re nearly on one line) leaves M_i near
    singular (det M / tr^2 M = 5e-5).  M^-1 would divide the velocity difference across the
    sheet by its tiny eigenvalue: -2241 1/s, a pressure of 200 rho V^2 on one particle.  The
    operator reads the kernel divergence there, bounded by the difference quotients."""
    c = lattice_constants(L0, kc=0.85)
    x = np.array([[0.0, 0.0], [-1.041, -1.055], [1.102, 1.087]]) * L0
    u = np.array([[2.3764, 0.6973], [2.6206, 1.0447], [2.0974, 0.6359]])
    ip, ind = neighbor_lists(x, 1, c.re_n)
    ren = op.divergence_renormalised(x, u, ip, ind, c.re_n, c.m0, 1, c.kc)[0]
    ker = op.divergence_kernel(x, u, ip, ind, c.re_n, c.m0, 1, c.kc)[0]
    assert ren == pytest.approx(ker, rel=1e-12)
    quotient = np.linalg.norm(u[1:] - u[0], axis=1) / np.linalg.norm(x[1:], axis=1)
    assert abs(ren) < quotient.max()


def test_gradient_perturbed_lattice_within_model_accuracy():
    """On a lattice jittered by 5 % of l0 the first-order model errs by O(jitter): < 20 %."""
    c = lattice_constants(L0)
    rng = np.random.default_rng(1)
    x = _lattice() + rng.uniform(-0.05, 0.05, (225, 2)) * L0
    ip, ind = neighbor_lists(x, 1, c.re_lap)
    a = np.array([1.0, 2.0])
    g = op.gradient_linear(x, x @ a, ip, ind, c.re_n, c.n0, 1)
    assert np.linalg.norm(g[0] - a) / np.linalg.norm(a) < 0.2


def test_surface_asymmetry_of_flat_surface_particle_equals_f0():
    c = lattice_constants(L0)
    x = _lattice()
    top = np.flatnonzero(np.isclose(x[:, 1], x[:, 1].max()))
    mid = top[np.argmin(np.abs(x[top, 0] - x[:, 0].mean()))]
    order = np.r_[mid, np.delete(np.arange(len(x)), mid)]
    x = x[order]
    ip, ind = neighbor_lists(x, 1, c.re_lap)
    assert op.asymmetry(x, ip, ind, c.re_n, c.n0, 1)[0] == pytest.approx(c.f0, rel=1e-12)
    nd = op.number_density(x, ip, ind, c.re_n, 1)
    flags = op.surface_flags(nd, np.array([c.f0]), np.array([True]), c.n0, c.f0, 0.8, 0.97, 0.9)
    assert flags[0]


@pytest.mark.parametrize("n,n_rows", [(500, 500), (800, 300)])
def test_neighbor_lists_equal_brute_force(n, n_rows):
    rng = np.random.default_rng(n)
    x = rng.uniform(0.0, 0.3, (n, 2))
    x[:10] = x[10]                       # coincident points are neighbours too
    cutoff = 0.045
    ip, ind = neighbor_lists(x, n_rows, cutoff)
    ref = brute_force_lists(x, n_rows, cutoff)
    got = [set(ind[ip[i]:ip[i + 1]].tolist()) for i in range(n_rows)]
    assert got == ref
    assert sum(len(s) for s in ref) > 5 * n_rows      # the test exercises real neighbourhoods


def _jittered(n=30, seed=3):
    rng = np.random.default_rng(seed)
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    x = np.stack([ii.ravel(), jj.ravel()], axis=1) * L0
    return x + rng.uniform(-0.2, 0.2, x.shape) * L0, rng


def test_cell_order_makes_neighbour_rows_sorted():
    x, rng = _jittered()
    perm = rng.permutation(len(x))
    x = x[perm]
    gid = np.arange(len(x))
    cut, origin = 5 * L0, (-L0, -L0)
    order = cell_order(x, gid, cut / 2, origin)
    assert order is not None
    x, gid = x[order], gid[order]
    assert cell_order(x, gid, cut / 2, origin) is None                 # idempotent
    ip, ind = neighbor_lists(x, len(x), cut, L0, origin)
    rows = [ind[ip[i]:ip[i + 1]] for i in range(len(x))]
    assert all(np.all(np.diff(r) > 0) for r in rows)
    assert [set(r) for r in rows] == brute_force_lists(x, len(x), cut)


def test_fused_neighbour_pass_laplacian_equals_the_operator_bit_for_bit():
    """The time step's viscous term comes from the neighbour pass: the same sums, in the same
    order, as operators.laplacian over the finished list (rows with fewer particles than x:
    the halo columns count too), and the quadratic's exact value on the lattice."""
    x, rng = _jittered(25)
    c = lattice_constants(L0)
    u = rng.normal(size=x.shape)
    n = len(x) - 60
    ip, ind, lap = neighbor_lists_laplacian(x, u, n, 5 * L0, c.re_lap, c.n0_lap, c.lam,
                                            c.kc, L0)
    ip0, ind0 = neighbor_lists(x, n, 5 * L0, L0)
    assert np.array_equal(ip, ip0) and np.array_equal(ind, ind0)
    ref = op.laplacian(x, u, ip, ind, c.re_lap, c.n0_lap, c.lam, n, c.kc)
    assert np.array_equal(lap, ref)
    assert np.abs(lap).max() > 1.0                    # real sums, not zeros
    xl = _lattice()
    q = np.stack([xl[:, 0] ** 2, xl[:, 0] ** 2 + xl[:, 1] ** 2], axis=1)   # lap = 2, 4
    lap = neighbor_lists_laplacian(xl, q, 1, c.re_lap + 0.5 * L0, c.re_lap, c.n0_lap,
                                   c.lam, c.kc)[2]
    assert lap[0] == pytest.approx([2.0, 4.0], rel=1e-12)
    with pytest.raises(ValueError, match="Laplacian radius"):
        neighbor_lists_laplacian(xl, q, 1, c.re_lap, 2 * c.re_lap, c.n0_lap, c.lam)


def test_ppe_rows_divergence_equals_the_divergence_operator():
    x, rng = _jittered(20)
    c = lattice_constants(L0)
    u = rng.normal(size=x.shape)
    n = len(x)
    ip, ind = neighbor_lists(x, n, 5 * L0, L0)
    grow = np.arange(n, dtype=np.int64)
    grow[::7] = -1                                    # some dummies: not rows, still in div
    solved = grow >= 0
    solved[::5] = False                               # and some surface rows (div 0 there)
    _, _, _, div = pr.ppe_rows(x, u, grow, solved, ip, ind, c.re_lap, c.n0_lap, n, 0.0, 1.0)
    ref = op.divergence(x, u, ip, ind, c.re_lap, c.n0_lap, n)
    np.testing.assert_allclose(div[solved], ref[solved], rtol=1e-12, atol=1e-9)
    assert np.all(div[~solved] == 0.0)
    # without the fused divergence (the schemes whose source reads another): the same rows
    rows = pr.ppe_rows(x, u, grow, solved, ip, ind, c.re_lap, c.n0_lap, n, 0.0, 1.0)
    bare = pr.ppe_rows(x, u, grow, solved, ip, ind, c.re_lap, c.n0_lap, n, 0.0, 1.0,
                       with_div=False)
    assert all(np.array_equal(a, b) for a, b in zip(rows[:3], bare[:3]))
    assert np.all(bare[3] == 0.0)


def test_rows_of_keeps_exactly_the_selected_rows():
    x, rng = _jittered(12)
    ip, ind = neighbor_lists(x, len(x), 3 * L0, L0)
    keep = rng.random(len(x)) < 0.3
    kp, ki = pr.rows_of(ip, ind, keep)
    for i in range(len(x)):
        got = ki[kp[i]:kp[i + 1]]
        assert np.array_equal(got, ind[ip[i]:ip[i + 1]] if keep[i] else ind[:0])


@pytest.mark.parametrize("kl", [2.0, 4.0])
def test_compressibility_diagonal_screens_over_dt_over_sqrt_rho_alpha(kl):
    """A long strip of lattice between two rows of known p = 0 (y = 0 and y = L), uniform
    source s: lap p - k^2 p = s gives, mid-strip, p(k) / p(0) = 8 (1 - sech(k L / 2)) / (k L)^2
    with k = sqrt(rho alpha) / dt."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    c = lattice_constants(L0)
    m, nx = 20, 121                                  # L = 20 l0; strip 6 L long
    ii, jj = np.meshgrid(np.arange(nx), np.arange(-5, m + 6), indexing="ij")
    x = np.stack([ii.ravel(), jj.ravel()], axis=1) * L0
    n = len(x)
    solved = (jj.ravel() > 0) & (jj.ravel() < m) & (ii.ravel() > 5) & (ii.ravel() < nx - 6)
    grow = np.arange(n, dtype=np.int64)
    ip, ind = neighbor_lists(x, n, c.re_lap + 0.5 * L0)
    rho, dt, length = 1000.0, 1.0e-3, m * L0
    alpha = (kl / length * dt) ** 2 / rho
    centre = np.argmin(np.linalg.norm(x - [nx // 2 * L0, m / 2 * L0], axis=1))
    p_mid = []
    for a in (0.0, alpha):
        diag = pr.screening_diagonal(rho, a, dt, c.n0_lap, c.lam)
        rows, cols, vals, _ = pr.ppe_rows(x, np.zeros_like(x), grow, solved, ip, ind, c.re_lap,
                                          c.n0_lap, n, diag, 1.0)
        a_mat = sp.csr_matrix((vals, cols, rows), shape=(n, n))
        rhs = np.where(solved, -c.n0_lap * c.lam / 4.0 * 1.0, 0.0)
        p_mid.append(spsolve(a_mat.tocsc(), rhs)[centre])
    # s = 1: p(0) = -L^2 / 8.  The discrete Dirichlet line lies a fraction of l0 beyond the
    # last p = 0 row (the Laplacian's support reaches across it): take L from that solve.
    l_eff = np.sqrt(-8.0 * p_mid[0])
    assert abs(l_eff - length) < L0
    kl = kl * l_eff / length
    expected = 8.0 * (1.0 - 1.0 / np.cosh(kl / 2.0)) / kl ** 2
    assert p_mid[1] / p_mid[0] == pytest.approx(expected, rel=0.02)


def test_kernel_laplacian_rows_are_exact_for_a_quadratic_on_the_lattice():
    """ppe_rows with kernel weights: row i is sum_j |W'|/r (p_i - p_j) = -(m0 / 2D) <lap p>_i,
    and on the lattice sum_j |W'| / r r_ij^2 = m0, so p = x^2 + y^2 (lap p = 4) gives -m0,
    at radii between lattice distances (|W'| does not vanish at re: a neighbour at exactly re
    counts or not by round-off)."""
    import scipy.sparse as sp
    for re_lap in (2.1, 3.5):
        c = lattice_constants(L0, 2.1, re_lap)
        x = _lattice()
        n = len(x)
        ip, ind = neighbor_lists(x, n, c.re_lap + 0.5 * L0)
        grow = np.arange(n, dtype=np.int64)
        rows, cols, vals, _ = pr.ppe_rows(x, np.zeros_like(x), grow, np.ones(n, bool), ip,
                                          ind, c.re_lap, c.m0_lap, n, 0.0, 1.0, True)
        a = sp.csr_matrix((vals, cols, rows), shape=(n, n))
        f = x[:, 0] ** 2 + x[:, 1] ** 2
        assert (a @ f)[0] == pytest.approx(-c.m0_lap, rel=1e-10)
        assert abs(a - a.T).max() < 1e-12 * abs(a).max()          # symmetric, as the MPS form


def test_kernel_ppe_rows_divergence_is_the_kernel_divergence():
    x, rng = _jittered(20)
    c = lattice_constants(L0, 2.1, 2.1)
    u = rng.normal(size=x.shape)
    n = len(x)
    ip, ind = neighbor_lists(x, n, 5 * L0, L0)
    grow = np.arange(n, dtype=np.int64)
    grow[::7] = -1
    solved = grow >= 0
    _, _, _, div = pr.ppe_rows(x, u, grow, solved, ip, ind, c.re_lap, c.m0_lap, n, 0.0, 1.0,
                               True)
    ref = op.divergence_kernel(x, u, ip, ind, c.re_n, c.m0, n)
    np.testing.assert_allclose(div[solved], ref[solved], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("laplacian, re_lap", [("mps", 4.0), ("kernel", 2.1)])
@pytest.mark.parametrize("calibrated", [False, True])
def test_ghost_free_surface_puts_p_zero_half_a_spacing_beyond_the_last_row(laplacian, re_lap,
                                                                           calibrated):
    """[mps] free_surface = "ghost": every row solved, the neighbours missing from its support
    taken at p = 0.  A strip of lattice 20 l0 thick with free upper and lower edges and a
    uniform source s = 1 solves lap p = s with p = 0 on two lines outside it:
    p = -(y - y0)(y1 - y) / 2, a parabola through the rows.  With ghost weight 1 the lines lie
    where the row-reduced strip of ``freesurface.surface_offset`` says (with weight 1: 1.35 l0
    beyond the outer rows with the MPS Laplacian at 4 l0, 1.07 l0 with the kernel one at
    2.1 l0); the calibrated weight (``freesurface.ghost_weight``) puts them half a spacing
    beyond on a thick strip, where the water ends.  The diagonal of
    every row is kappa times the full lattice sum."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    from parmps.freesurface import EDGE_ROWS, SURFACE_OFFSET, full_sum, ghost_weight, surface_offset

    c = lattice_constants(L0, 2.1, re_lap)
    kernel = laplacian == "kernel"
    full = full_sum(re_lap, laplacian, L0)
    kappa = ghost_weight(re_lap, laplacian) if calibrated else 1.0
    m, nx = 20, 81
    offset = surface_offset(kappa, re_lap, laplacian, m)       # the row-reduced strip
    if calibrated:                     # thick strips: the calibration's target
        assert surface_offset(kappa, re_lap, laplacian) == pytest.approx(SURFACE_OFFSET,
                                                                         abs=1e-6)
    norm = c.m0_lap if kernel else c.n0_lap * c.lam
    ii, jj = np.meshgrid(np.arange(nx), np.arange(m + 1), indexing="ij")
    x = np.stack([ii.ravel(), jj.ravel()], axis=1) * L0
    n = len(x)
    solved = (ii.ravel() >= 5) & (ii.ravel() <= nx - 6)     # the strip's ends held at 0
    grow = np.arange(n, dtype=np.int64)
    ip, ind = neighbor_lists(x, n, c.re_lap + 0.5 * L0)
    rows, cols, vals, _ = pr.ppe_rows(x, np.zeros_like(x), grow, solved, ip, ind, c.re_lap,
                                      c.m0_lap if kernel else c.n0_lap, n, 0.0, 1.0, kernel,
                                      full, kappa)
    a = sp.csr_matrix((vals, cols, rows), shape=(n, n))
    d = a.diagonal()[solved]
    assert d.min() == pytest.approx(full, rel=1e-9)                  # interior rows
    assert d.max() <= kappa * full * (1 + 1e-9)                      # edge rows
    p = spsolve(a.tocsc(), np.where(solved, -norm / 4.0, 0.0))
    col = ii.ravel() == nx // 2
    y, pc = x[col, 1], p[col]
    inner = slice(EDGE_ROWS, m + 1 - EDGE_ROWS)                     # past the edge layer
    quad = np.polyfit(y[inner], pc[inner], 2)
    assert np.abs(np.polyval(quad, y) - pc)[inner].max() < 1e-3 * np.abs(pc).max()
    assert quad[0] == pytest.approx(0.5, rel=0.02)                   # p'' = s = 1
    y0, y1 = np.sort(np.roots(quad).real)
    assert -y0 == pytest.approx(offset * L0, abs=0.02 * L0)
    assert y1 - m * L0 == pytest.approx(offset * L0, abs=0.02 * L0)


def test_c1_kernel_and_its_derivative_vanish_at_re():
    """[mps] kernel = "c1": W less its tangent at re; positive and decreasing inside re, W and
    W' zero at re (the paper's W' is -0.85 / re there); kc = 0 is the paper's kernel."""
    from parmps.kernel import KERNEL_TANGENT, weight_derivative
    re, kc = 2.1 * L0, KERNEL_TANGENT["c1"]
    r = np.linspace(0.0, re, 2001)[:-1]
    w1, d1 = weight(r, re, kc), weight_derivative(r, re, kc)
    assert np.all(w1 > 0) and np.all(d1 < 0)
    near = re * (1 - 1e-9)
    assert weight(near, re, kc) == pytest.approx(0.0, abs=1e-8)
    assert weight_derivative(near, re, kc) == pytest.approx(0.0, abs=1e-6 / L0)
    assert weight_derivative(near, re) == pytest.approx(-0.85 / re, rel=1e-6)
    np.testing.assert_array_equal(weight(r, re, 0.0), weight(r, re))
    np.testing.assert_allclose(weight(r, re) - w1, 0.85 * (1 - r / re), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kernel", ["paper", "c1"])
def test_kernel_divergence_across_re(kernel):
    """Two particles, the neighbour moving away at 1 m/s: the kernel divergence of the first as
    the neighbour crosses re jumps by (D / m0) 0.85 / re with the paper's kernel and not at all
    with "c1"; both read div = 1 exactly for u = x on the lattice (m0 from the same kernel)."""
    from parmps.kernel import KERNEL_TANGENT
    kc = KERNEL_TANGENT[kernel]
    c = lattice_constants(L0, kc=kc)
    x = _lattice()
    ip, ind = neighbor_lists(x, 1, c.re_lap)
    u = np.stack([x[:, 0], np.zeros(len(x))], axis=1)
    assert op.divergence_kernel(x, u, ip, ind, c.re_n, c.m0, 1, kc)[0] == pytest.approx(1.0,
                                                                                        rel=1e-10)
    jumps = []
    for r in (c.re_n * (1 - 1e-9), c.re_n * (1 + 1e-9)):
        xp = np.array([[0.0, 0.0], [r, 0.0]])
        up = np.array([[0.0, 0.0], [1.0, 0.0]])
        jumps.append(op.divergence_kernel(xp, up, np.array([0, 1]), np.array([1]), c.re_n, c.m0,
                                          1, kc)[0])
    expected = 2.0 / c.m0 * 0.85 / c.re_n if kernel == "paper" else 0.0
    assert jumps[0] - jumps[1] == pytest.approx(expected, rel=1e-6, abs=1e-4)


@pytest.mark.parametrize("laplacian, re_lap", [("mps", 4.0), ("kernel", 2.1)])
@pytest.mark.parametrize("kernel_shape", ["paper", "c1"])
def test_linear_ghost_makes_a_linear_field_through_the_waters_edge_solve_every_row(
        laplacian, re_lap, kernel_shape):
    """[mps] free_surface = "linear": on a lattice half-plane, p = y_edge - y with the water's
    edge half a spacing above the top row gives a zero residual in every row, the rows next to
    the surface included; the kappa ghost leaves a residual of order the top rows' missing
    weight there (the edge layer that sets still water moving)."""
    from parmps.freesurface import full_sum, ghost_weight, linear_ghost_table
    from parmps.kernel import KERNEL_TANGENT

    kc = KERNEL_TANGENT[kernel_shape]
    c = lattice_constants(L0, 2.1, re_lap, kc=kc)
    kernel = laplacian == "kernel"
    full = full_sum(re_lap, laplacian, L0, kc)
    table = linear_ghost_table(re_lap, laplacian, kc) / np.array([[1.0], [L0]])
    nx, ny = 41, 16
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = np.stack([ii.ravel(), -jj.ravel()], axis=1) * L0             # top row at y = 0
    n = len(x)
    grow = np.arange(n, dtype=np.int64)
    solved = np.ones(n, bool)
    ip, ind = neighbor_lists(x, n, c.re_lap + 0.5 * L0)
    p = 0.5 * L0 - x[:, 1]
    middle = (ii.ravel() >= 8) & (ii.ravel() <= nx - 9) & (jj.ravel() <= ny - 6)
    res = {}
    for name, args in (("linear", (full, 1.0, kc, table)),
                       ("kappa", (full, ghost_weight(re_lap, laplacian, kc), kc))):
        rows, cols, vals, _ = pr.ppe_rows(x, np.zeros_like(x), grow, solved, ip, ind,
                                          c.re_lap, c.m0_lap if kernel else c.n0_lap, n, 0.0,
                                          1.0, kernel, *args)
        r = np.array([vals[rows[i]:rows[i + 1]] @ p[cols[rows[i]:rows[i + 1]]]
                      for i in range(n)])
        res[name] = np.abs(r[middle]).max() / (full * L0)
    assert res["linear"] < 1e-12
    assert res["kappa"] > 1e-3


@pytest.mark.parametrize("kernel_shape", ["paper", "c1"])
def test_ghost_gradient_is_exact_for_a_hydrostatic_field_up_to_the_surface(kernel_shape):
    """[mps] gradient = "ghost": on a lattice half-plane, p = rho g (y_edge - y) with the edge
    half a spacing above the top row reads (0, -rho g) in every row, the surface rows
    included (the plain kernel gradient reads half of it on the top row), and equals the
    kernel gradient wherever the support is full, for any field."""
    from parmps.freesurface import gradient_ghost
    from parmps.kernel import KERNEL_TANGENT

    kc = KERNEL_TANGENT[kernel_shape]
    c = lattice_constants(L0, kc=kc)
    nx, ny = 31, 10
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = np.stack([ii.ravel(), -jj.ravel()], axis=1) * L0             # top row at y = 0
    n = len(x)
    ip, ind = neighbor_lists(x, n, c.re_n + 0.1 * L0)
    rho_g = 9810.0
    p = rho_g * (0.5 * L0 - x[:, 1])
    g = gradient_ghost(x, p, ip, ind, c, n)
    gk = op.gradient_kernel(x, p, ip, ind, c.re_n, c.m0, n, kc)
    middle = (ii.ravel() >= 4) & (ii.ravel() <= nx - 5) & (jj.ravel() <= ny - 4)
    np.testing.assert_allclose(g[middle], np.tile([0.0, -rho_g], (middle.sum(), 1)),
                               atol=1e-9 * rho_g)
    top = middle & (jj.ravel() == 0)
    np.testing.assert_allclose(gk[top, 1], -0.5 * rho_g, rtol=0.05)
    inside = middle & (jj.ravel() >= 3)
    q = np.sin(37.0 * x[:, 0]) * np.cos(23.0 * x[:, 1])                  # any field
    np.testing.assert_allclose(gradient_ghost(x, q, ip, ind, c, n)[inside],
                               op.gradient_kernel(x, q, ip, ind, c.re_n, c.m0, n, kc)[inside],
                               atol=1e-12)


def test_preconditioner_rows_keep_the_short_range_stencil_and_every_row_sum():
    """pperows.weak_dropped at the default [solver] amg_drop: on the lattice an interior row of
    the re = 4 l0 Laplacian (c1 kernel: W(sqrt 2 l0) / W(l0) = 0.60, W(2 l0) / W(l0) = 0.28)
    keeps its diagonal and the 8 neighbours within sqrt 2 l0 of its 45 (44 neighbours within
    4 l0), the compact 9-point stencil; on a jittered arrangement (global columns offset as on
    a second rank) every kept entry is at least amg_drop x its row's largest off-diagonal,
    every dropped one below, and each row sum is unchanged (the dropped entries went to the
    diagonal)."""
    import scipy.sparse as sp

    from parmps.config import MPS, Solver
    from parmps.kernel import KERNEL_TANGENT
    theta = Solver().amg_drop
    kc = KERNEL_TANGENT[MPS().kernel]
    for x, first in ((_lattice(), 0), (_jittered(20)[0], 1000)):
        c = lattice_constants(L0, 2.1, 4.0, kc=kc)
        n = len(x)
        ip, ind = neighbor_lists(x, n, c.re_lap + 0.5 * L0)
        grow = np.arange(n, dtype=np.int64) + first
        rows, cols, vals, _ = pr.ppe_rows(x, np.zeros_like(x), grow, np.ones(n, bool), ip,
                                          ind, c.re_lap, c.n0_lap, n, 0.0, 1.0, kc=kc)
        rp, rc, rv = pr.weak_dropped(rows, cols, vals, first, theta)
        a = sp.csr_matrix((vals, cols - first, rows), shape=(n, n))
        b = sp.csr_matrix((rv, rc - first, rp), shape=(n, n))
        assert np.allclose(np.asarray(a.sum(axis=1)).ravel(), np.asarray(b.sum(axis=1)).ravel(),
                           rtol=0, atol=1e-12 * abs(a).max())
        off = abs(a - sp.diags(a.diagonal())).tocsr()
        big = off.max(axis=1).toarray().ravel()
        kept = (b != 0).toarray() & ~np.eye(n, dtype=bool)
        strong = (off.toarray() >= theta * big[:, None]) & (off.toarray() > 0)
        assert (kept == strong).all()
        assert (b.diagonal() != 0).all()
        if first == 0:
            assert rows[1] - rows[0] >= 1 + len(lattice_offsets(L0, 4.0 * L0)) == 45
            assert rp[1] - rp[0] == 9
            r = np.linalg.norm(x[rc[:rp[1]]] - x[0], axis=1)
            assert r.max() == pytest.approx(np.sqrt(2) * L0)
