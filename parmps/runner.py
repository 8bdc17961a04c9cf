"""Drive a simulation: output on rank 0, progress lines, snapshots, checkpoints, restart and
collective failure handling."""
from __future__ import annotations

import contextlib
import signal
import time

import numpy as np

from .checkpoint import checkpoint_path, write_checkpoint
from .config import Case, mps_json
from .console import Log, format_hms, warning_line
from .errors import EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_OK, EXIT_OUTPUT
from .ppe import SolveError, unused_options
from .results import (
    BODY_ACCELERATION,
    BODY_POSITION,
    BODY_VELOCITY,
    FORCE_FX,
    FORCE_FY,
    FORCE_STEP,
    FORCE_TIME,
    KINETIC_ENERGY,
    KSP_ITERATIONS,
    MAX_SPEED,
    fit_force,
    one_line,
    sensor_series,
)
from .solver import Simulation
from .stepinfo import PHASES, BlowUp, StepInfo

__all__ = ["Log", "run_case"]


class _Signals:
    """SIGINT / SIGTERM only set a flag; the ranks agree on it after the step (collective)."""

    def __init__(self) -> None:
        self.caught = 0
        self._old = {}
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handler)

    def _handler(self, signum, frame) -> None:
        self.caught = signum

    def restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


class _Writer:
    """Every write of rank 0 (output file, snapshots, checkpoints) goes through ``call``: an
    OSError (disk full, quota, permissions) is recorded instead of raised, later writes are
    skipped, and the ranks learn of it at the next ``failed_everywhere`` (collective)."""

    def __init__(self, rank: int) -> None:
        self.rank = rank
        self.out = None
        self.failure: str | None = None

    def call(self, fn, *args, **kw):
        if self.rank != 0 or self.failure is not None:
            return None
        try:
            return fn(*args, **kw)
        except (OSError, RuntimeError, ValueError, KeyError) as exc:   # h5py's write errors
            self.failure = f"cannot write ({one_line(exc)})"
            return None

    def failed_everywhere(self, decomp) -> bool:
        return decomp.any(self.failure is not None)


def run_case(case: Case, comm, output: str, log: Log, restart: dict | None = None) -> int:
    """Run to t_end (from t = 0 or from a checkpoint); returns the exit code, equal on all ranks.

    With ``restart`` the run continues from the checkpoint state and appends to ``output`` if it
    exists (dropping samples and snapshots after the checkpoint's step), else starts a new file.
    A write that fails on rank 0 stops every rank after the step with EXIT_OUTPUT; the file
    keeps everything flushed before it and the last good checkpoint stays in place.
    """
    from .output import OutputFile
    sim = Simulation(case, comm)
    if restart is None:
        sim.initialise()
    else:
        sim.set_state(restart["parts"], restart["step"], restart["time"], restart["body_ref"],
                      restart["body_vel"], restart.get("body_acc"))
    counts = sim.global_counts()
    n_steps = int(round(case.time.t_end / case.time.dt))
    w = _Writer(comm.Get_rank())
    w.out = w.call(OutputFile, output, case, comm.Get_size(), case.output.flush_every,
                   append_after_step=None if restart is None else restart["step"])
    if w.failed_everywhere(sim.decomp):
        log.error(f"output {output}: {w.failure or 'cannot write'}")
        sim.destroy()
        return EXIT_OUTPUT
    log(f"parmps: case {case.case.name}: {counts['particles']} particles "
        f"({counts['fluid']} fluid, {counts['ppe']} in the PPE), steps {sim.step_no}..{n_steps} "
        f"of {case.time.dt:g} s on {comm.Get_size()} rank(s), {sim.decomp.describe()} "
        f"-> {output}")
    ckpt = checkpoint_path(output)
    wall0 = time.perf_counter()
    step0 = sim.step_no
    totals = dict.fromkeys(PHASES, 0.0)
    its_total = its_position = 0
    code, status = EXIT_OK, "completed"
    sig = _Signals()
    try:
        if restart is None and case.time.settle > 0:
            n_settle = sim.settle(case.time.settle, case.time.settle_damping)
            damped = (f", velocity damped over {case.time.settle_damping:g} s"
                      if case.time.settle_damping > 0 else "")
            log(f"settled the water for {case.time.settle:g} s ({n_settle} steps), body held "
                f"still{damped}")
        if restart is None:
            _snapshot(sim, w)
        spilled = sim.spilled
        while sim.step_no < n_steps and code == EXIT_OK:
            info = sim.step()
            its_total += info.iterations
            its_position += info.ppe.position_iterations
            if sim.spilled > spilled:
                log(f"step {info.step}, t = {sim.t:.5f} s: {sim.spilled - spilled} fluid "
                    f"particle(s) flew over the tank's walls and left the run "
                    f"({sim.spilled} so far)")
                spilled = sim.spilled
            if info.ppe.retried:
                log(f"step {info.step}: the PPE solve failed with the hierarchy of the matrix's "
                    f"strong entries ([solver] amg_drop) or of an earlier step and was solved "
                    f"again with one of the full matrix ({info.ppe.iterations} iterations "
                    f"in all)")
            if info.rebalanced:
                log(f"rebalance at step {info.step}: imbalance {info.rebalanced:.3f} > "
                    f"{case.parallel.rebalance_threshold:g}; now {sim.decomp.describe()}")
            for k, v in info.phases.items():
                totals[k] += v
            with sim.clock.phase(totals, "output"):
                _record(sim, w, info, ckpt)
            if info.step % case.output.steps("progress", case.time.dt) == 0 \
                    or info.step == n_steps:
                log(_progress(info, case, time.perf_counter() - wall0, info.step - step0,
                              n_steps))
            if w.failed_everywhere(sim.decomp):
                code, status = EXIT_OUTPUT, f"output failed at step {sim.step_no}"
                log.error(f"output {output}: {w.failure} at step {sim.step_no}; the file holds "
                          f"everything flushed before, the last good checkpoint is kept")
            elif caught := sim.decomp.max(sig.caught):
                name = signal.Signals(caught).name
                _checkpoint(sim, ckpt, w)
                code, status = EXIT_INTERRUPTED, f"interrupted by {name} at step {sim.step_no}"
                log.error(f"{status}; checkpoint written to {ckpt} (continue with --restart)")
    except (SolveError, BlowUp) as exc:
        code, status = EXIT_FAILURE, f"failed: {exc}"
        log.error(f"step {sim.step_no + 1}, t = {(sim.step_no + 1) * case.time.dt:.5f} s: {exc}")
    except Exception as exc:
        # A bug on this rank: the others may wait in a collective, so nothing collective here.
        # The rank holding the file marks and closes it before the CLI aborts the job.
        _abandon(w, f"aborted: unexpected {type(exc).__name__} in step {sim.step_no + 1}")
        raise
    finally:
        sig.restore()
    wall = time.perf_counter() - wall0
    snap_every = case.output.steps("snapshot", case.time.dt)
    if code != EXIT_OK or snap_every == 0 or sim.step_no % snap_every:
        # the last state; after a failure it is never written over a good snapshot
        _snapshot(sim, w, replace=code == EXIT_OK)
    steps_done = max(sim.step_no - step0, 1)
    coef = _finish(w, case, output, code, status, wall=wall, steps=sim.step_no,
                   rebalances=sim.decomp.rebalances, mean_ksp_iterations=its_total / steps_done)
    if w.failed_everywhere(sim.decomp) and code == EXIT_OK:
        code = EXIT_OUTPUT
        log.error(f"output {output}: {w.failure} while closing it")
    per = {k: v / steps_done for k, v in totals.items()}
    log(f"parmps: {status}: {sim.step_no - step0} steps in {format_hms(wall)} "
        f"({wall / steps_done:.3f} s/step), mean KSP iterations {its_total / steps_done:.1f}"
        + (f" (+ {its_position / steps_done:.1f} for the position correction)"
           if its_position else "") + ", "
        f"rebalances {sim.decomp.rebalances}"
        + (f", F/(rho V^3 t) = {coef:.3f}" if coef is not None else ""), level=0)
    if sim.returned:
        log(f"fluid particles put back on the body's outline after passing its wall layer: "
            f"{sim.returned} (parmps.impermeable)")
    if sim.spilled:
        log(f"fluid particles that flew over the tank's walls and left the run: {sim.spilled}, "
            f"the first at t = {sim.first_spill:.5f} s", level=0)
    log("phases (s/step): " + "  ".join(f"{k} {v:.4f}" for k, v in per.items()), level=2)
    left = unused_options()
    if left and comm.Get_rank() == 0:
        warning_line("PETSc options nothing used (misspelt?): " + " ".join(left))
    sim.destroy()
    return code


def _record(sim: Simulation, w: _Writer, info: StepInfo, ckpt: str) -> None:
    """The step's force sample, snapshot and checkpoint, as the [output] table asks."""
    o, dt = sim.case.output, sim.case.time.dt
    if w.out is not None and info.step % o.force_every == 0:
        w.call(w.out.add_sample, **{FORCE_TIME: info.t, FORCE_STEP: info.step,
                                    FORCE_FX: info.fx, FORCE_FY: info.fy,
                                    BODY_POSITION: sim.body_ref, BODY_VELOCITY: sim.body_vel,
                                    BODY_ACCELERATION: sim.body.acceleration,
                                    KSP_ITERATIONS: info.iterations, MAX_SPEED: info.max_speed,
                                    KINETIC_ENERGY: info.kinetic_energy,
                                    **{sensor_series(g.name): v for g, v in
                                       zip(sim.case.sensors, info.sensors)}})
    if (every := o.steps("snapshot", dt)) and info.step % every == 0:
        _snapshot(sim, w)
    if (every := o.steps("checkpoint", dt)) and info.step % every == 0:
        _checkpoint(sim, ckpt, w)


def _progress(info: StepInfo, case: Case, elapsed: float, done: int, n_steps: int) -> str:
    eta = elapsed / done * (n_steps - info.step) if done else float("inf")
    force = f"  Fy {info.fy:10.2f} N/m" if case.wedge is not None else ""
    # the pressure solve's iterations, + the position correction's
    ksp = f"{info.iterations:3d}" + (f"+{info.ppe.position_iterations}"
                                     if info.ppe.position_iterations else "")
    return (f"step {info.step:6d}  t {info.t:.4f} s  dt {case.time.dt:.2e}  "
            f"ksp {ksp}  |u|max {info.max_speed:6.3f} m/s{force}  "
            f"wall {format_hms(elapsed)}  eta {format_hms(eta)}")


def _finish(w: _Writer, case: Case, output: str, code: int, status: str, **attrs) -> float | None:
    """Final status, fitted coefficient and XDMF index on rank 0; the coefficient or None."""
    coef = None
    if w.out is not None and w.failure is None:
        w.call(w.out.set_status, code == EXIT_OK, status,
               wall_time_s=w.out.previous_wall_s + attrs.pop("wall"), **attrs)
        coef = w.call(_coefficient, w.out, case)
    if w.out is not None:
        try:
            w.out.close()
        except OSError as exc:
            w.failure = w.failure or f"cannot close ({one_line(exc)})"
        from .xdmf import write_xdmf
        w.call(write_xdmf, output)      # ParaView / VisIt sidecar, while the lock is held
        w.out.release()
    return coef


def _abandon(w: _Writer, status: str) -> None:
    """This rank's own part of an abort: a file it holds gets ``status`` and is closed and
    unlocked (best effort: the job is ending anyway)."""
    if w.out is None:
        return
    with contextlib.suppress(Exception):
        w.out.set_status(False, status)
    with contextlib.suppress(Exception):
        w.out.close()
    with contextlib.suppress(Exception):
        w.out.release()


def _snapshot(sim: Simulation, w: _Writer, replace: bool = True) -> None:
    parts = sim.gather()
    if w.out is not None:
        w.call(w.out.snapshot, sim.step_no, sim.t, parts, replace=replace)


def _checkpoint(sim: Simulation, path: str, w: _Writer) -> None:
    parts = sim.gather(state=True)
    if w.out is not None:
        w.call(w.out.flush)          # the output holds at least what the checkpoint does
        w.call(write_checkpoint, path, parts, sim.step_no, sim.t, sim.body_ref, sim.body_vel,
               sim.case.text, sim.decomp.size, sim.body.acceleration,
               mps_json(sim.case.mps))
    # a run restarted from here starts with a fresh preconditioner: so does this one
    sim.ppe.invalidate()


def _coefficient(out, case: Case) -> float | None:
    """Fitted F/(rho V^3 t) (``results.fit_force``), stored as root attributes; None if the
    case has no wedge or the run did not reach the fit window."""
    out.flush()
    fit = fit_force(out.f[FORCE_TIME][:], out.f[FORCE_FY][:], case, case.contact_time())
    if fit is None or fit.coefficient is None:
        return None
    out.f.attrs["force_coefficient"] = fit.coefficient
    out.f.attrs["fit_window"] = np.asarray(fit.window)
    return fit.coefficient
