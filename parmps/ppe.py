"""The pressure Poisson equation in PETSc: the only module that imports petsc4py.

Each rank passes the CSR rows of its owned PPE particles with global column numbers (from the
neighbour pairs, see ``pperows.ppe_rows``); the matrix is an AIJ matrix created with these
ownership sizes and preallocated exactly from the rows, so assembly needs no off-process
insertion.  KSP (CG by default) with hypre BoomerAMG solves it; every option lives under the
prefix ``ppe_`` and can come from the case file ([solver] petsc_options) or the command line
(``-ppe_ksp_monitor``, ``-ppe_ksp_type gmres``), the command line winning.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

from .pperows import split_rows, weak_dropped

PREFIX = "ppe_"

# Defaults chosen for the wide (re = 4 l0, ~50 neighbours) MPS Laplacian stencil in 2D.
DEFAULT_OPTIONS = {
    "ksp_type": "cg",
    "pc_type": "hypre",
    "pc_hypre_type": "boomeramg",
    "pc_hypre_boomeramg_coarsen_type": "HMIS",
    "pc_hypre_boomeramg_interp_type": "ext+i",
    "pc_hypre_boomeramg_P_max": "4",
    "pc_hypre_boomeramg_strong_threshold": "0.5",
    "pc_hypre_boomeramg_agg_nl": "1",      # aggressive coarsening on the first level: the
                                           # set-up and each V-cycle cost 40 % less here
    "ksp_norm_type": "unpreconditioned",
}

_initialised = False
_command_line: set[str] = set()     # option names PETSc was started with: they win
_ours: set[str] = set()             # option names set_options put there last


def init_petsc(argv: list[str] | None = None) -> None:
    """Initialise petsc4py once, with PETSc options from the command line (e.g. -log_view)."""
    global _initialised
    if _initialised:
        return
    import petsc4py
    petsc4py.init([sys.argv[0]] + list(argv or []))
    from petsc4py import PETSc
    _command_line.update(PETSc.Options().getAll())   # (hasName would count as a use)
    _initialised = True


def set_options(options: dict | None = None) -> None:
    """Put DEFAULT_OPTIONS and the case's [solver] petsc_options into PETSc's options database
    under PREFIX; an option given on the command line wins.  A later call (another case in the
    same process) replaces what an earlier one put there."""
    init_petsc()
    from petsc4py import PETSc

    opts = PETSc.Options()
    wanted = {PREFIX + k: v for k, v in {**DEFAULT_OPTIONS,
                                         **{k: str(v) for k, v in (options or {}).items()}
                                         }.items()}
    for name in _ours - set(wanted):
        opts.delValue(name)
    _ours.clear()
    for name, val in wanted.items():
        if name not in _command_line:
            opts[name] = val
            _ours.add(name)


def check_options() -> str | None:
    """Configure a KSP from the options under PREFIX on a tiny matrix on this process alone
    (no communication) and set it up; return one line naming the option PETSc rejects (an
    unknown KSP / PC type, a malformed value), or None if it accepts them all."""
    init_petsc()
    from petsc4py import PETSc

    opts = PETSc.Options()
    ours = {k: v for k, v in opts.getAll().items() if k.startswith(PREFIX)}
    if _configure_fails(PETSc) is None:
        return None
    # Find the culprit: start from none of ours and add them back one at a time.
    for k in ours:
        opts.delValue("-" + k)
    culprit, code = None, 0
    try:
        for k, v in ours.items():
            opts.setValue("-" + k, v)
            code = _configure_fails(PETSc)
            if code is not None:
                culprit = f"-{k} {v}".rstrip()
                break
    finally:
        for k, v in ours.items():
            opts.setValue("-" + k, v)
    what = "unknown type" if code == 86 else f"invalid value (PETSc error {code})"
    if culprit is None:
        return "PETSc options under ppe_: PETSc rejects their combination"
    return (f"PETSc option {culprit} ([solver] petsc_options or the command line): {what}; "
            "see the PETSc KSP / PC manual pages for the allowed values")


def _configure_fails(PETSc) -> int | None:
    """Error code of configuring and setting up a KSP on a 2 x 2 SPD matrix, None if fine."""
    A = PETSc.Mat().createAIJ([2, 2], nnz=2, comm=PETSc.COMM_SELF)
    ksp = None
    PETSc.Sys.pushErrorHandler("ignore")
    try:
        A.setValues([0, 1], [0, 1], [[2.0, -1.0], [-1.0, 2.0]])
        A.assemble()
        ksp = PETSc.KSP().create(PETSc.COMM_SELF)
        ksp.setOptionsPrefix(PREFIX)
        ksp.setOperators(A)
        ksp.setFromOptions()
        ksp.setUp()
        return None
    except PETSc.Error as exc:
        return int(exc.ierr)
    finally:
        PETSc.Sys.popErrorHandler()
        if ksp is not None:
            ksp.destroy()
        A.destroy()


def unused_options() -> list[str]:
    """Options set (command line or case file) that nothing has used so far, as "-name value"
    (PETSc's PetscOptionsLeftGet, what -options_left prints); [] if that cannot be asked."""
    import ctypes
    import ctypes.util

    init_petsc()
    from petsc4py import PETSc
    lib = None
    for name in ("libpetsc_real.so.3.18", ctypes.util.find_library("petsc_real"),
                 ctypes.util.find_library("petsc"), "libpetsc.so"):
        if name:
            try:
                lib = ctypes.CDLL(name)
                break
            except OSError:
                continue
    if lib is None or not hasattr(lib, "PetscOptionsLeftGet"):
        return []
    int_t = ctypes.c_int64 if np.dtype(PETSc.IntType).itemsize == 8 else ctypes.c_int32
    n = int_t(0)
    names = ctypes.POINTER(ctypes.c_char_p)()
    values = ctypes.POINTER(ctypes.c_char_p)()
    args = (None, ctypes.byref(n), ctypes.byref(names), ctypes.byref(values))
    if lib.PetscOptionsLeftGet(*args) != 0:
        return []
    left = [f"-{names[i].decode()} {(values[i] or b'').decode()}".rstrip()
            for i in range(n.value)]
    lib.PetscOptionsLeftRestore(*args)
    return left


def log_event(name: str):
    """A PETSc log event (begin()/end(); listed by -log_view)."""
    init_petsc()
    from petsc4py import PETSc
    return PETSc.Log.Event(name)


class SolveError(RuntimeError):
    """The PPE did not converge; raised on every rank together (the reason is collective)."""


@dataclass
class SolveStats:
    iterations: int = 0
    position_iterations: int = 0  # the second solve's (``solve_again``), if there was one
    reason: int = 0
    setup_s: float = 0.0
    solve_s: float = 0.0
    rebuilt: bool = True          # a new preconditioner hierarchy was built for this solve
    retried: bool = False         # failed on the weak-dropped or reused hierarchy, then
                                  # solved again with one built on the full matrix


class _Reused:
    """PETSc python PC: an earlier step's preconditioner applied through the row permutation
    between that step's numbering and this one's (y = S^T M_old^-1 S x)."""

    def __init__(self, pc_old, scatter, x_old, y_old) -> None:
        self.pc_old, self.scatter, self.x_old, self.y_old = pc_old, scatter, x_old, y_old

    def apply(self, pc, x, y) -> None:
        from petsc4py import PETSc
        self.scatter.scatter(x, self.x_old, PETSc.InsertMode.INSERT_VALUES,
                             PETSc.ScatterMode.FORWARD)
        self.pc_old.apply(self.x_old, self.y_old)
        self.scatter.scatter(self.y_old, y, PETSc.InsertMode.INSERT_VALUES,
                             PETSc.ScatterMode.REVERSE)


class PressureSolver:
    """Builds each step's matrix and solves it; the preconditioner (BoomerAMG hierarchy) of a
    step is reused for up to ``reuse`` steps.

    Reuse: the matrix changes little from one step to the next, but particles are renumbered
    (cell order, migration), so an old hierarchy is applied through the permutation from the
    rows of this step to the rows it was built for (``solve``'s ``rows`` and ``ref_rows``, the
    global row each particle has now and had then).  It is rebuilt after ``reuse`` steps, when
    a solve needs more than REBUILD_EXTRA iterations beyond the fresh hierarchy's first solve,
    after ``invalidate`` (restart, checkpoint: so a restarted run repeats the uninterrupted one
    bit for bit) and whenever a row has no earlier counterpart.  Cost: the old matrix and its
    hierarchy stay in memory between rebuilds."""

    REBUILD_EXTRA = 2

    def __init__(self, comm, rtol: float, max_it: int, options: dict | None = None,
                 reuse: int = 1, drop: float = 0.0) -> None:
        init_petsc()
        from petsc4py import PETSc
        self.PETSc = PETSc
        self.comm = comm
        set_options(options)
        self.rtol, self.max_it = rtol, max_it
        self.atol = 1e-50          # absolute tolerance on the residual's 2-norm (Pa x W sums)
        self.reuse = max(1, int(reuse))
        # [solver] amg_drop: 0 builds the hierarchy on A itself, and so does CG
        self.drop = float(drop) if _krylov_takes_any_preconditioner(PETSc) else 0.0
        self.ksp = None
        self.A = None
        self.P = None              # the preconditioner's matrix (None: A)
        self._csr = None
        self._old = None           # (ksp, A, csr, x, y) of the hierarchy being reused
        self._pending = None       # (stats, reused, scatter) of a solve(keep=True)
        self._age = 0
        self._its0 = 0
        self._stale = True
        self.ev_assemble = log_event("PPEAssemble")
        self.ev_setup = log_event("PPESetup")
        self.ev_solve = log_event("PPESolve")

    def invalidate(self) -> None:
        """Build a fresh hierarchy at the next solve (collective by construction: call it on
        every rank at the same step)."""
        self._stale = True

    def set_operator(self, n_local: int, indptr: np.ndarray, cols: np.ndarray,
                     vals: np.ndarray, first_row: int, product: tuple | None = None) -> None:
        """Assemble this step's matrix from this rank's n_local CSR rows (global columns);
        ``first_row`` is the global number of the first of them (the caller numbered them).
        ``product`` (D, M, G rows), each (indptr, cols, vals) with global columns, adds
        D M G to it: D with n_local rows and 2 n_local columns here, M 2 n_local square, G
        with 2 n_local rows (``parmps.exact``); rows held by other ranks come through PETSc.

        The arrays are taken in place and kept alive here until the matrix is released, so
        the caller need not keep them."""
        self.ev_assemble.begin()
        self._release()
        if product is not None:
            self._set_product(n_local, indptr, cols, vals, product)
            self.ev_assemble.end()
            return
        # the preconditioner's rows first: on several ranks _aij splits the rows in place
        short = weak_dropped(indptr, cols, vals, first_row, self.drop) if self.drop > 0 else None
        self.A, self._csr = self._aij(n_local, (indptr, cols, vals), first_row)
        if short is not None:
            self.P, self._pcsr = self._aij(n_local, short, first_row)
        self.ev_assemble.end()

    def _aij(self, n_local: int, csr: tuple, first_row: int):
        """(matrix, the arrays it holds in place) from a rank's CSR rows with global columns.
        PETSc takes the arrays in place (far cheaper than setting values row by row); on
        several ranks as the owned-column block plus the rest, split in place (``csr`` is
        consumed: its arrays hold the owned block after)."""
        PETSc = self.PETSc
        csr = tuple(np.ascontiguousarray(a, dtype=t) for a, t in
                    zip(csr, (PETSc.IntType, PETSc.IntType, PETSc.ScalarType)))
        if self.comm.size > 1:
            dp, dc, dv, opp, oc, ov = split_rows(*csr, first_row, first_row + n_local)
            csr = ((dp, dc, dv), (opp, oc, ov))
        A = PETSc.Mat().createAIJWithArrays(size=((n_local, None), (n_local, None)), csr=csr,
                                            comm=self.comm)
        A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        A.assemble()
        return A, csr

    def _set_product(self, n_local: int, indptr: np.ndarray, cols: np.ndarray,
                     vals: np.ndarray, product: tuple) -> None:
        """self.A = the rows (indptr, cols, vals) + D G (``set_operator``)."""
        PETSc, comm = self.PETSc, self.comm

        def aij(rows, size):
            ip, c, v = rows
            return PETSc.Mat().createAIJ(size=size, csr=(ip.astype(PETSc.IntType),
                                                         c.astype(PETSc.IntType),
                                                         np.asarray(v, PETSc.ScalarType)),
                                         comm=comm)
        d_rows, m_rows, g_rows = product
        L = aij((indptr, cols, vals), ((n_local, None), (n_local, None)))
        D = aij(d_rows, ((n_local, None), (2 * n_local, None)))
        M = aij(m_rows, ((2 * n_local, None), (2 * n_local, None)))
        G = aij(g_rows, ((2 * n_local, None), (n_local, None)))
        DM = None
        try:
            DM = D.matMult(M)
            A = DM.matMult(G)
            A.axpy(1.0, L, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
        finally:
            for m in (L, D, M, G, DM):
                if m is not None:
                    m.destroy()
        self.A = A

    def solve(self, rhs: np.ndarray, guess: np.ndarray, rows: np.ndarray | None = None,
              ref_rows: np.ndarray | None = None,
              keep: bool = False) -> tuple[np.ndarray, SolveStats]:
        """Solve A p = rhs with the operator of ``set_operator``; returns (p_local, stats).

        ``rows``: the global row of each local row; ``ref_rows``: the global row the same
        particle had when the current hierarchy was built (-1: none), both only needed for
        reuse.  Without reuse the matrix, the KSP and its hierarchy are released afterwards;
        ``keep`` defers that to ``solve_again`` (a second right-hand side, same operator)."""
        PETSc = self.PETSc
        st = SolveStats()
        A = self.A
        b = A.createVecRight()
        b.array[:] = rhs
        x = A.createVecRight()
        x.array[:] = guess
        t1 = time.perf_counter()
        self.ev_setup.begin()
        # every condition is the same on every rank, so every rank takes the same branch
        reuse = (self.reuse > 1 and self._old is not None and not self._stale
                 and self._age < self.reuse)
        if reuse:        # a row without a counterpart on any rank: rebuild everywhere
            missing = rows is None or ref_rows is None or bool(np.any(ref_rows < 0))
            flag = np.array([int(missing)], np.int64)
            self.comm.Allreduce(flag.copy(), flag)      # default op: sum (a buffer, no pickle)
            reuse = not flag[0]
        scatter = None
        if reuse:
            old_ksp, _, _, x_old, y_old = self._old
            scatter = PETSc.Scatter().create(
                x, PETSc.IS().createGeneral(rows.astype(PETSc.IntType), comm=self.comm),
                x_old, PETSc.IS().createGeneral(ref_rows.astype(PETSc.IntType),
                                                comm=self.comm))
            ksp = self.ksp = self._new_ksp()
            ksp.setOperators(A)
            pc = ksp.getPC()
            pc.setType(PETSc.PC.Type.PYTHON)
            pc.setPythonContext(_Reused(old_ksp.getPC(), scatter, x_old, y_old))
            ksp.setUp()
        else:
            self._drop_old()
            ksp = self.ksp = self._new_ksp()
            ksp.setOperators(A, A if self.P is None else self.P)
            ksp.setUp()
        self.ev_setup.end()
        t2 = time.perf_counter()
        self.ev_solve.begin()
        ksp.solve(b, x)
        st.iterations = ksp.getIterationNumber()
        st.reason = int(ksp.getConvergedReason())
        if st.reason < 0 and (reuse or self.P is not None):
            # The hierarchy was not built on this matrix (an earlier step's, or the one of its
            # strong entries, [solver] amg_drop) and failed it: 45 deg, 5 mm, dt 0.4 ms on
            # 2 ranks, step 241, needed 868 iterations with the dropped one, 10 with the full
            # matrix's.  Once more from the same guess with a hierarchy built on A itself; the
            # reason is global, so every rank retries.
            if reuse:               # break the python PC's cycle before dropping it
                ksp.getPC().setType(PETSc.PC.Type.NONE)
            ksp.destroy()
            ksp = self.ksp = self._new_ksp()
            ksp.setOperators(A, A)
            x.array[:] = guess
            ksp.solve(b, x)
            st.iterations += ksp.getIterationNumber()
            st.reason = int(ksp.getConvergedReason())
            st.retried = True
        self.ev_solve.end()
        t3 = time.perf_counter()
        st.rebuilt = not reuse or st.retried
        p = x.array.copy()
        b.destroy()
        x.destroy()
        st.setup_s, st.solve_s = t2 - t1, t3 - t2
        if keep and st.reason >= 0:
            self._pending = (st, reuse, scatter)
            return p, st
        self._done(st, reuse, scatter)
        return p, st

    def solve_again(self, rhs: np.ndarray, guess: np.ndarray,
                    rtol: float | None = None) -> tuple[np.ndarray, int]:
        """A second right-hand side with the operator and preconditioner of the last
        ``solve(keep=True)`` (to relative tolerance ``rtol``, default the first solve's), then
        that solve's clean-up; returns (solution, iterations)."""
        st, reuse, scatter = self._pending
        self._pending = None
        if rtol is not None:
            self.ksp.setTolerances(rtol=rtol, atol=self.atol, max_it=self.max_it)
        b = self.A.createVecRight()
        b.array[:] = rhs
        x = self.A.createVecRight()
        x.array[:] = guess
        t0 = time.perf_counter()
        self.ev_solve.begin()
        self.ksp.solve(b, x)
        self.ev_solve.end()
        st.solve_s += time.perf_counter() - t0
        its, reason = self.ksp.getIterationNumber(), int(self.ksp.getConvergedReason())
        st.position_iterations = its
        q = x.array.copy()
        b.destroy()
        x.destroy()
        self._done(st, reuse, scatter)
        if reason < 0:
            self._stale = True
            raise SolveError(f"second PPE solve (position correction) diverged (KSP reason "
                             f"{reason}: {_reason_name(self.PETSc, reason)}) after {its} "
                             "iterations")
        return q, its

    def _done(self, st: SolveStats, reuse: bool, scatter) -> None:
        """After the last solve with this step's operator: keep or release it; raises
        SolveError if the solve diverged."""
        PETSc, ksp = self.PETSc, self.ksp
        if scatter is not None:
            # drop the python context first: it and the PC reference each other, which would
            # keep this step's PC, matrix and CSR arrays alive until Python's cycle collector
            ksp.getPC().setType(PETSc.PC.Type.NONE)
            scatter.destroy()
        if reuse:
            self._age += 1
            if st.iterations > self._its0 + self.REBUILD_EXTRA:
                self._stale = True           # global: the iteration count is
            self._release()
        elif self.reuse > 1:
            # keep this step's KSP (its hierarchy) and matrix for the next steps
            self._old = (self.ksp, self.A, (self._csr, self.P, self._pcsr),
                         self.A.createVecRight(), self.A.createVecRight())
            self.ksp, self.A, self._csr, self.P, self._pcsr = None, None, None, None, None
            self._age, self._its0, self._stale = 1, st.iterations, False
        else:
            self._release()
        if st.reason < 0:
            self._stale = True
            raise SolveError(f"PPE solve diverged (KSP reason {st.reason}: "
                             f"{_reason_name(self.PETSc, st.reason)}) after {st.iterations} "
                             "iterations")

    def _new_ksp(self):
        """A KSP configured from the options database (prefix ppe_).  A fresh one per solve
        costs well under a millisecond and, unlike KSPReset, leaves no state behind in any
        preconditioner (GAMG keeps its coarse solver's sizes across a reset)."""
        ksp = self.PETSc.KSP().create(comm=self.comm)
        ksp.setOptionsPrefix(PREFIX)
        ksp.setTolerances(rtol=self.rtol, atol=self.atol, max_it=self.max_it)
        ksp.setInitialGuessNonzero(True)
        ksp.setFromOptions()
        return ksp

    def _drop_old(self) -> None:
        if self._old is not None:
            ksp, A, (_, P, _), xo, yo = self._old
            for obj in (xo, yo, ksp, A, P):
                if obj is not None:
                    obj.destroy()
            self._old = None

    def _release(self) -> None:
        """Drop this step's solver, its preconditioner's data and the matrix (collective)."""
        if self.ksp is not None:
            self.ksp.destroy()
            self.ksp = None
        if self.P is not None:
            self.P.destroy()
            self.P = None
            self._pcsr = None
        if self.A is not None:
            self.A.destroy()
            self.A = None
            self._csr = None

    def destroy(self) -> None:
        self._release()
        self._drop_old()


def _krylov_takes_any_preconditioner(PETSc) -> bool:
    """False for CG: the dropped rows are not symmetric (a pair can be weak in one row and
    strong in the other), and CG with a non-symmetric preconditioner can stall.  The
    matrices CG gets (walls without Neumann rows) keep the hierarchy on A itself."""
    ksp_type = PETSc.Options().getString(PREFIX + "ksp_type", "cg")
    return ksp_type not in ("cg", "pipecg", "cr", "minres", "symmlq")


def _reason_name(PETSc, reason: int) -> str:
    for name in dir(PETSc.KSP.ConvergedReason):
        if not name.startswith("_") and getattr(PETSc.KSP.ConvergedReason, name) == reason:
            return name
    return "unknown"
