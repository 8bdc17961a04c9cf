"""The MPS time step (Koshizuka & Oka 1996 with the seed paper's choices), MPI-agnostic.

One step, for the particles this rank owns (halo copies come from the decomposition), as the
phases of ``Simulation.step``:
 1. own: migrate to the owning part (rebalance now and then), number the PPE rows;
    halo: copies of the neighbouring parts' particles;
 2. neighbours: one list at x^n with radius re_lap + skin, reused for every operator;
 3. predict: u* = u + dt (nu <lap u> + g) for fluid, walls still, body at its velocity;
    x* = x + dt u*; collision guard;
 4. surface: n* (re = 2.1 l0), free-surface flags (Zhang & Wan), solids in the air;
 5. assemble + solve: the mixed-source PPE (Lee et al. 2011, seed eq. 7) in PETSc, negative
    pressure clipped to 0, with the walls as [mps] wall_pressure says;
 6. correct: u = u* - dt/rho <grad p>, x = x* + dt (u - u*), the gradient and the source's
    divergence chosen by name ([mps] gradient / divergence, ``parmps.schemes``); an optional
    position correction (``parmps.position``);
 6b. shift (if [mps] shifting > 0): fluid moved down grad C (``parmps.shifting``);
 7. body: F = -sum_k p_k n_k ds_k on the body's outline, summed over ranks; the body moves.
Phases 4-6 live in ``parmps.projection`` (a mixin of ``Simulation``).  The default choices
of every phase are the README's Method section.
"""
from __future__ import annotations

import math

import numpy as np

from . import neumann as nm
from . import operators as op
from .body import RigidBody, make_body
from .config import Case, case_dir, ppe_options, reference_speed
from .decomp import Decomposition
from .freesurface import full_sum, ghost_knots, ghost_weight
from .geometry import BODY, DUMMY, FLUID, WALL, body_outline, build_particles, nearest_on_outline
from .impermeable import keep_out, trigger_depth
from .kernel import KERNEL_TANGENT, lattice_constants
from .mirror import image_guard, reflect_into_fluid, tank_mirrors
from .neighbors import cell_order, neighbor_lists_laplacian, subset_lists
from .ppe import PressureSolver, log_event
from .projection import Local, ProjectionPhases
from .results import CHECKPOINT_FIELDS, OPTIONAL_CHECKPOINT_FIELDS
from .schemes import DIVERGENCES, GRADIENTS, SOURCES
from .sensors import gauge_points, partial_sums, readings
from .shifting import DIFFUSION, MAX_SHIFT, concentration_norm, neighbourhood_velocity, shift
from .stepinfo import BlowUp, PhaseClock, StepInfo


class Simulation(ProjectionPhases):
    """State and time stepping of one case on one communicator."""

    def __init__(self, case: Case, comm) -> None:
        self.case = case
        d, m = case.domain, case.mps
        self.l0 = d.spacing
        self.lc = lattice_constants(self.l0, m.re_density, m.re_laplacian,
                                    kc=KERNEL_TANGENT[m.kernel])
        self.dt = case.time.dt
        self.rho = case.fluid.density
        self.g = np.array([0.0, -case.fluid.gravity])
        cutoff = self.lc.re_lap + m.skin * self.l0
        self.cutoff = cutoff
        self.decomp = Decomposition(comm, halo_width=cutoff + m.skin * self.l0,
                                    bin_width=self.l0)
        self.gradient = GRADIENTS[m.gradient].fn
        self.divergence = DIVERGENCES[m.divergence].fn
        # only the PPE operator's own divergence reads the one ppe_rows can fuse into its pass
        self.fused_div = DIVERGENCES[m.divergence].radius == "re_lap"
        self.source = SOURCES[m.source].fn
        tau = m.density_relaxation_time
        self.gamma = min(1.0, self.dt / tau) if tau > 0 else m.gamma
        if m.density_relaxation_spacings > 0:
            # tau = k l0 / V_ref: the same relaxation per spacing travelled at every dt and
            # speed (a fixed tau in seconds breaks the similarity in V)
            # (no reference speed, no time scale: the density term is off, as warned)
            v_ref = reference_speed(case)
            self.gamma = min(1.0, self.dt * v_ref / (m.density_relaxation_spacings * self.l0))
        if m.density_stiffness_spacings > 0:
            # gamma rho / dt^2 = rho / tau^2 with tau = k l0 / V_ref: the density term's
            # stiffness no longer grows as 1 / dt^2, and it scales with the flow's speed
            tau = m.density_stiffness_spacings * self.l0 / reference_speed(case)
            self.gamma = min(1.0, (self.dt / tau) ** 2)
        # gamma per kind code: [mps] wall_density_term scales it on tank and body wall rows
        self.gamma_of_kind = self.gamma * np.array([1.0, m.wall_density_term, 1.0,
                                                    m.wall_density_term, 1.0])
        self.walls_solved = m.wall_pressure == "solved"
        # walls and dummies as PPE unknowns with extrapolation rows (parmps.neumann)
        self.neumann = m.wall_pressure == "neumann"
        self.re_of_kind = nm.radius_of_kind(self.lc.re_n, self.lc.re_lap)
        # rho (g - a) per wall kind (the tank's a = 0; the body's set every step)
        self.q_of_kind = np.tile(self.rho * self.g, (5, 1))
        self.free_slip = m.wall_slip == "free"
        self.kernel_lap = m.laplacian == "kernel"
        # the PPE operator's normaliser: L = 2D / (n lam) sum_j c_ij (p_j - p_i), c = W or |W'|/r
        lc = self.lc
        self.lap_norm = (lc.m0_lap, 1.0) if self.kernel_lap else (lc.n0_lap, lc.lam)
        self.ghost_surface = m.free_surface in ("ghost", "linear")
        # (full lattice sum of the PPE's pair weight, ghost weight kappa); (0, 1): no ghosts
        self.ghost = (0.0, 1.0)
        self.ghost_table = None         # knots (m, 1 / d) of the linear ghost (no kappa)
        if m.free_surface == "ghost":
            self.ghost = (full_sum(m.re_laplacian, m.laplacian, self.l0, self.lc.kc),
                          ghost_weight(m.re_laplacian, m.laplacian, self.lc.kc))
        elif m.free_surface == "linear":
            full, self.ghost_table = ghost_knots(m.re_laplacian, m.laplacian, self.l0,
                                                 self.lc.kc)
            self.ghost = (full, 1.0)
        self.shifting = m.shifting > 0
        self.position_f = m.position_correction
        self.compression_only = m.position_correction_of == "compression"
        self.exact_w = m.exact_projection
        self.returned = 0       # fluid particles put back on the body outline (impermeable)
        self.keep_out_depth = (trigger_depth(case.wedge.arrangement) if case.wedge is not None
                               else 0.0)
        self.spilled = 0        # fluid particles that flew over the tank's walls (removed)
        self.first_spill: float | None = None     # the time of the first
        self.diffusion = DIFFUSION[m.shifting_form]
        self.c0 = concentration_norm(self.l0, self.lc.re_n)
        self.ppe = PressureSolver(comm, case.solver.rtol, case.solver.max_it,
                                  ppe_options(case), case.solver.amg_reuse,
                                  case.solver.amg_drop)
        self.clock = PhaseClock(log_event)
        self.step_no = 0
        self.t = 0.0
        self.body = make_body(case, case_dir(case)) or RigidBody(np.zeros(2), np.zeros(2))
        self.parts: dict[str, np.ndarray] = {}
        self.bounds_tank = (-(d.wall_layers + d.dummy_layers + 1) * self.l0,
                            d.width + (d.wall_layers + d.dummy_layers + 1) * self.l0,
                            -(d.wall_layers + d.dummy_layers + 1) * self.l0,
                            d.height + 1.0)
        self.origin = (self.bounds_tank[0], self.bounds_tank[2])   # fixed cell grid origin
        # the tank's side walls as mirror lines ([mps] tank_wall_gradient = "mirror")
        self.tank_lines = (tank_mirrors(d.width, self.lc.re_n, self.rho * self.g)
                           if m.tank_wall_gradient == "mirror" else None)

    # ---- state ----
    def initialise(self) -> None:
        """Build the initial particles on rank 0 and scatter them into balanced parts."""
        dec = self.decomp
        if dec.rank == 0:
            init = build_particles(self.case)
            n = len(init.kind)
            parts = {"gid": np.arange(n, dtype=np.int64), "kind": init.kind,
                     "x": init.x.astype(float), "u": np.zeros((n, 2)), "p": np.zeros(n),
                     "an": init.area_normal, "surface": np.zeros(n, bool)}
            parts["u"][init.kind >= BODY] = self.body_vel
        else:
            parts = None
        parts = dec.bcast(parts) if dec.size > 1 else parts
        self._adopt(parts)

    # the body's state lives in self.body (parmps.body); these two are its view for the
    # checkpoint, the output and the tests
    @property
    def body_ref(self) -> np.ndarray:
        return self.body.position

    @body_ref.setter
    def body_ref(self, value: np.ndarray) -> None:
        self.body.position = np.array(value, float)

    @property
    def body_vel(self) -> np.ndarray:
        return self.body.velocity

    @body_vel.setter
    def body_vel(self, value: np.ndarray) -> None:
        self.body.velocity = np.array(value, float)

    def _adopt(self, parts: dict[str, np.ndarray]) -> None:
        """Every rank holds all particles once: place the parts and keep ours."""
        dec = self.decomp
        x = parts["x"]
        if self.case.parallel.strips == "equal":
            dec.set_equal((0.0, 0.0), (self.case.domain.width, self.case.domain.height))
        else:
            dec.balance(x if dec.rank == 0 else x[:0],
                        self._ppe_weight(parts["kind"]) if dec.rank == 0 else np.zeros(0))
        own = dec.owner(x) == dec.rank
        self.parts = {k: v[own] for k, v in parts.items()}
        if self.ppe.reuse > 1:   # the PPE row each particle had when the reused
            # preconditioner was built (a field only then: it migrates with the particles)
            self.parts["ppe_ref"] = np.full(len(self.parts["gid"]), -1, np.int64)
        if self.position_f > 0 and "phi" not in self.parts:
            # the last position correction's potential, the next one's initial guess (a
            # field only then: it migrates with the particles, a checkpoint carries it)
            self.parts["phi"] = np.zeros(len(self.parts["gid"]))
        self.ppe.invalidate()

    def settle(self, duration: float, damping: float = 0.0) -> int:
        """Let the water settle under gravity with the body held still, then restart the clock
        at t = 0 with the body's velocity restored; returns the number of settling steps.

        With ``damping`` = tau > 0 the fluid's velocity is relaxed, u <- u exp(-dt / tau),
        after every settling step.  Why: the lattice the water is built on does not fit a
        slanted body, and next to it leaves gaps that the linear ghosts of the free surface
        read as missing water (a 45 deg keel's neighbours miss 16 % of the Laplacian's
        support), so an immersed body's first steps are far from hydrostatic and the water
        moves into the gaps; undamped, that motion goes on after the settle (still water
        round a held hull: 0.2 m/s after 0.02 s, 0.35 m/s at 1 s), damped it dies out
        (6e-4 m/s after 1 s at tau = 20 ms, 10 mm)."""
        n = int(round(duration / self.dt))
        fade = math.exp(-self.dt / damping) if damping > 0 else 1.0
        vel = self.body_vel.copy()
        self.body_vel = np.zeros(2)
        rule, self.body._next = self.body._next, None      # held still, whatever its motion
        body = self.parts["kind"] >= BODY
        self.parts["u"][body] = 0.0
        ref = self.body_ref.copy()
        for _ in range(n):
            self.step()
            if fade < 1.0:
                self.parts["u"][self.parts["kind"] == FLUID] *= fade
        self.body_ref = ref
        self.body_vel = vel
        self.body._next = rule
        self.parts["u"][self.parts["kind"] >= BODY] = vel
        self.step_no, self.t = 0, 0.0
        return n

    def set_state(self, parts: dict[str, np.ndarray], step: int, t: float, body_ref: np.ndarray,
                  body_vel: np.ndarray, body_acc: np.ndarray | None = None) -> None:
        """Adopt a global state (e.g. from a checkpoint) held identically on every rank;
        ``body_acc`` the body's last acceleration (None: zero)."""
        self.step_no, self.t = step, t
        self.body_ref, self.body_vel = np.array(body_ref, float), np.array(body_vel, float)
        self.body.acceleration = np.zeros(2) if body_acc is None else np.array(body_acc, float)
        self._adopt(parts)

    def _ppe_weight(self, kind: np.ndarray) -> np.ndarray:
        """1 for particles whose pressure is solved by a Laplacian row, else 0 (the balance
        weight)."""
        return _ppe_weight(kind) if self.walls_solved else (kind == FLUID).astype(np.float64)

    def _ppe_rows(self, kind: np.ndarray) -> np.ndarray:
        """Which particles are PPE unknowns: every one with Neumann walls, else those with a
        Laplacian row."""
        return np.ones(len(kind), bool) if self.neumann else self._ppe_weight(kind) > 0

    def global_counts(self) -> dict[str, int]:
        k = self.parts["kind"]
        return {"particles": self.decomp.sum(len(k)),
                "ppe": self.decomp.sum(int(self._ppe_rows(k).sum())),
                "fluid": self.decomp.sum(int((k == FLUID).sum()))}

    # ---- one step ----
    def step(self) -> StepInfo:
        """Advance one dt; every phase is timed into the returned StepInfo."""
        info = StepInfo()
        ph = info.phases
        clock = self.clock
        with clock.phase(ph, "migrate"):
            info.rebalanced = self._own()
        with clock.phase(ph, "halo"):
            loc = self._halo()
        with clock.phase(ph, "neighbors"):      # and the viscous Laplacian, from one pass
            lc = self.lc
            loc.indptr, loc.indices, lap_u = neighbor_lists_laplacian(
                loc.x, loc.u, loc.n_own, self.cutoff, lc.re_lap, lc.n0_lap, lc.lam, lc.kc,
                self.l0, self.origin)
        with clock.phase(ph, "predict"):
            us, xs = self._predict(loc, lap_u)
        with clock.phase(ph, "surface"):
            nd, surf_own, solved = self._free_surface(loc)
        with clock.phase(ph, "assemble"):
            rhs = self._assemble(loc, nd, solved)
        rows = ref = None
        if self.ppe.reuse > 1:
            rows = loc.grow[:loc.n_own][loc.is_ppe]
            ref = self.parts["ppe_ref"][loc.is_ppe]
        p_rows, info.ppe = self.ppe.solve(rhs, self.parts["p"][loc.is_ppe], rows, ref,
                                          keep=self.position_f > 0)
        if info.ppe.rebuilt and rows is not None:    # rows the new hierarchy was built for
            self.parts["ppe_ref"][loc.is_ppe] = rows
        ph["amg_setup"] += info.ppe.setup_s
        with clock.phase(ph, "correct"):
            self._correct(loc, p_rows, us, xs, surf_own)
        if self.position_f > 0:
            with clock.phase(ph, "position"):
                self._position(loc, solved)
        ph["ksp_solve"] += info.ppe.solve_s
        if self.shifting:
            with clock.phase(ph, "shift"):
                self._shift(loc, surf_own)
        if self.case.mps.tank_wall_gradient == "mirror":    # no particles to hold water in
            P = self.parts
            reflect_into_fluid(P["x"], P["u"], P["kind"] == FLUID, self.tank_lines,
                               self.case.mps.collision_restitution)
        with clock.phase(ph, "body"):
            (info.fx, info.fy, info.max_speed, info.kinetic_energy,
             info.sensors) = self._body_and_force()
        info.step, info.t = self.step_no, self.t
        return info

    def _own(self) -> float:
        """Rebalance if due and needed, migrate to the owners, keep cell order; returns the
        imbalance that triggered a rebalance (0 if none)."""
        dec, par = self.decomp, self.case.parallel
        rebalanced = 0.0
        if (self.step_no % par.rebalance_check_every == 0 and dec.size > 1
                and par.strips == "balanced"):
            w = self._ppe_weight(self.parts["kind"])
            imb = dec.imbalance(w)
            if imb > par.rebalance_threshold:
                dec.balance(self.parts["x"], w)
                dec.rebalances += 1
                rebalanced = imb
        self.parts = dec.migrate(self.parts)
        order = cell_order(self.parts["x"], self.parts["gid"], 0.5 * self.cutoff,
                           self.origin)
        if order is not None:
            self.parts = {k: v[order] for k, v in self.parts.items()}
        return rebalanced

    def _halo(self) -> Local:
        """Number the owned PPE rows globally and fetch the halo with them."""
        P, dec = self.parts, self.decomp
        n_own = len(P["gid"])
        is_ppe = self._ppe_rows(P["kind"])
        n_rows = int(is_ppe.sum())
        offset = dec.exscan(n_rows)
        grow_own = np.full(n_own, -1, np.int64)
        grow_own[is_ppe] = offset + np.arange(n_rows)
        own = {"gid": P["gid"], "kind": P["kind"], "x": P["x"], "u": P["u"], "grow": grow_own}
        both = _joined(own, dec.build_halo(own))
        return Local(n_own, both["kind"], both["x"], both["u"], both["grow"], is_ppe, n_rows,
                     offset)

    def _with_halo(self, **own: np.ndarray) -> dict[str, np.ndarray]:
        """Owned values of fields followed by their halo copies (same particles as the halo)."""
        return _joined(own, self.decomp.refresh(own))

    def _predict(self, loc: Local, lap_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """u* and x* of the owned particles (also into loc with their halo) from the viscous
        Laplacian ``lap_u`` at x^n, the short list at x*, and the collision guard's correction
        of both."""
        P, dt, lc, mp, n_own = self.parts, self.dt, self.lc, self.case.mps, loc.n_own
        fluid_own = P["kind"] == FLUID
        body_own = P["kind"] >= BODY
        us = P["u"].copy()
        us[fluid_own] += dt * (self.case.fluid.viscosity * lap_u[fluid_own] + self.g)
        us[body_own] = self.body_vel
        xs = P["x"] + dt * us
        moved = self.decomp.max(float(np.abs(dt * us).max()) if n_own else 0.0)
        if moved > 0.5 * mp.skin * self.l0:
            raise BlowUp(f"a particle moved {moved:.3g} m in one step, more "
                         f"than half the neighbour skin ({0.5 * mp.skin * self.l0:.3g} m): "
                         "velocity blow-up or dt too large")
        both = self._with_halo(x=xs, u=us)
        loc.x, loc.u = both["x"], both["u"]
        # short list for the re_n operators at x*, with a margin for the collision's nudge
        loc.sp, loc.si = subset_lists(loc.x, loc.indptr, loc.indices, n_own,
                                      lc.re_n + 0.25 * self.l0)
        if mp.collision_distance > 0:
            dist = mp.collision_distance * self.l0
            du = op.collision(loc.x, loc.u, loc.kind == FLUID, loc.sp, loc.si, dist,
                              mp.collision_restitution, n_own)
            if mp.tank_wall_gradient == "mirror":       # and a row's own image in the wall
                du += image_guard(loc.x, loc.u, loc.kind == FLUID, self.tank_lines, dist,
                                  mp.collision_restitution, n_own)
            us += du
            xs += dt * du
            both = self._with_halo(x=xs, u=us)
            loc.x, loc.u = both["x"], both["u"]
        return us, xs

    def _outline_new(self) -> np.ndarray:
        """The body's outline at its place after this step (where x* puts its particles)."""
        return body_outline(self.case, self.body_ref + self.dt * self.body_vel)

    def _shift(self, loc: Local, surf_own: np.ndarray) -> None:
        """Particle shifting of the fluid at x^{n+1}, u carried by the Taylor step or kept
        (``parmps.shifting``), over the short list built at x* (its 0.25 l0 margin covers the
        correction's displacement)."""
        P, lc, n_own, l0 = self.parts, self.lc, loc.n_own, self.l0
        taylor = self.case.mps.shifting_velocity == "taylor"
        both = self._with_halo(x=P["x"], u=P["u"], surface=surf_own)
        speed_of = P["u"]
        if self.case.mps.shifting_speed == "neighbourhood":
            speed_of = neighbourhood_velocity(both["x"], both["u"], loc.kind == FLUID, loc.sp,
                                              loc.si, lc.re_n, n_own)
        diff = self.diffusion(self.case.mps.shifting, l0, speed_of, self.dt)
        cap = np.full(n_own, MAX_SHIFT * l0)
        limit = self.case.mps.shifting_travel_limit
        if limit > 0.0:         # no faster than limit x the particle's own speed
            cap = np.minimum(cap, limit * self.dt * np.hypot(P["u"][:, 0], P["u"][:, 1]))
        dr, du = shift(both["x"], both["u"], loc.kind == FLUID, both["surface"],
                       _IS_TANK[loc.kind], loc.sp, loc.si, lc.re_n, self.c0, diff,
                       cap, n_own, taylor)
        P["x"] = P["x"] + dr
        if taylor:
            P["u"] = P["u"] + du

    def _body_and_force(self) -> tuple[float, float, float, np.ndarray]:
        """Sum the force on the body and the gauges' sums over ranks, check the state, move the
        body, advance the clock; returns (Fx, Fy, max fluid speed, fluid kinetic energy, gauge
        pressures)."""
        P, dec, dt = self.parts, self.decomp, self.dt
        outline = None
        if self.case.wedge is not None:     # the body at its new place, where its walls are
            outline = self._outline_new()
        f_loc = -(self._force_pressure(outline)[:, None] * P["an"]).sum(axis=0)
        fluid_own = P["kind"] == FLUID
        returned = 0
        if outline is not None:             # the body is impermeable
            P["x"], P["u"], returned = keep_out(P["x"], P["u"], fluid_own, outline,
                                                self.body_vel, self.l0, self.keep_out_depth)
        P, fluid_own, spilled = self._spill(P, fluid_own)
        speed = np.hypot(P["u"][fluid_own, 0], P["u"][fluid_own, 1])
        bad_nan = not (np.isfinite(P["x"]).all() and np.isfinite(P["u"]).all()
                       and np.isfinite(P["p"]).all())
        out = int(self._outside(P["x"][fluid_own]).sum())
        # the force, the state checks and the fastest particle in one reduction per operation
        gauges = np.zeros(0)
        if self.case.sensors:          # the gauges at the step's end, body at its new place
            pts = gauge_points(self.case, self.body_ref + dt * self.body_vel)
            gauges = partial_sums(pts, P["x"][fluid_own], P["p"][fluid_own], self.lc.re_n,
                                  self.rho * self.case.fluid.gravity)
        # particle mass rho l0^2 per unit span (the lattice's volume per particle)
        ke = 0.5 * self.rho * self.l0 ** 2 * float(np.dot(speed, speed))
        sums, (vmax, nan_any) = dec.sums_and_maxes(
            [float(f_loc[0]), float(f_loc[1]), out, returned, ke, spilled, *gauges],
            [float(speed.max()) if speed.size else 0.0, float(bad_nan)])
        fx, fy, out_tot, returned_tot, ke_tot, spilled_tot = sums[:6]
        self.returned += int(returned_tot)
        if spilled_tot and self.first_spill is None:
            self.first_spill = self.t + dt
        self.spilled += int(spilled_tot)
        self._check_state(bool(nan_any), int(out_tot), float(vmax))
        self.body.advance(self.t, dt, (float(fx), float(fy)))
        self.step_no += 1
        self.t = self.step_no * dt
        return float(fx), float(fy), float(vmax), float(ke_tot), readings(sums[6:])

    def _force_pressure(self, outline: np.ndarray | None) -> np.ndarray:
        """The pressure the body force integrates, per owned particle ([wedge]
        force_pressure): a wet wall particle's p + rho (g - a) . (q - x), q its nearest point
        of the outline, with the wall condition's rho (g - a) (the Neumann rows'), so the
        force is that on the body's surface; or p at the particle."""
        P = self.parts
        if outline is None or self.case.wedge.force_pressure == "particles":
            return P["p"]
        wet = (P["kind"] == BODY) & (P["p"] > 0.0)
        if not wet.any():
            return P["p"]
        foot, _ = nearest_on_outline(P["x"][wet], outline)
        p = P["p"].copy()
        p[wet] += (foot - P["x"][wet]) @ self.q_of_kind[BODY]
        return np.maximum(p, 0.0)

    def _outside(self, xf: np.ndarray) -> np.ndarray:
        """Which of these positions lie outside the tank's box (walls, dummies and 1 m of air
        above the walls' top)."""
        x0, x1, y0, y1 = self.bounds_tank
        return (xf[:, 0] < x0) | (xf[:, 0] > x1) | (xf[:, 1] < y0) | (xf[:, 1] > y1)

    def _spill(self, P: dict, fluid_own: np.ndarray) -> tuple[dict, np.ndarray, int]:
        """Remove the owned fluid particles outside the tank's box and above its walls' top:
        spray that flew over a wall (the tank is open) or 1 m above it, lost to the run as it
        is to the tank (counted, ``spilled``).  Why not an error: past separation the 30 deg
        entry throws droplets at 7-8 m/s that clear the 1.5 m walls.  A particle outside
        below the top went through a wall: that stays a blow-up (``_check_state``)."""
        gone = fluid_own & (P["x"][:, 1] > self.case.domain.height)
        gone[gone] = self._outside(P["x"][gone])
        n = int(gone.sum())
        if n:
            P = self.parts = {k: v[~gone] for k, v in P.items()}
            fluid_own = P["kind"] == FLUID
        return P, fluid_own, n

    def _check_state(self, nan_any: bool, out_tot: int, vmax: float) -> None:
        """Raise BlowUp on every rank alike (the arguments are global)."""
        if nan_any or not math.isfinite(vmax):
            raise BlowUp("NaN in particle positions, velocities or pressure")
        if out_tot:
            raise BlowUp(f"{out_tot} fluid particle(s) left the tank")

    def gather(self, state: bool = False) -> dict[str, np.ndarray] | None:
        """The particles on rank 0 (``decomp.gather``): a snapshot's fields, or with ``state``
        also what a checkpoint carries besides them (``results.OPTIONAL_CHECKPOINT_FIELDS``)."""
        P = self.parts
        keys = CHECKPOINT_FIELDS + (OPTIONAL_CHECKPOINT_FIELDS if state else ())
        return self.decomp.gather({k: P[k] for k in keys if k in P})

    def destroy(self) -> None:
        self.ppe.destroy()


def _joined(own: dict[str, np.ndarray], halo: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Owned arrays followed by the halo's, field by field."""
    return {k: np.concatenate([v, halo[k]]) for k, v in own.items()}


# Kinds of the tank's wall and dummy particles (the water-line rule of shifting).
_IS_TANK = np.array([k in (WALL, DUMMY) for k in range(5)])


def _ppe_weight(kind: np.ndarray) -> np.ndarray:
    """1 for particles whose pressure is solved (fluid, tank wall, body wall), else 0."""
    return ((kind == FLUID) | (kind == WALL) | (kind == BODY)).astype(np.float64)
