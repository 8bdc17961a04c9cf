"""The PPE rows' hand-over to PETSc allocates each array once at its exact size (issue #16's
memory per particle): ``ppe_rows`` with given rows (the Neumann walls' extrapolation) equals its
own rows with those rows replaced, the in-place split into MPIAIJ blocks puts every entry back
where it was, the weak-entry filter's arrays hold no slack, and ``kernel.interp1`` (the
allocation-free np.interp of the compiled loops) is np.interp bit for bit."""
import numba
import numpy as np
import pytest

from parmps import pperows as pr
from parmps.kernel import interp1, lattice_constants
from parmps.neighbors import neighbor_lists

L0 = 0.01


def _cloud(n=24, seed=5):
    rng = np.random.default_rng(seed)
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    x = np.stack([ii.ravel(), jj.ravel()], axis=1) * L0
    x = x + rng.uniform(-0.2, 0.2, x.shape) * L0
    grow = np.arange(len(x), dtype=np.int64)
    grow[::11] = -1                             # dummies: not rows
    grow[grow >= 0] = np.arange(np.count_nonzero(grow >= 0))
    solved = np.ones(len(x), np.int8)
    solved[::7] = 0                             # free-surface rows: p = 0
    solved[3::13] = 2                           # rows that are not a Laplacian (placeholders)
    return x, grow, solved, rng


def _rows(ip, cols, vals):
    return [(cols[ip[r]:ip[r + 1]].copy(), vals[ip[r]:ip[r + 1]].copy())
            for r in range(len(ip) - 1)]


def test_given_rows_replace_the_flagged_rows_exactly():
    x, grow, solved, rng = _cloud()
    c = lattice_constants(L0)
    n = len(x)
    u = rng.normal(size=x.shape)
    ip, ind = neighbor_lists(x, n, c.re_lap + L0, L0)
    base = pr.ppe_rows(x, u, grow, solved, ip, ind, c.re_lap, c.n0_lap, n, 0.0, 1.0)
    n_rows = len(base[0]) - 1
    take = np.zeros(n_rows, bool)
    take[::4] = True                            # solved, surface and placeholder rows alike
    lengths = rng.integers(1, 9, take.sum())
    ext_ip = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    ext_cols = rng.integers(0, n_rows, ext_ip[-1]).astype(np.int32)
    ext_vals = rng.normal(size=ext_ip[-1])
    got = pr.ppe_rows(x, u, grow, solved, ip, ind, c.re_lap, c.n0_lap, n, 0.0, 1.0,
                      take=take, ext_ip=ext_ip, ext_cols=ext_cols, ext_vals=ext_vals)
    want = _rows(*base[:3])
    e = 0
    for r in np.flatnonzero(take):
        want[r] = (ext_cols[ext_ip[e]:ext_ip[e + 1]], ext_vals[ext_ip[e]:ext_ip[e + 1]])
        e += 1
    rows = _rows(*got[:3])
    assert len(rows) == n_rows
    for (gc, gv), (wc, wv) in zip(rows, want):
        np.testing.assert_array_equal(gc, wc)
        np.testing.assert_array_equal(gv, wv)
    np.testing.assert_array_equal(got[3], base[3])      # the divergence is still formed
    for parts in (base, got):                           # exact size: no slack to cut
        assert len(parts[1]) == len(parts[2]) == parts[0][-1]


def _matrix():
    """The PPE rows (indptr, cols, vals) of ``_cloud`` at rest."""
    x, grow, solved, _ = _cloud()
    c = lattice_constants(L0)
    n = len(x)
    ip, ind = neighbor_lists(x, n, c.re_lap + L0, L0)
    return pr.ppe_rows(x, np.zeros_like(x), grow, solved, ip, ind, c.re_lap, c.n0_lap, n, 0.0,
                       1.0)[:3]


def test_split_in_place_puts_every_entry_back():
    rows, cols, vals = _matrix()
    n_rows = len(rows) - 1
    lo, hi = n_rows // 3, 2 * n_rows // 3       # a middle strip's owned columns
    want = _rows(rows, cols, vals)
    dp, dc, dv, op_, oc, ov = pr.split_rows(rows, cols, vals, lo, hi)
    assert np.shares_memory(dc, cols) and np.shares_memory(dv, vals)   # consumed, not copied
    assert len(oc) > 0 and len(dc) > 0
    for r, (wc, wv) in enumerate(want):
        own = (wc >= lo) & (wc < hi)
        np.testing.assert_array_equal(dc[dp[r]:dp[r + 1]] + lo, wc[own])
        np.testing.assert_array_equal(dv[dp[r]:dp[r + 1]], wv[own])
        np.testing.assert_array_equal(oc[op_[r]:op_[r + 1]], wc[~own])
        np.testing.assert_array_equal(ov[op_[r]:op_[r + 1]], wv[~own])


def test_weak_dropped_arrays_are_exact_and_keep_the_row_sums():
    rows, cols, vals = _matrix()
    rp, rc, rv = pr.weak_dropped(rows, cols, vals, 0, 0.35)
    assert len(rc) == len(rv) == rp[-1] < 0.5 * len(cols)
    sums = np.add.reduceat(vals, rows[:-1])
    np.testing.assert_allclose(np.add.reduceat(rv, rp[:-1]), sums, atol=1e-12 * abs(vals).max())


@numba.njit
def _both(xs, xp, fp):
    out = np.empty_like(xs)
    ref = np.empty_like(xs)
    for i in range(xs.size):
        out[i] = interp1(xs[i], xp, fp)
        ref[i] = np.interp(xs[i], xp, fp)
    return out, ref


@pytest.mark.parametrize("knots", [2, 3, 8, 41])
def test_interp1_is_np_interp_bit_for_bit(knots):
    rng = np.random.default_rng(knots)
    xp = np.sort(rng.uniform(0.0, 1.0, knots))
    fp = rng.normal(size=knots)
    xs = np.concatenate([rng.uniform(-0.2, 1.2, 5000), xp, [np.nan, -np.inf, np.inf]])
    out, ref = _both(xs, xp, fp)
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_array_equal(out, np.interp(xs, xp, fp))


def test_a_nan_position_is_counted_as_it_is_written():
    """A blown-up particle (NaN position) must not make the rows longer than their count: the
    arrays are sized by the counting pass, with no check on the writes."""
    x, grow, solved, _ = _cloud()
    c = lattice_constants(L0)
    n = len(x)
    ip, ind = neighbor_lists(x, n, c.re_lap + L0, L0)
    x[n // 2] = np.nan
    rows, cols, vals, _ = pr.ppe_rows(x, np.zeros_like(x), grow, solved, ip, ind, c.re_lap,
                                      c.n0_lap, n, 0.0, 1.0)
    assert len(cols) == len(vals) == rows[-1]
