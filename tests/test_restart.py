"""Restart and faults: checkpoints, SIGTERM, SIGKILL, solver failure, rank-count change."""
import signal
import time

import h5py
import numpy as np
import pytest

from parmps.checkpoint import read_checkpoint
from parmps.config import parse_case
from parmps.console import Log
from parmps.runner import run_case
from tests_helpers import run_parmps, small_wedge_toml, spawn_parmps

DT = 0.0004          # small_wedge_toml's dt at 10 mm


def _case_text(t_end, extra=""):
    """The coarse wedge in a 0.6 m wide tank with 0.3 m of water (1 800 fluid particles, a
    third of tests_helpers' default tank): what is checked here, the state a checkpoint
    carries, does not depend on the tank's size."""
    return small_wedge_toml(45.0, t_end=t_end, extra=extra, width=0.6, depth=0.3).replace(
        "snapshot_every = 50", "snapshot_every = 10\ncheckpoint_every = 20\nflush_every = 1")


def _force(path):
    with h5py.File(path) as f:
        return f["force/step"][:], f["force/fy"][:], sorted(f["snapshots"]), dict(f.attrs)


def test_restart_is_bit_for_bit_serially(tmp_path, comm_self):
    full = tmp_path / "full.h5"
    part = tmp_path / "part.h5"
    assert run_case(parse_case(_case_text(40 * DT)), comm_self, str(full), Log(0, 0)) == 0
    # the "interrupted" run stops at step 20, leaving a checkpoint at step 20
    assert run_case(parse_case(_case_text(20 * DT)), comm_self, str(part), Log(0, 0)) == 0
    state = read_checkpoint(str(tmp_path / "part.ckpt.h5"))
    assert state["step"] == 20
    assert run_case(parse_case(_case_text(40 * DT)), comm_self, str(part), Log(0, 0),
                    restart=state) == 0
    s1, f1, snaps1, a1 = _force(full)
    s2, f2, snaps2, a2 = _force(part)
    assert np.array_equal(s1, s2) and len(s1) == 40
    assert np.array_equal(f1, f2)               # bit for bit
    assert snaps1 == snaps2 and a2["completed"]
    with h5py.File(full) as fa, h5py.File(part) as fb:
        assert np.array_equal(fa["snapshots/000040/xy"][:], fb["snapshots/000040/xy"][:])


def test_checkpoint_carries_the_position_correction_potential(tmp_path, comm_self):
    """The position correction's last potential (the next solve's initial guess) is part of
    the state: in the checkpoint of a run with the correction (by gid, finite, not all zero
    once the wedge presses the water), absent without it, and a non-finite one rejected."""
    from parmps.checkpoint import write_checkpoint
    from parmps.config import CaseError

    assert run_case(parse_case(_case_text(20 * DT)), comm_self, str(tmp_path / "pc.h5"),
                    Log(0, 0)) == 0
    state = read_checkpoint(str(tmp_path / "pc.ckpt.h5"))
    phi = state["parts"]["phi"]
    assert len(phi) == len(state["parts"]["gid"]) and np.isfinite(phi).all()
    assert np.abs(phi).max() > 0
    off = _case_text(20 * DT, "[mps]\nposition_correction = 0")
    assert run_case(parse_case(off), comm_self, str(tmp_path / "off.h5"), Log(0, 0)) == 0
    assert "phi" not in read_checkpoint(str(tmp_path / "off.ckpt.h5"))["parts"]
    parts = {**state["parts"], "phi": phi.copy()}
    parts["phi"][0] = np.inf
    path = str(tmp_path / "inf.ckpt.h5")
    write_checkpoint(path, parts, 20, 20 * DT, np.zeros(2), np.zeros(2), "x", 1)
    with pytest.raises(CaseError, match="non-finite values in phi"):
        read_checkpoint(path)


def test_free_heave_restart_is_bit_for_bit_serially(tmp_path, comm_self):
    """The checkpoint carries the body's state: a free-falling wedge restarted at step 20
    gives the same force, velocity and position histories bit for bit."""
    def text(t_end):
        return _case_text(t_end).replace('arrangement = "uniform"', 'arrangement = "uniform"\n'
                                         'motion = "free_heave"\nmass = 80.0')
    full, part = tmp_path / "full.h5", tmp_path / "part.h5"
    assert run_case(parse_case(text(40 * DT)), comm_self, str(full), Log(0, 0)) == 0
    assert run_case(parse_case(text(20 * DT)), comm_self, str(part), Log(0, 0)) == 0
    state = read_checkpoint(str(tmp_path / "part.ckpt.h5"))
    assert run_case(parse_case(text(40 * DT)), comm_self, str(part), Log(0, 0),
                    restart=state) == 0
    with h5py.File(full) as fa, h5py.File(part) as fb:
        for name in ("force/fy", "body/velocity", "body/position", "body/acceleration"):
            assert np.array_equal(fa[name][:], fb[name][:]), name
        v = fa["body/velocity"][:, 1]
        assert v[-1] < v[0] < -1.0          # it accelerates (the water is still light on it)


def test_restart_of_a_file_without_a_newer_series(tmp_path, comm_self):
    """A run written before /body/acceleration existed restarts: the series is added, NaN for
    the samples before the restart."""
    part = tmp_path / "part.h5"
    assert run_case(parse_case(_case_text(20 * DT)), comm_self, str(part), Log(0, 0)) == 0
    with h5py.File(part, "a") as f:
        del f["body/acceleration"]
    state = read_checkpoint(str(tmp_path / "part.ckpt.h5"))
    assert run_case(parse_case(_case_text(30 * DT)), comm_self, str(part), Log(0, 0),
                    restart=state) == 0
    with h5py.File(part) as f:
        acc = f["body/acceleration"][:]
        assert acc.shape == (30, 2) and f["body/acceleration"].attrs["units"] == "m/s^2"
    assert np.isnan(acc[:20]).all() and np.array_equal(acc[20:], np.zeros((10, 2)))


def _spawn(tmp_path, args, mpi=0):
    return spawn_parmps(args, tmp_path, mpi)


def _wait_for_step(proc, step, timeout=120):
    t0 = time.time()
    for line in proc.stdout:
        if line.startswith("step") and int(line.split()[1]) >= step:
            return
        assert time.time() - t0 < timeout
    raise AssertionError("run ended before the step was reached: " + proc.stderr.read())


def test_sigterm_checkpoints_and_restart_matches(tmp_path, comm_self):
    text = _case_text(40 * DT).replace("progress_every = 100000", "progress_every = 5") \
        .replace("checkpoint_every = 20", "checkpoint_every = 0")
    (tmp_path / "c.toml").write_text(text)
    ref = tmp_path / "ref.h5"
    assert run_case(parse_case(text), comm_self, str(ref), Log(0, 0)) == 0
    proc = _spawn(tmp_path, ["c.toml", "-o", "run.h5"])
    _wait_for_step(proc, 15)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted by SIGTERM" in err and "--restart" in err
    with h5py.File(tmp_path / "run.h5") as f:
        assert not f.attrs["completed"] and "interrupted" in f.attrs["status"]
        stopped = int(f["force/step"][-1])
        first_wall = float(f.attrs["wall_time_s"])
    assert 15 <= stopped < 40
    res = run_parmps(["c.toml", "-o", "run.h5", "--restart", "run.ckpt.h5", "-q"], tmp_path)
    assert res.returncode == 0, res.stderr
    s1, f1, _, _ = _force(ref)
    s2, f2, _, a2 = _force(tmp_path / "run.h5")
    assert np.array_equal(s1, s2) and np.array_equal(f1, f2) and a2["completed"]
    assert a2["wall_time_s"] > first_wall      # both segments' wall time, for s/step


def test_sigkill_leaves_readable_file(tmp_path):
    text = _case_text(200 * DT).replace("progress_every = 100000", "progress_every = 10")
    (tmp_path / "c.toml").write_text(text)
    proc = _spawn(tmp_path, ["c.toml", "-o", "run.h5"])
    _wait_for_step(proc, 40)       # step 40's sample and snapshot were flushed before printing
    proc.kill()
    proc.wait(timeout=30)
    with h5py.File(tmp_path / "run.h5") as f:
        steps = f["force/step"][:]
        assert len(steps) >= 40 and np.array_equal(steps, np.arange(1, len(steps) + 1))
        assert "000040" in f["snapshots"] and len(f["snapshots/000040/xy"]) > 1000
        assert not f.attrs["completed"]


def test_solver_failure_stops_with_exit_3(tmp_path):
    text = _case_text(20 * DT).replace("[output]", "[solver]\nrtol = 1e-14\nmax_it = 1\n[output]")
    (tmp_path / "c.toml").write_text(text)
    proc = _spawn(tmp_path, ["c.toml", "-o", "run.h5"])
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "step 1, t = 0.00040 s" in lines[0] and "diverged" in lines[0]
    with h5py.File(tmp_path / "run.h5") as f:
        assert not f.attrs["completed"] and f.attrs["status"].startswith("failed")
        assert "000000" in f["snapshots"]


def test_restart_on_two_ranks_from_serial_checkpoint(tmp_path, comm_self):
    """A serial checkpoint continued on 2 ranks agrees with the serial run within the KSP
    tolerance (1e-10 here): force within 1e-5 relative."""
    text = _case_text(40 * DT, extra="[solver]\nrtol = 1e-10\nposition_rtol = 1e-10")
    (tmp_path / "c.toml").write_text(text)
    assert run_case(parse_case(text), comm_self, str(tmp_path / "ref.h5"), Log(0, 0)) == 0
    part = _case_text(20 * DT, extra="[solver]\nrtol = 1e-10\nposition_rtol = 1e-10")
    assert run_case(parse_case(part), comm_self, str(tmp_path / "run.h5"), Log(0, 0)) == 0
    proc = _spawn(tmp_path, ["c.toml", "-o", "run.h5", "--restart", "run.ckpt.h5", "-q"], mpi=2)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    s1, f1, _, _ = _force(tmp_path / "ref.h5")
    s2, f2, _, a2 = _force(tmp_path / "run.h5")
    assert np.array_equal(s1, s2) and a2["nprocs_restart"] == 2
    assert np.abs(f1 - f2).max() <= 1e-5 * np.abs(f1).max()


@pytest.mark.parametrize("bad,fragment", [("missing.ckpt.h5", "not found"),
                                          ("c.toml", "not a readable HDF5")])
def test_bad_restart_file_exits_2(tmp_path, bad, fragment):
    (tmp_path / "c.toml").write_text(_case_text(20 * DT))
    res = run_parmps(["c.toml", "--restart", bad], tmp_path)
    assert res.returncode == 2 and fragment in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("fault,cause", [("nan", "NaN"), ("escape", "left the tank")])
def test_blowup_checks_name_the_cause(comm_self, fault, cause):
    """NaN anywhere, or a fluid particle outside the tank, is a BlowUp (collective checks)."""
    from parmps.solver import BlowUp, Simulation
    sim = Simulation(parse_case(_case_text(20 * DT)), comm_self)
    sim.initialise()
    P = sim.parts
    fluid = P["kind"] == 0
    i = int(np.flatnonzero(fluid)[0])
    if fault == "nan":
        P["u"][i, 0] = np.nan
    else:
        P["x"][i] = [-1.0, 0.2]
    with pytest.raises(BlowUp, match=cause):
        sim._body_and_force()          # the force reduction carries the checks
    sim.destroy()


def _small_state(n: int = 400):
    rng = np.random.default_rng(7)
    parts = {"gid": np.arange(n, dtype=np.int64), "kind": np.zeros(n, np.int64),
             "x": rng.random((n, 2)), "u": rng.random((n, 2)), "p": rng.random(n),
             "an": np.zeros((n, 2)), "surface": np.zeros(n, bool)}
    return parts


def test_damaged_checkpoint_is_an_input_error(tmp_path):
    """Bytes flipped in a dataset's stored data fail its Fletcher-32 checksum; random 4 KB
    anywhere in the file either give the same one-line CaseError or, where they hit unused
    space, the unchanged state: never a traceback and never a different state."""
    from parmps.checkpoint import write_checkpoint
    from parmps.config import CaseError

    good = str(tmp_path / "good.ckpt.h5")
    parts = _small_state()
    write_checkpoint(good, parts, 10, 0.01, np.zeros(2), np.array([0.0, -1.0]), "x", 1)
    ref = read_checkpoint(good)
    np.testing.assert_array_equal(ref["parts"]["x"], parts["x"])
    with h5py.File(good, "r") as f:
        info = f["x"].id.get_chunk_info(0)
    bad = str(tmp_path / "flip.ckpt.h5")
    data = bytearray(open(good, "rb").read())
    data[info.byte_offset + 8] ^= 0xFF
    open(bad, "wb").write(bytes(data))
    with pytest.raises(CaseError, match="damaged"):
        read_checkpoint(bad)
    rng = np.random.default_rng(1)
    size = len(data)
    for trial in range(12):
        junk = bytearray(open(good, "rb").read())
        at = int(rng.integers(0, size - 4096))
        junk[at:at + 4096] = rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()
        path = str(tmp_path / f"junk{trial}.ckpt.h5")
        open(path, "wb").write(bytes(junk))
        try:
            state = read_checkpoint(path)
        except CaseError as exc:
            assert "\n" not in str(exc) and path in str(exc)
            continue
        for k in ("gid", "kind", "x", "u", "p"):
            np.testing.assert_array_equal(state["parts"][k], ref["parts"][k])


def test_checkpoint_attributes_are_checksummed(tmp_path):
    """A step, body state or operator record changed in the attributes (not a dataset) is
    caught as well."""
    from parmps.checkpoint import write_checkpoint
    from parmps.config import CaseError

    path = str(tmp_path / "a.ckpt.h5")
    write_checkpoint(path, _small_state(), 10, 0.01, np.zeros(2), np.array([0.0, -1.0]),
                     "case text", 1)
    assert read_checkpoint(path)["step"] == 10
    for name, value in (("step", 11), ("body_vel", np.array([0.0, -2.0])),
                        ("case_toml", "other text"), ("body_acc", np.array([0.0, 3.0])),
                        ("mps_settings", '{"gamma": 0.5}')):
        bad = str(tmp_path / f"{name}.ckpt.h5")
        write_checkpoint(bad, _small_state(), 10, 0.01, np.zeros(2), np.array([0.0, -1.0]),
                         "case text", 1, np.array([0.0, -9.0]), '{"gamma": 0.0}')
        with h5py.File(bad, "a") as f:
            f.attrs[name] = value
        with pytest.raises(CaseError, match="checksum"):
            read_checkpoint(bad)


def test_checkpoint_with_nan_state_is_rejected(tmp_path):
    from parmps.checkpoint import write_checkpoint
    from parmps.config import CaseError

    parts = _small_state()
    parts["u"][3, 1] = np.nan
    path = str(tmp_path / "nan.ckpt.h5")
    write_checkpoint(path, parts, 10, 0.01, np.zeros(2), np.zeros(2), "x", 1)
    with pytest.raises(CaseError, match="non-finite values in u"):
        read_checkpoint(path)


def test_checkpoint_of_an_older_version_reads_and_names_the_scheme_it_needs(tmp_path):
    """A checkpoint written before the body acceleration and the [mps] record were kept (no
    body_acc, no mps_settings; digest without them) still reads, with zero acceleration; a
    restart of it with today's defaults says to name the classic scheme it ran with."""
    from parmps.checkpoint import _digest, write_checkpoint
    from parmps.cli import _check_restart
    from parmps.config import CaseError

    text = _case_text(60 * DT)
    path = str(tmp_path / "old.ckpt.h5")
    write_checkpoint(path, _small_state(), 10, 10 * DT, np.zeros(2), np.array([0.0, -1.0]), text, 1)
    with h5py.File(path, "a") as f:
        del f.attrs["body_acc"], f.attrs["mps_settings"]
        f.attrs["state_sha256"] = _digest(10, 10 * DT, np.zeros(2), np.array([0.0, -1.0]),
                                          text, 1)
    state = read_checkpoint(path)
    assert state["body_acc"] is None and state["mps_settings"] == ""
    with pytest.raises(CaseError, match='scheme = "classic"'):
        _check_restart(parse_case(text), state, path)
    _check_restart(parse_case(_case_text(60 * DT, '[mps]\nscheme = "classic"')), state, path)
