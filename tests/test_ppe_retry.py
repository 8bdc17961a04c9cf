"""The PPE solve's second chance: a hierarchy that was not built on this step's matrix (the one
of its strong entries, [solver] amg_drop, or an earlier step's) can fail where one built on
the matrix itself converges (45 deg, 5 mm, dt 0.4 ms, 2 ranks, step 241: 868 iterations
against 10); the solve then runs once more with the full matrix's hierarchy."""
import numpy as np
import scipy.sparse as sp

from parmps.ppe import PressureSolver


def _poisson(m: int) -> sp.csr_matrix:
    """The 5-point Laplacian of an m x m grid with p = 0 beyond its edges (SPD)."""
    one = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(m, m))
    return (sp.kron(sp.identity(m), one) + sp.kron(one, sp.identity(m))).tocsr()


def _solver(comm, A):
    s = PressureSolver(comm, rtol=1e-10, max_it=40, options={"ksp_type": "fgmres"}, drop=0.35)
    s.set_operator(A.shape[0], A.indptr.copy(), A.indices.copy(), A.data.copy(), 0)
    return s


def test_a_solve_that_fails_on_a_foreign_hierarchy_is_solved_again_on_the_full_matrix(
        comm_self):
    from petsc4py import PETSc
    A = _poisson(40)
    b = np.random.default_rng(3).standard_normal(A.shape[0])
    s = _solver(comm_self, A)
    try:
        p, st = s.solve(b, np.zeros_like(b))
        assert st.reason > 0 and not st.retried      # the strong entries' hierarchy suffices
        # a preconditioning matrix of another operator (the identity): 40 iterations of
        # FGMRES on it leave the residual far above 1e-10, so the first solve fails
        s.set_operator(A.shape[0], A.indptr.copy(), A.indices.copy(), A.data.copy(), 0)
        s.P.destroy()
        n = A.shape[0]
        s.P = PETSc.Mat().createAIJ(size=(n, n), csr=(np.arange(n + 1, dtype=PETSc.IntType),
                                                      np.arange(n, dtype=PETSc.IntType),
                                                      np.ones(n)), comm=comm_self)
        s.P.assemble()
        q, st = s.solve(b, np.zeros_like(b))
        assert st.retried and st.reason > 0
        assert st.iterations > 40                      # the failed attempt's are counted
        assert np.linalg.norm(A @ q - b) < 1e-9 * np.linalg.norm(b)
        np.testing.assert_allclose(q, p, rtol=1e-7, atol=1e-9 * np.abs(p).max())
    finally:
        s.destroy()
