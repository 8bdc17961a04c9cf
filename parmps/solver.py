"""The MPS time step (Koshizuka & Oka 1996 with the seed paper's choices), MPI-agnostic.

One step, for the particles this rank owns (halo copies come from the decomposition):
 1. migrate to owning strips (rebalance now and then), number PPE rows, build the halo;
 2. one neighbour list at x^n with radius re_lap + skin, reused for every operator;
 3. prediction u* = u + dt (nu <lap u> + g) for fluid; walls still, body at its velocity;
    x* = x + dt u*; collision guard;
 4. n* (re = 2.1 l0), free surface (number density + asymmetry, Zhang & Wan);
 5. mixed-source PPE (Lee et al. 2011, seed eq. 7) in PETSc, negative pressure clipped to 0;
 6. correction u' = -dt/rho <grad p> ((p_i + p_j) form, eq. 4), u = u* + u', x = x* + dt u';
 7. force on the body F = -sum_k p_k n_k ds_k over its wall particles (n outward, ds the
    boundary length each particle stands for), summed over ranks.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import operators as op
from .config import Case
from .decomp import Decomposition
from .geometry import BODY, FLUID, WALL, build_particles
from .kernel import lattice_constants
from .neighbors import cell_order, neighbor_lists, subset_lists
from .ppe import PressureSolver, log_event


class PhaseClock:
    """Wall time per phase of a step (into a dict), each phase also a PETSc log event named
    MPS<Phase> so that ``-log_view`` shows the same split (the PPE adds PPESetup/PPESolve)."""

    def __init__(self, make_event) -> None:
        self._make = make_event
        self._events: dict = {}
        self._times: dict = {}
        self._open: str | None = None
        self._t0 = 0.0

    def start(self, times: dict, name: str) -> None:
        self._times = times
        ev = self._events.get(name)
        if ev is None:
            ev = self._events[name] = self._make("MPS" + name.title().replace("_", ""))
        self._open, self._t0 = name, time.perf_counter()
        ev.begin()

    def switch(self, name: str) -> None:
        self.stop()
        self.start(self._times, name)

    def stop(self) -> None:
        if self._open is not None:
            self._events[self._open].end()
            self._times[self._open] += time.perf_counter() - self._t0
            self._open = None


class BlowUp(RuntimeError):
    """The state became unphysical (NaN, particle outside the tank); raised on all ranks."""


PHASES = ("migrate", "halo", "neighbors", "predict", "surface", "assemble", "amg_setup",
          "ksp_solve", "correct", "output")


@dataclass
class StepInfo:
    step: int = 0
    t: float = 0.0
    iterations: int = 0
    max_speed: float = 0.0
    fx: float = 0.0
    fy: float = 0.0
    rebalanced: float = 0.0      # imbalance (max / mean) that triggered a rebalance, else 0
    phases: dict = field(default_factory=lambda: dict.fromkeys(PHASES, 0.0))


class Simulation:
    """State and time stepping of one case on one communicator."""

    def __init__(self, case: Case, comm) -> None:
        self.case = case
        d, m = case.domain, case.mps
        self.l0 = d.spacing
        self.lc = lattice_constants(self.l0, m.re_density, m.re_laplacian)
        self.dt = case.time.dt
        self.rho = case.fluid.density
        self.g = np.array([0.0, -case.fluid.gravity])
        cutoff = self.lc.re_lap + m.skin * self.l0
        self.cutoff = cutoff
        self.decomp = Decomposition(comm, halo_width=cutoff + m.skin * self.l0,
                                    bin_width=self.l0)
        self.ppe = PressureSolver(comm, case.solver.rtol, case.solver.max_it,
                                  case.solver.petsc_options)
        self.clock = PhaseClock(log_event)
        self.step_no = 0
        self.t = 0.0
        self.body_ref = np.zeros(2)
        self.body_vel = np.zeros(2)
        self.parts: dict[str, np.ndarray] = {}
        self.bounds_tank = (-(d.wall_layers + d.dummy_layers + 1) * self.l0,
                            d.width + (d.wall_layers + d.dummy_layers + 1) * self.l0,
                            -(d.wall_layers + d.dummy_layers + 1) * self.l0,
                            d.height + 1.0)
        self.origin = (self.bounds_tank[0], self.bounds_tank[2])   # fixed cell grid origin

    # ---- state ----
    def initialise(self) -> None:
        """Build the initial particles on rank 0 and scatter them into balanced strips."""
        dec = self.decomp
        if dec.rank == 0:
            init = build_particles(self.case)
            n = len(init.kind)
            parts = {"gid": np.arange(n, dtype=np.int64), "kind": init.kind,
                     "x": init.x.astype(float), "u": np.zeros((n, 2)), "p": np.zeros(n),
                     "an": init.area_normal, "surface": np.zeros(n, bool)}
            body = init.body
            ref = body.reference if body is not None else np.zeros(2)
            vel = body.velocity if body is not None else np.zeros(2)
            parts["u"][init.kind >= BODY] = vel
        else:
            parts, ref, vel = None, None, None
        self.body_ref, self.body_vel = dec.bcast((ref, vel))
        self.body_ref = np.array(self.body_ref, float)
        parts = dec.bcast(parts) if dec.size > 1 else parts
        self._adopt(parts)

    def _adopt(self, parts: dict[str, np.ndarray]) -> None:
        """Every rank holds all particles once: place the strips and keep ours."""
        dec = self.decomp
        x = parts["x"][:, 0]
        if self.case.parallel.strips == "equal":
            dec.set_equal_strips(0.0, self.case.domain.width)
        else:
            dec.balance(x if dec.rank == 0 else x[:0],
                        _ppe_weight(parts["kind"]) if dec.rank == 0 else np.zeros(0))
        own = dec.owner(x) == dec.rank
        self.parts = {k: v[own] for k, v in parts.items()}

    def settle(self, duration: float) -> int:
        """Let the water settle under gravity with the body held still, then restart the clock
        at t = 0 with the body's velocity restored; returns the number of settling steps."""
        n = int(round(duration / self.dt))
        vel = self.body_vel.copy()
        self.body_vel = np.zeros(2)
        body = self.parts["kind"] >= BODY
        self.parts["u"][body] = 0.0
        ref = self.body_ref.copy()
        for _ in range(n):
            self.step()
        self.body_ref = ref
        self.body_vel = vel
        self.parts["u"][self.parts["kind"] >= BODY] = vel
        self.step_no, self.t = 0, 0.0
        return n

    def set_state(self, parts: dict[str, np.ndarray], step: int, t: float, body_ref: np.ndarray,
                  body_vel: np.ndarray) -> None:
        """Adopt a global state (e.g. from a checkpoint) held identically on every rank."""
        self.step_no, self.t = step, t
        self.body_ref, self.body_vel = np.array(body_ref, float), np.array(body_vel, float)
        self._adopt(parts)

    def global_counts(self) -> dict[str, int]:
        k = self.parts["kind"]
        return {"particles": self.decomp.sum(len(k)),
                "ppe": self.decomp.sum(int(_ppe_weight(k).sum())),
                "fluid": self.decomp.sum(int((k == FLUID).sum()))}

    # ---- one step ----
    def step(self) -> StepInfo:
        info = StepInfo()
        ph = info.phases
        dec, lc, dt, case = self.decomp, self.lc, self.dt, self.case
        mp = case.mps
        clock = self.clock
        clock.start(ph, "migrate")

        # 1. ownership, rows, halo
        if (self.step_no % case.parallel.rebalance_check_every == 0 and dec.size > 1
                and case.parallel.strips == "balanced"):
            w = _ppe_weight(self.parts["kind"])
            imb = dec.imbalance(self.parts["x"][:, 0], w)
            if imb > case.parallel.rebalance_threshold:
                dec.balance(self.parts["x"][:, 0], w)
                dec.rebalances += 1
                info.rebalanced = imb
        self.parts = dec.migrate(self.parts)
        order = cell_order(self.parts["x"], self.parts["gid"], 0.5 * self.cutoff,
                           self.origin)
        if order is not None:
            self.parts = {k: v[order] for k, v in self.parts.items()}
        P = self.parts
        n_own = len(P["gid"])
        is_ppe_own = _ppe_weight(P["kind"]).astype(bool)
        n_rows = int(is_ppe_own.sum())
        offset = dec.exscan(n_rows)
        grow_own = np.full(n_own, -1, np.int64)
        grow_own[is_ppe_own] = offset + np.arange(n_rows)
        clock.switch("halo")
        halo = dec.build_halo({"gid": P["gid"], "kind": P["kind"], "x": P["x"], "u": P["u"],
                               "grow": grow_own})
        kind = np.concatenate([P["kind"], halo["kind"]])
        x = np.concatenate([P["x"], halo["x"]])
        u = np.concatenate([P["u"], halo["u"]])
        grow = np.concatenate([grow_own, halo["grow"]])
        clock.switch("neighbors")

        # 2. neighbour list at x^n
        indptr, indices = neighbor_lists(x, n_own, self.cutoff, self.l0, self.origin)
        clock.switch("predict")

        # 3. prediction
        fluid_own = P["kind"] == FLUID
        body_own = P["kind"] >= BODY
        lap_u = op.laplacian(x, u, indptr, indices, lc.re_lap, lc.n0_lap, lc.lam, n_own)
        us = P["u"].copy()
        us[fluid_own] += dt * (case.fluid.viscosity * lap_u[fluid_own] + self.g)
        us[body_own] = self.body_vel
        xs = P["x"] + dt * us
        moved = float(np.abs(dt * us).max()) if n_own else 0.0
        if dec.max(moved) > 0.5 * mp.skin * self.l0:
            raise BlowUp(f"a particle moved {dec.max(moved):.3g} m in one step, more than half "
                         f"the neighbour skin ({0.5 * mp.skin * self.l0:.3g} m): velocity "
                         "blow-up or dt too large")
        hv = dec.refresh({"x": xs, "u": us})
        x = np.concatenate([xs, hv["x"]])
        u = np.concatenate([us, hv["u"]])
        # short list for the re_n operators at x*, with a margin for the collision's nudge
        sp, si = subset_lists(x, indptr, indices, n_own, lc.re_n + 0.25 * self.l0)
        if mp.collision_distance > 0:
            movable = kind == FLUID
            du = op.collision(x, u, movable, sp, si, mp.collision_distance * self.l0,
                              mp.collision_restitution, n_own)
            us += du
            xs += dt * du
            hv = dec.refresh({"x": xs, "u": us})
            x = np.concatenate([xs, hv["x"]])
            u = np.concatenate([us, hv["u"]])
        clock.switch("surface")

        # 4. number density and free surface
        nd, fabs = op.density_asymmetry(x, sp, si, lc.re_n, lc.n0, n_own)
        surf_own = op.surface_flags(nd, fabs, is_ppe_own, lc.n0, lc.f0, mp.surface_n_low,
                                    mp.surface_n_high, mp.surface_asymmetry)
        solved_own = is_ppe_own & ~surf_own
        hs = dec.refresh({"solved": solved_own})
        solved = np.concatenate([solved_own, hs["solved"]])
        clock.switch("assemble")

        # 5. PPE: rows scaled by -n0 lam / (2D) so the matrix holds W sums (SPD, O(n0_lap)).
        # The rows come with the MPS div u* at the Laplacian's radius (same pairs), the default;
        # the kernel divergence pairs with the kernel gradient (see parmps/stability.py).
        diag_extra = op.screening_diagonal(self.rho, mp.compressibility, dt, lc.n0_lap, lc.lam)
        ip, cols, vals, div = op.ppe_rows(x, u, grow, solved, indptr, indices, lc.re_lap,
                                          lc.n0_lap, n_own, diag_extra, lc.n0_lap)
        if mp.divergence == "density":
            div = op.divergence(x, u, sp, si, lc.re_n, lc.n0, n_own)
        elif mp.divergence == "kernel":
            div = op.divergence_kernel(x, u, sp, si, lc.re_n, lc.m0, n_own)
        g = mp.gamma
        src = ((1 - g) * self.rho / dt * div
               - g * self.rho / dt ** 2 * (nd - lc.n0) / lc.n0)
        scale = -lc.n0_lap * lc.lam / 4.0
        rhs_all = np.where(solved_own, scale * src, 0.0)
        self.ppe.set_operator(n_rows, ip, cols, vals)
        del ip, cols, vals                  # the solver keeps what it needs
        # Only the dummies' rows of the long list are needed after the solve: keep those and
        # drop the rest before hypre builds its hierarchy (the memory peak of the step).
        indptr, indices = op.rows_of(indptr, indices, _WALL_OF[P["kind"]] >= 0)
        clock.stop()
        p_rows, st = self.ppe.solve(rhs_all[is_ppe_own], P["p"][is_ppe_own])
        ph["amg_setup"] += st.setup_s
        ph["ksp_solve"] += st.solve_s
        clock.start(ph, "correct")
        p_own = np.zeros(n_own)
        p_own[is_ppe_own] = np.maximum(p_rows, 0.0)
        hp = dec.refresh({"p": p_own})
        p = np.concatenate([p_own, hp["p"]])
        p_own = op.dummy_pressure(x, p, kind, _WALL_OF, indptr, indices, lc.re_lap,
                                  self.rho * case.fluid.gravity, n_own)
        hp = dec.refresh({"p": p_own})
        p = np.concatenate([p_own, hp["p"]])

        # 6. correction
        use = np.ones(len(kind), np.bool_)
        if mp.gradient == "kernel":
            grad = op.gradient_kernel(x, p, use, sp, si, lc.re_n, lc.m0, n_own)
        else:
            grad = (op.gradient_min if mp.gradient == "min" else op.gradient_sym)(
                x, p, use, sp, si, lc.re_n, lc.n0, n_own)
        du = np.zeros((n_own, 2))
        du[fluid_own] = -dt / self.rho * grad[fluid_own]
        P["u"] = us + du
        P["x"] = xs + dt * du
        P["p"] = p_own
        P["surface"] = surf_own

        # 7. body and force
        self.body_ref = self.body_ref + dt * self.body_vel
        f_loc = -(p_own[:, None] * P["an"]).sum(axis=0) if n_own else np.zeros(2)
        fx, fy = dec.sum(float(f_loc[0])), dec.sum(float(f_loc[1]))
        speed = np.hypot(P["u"][fluid_own, 0], P["u"][fluid_own, 1])
        vmax = dec.max(float(speed.max()) if speed.size else 0.0)
        self._check_state(P, fluid_own, vmax)
        self.step_no += 1
        self.t = self.step_no * dt
        clock.stop()
        info.step, info.t, info.iterations = self.step_no, self.t, st.iterations
        info.max_speed, info.fx, info.fy = vmax, fx, fy
        return info

    def _check_state(self, P, fluid_own, vmax: float) -> None:
        x0, x1, y0, y1 = self.bounds_tank
        xf = P["x"][fluid_own]
        bad_nan = not (np.isfinite(P["x"]).all() and np.isfinite(P["u"]).all()
                       and np.isfinite(P["p"]).all())
        out = int(((xf[:, 0] < x0) | (xf[:, 0] > x1) | (xf[:, 1] < y0) | (xf[:, 1] > y1)).sum())
        nan_any = self.decomp.any(bad_nan)
        out_tot = self.decomp.sum(out)
        if nan_any or not math.isfinite(vmax):
            raise BlowUp("NaN in particle positions, velocities or pressure")
        if out_tot:
            raise BlowUp(f"{out_tot} fluid particle(s) left the tank")

    def gather(self) -> dict[str, np.ndarray] | None:
        P = self.parts
        return self.decomp.gather({k: P[k] for k in ("gid", "kind", "x", "u", "p", "surface",
                                                     "an")})

    def destroy(self) -> None:
        self.ppe.destroy()


# For each kind code, the kind of wall a dummy takes its pressure from (-1: not a dummy).
_WALL_OF = np.array([-1, -1, WALL, -1, BODY], np.int64)


def _ppe_weight(kind: np.ndarray) -> np.ndarray:
    """1 for particles whose pressure is solved (fluid, tank wall, body wall), else 0."""
    return ((kind == FLUID) | (kind == WALL) | (kind == BODY)).astype(np.float64)
