"""The projection half of the MPS step (``Simulation.step`` phases 4-6): free surface and
air, the PPE's assembly, the pressure-gradient correction and the optional position
correction.  A mixin of ``parmps.solver.Simulation``, whose state it reads (the case, the
lattice constants, the decomposition's halo through ``_with_halo``, the PPE solver); kept
apart so that each module stays small, with no MPI of its own.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import exact, position
from . import neumann as nm
from . import operators as op
from . import pperows as pr
from .consistent import consistent_rows
from .geometry import BODY, DUMMY, FLUID, WALL, nearest_on_outline
from .mirror import Mirrors, mirrored_support, outline_mirrors


@dataclass
class Local:
    """What the operators read: the owned particles (rows 0 .. n_own - 1) followed by their
    halo copies.  ``x`` and ``u`` are x^n, u^n after the halo phase and x*, u* after the
    prediction; the long neighbour list (indptr, indices) is at x^n, the short one (sp, si)
    at x*."""

    n_own: int
    kind: np.ndarray
    x: np.ndarray
    u: np.ndarray
    grow: np.ndarray                 # global PPE row, -1 outside the PPE (dummies)
    is_ppe: np.ndarray               # owned rows solved in the PPE or on the surface
    n_rows: int                      # owned PPE rows
    first_row: int                   # global number of the first of them
    indptr: np.ndarray = None
    indices: np.ndarray = None
    sp: np.ndarray = None
    air: np.ndarray = None           # solids above the water (Neumann walls), owned + halo
    si: np.ndarray = None
    presence: np.ndarray = None      # pair-weight factor of a solid at the water line, or None


class ProjectionPhases:
    """Phases 4-6 of the step (module docstring); mixed into ``Simulation``."""

    def _free_surface(self, loc: Local) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """n* of the owned rows, their surface flags, and which rows (owned + halo) are solved
        (in the PPE and not on the surface)."""
        lc, mp = self.lc, self.case.mps
        nd, fabs = op.density_asymmetry(loc.x, loc.sp, loc.si, lc.re_n, lc.n0, loc.n_own,
                                        lc.kc)
        lap_rows = loc.is_ppe
        if self.neumann:
            lap_rows = loc.is_ppe & (nm.SOURCE_OF[loc.kind[:loc.n_own]] < 0)
        surf_own = op.surface_flags(nd, fabs, lap_rows, lc.n0, lc.f0, mp.surface_n_low,
                                    mp.surface_n_high, mp.surface_asymmetry)
        free = (lap_rows & ~surf_own if not self.ghost_surface else lap_rows).astype(np.int8)
        if self.neumann:
            free[loc.is_ppe & ~lap_rows] = nm.EXTRAPOLATED
            # the body's wall condition (RigidBody.wall_acceleration: none for a free body)
            self.q_of_kind[BODY] = self.rho * (self.g - self.body.wall_acceleration())
            air = nm.air_solids(loc.x, loc.kind, loc.indptr, loc.indices, lc.re_lap,
                                self.q_of_kind, nm.AIR_DEPTH * self.l0, loc.n_own,
                                self._contact_lift(loc))
            if mp.solids_above_water != "air":      # the tank's solids only: a body keeps it
                air &= loc.kind[:loc.n_own] >= BODY
            free[air] = nm.AIR
            if mp.solids_above_water == "blended":
                phi = nm.presence(loc.x, loc.kind, loc.indptr, loc.indices, lc.re_lap,
                                  self.q_of_kind, self.l0, loc.n_own)
                phi = nm.dummy_presence(loc.x, loc.kind, self._with_halo(presence=phi)[
                    "presence"], loc.indptr, loc.indices, loc.n_own)
                free[phi <= 0.0] = nm.AIR
                loc.presence = self._with_halo(presence=phi)["presence"]
            if mp.dry_solids == "air":      # walls first, then the dummies behind them
                for wall_kinds in (_IS_WALL, ~_IS_WALL):
                    solved = self._with_halo(solved=free)["solved"]
                    dry = nm.dry_solids(loc.x, loc.kind, solved, loc.indptr, loc.indices,
                                        self.re_of_kind, loc.n_own)
                    free[dry & wall_kinds[loc.kind[:loc.n_own]]] = nm.AIR
        solved = self._with_halo(solved=free)["solved"]
        return nd, surf_own, solved

    def _contact_lift(self, loc: Local) -> np.ndarray:
        """Per owned particle, the step from a body solid to the point 0.5 l0 outside the
        body's outline straight out from it (at x*, the body at its new place), where fluid in
        contact sits; 0 elsewhere (``neumann.air_solids``)."""
        lift = np.zeros((loc.n_own, 2))
        solid = loc.kind[:loc.n_own] >= BODY
        if self.case.wedge is None or not solid.any():
            return lift
        outline = self._outline_new()
        xs = loc.x[:loc.n_own][solid]
        foot, depth = nearest_on_outline(xs, outline)
        inside = depth > 1e-9 * self.l0          # (on the outline: no direction, no lift)
        step = foot - xs
        step[inside] *= (1.0 + 0.5 * self.l0 / depth[inside])[:, None]
        lift[solid] = step
        return lift

    def _assemble(self, loc: Local, nd: np.ndarray, solved: np.ndarray) -> np.ndarray:
        """Hand the PPE matrix to the solver and return the right-hand side of its rows.

        Rows are scaled by -n0 lam / (2D) so the matrix holds W sums (SPD, O(n0_lap)).  The
        source is the mixed one of Lee et al. (2011), seed eq. 7:
            (1 - gamma) rho / dt <div u*> - gamma rho / dt^2 (n* - n0) / n0,
        with the divergence named by [mps] divergence, or another [mps] source; gamma is
        [mps] gamma, or dt / tau when [mps] density_relaxation_time (tau) or
        density_relaxation_spacings (tau = k l0 / V_ref) is set, times
        [mps] wall_density_term on wall and body rows.
        """
        lc, mp, dt, n_own = self.lc, self.case.mps, self.dt, loc.n_own
        kernel_lap, (n_lap, lam) = self.kernel_lap, self.lap_norm
        diag_extra = pr.screening_diagonal(self.rho, mp.compressibility, dt, n_lap, lam)
        u_div = loc.u
        if self.neumann:            # the walls' velocity enters through q (parmps.neumann)
            gdt = dt * self.g       # the normal velocity the walls' q already accounts for
            u_div = self._with_halo(u=op.slip_velocity(loc.x, loc.u, loc.kind, FLUID,
                                                       loc.indptr, loc.indices, lc.re_lap,
                                                       n_own, lc.kc, gdt[0], gdt[1]))["u"]
        elif self.free_slip:
            u_div = self._with_halo(u=op.slip_velocity(loc.x, loc.u, loc.kind, FLUID, loc.indptr,
                                                       loc.indices, lc.re_lap, n_own,
                                                       lc.kc))["u"]
        given = (None,) * 4         # rows ppe_rows takes as given: (take, indptr, cols, vals)
        if self.neumann:            # the walls' and dummies' rows: the extrapolation
            loc.air = solved == nm.AIR
            ip2, cols2, vals2, b, take = nm.extrapolation_rows(
                loc.x, loc.kind, loc.grow, solved, loc.indptr, loc.indices, self.re_of_kind,
                self.q_of_kind, n_lap, n_own, lc.kc, loc.presence)
            given = (take, ip2, cols2, vals2)
        ip, cols, vals, div = pr.ppe_rows(loc.x, u_div, loc.grow, solved, loc.indptr,
                                          loc.indices, lc.re_lap, n_lap, n_own, diag_extra,
                                          lc.n0_lap, kernel_lap, *self.ghost, lc.kc,
                                          self.ghost_table, loc.presence, self.fused_div,
                                          *given)
        div = self.divergence(loc.x, u_div, loc.sp, loc.si, lc, n_own, div)
        gamma = self.gamma_of_kind[loc.kind[:n_own]]
        if self.ghost_surface:      # no density term where the support is cut by the surface
            gamma = gamma * self._surface_fade(nd)
            if mp.surface_fade == "sparse":     # nor a divergence measured across air
                div = div * _ramp(nd / lc.n0, mp.sparse_n_low, mp.sparse_n_high)
        src = self.source(div, nd, lc.n0, gamma, self.rho, dt)
        scale = self._row_scale()
        rhs_all = np.where(solved[:n_own] == 1, scale * src, 0.0)
        if self.neumann:
            rhs_all[loc.is_ppe & (nm.SOURCE_OF[loc.kind[:n_own]] >= 0)] = b
        product = None
        if self.exact_w > 0:
            vals = vals * np.repeat(np.where(solved[:n_own] == 1, 1.0 - self.exact_w, 1.0),
                                    np.diff(ip))
            product, extra = exact.operator_factors(
                loc, solved, self.lc, scale * self.exact_w, self.dt * self.g,
                self.rho / self.dt, lambda u: self._with_halo(u=u)["u"],
                self.case.mps.surface_normal)
            rhs_all += extra
        self.ppe.set_operator(loc.n_rows, ip, cols, vals, loc.first_row, product)
        del ip, cols, vals                  # the solver keeps what it needs
        # Only the dummies' rows of the long list are needed after the solve: keep those and
        # drop the rest before hypre builds its hierarchy (the memory peak of the step).
        loc.indptr, loc.indices = pr.rows_of(loc.indptr, loc.indices,
                                             _WALL_OF[self.parts["kind"]] >= 0)
        return rhs_all[loc.is_ppe]

    def _surface_fade(self, nd: np.ndarray) -> np.ndarray:
        """The density term's weight, 0 below surface_n_low n0 to 1 above surface_n_high n0
        (the ghost surfaces: no density term where the support is cut by the surface)."""
        mp = self.case.mps
        return _ramp(nd / self.lc.n0, mp.surface_n_low, mp.surface_n_high)

    def _row_scale(self) -> float:
        """The PPE rows' scale -n0 lam / (2D) (the matrix then holds W sums)."""
        n_lap, lam = self.lap_norm
        return -n_lap * lam / 4.0

    def _correct(self, loc: Local, p_rows: np.ndarray, us: np.ndarray, xs: np.ndarray,
                 surf_own: np.ndarray) -> None:
        """Pressure of every owned particle (dummies extrapolated from their walls), then
        u = u* - dt / rho <grad p> and x = x* + dt (u - u*) for fluid."""
        P, lc, dt, n_own = self.parts, self.lc, self.dt, loc.n_own
        p_own = np.zeros(n_own)
        p_own[loc.is_ppe] = np.maximum(p_rows, 0.0)
        p_grad = p_own
        if self.neumann and self.case.mps.solids_above_water != "air":
            # the gradient reads the tank solids' linear continuation (negative above the
            # water); a body keeps the air rule and its clipped pressure (unclipped at a free
            # hull's moving water line, the pool's pressure collapsed within 0.3 s)
            solid = loc.is_ppe & ((P["kind"] == WALL) | (P["kind"] == DUMMY))
            p_grad = p_own.copy()
            p_grad[solid] = p_rows[solid[loc.is_ppe]]
        p = self._with_halo(p=p_grad)["p"]
        if not self.neumann:        # (Neumann walls and dummies were solved with the fluid)
            if not self.walls_solved:
                rg = self.rho * self.g
                p_own = op.wall_pressure(loc.x, p, loc.kind, FLUID, _IS_WALL, loc.sp, loc.si,
                                         lc.re_n, rg[0], rg[1], n_own, lc.kc)
                p = self._with_halo(p=p_own)["p"]
            p_own = op.dummy_pressure(loc.x, p, loc.kind, _WALL_OF, loc.indptr, loc.indices,
                                      lc.re_lap, self.rho * self.case.fluid.gravity, n_own,
                                      lc.kc)
            p = self._with_halo(p=p_own)["p"]
        sp, si = loc.sp, loc.si
        if self.neumann:            # the solids above the water are not there
            sp, si = nm.without(sp, si, loc.air, n_own)
        xg, presence = loc.x, loc.presence
        mirrors = self._mirrors()
        if mirrors is not None:
            xg, p, sp, si = mirrored_support(loc.x, p, loc.kind, sp, si, mirrors, lc.re_n, n_own)
            if presence is not None:        # the images are all there
                presence = np.r_[presence, np.ones(len(xg) - len(presence))]
        grad = self.gradient(xg, p, sp, si, lc, n_own, self.case.mps.surface_normal, presence)
        fluid_own = P["kind"] == FLUID
        du = np.zeros((n_own, 2))
        du[fluid_own] = -dt / self.rho * grad[fluid_own]
        P["u"] = us + du
        P["x"] = xs + dt * du
        P["p"] = p_own
        P["surface"] = surf_own

    def _mirrors(self) -> Mirrors | None:
        """The wall lines the gradient reads as mirrors ([mps] tank_wall_gradient,
        body_gradient; parmps.mirror), the body at x*; None for none."""
        mp, re = self.case.mps, self.lc.re_n
        out = []
        if mp.tank_wall_gradient == "mirror":
            out.append(self.tank_lines)
        if mp.body_gradient == "mirror" and self.case.wedge is not None:
            out.append(outline_mirrors(self._outline_new(), re, self.q_of_kind[BODY]))
        return sum(out[1:], out[0]) if out else None

    def _position(self, loc: Local, solved: np.ndarray) -> None:
        """The position correction of ``parmps.position`` at x^{n+1}, solved with this step's
        PPE matrix and preconditioner (the short list built at x* covers the correction)."""
        P, lc, n_own, dt = self.parts, self.lc, loc.n_own, self.dt
        x_new = self._with_halo(x=P["x"])["x"]
        nd = op.number_density(x_new, loc.sp, loc.si, lc.re_n, n_own, lc.kc)
        fade = self._surface_fade(nd) if self.ghost_surface else np.ones(n_own)
        src = position.density_source(nd, lc.n0, fade, self.position_f, self.rho, dt,
                                      self.compression_only)
        rhs = np.where(solved[:n_own] == 1, self._row_scale() * src, 0.0)
        # the last step's potential is the initial guess: the crowding sits where it sat
        phi_rows, _ = self.ppe.solve_again(rhs[loc.is_ppe], P["phi"][loc.is_ppe],
                                           self.case.solver.position_rtol)
        phi_own = np.zeros(n_own)
        phi_own[loc.is_ppe] = phi_rows
        P["phi"] = phi_own
        phi = self._with_halo(p=phi_own)["p"]
        sp, si = loc.sp, loc.si
        if self.neumann:
            sp, si = nm.without(sp, si, loc.air, n_own)
        grad = consistent_rows(x_new, phi, sp, si, lc, n_own, repulsion=False,
                               normal=self.case.mps.surface_normal)[0]
        P["x"] = P["x"] + position.displacement(grad, P["kind"] == FLUID, self.rho, dt,
                                                position.MAX_STEP * self.l0)


def _ramp(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """0 at and below lo, 1 at and above hi, linear between."""
    return np.clip((x - lo) / max(hi - lo, 1e-9), 0.0, 1.0)


# For each kind code, the kind of wall a dummy takes its pressure from (-1: not a dummy).
_WALL_OF = np.array([-1, -1, WALL, -1, BODY], np.int64)
# Kinds whose pressure a Neumann wall extrapolates from the fluid ([mps] wall_pressure).
_IS_WALL = np.array([k in (WALL, BODY) for k in range(5)])
