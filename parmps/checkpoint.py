"""Checkpoints: the full state needed to continue a run, written atomically by rank 0.

The file (HDF5) holds every particle field sorted by gid, the body state, step and time, the
case text and the rank count it was written with.  It is written to ``PATH.tmp`` and renamed
over ``PATH``, so a crash during the write leaves the previous checkpoint intact.  Every
dataset carries HDF5's Fletcher-32 checksum, verified on every read, the attributes (step,
time, body state, case text) a SHA-256 of their own, and ``read_checkpoint`` checks the state
itself (lengths, finite values, unique sorted gids, known kinds), so a damaged
checkpoint is a one-line input error, never a traceback or a silently wrong run.
"""
from __future__ import annotations

import hashlib
import os

import h5py
import numpy as np

from . import __version__
from .errors import CaseError
from .geometry import KIND_NAMES
from .output import require_space
from .results import CHECKPOINT_FIELDS as FIELDS
from .results import OPTIONAL_CHECKPOINT_FIELDS as OPTIONAL
from .results import one_line


def checkpoint_path(output: str) -> str:
    base = output[:-3] if output.endswith(".h5") else output
    return base + ".ckpt.h5"


def write_checkpoint(path: str, parts: dict[str, np.ndarray], step: int, t: float,
                     body_ref: np.ndarray, body_vel: np.ndarray, case_text: str,
                     nprocs: int, body_acc: np.ndarray | None = None,
                     mps_settings: str = "") -> None:
    """Write the state to ``path`` atomically; ``body_acc`` is the body's last acceleration
    (the Neumann walls' condition of the next step reads it), ``mps_settings`` the JSON of
    the [mps] table as resolved (``config.stored_case``)."""
    acc = np.zeros(2) if body_acc is None else np.asarray(body_acc, float)
    tmp = path + ".tmp"
    keys = FIELDS + tuple(k for k in OPTIONAL if k in parts)
    require_space(path, sum(np.asarray(parts[k]).nbytes for k in keys))
    try:
        with h5py.File(tmp, "w") as f:
            for k in keys:
                f.create_dataset(k, data=parts[k], fletcher32=True, chunks=True)
            f.attrs.update({"step": step, "time": t, "body_ref": body_ref,
                            "body_vel": body_vel, "body_acc": acc, "case_toml": case_text,
                            "mps_settings": mps_settings,
                            "nprocs": nprocs, "parmps_version": __version__,
                            "state_sha256": _digest(step, t, body_ref, body_vel, case_text,
                                                    nprocs, acc, mps_settings)})
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):      # a partial file must not linger (disk full, ...)
            os.remove(tmp)
        raise


def read_checkpoint(path: str) -> dict:
    """Load and check a checkpoint; CaseError (exit 2) for a missing, damaged or unusable file."""
    if not os.path.isfile(path):
        raise CaseError(f"--restart {path}: checkpoint file not found")
    try:
        with h5py.File(path, "r") as f:
            missing = [k for k in FIELDS if k not in f]
            if missing or "step" not in f.attrs:
                raise CaseError(f"--restart {path}: not a parmps checkpoint "
                                f"(missing {', '.join(missing) or 'step'})")
            keys = FIELDS + tuple(k for k in OPTIONAL if k in f)
            state = {"parts": {k: f[k][()] for k in keys},
                     "step": int(f.attrs["step"]), "time": float(f.attrs["time"]),
                     "body_ref": np.array(f.attrs["body_ref"], float),
                     "body_vel": np.array(f.attrs["body_vel"], float),
                     # absent in checkpoints written before it was kept (then not digested)
                     "body_acc": (np.array(f.attrs["body_acc"], float)
                                  if "body_acc" in f.attrs else None),
                     "case_toml": str(f.attrs["case_toml"]), "nprocs": int(f.attrs["nprocs"]),
                     "mps_settings": str(f.attrs.get("mps_settings", ""))}
            stored = f.attrs.get("state_sha256")
            if isinstance(stored, bytes):
                stored = stored.decode("ascii", "replace")
    except CaseError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise CaseError(f"--restart {path}: not a readable HDF5 checkpoint or damaged "
                        f"({one_line(exc)})") from None
    if stored is not None and stored != _digest(state["step"], state["time"],
                                                state["body_ref"], state["body_vel"],
                                                state["case_toml"], state["nprocs"],
                                                state["body_acc"], state["mps_settings"]):
        raise CaseError(f"--restart {path}: damaged checkpoint (step, time, body state or case "
                        "text do not match their checksum)")
    problem = _state_problem(state)
    if problem:
        raise CaseError(f"--restart {path}: damaged checkpoint ({problem})")
    return state


def _digest(step: int, t: float, body_ref, body_vel, case_text: str, nprocs: int,
            body_acc=None, mps_settings: str = "") -> str:
    """SHA-256 of the attributes (the datasets carry HDF5's own Fletcher-32 checksums)."""
    h = hashlib.sha256()
    h.update(np.array([step, nprocs], np.int64).tobytes())
    h.update(np.array([t, *np.asarray(body_ref, float), *np.asarray(body_vel, float)]).tobytes())
    h.update(case_text.encode("utf-8"))
    if body_acc is not None:        # absent from (and so not digested in) older checkpoints
        h.update(np.asarray(body_acc, float).tobytes())
    if mps_settings:
        h.update(mps_settings.encode("utf-8"))
    return h.hexdigest()


def _state_problem(state: dict) -> str:
    """What is wrong with a loaded state, "" if nothing."""
    P = state["parts"]
    n = len(P["gid"])
    for k in P:
        if len(P[k]) != n:
            return f"{k} has {len(P[k])} entries, gid {n}"
    for k in ("x", "u", "p", "an", *(k for k in OPTIONAL if k in P)):
        if not np.isfinite(P[k]).all():
            return f"non-finite values in {k}"
    acc = state.get("body_acc")
    if not (np.isfinite(state["body_ref"]).all() and np.isfinite(state["body_vel"]).all()
            and (acc is None or np.isfinite(acc).all())
            and np.isfinite(state["time"]) and state["step"] >= 0):
        return "non-finite body state, time or step"
    if n == 0 or (np.diff(P["gid"]) <= 0).any():
        return "particle ids not unique and sorted"
    if not np.isin(P["kind"], list(KIND_NAMES)).all():
        return "unknown particle kinds"
    return ""
