"""The one reader of parmps files: dataset names, opening a run, its case, force fit, snapshots.

Every HDF5 name is defined here once; the writers (``output``, ``checkpoint``), the ParaView
index (``xdmf``), the figures (``plotting``), the command line and the scripts import them.
Reading never locks the file, so a finished run, the file of a killed run (``completed``
false: everything up to the last flush) and a run that is still writing all open the same way.
A missing, non-HDF5 or non-parmps file raises ``OutputError`` with one line for the user.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .errors import OutputError

#: Output file layout version (root attribute ``schema_version``).  2: positions and velocities
#: of a snapshot as (n, 2) datasets ``xy`` and ``uv`` (1 had x, y, u, v apart); ``Run.snapshot``
#: reads both.
SCHEMA_VERSION = 2

# ---- output file: time series (one sample every [output] force_every steps) ----
FORCE_TIME = "force/time"
FORCE_STEP = "force/step"
FORCE_FX = "force/fx"
FORCE_FY = "force/fy"
BODY_POSITION = "body/position"
BODY_VELOCITY = "body/velocity"
#: (velocity after the step - before) / dt: -g in free fall, 0 for a constant velocity
BODY_ACCELERATION = "body/acceleration"
#: the body's outline at t = 0 ((k, 2) m, counter-clockwise from the apex, heel applied;
#: attrs heel_deg, shape "wedge" or "outline"): the outline at t is it moved by
#: /body/position(t) - /body/position(0) (the body translates without turning)
BODY_OUTLINE = "body/outline"
KSP_ITERATIONS = "diagnostics/ksp_iterations"
MAX_SPEED = "diagnostics/max_speed"
#: 1/2 rho l0^2 sum |u|^2 over the fluid (per unit span): against the work the body did,
#: the energy balance of ``parmps.analysis.energy_balance``
KINETIC_ENERGY = "diagnostics/kinetic_energy"
#: name -> (units, shape of one sample)
SERIES: dict[str, tuple[str, tuple[int, ...]]] = {
    FORCE_TIME: ("s", ()), FORCE_STEP: ("", ()), FORCE_FX: ("N/m", ()), FORCE_FY: ("N/m", ()),
    BODY_POSITION: ("m", (2,)), BODY_VELOCITY: ("m/s", (2,)),
    BODY_ACCELERATION: ("m/s^2", (2,)), KSP_ITERATIONS: ("", ()),
    MAX_SPEED: ("m/s", ()), KINETIC_ENERGY: ("J/m", ()),
}

#: Pressure gauges ([[sensor]]): one (n,) series in Pa per gauge, sampled with the force.
SENSORS = "sensors"


def sensor_series(name: str) -> str:
    """Dataset of the gauge ``name``."""
    return f"{SENSORS}/{name}"


def series_of(case) -> dict[str, tuple[str, tuple[int, ...]]]:
    """Every time series a run of this case writes: SERIES and one per gauge."""
    return SERIES | {sensor_series(s.name): ("Pa", ()) for s in case.sensors}


# ---- output file: particle snapshots /snapshots/NNNNNN (attrs time, step) ----
SNAPSHOTS = "snapshots"
#: dataset -> units, in the order they are written (float fields as float32, sorted by gid)
SNAPSHOT_DATASETS: dict[str, str] = {"gid": "", "xy": "m", "uv": "m/s", "p": "Pa", "kind": "",
                                     "free_surface": ""}
#: Fields ``Run.snapshot`` returns: the datasets, with the columns of xy and uv as x, y, u, v.
SNAPSHOT_FIELDS: dict[str, str] = {"gid": "", "x": "m", "y": "m", "u": "m/s", "v": "m/s",
                                   "p": "Pa", "kind": "", "free_surface": ""}
_COLUMNS = {"x": ("xy", 0), "y": ("xy", 1), "u": ("uv", 0), "v": ("uv", 1)}
#: Root dataset 0 .. n-1 (int32): the Polyvertex connectivity of every snapshot for XDMF.
POLYVERTEX = "polyvertex"


def polyvertex_name(f, n: int) -> str:
    """The root dataset holding 0 .. n - 1 for a snapshot of n particles: ``/polyvertex``,
    which the first snapshot writes, or ``/polyvertex_<n>`` for another count (spray that left
    the tank, ``solver.Simulation._spill``)."""
    if POLYVERTEX not in f or f[POLYVERTEX].shape[0] == n:
        return POLYVERTEX
    return f"{POLYVERTEX}_{n}"

# ---- checkpoint file: full particle state, sorted by gid ----
CHECKPOINT_FIELDS = ("gid", "kind", "x", "u", "p", "an", "surface")
#: Fields a checkpoint carries when the run has them: the position correction's potential
#: (the next correction's initial guess; a checkpoint without it restarts from phi = 0).
OPTIONAL_CHECKPOINT_FIELDS = ("phi",)

#: Root attributes every parmps output has.
REQUIRED_ATTRS = ("parmps_version", "case_toml")


def snapshot_group(step: int) -> str:
    """Name of the snapshot group of a step inside /snapshots."""
    return f"{step:06d}"


def open_output(path: str):
    """Open a parmps HDF5 output read-only (without file locking, so a running job's file opens
    too); raise OutputError for a missing, unreadable, non-HDF5 or non-parmps file."""
    import h5py

    if not os.path.exists(path):
        raise OutputError(f"{path}: no such file")
    if os.path.isdir(path):
        raise OutputError(f"{path}: is a directory, expected a parmps .h5 output file")
    try:
        if not h5py.is_hdf5(path):
            raise OutputError(f"{path}: not an HDF5 file")
    except OSError as exc:
        raise OutputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        f = h5py.File(path, "r", locking=False)
    except (TypeError, ValueError):     # h5py or HDF5 without the locking switch
        try:
            f = h5py.File(path, "r")
        except OSError as exc:
            raise OutputError(f"{path}: cannot open HDF5 file ({one_line(exc)})") from None
    except OSError as exc:
        raise OutputError(f"{path}: cannot open HDF5 file ({one_line(exc)})") from None
    missing = [k for k in REQUIRED_ATTRS if k not in f.attrs]
    missing += [k for k in (FORCE_TIME, FORCE_FY, SNAPSHOTS) if k not in f]
    if missing:
        f.close()
        raise OutputError(f"{path}: not a parmps output file (missing {', '.join(missing)})")
    return f


def one_line(exc: BaseException) -> str:
    """An exception's message on one line."""
    return " ".join(str(exc).split())


def attr(f, name: str, default=None):
    """A root attribute as a plain Python value (str for bytes, int/float for numpy scalars)."""
    v = f.attrs.get(name, default)
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.generic):
        return v.item()
    return v


def read_case(f):
    """The Case stored in the file's ``case_toml`` attribute, with the operators it ran
    (``mps_settings``; ``config.stored_case``)."""
    from .config import CaseError, stored_case

    try:
        return stored_case(str(attr(f, "case_toml")), f.filename, attr(f, "mps_settings"))
    except CaseError as exc:
        raise OutputError(f"{f.filename}: stored case does not parse ({exc})") from None


class SnapshotInfo(NamedTuple):
    """One snapshot group: its name under /snapshots, step and time (s)."""

    name: str
    step: int
    time: float


def snapshot_list(f) -> list[SnapshotInfo]:
    """Every snapshot, sorted by step."""
    out = []
    for name, g in f[SNAPSHOTS].items():
        step = int(g.attrs.get("step", int(name) if name.isdigit() else -1))
        out.append(SnapshotInfo(name, step, float(g.attrs.get("time", math.nan))))
    return sorted(out, key=lambda s: s.step)


@dataclass
class ForceFit:
    """Fitted F / (rho V^3 t) over the default window, with the theories to compare: the exact
    self-similar value (``parmps.similarity``, computed on first use) and the approximate MLM and
    Wagner closed forms (``parmps.theory``)."""

    window: tuple[float, float]         # time since contact (s)
    t_sep: float                        # Wagner separation time (s)
    n_samples: int                      # samples inside the window
    coefficient: float | None           # raw Fy fit, None if too few samples
    rms_rel: float | None
    buoyancy_corrected: float | None    # fit of Fy - rho g A_sub
    mlm: float
    wagner: float
    message: str = ""                   # why there is no fit, if none
    deadrise_deg: float = 0.0
    gravity: float = 0.0                # m/s^2 of the run

    @property
    def exact(self) -> float | None:
        """Exact potential-flow F / (rho V^3 t) (g = 0), None outside the solver's range."""
        from .similarity import exact_or_none

        sol = exact_or_none(self.deadrise_deg)
        return None if sol is None else sol.force_coefficient

    @property
    def hydrodynamic(self) -> float | None:
        """The coefficient to hold against the gravity-free theories: the raw fit without
        gravity, the buoyancy-corrected one with it."""
        return self.buoyancy_corrected if self.gravity else self.coefficient


def fit_force(t: np.ndarray, fy: np.ndarray, case, t_contact: float) -> ForceFit | None:
    """Fit Fy = C rho V^3 (t - t_contact) over the default pre-separation window
    (``analysis.default_fit_window``), raw and with the buoyancy rho g A_sub removed; None for a
    case without a wedge or whose wedge is not moved at a constant prescribed velocity.  The
    runner's summary, ``parmps info``, the plots and the report all take their coefficient
    from here."""
    from .analysis import default_fit_window, fit_force_coefficient
    from .theory import (
        mlm_coefficient,
        separation_time,
        submerged_area_truncated,
        wagner_coefficient,
    )

    w = case.wedge
    if w is None or w.motion != "prescribed":    # the fit needs a constant entry speed
        return None
    height = case.keel_height()
    win = default_fit_window(w.deadrise_deg, height, w.velocity)
    tau = t - t_contact
    n = int(np.sum((tau >= win[0]) & (tau <= win[1]) & np.isfinite(fy)))
    res = ForceFit(window=win, t_sep=separation_time(height, w.velocity), n_samples=n,
                   coefficient=None, rms_rel=None, buoyancy_corrected=None,
                   mlm=mlm_coefficient(w.deadrise_deg), wagner=wagner_coefficient(w.deadrise_deg),
                   deadrise_deg=w.deadrise_deg, gravity=case.fluid.gravity)
    rho = case.fluid.density
    try:
        res.coefficient, res.rms_rel = fit_force_coefficient(t, fy, t_contact, win, rho,
                                                             w.velocity)
        area = submerged_area_truncated(w.velocity * tau, w.deadrise_deg, height)
        corrected = fy - rho * case.fluid.gravity * np.asarray(area)
        res.buoyancy_corrected, _ = fit_force_coefficient(t, corrected, t_contact, win, rho,
                                                          w.velocity)
    except ValueError as exc:
        res.message = str(exc)
    return res


def snapshot_fields(group, fields) -> dict:
    """Fields of a snapshot group: datasets as stored, x / y / u / v as columns of xy / uv
    (schema 2) or as their own datasets (schema 1)."""
    out, cache = {}, {}
    for k in fields:
        if k in group or k not in _COLUMNS:
            out[k] = group[k][:]
        else:
            name, col = _COLUMNS[k]
            if name not in cache:
                cache[name] = group[name][:]
            out[k] = cache[name][:, col]
    return out


class Run:
    """An output file opened for reading, with its case; use as a context manager.

    ``Run(path)`` raises OutputError for a file that is not a readable parmps output.
    """

    def __init__(self, path: str) -> None:
        self.path = path
        self.f = open_output(path)
        try:
            self.case = read_case(self.f)
        except OutputError:
            self.f.close()
            raise

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.f.close()

    def attr(self, name: str, default=None):
        return attr(self.f, name, default)

    @property
    def completed(self) -> bool:
        return bool(self.attr("completed", False))

    @property
    def t_contact(self) -> float:
        """Time (s) at which the apex touched the calm surface."""
        return float(self.attr("t_contact", self.case.contact_time()))

    def series(self, name: str) -> np.ndarray:
        """One time series (see SERIES), everything flushed so far."""
        return self.f[name][:]

    def force(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, Fy): sample times (s) and vertical force per unit span (N/m)."""
        return self.series(FORCE_TIME), self.series(FORCE_FY)

    def fit(self) -> ForceFit | None:
        t, fy = self.force()
        return fit_force(t, fy, self.case, self.t_contact)

    def snapshots(self) -> list[SnapshotInfo]:
        return snapshot_list(self.f)

    def snapshot(self, snap: SnapshotInfo | str, fields=tuple(SNAPSHOT_FIELDS)) -> dict:
        """The requested fields of one snapshot (numpy arrays; see SNAPSHOT_FIELDS)."""
        return snapshot_fields(self.f[SNAPSHOTS][snap.name if isinstance(snap, SnapshotInfo)
                                                 else snap], fields)

    def body_outline(self, t: float) -> np.ndarray | None:
        """The body's outline (k, 2) at time t (None without a body, or for a file written
        before /body/outline existed: rebuilt from the case then)."""
        if self.case.wedge is None:
            return None
        from .geometry import body_outline
        start = (self.f[BODY_OUTLINE][:] if BODY_OUTLINE in self.f
                 else body_outline(self.case))
        return start + (self.body_position(t) - np.asarray(self.case.wedge.apex, float))

    def body_position(self, t: float) -> np.ndarray:
        """Reference point (apex) at time t, interpolated in /body/position (the case's apex
        before the first sample)."""
        tb, pos = self.series(FORCE_TIME), self.series(BODY_POSITION)
        apex = self.case.wedge.apex if self.case.wedge is not None else (0.0, 0.0)
        if not tb.size:
            return np.array(apex, float)
        return np.array([float(np.interp(t, tb, pos[:, i], left=apex[i])) for i in (0, 1)])
