"""Malformed case files and command lines: one line on stderr, exit code 2, no traceback."""
import os

import pytest

from tests_helpers import run_parmps, small_wedge_toml

GOOD = small_wedge_toml()


def _edit(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new)


_W = 'arrangement = "uniform"'
# (case text, a fragment the message must contain)
CORPUS = {
    "typo_key": (_edit("spacing = 0.01", "spacnig = 0.01"), "did you mean 'spacing'"),
    "typo_table": (_edit("[fluid]", "[fluids]"), "unknown table [fluids]"),
    "negative_spacing": (_edit("spacing = 0.01", "spacing = -0.01"), "spacing = -0.01"),
    "zero_dt": (_edit("dt = 0.0004", "dt = 0.0"), "[time] dt"),
    "string_number": (_edit("spacing = 0.01", 'spacing = "fine"'), "expected a number"),
    "bool_number": (_edit("gravity = 9.81", "gravity = true"), "expected a number"),
    "bad_choice": (_edit('arrangement = "uniform"', 'arrangement = "staircase"'),
                   "'uniform', 'lattice'"),
    "angle_range": (_edit("deadrise_deg = 45.0", "deadrise_deg = 95.0"), "deadrise_deg"),
    "wedge_outside": (_edit("apex = [0.6, 0.5]", "apex = [1.15, 0.5]"), "inside the tank"),
    "wedge_too_high": (_edit("apex = [0.6, 0.5]", "apex = [0.6, 0.75]"), "wedge top"),
    "water_outside": (_edit("x = [0.0, 1.2]", "x = [0.0, 1.5]"), "[water.0] x"),
    "water_inverted": (_edit("y = [0.0, 0.5]", "y = [0.5, 0.1]"), "[water.0] y"),
    "missing_table": (_edit("[time]\ndt = 0.0004\nt_end = 0.06", ""), "missing required table"),
    "missing_key": (_edit("height = 0.8\n", ""), "missing required key 'height'"),
    "dt_cfl": (_edit("dt = 0.0004", "dt = 0.004"), "half the neighbour skin"),
    "not_toml": ("this is = = not toml [", "not valid TOML"),
    "empty": ("", "empty case file"),
    "apex_shape": (_edit("apex = [0.6, 0.5]", "apex = [0.6]"), "expected two numbers"),
    "both_height_width": (_edit("height = 0.15", "height = 0.15\nwidth = 0.3"),
                          "exactly one of height or width"),
    "spacing_not_whole": (_edit("spacing = 0.01", "spacing = 0.007"), "whole number"),
    "wedge_hits_bottom": (_edit("t_end = 0.06", "t_end = 0.6"), "closer than 4 spacings"),
    "negative_every": (_edit("snapshot_every = 50", "snapshot_every = -5"), "snapshot_every"),
    "unknown_solver_key": ("[solver]\nksp_rtol = 1e-8\n" + GOOD, "did you mean 'rtol'"),
    "coarse_wedge": (_edit("height = 0.15", "height = 0.03"), "4 spacings"),
    "water_overlap": (_edit("[wedge]", "[[water]]\nx = [0.5, 0.9]\ny = [0.3, 0.6]\n[wedge]"),
                      "overlap"),
    "water_plain_table": (_edit("[[water]]", "[water]"), "write each block as [[water]]"),
    "nan_literal": (_edit("spacing = 0.01", "spacing = nan"), "finite number"),
    "inf_literal": (_edit("t_end = 0.06", "t_end = inf"), "finite number"),
    "huge_integer": (_edit("t_end = 0.06", "t_end = 12345678901234567890123456"),
                     "[time] t_end"),
    "huge_integer_int_key": (_edit("snapshot_every = 50",
                                   "snapshot_every = 123456789012345678901234567"),
                             "snapshot_every"),
    "list_for_number": (_edit("gravity = 9.81", "gravity = [9.81]"), "expected a number"),
    "bool_for_list": (_edit("apex = [0.6, 0.5]", "apex = true"), "expected two numbers"),
    "duplicate_key": (_edit("spacing = 0.01", "spacing = 0.01\nspacing = 0.02"),
                      "not valid TOML"),
    "duplicate_table": (_edit("[fluid]", "[time]\ndt = 0.0004\n[fluid]"), "not valid TOML"),
    "heel_past_deadrise": (_edit(_W, _W + "\nheel_deg = 50.0"), "heel_deg = 50"),
    "bad_motion": (_edit(_W, _W + '\nmotion = "falling"'), "'prescribed', 'prescribed_table'"),
    "table_missing_file": (_edit(_W, _W + '\nmotion = "prescribed_table"\n'
                                 'velocity_table = "nope.csv"'), "no such file"),
    "table_not_named": (_edit(_W, _W + '\nmotion = "prescribed_table"'), "needs velocity_table"),
    "table_unused": (_edit(_W, _W + '\nvelocity_table = "v.csv"'), "only read with"),
    "free_heave_too_light": (_edit(_W, _W + '\nmotion = "free_heave"\nmass = 1.0'),
                             "added mass"),
    "mass_unused": (_edit(_W, _W + "\nmass = 50.0"), "only used with"),
    "oblique_leaves_tank": (_edit(_W, _W + "\nhorizontal_velocity = 10.0"), "outside"),
    "zero_speed_prescribed": (_edit(_W, _W + "\nvelocity = 0.0"), "velocity = 0 m/s: must be > 0"),
    "damping_without_settle": (_edit("t_end = 0.06", "t_end = 0.06\nsettle_damping = 0.02"),
                               "only used with settle > 0"),
    "sparse_bounds_inverted": (GOOD + "\n[mps]\nsparse_n_low = 0.7\n",
                               "sparse_n_low = 0.7: must not exceed sparse_n_high"),
}


def run_cli(args, cwd, mpi: int = 0, timeout: float = 60):
    return run_parmps(args, cwd, mpi, timeout)


def _assert_one_line(res, fragment, mpi: int = 0):
    """Exit 2 with one line; under mpirun, one line of ours beside Open MPI's own notice."""
    assert res.returncode == 2, (res.returncode, res.stderr)
    lines = [ln for ln in res.stderr.splitlines()
             if ln.strip() and (not mpi or ln.startswith("parmps:"))]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("parmps: error:")
    assert fragment in lines[0], lines[0]
    assert "Traceback" not in res.stderr + res.stdout


@pytest.mark.parametrize("name", sorted(CORPUS))
def test_malformed_case_exits_2_with_one_line(tmp_path, name):
    text, fragment = CORPUS[name]
    (tmp_path / "bad.toml").write_text(text)
    _assert_one_line(run_cli(["bad.toml"], tmp_path), fragment)


@pytest.mark.parametrize("args,fragment", [
    (["missing.toml"], "not found"),
    (["."], "is a directory"),
    (["case.toml", "--t-end", "-1"], "--t-end"),
    (["case.toml", "--t-end", "abc"], "invalid float"),
    (["case.toml", "--no-such-flag"], "unrecognized arguments"),
    (["case.toml", "--output", "/proc/parmps/out.h5"], "not writable"),
])
def test_bad_command_line_exits_2(tmp_path, args, fragment):
    (tmp_path / "case.toml").write_text(GOOD)
    _assert_one_line(run_cli(args, tmp_path), fragment)


@pytest.mark.parametrize("mpi", [0, 2])
def test_unusual_files_exit_2(tmp_path, mpi):
    """Non-UTF-8 bytes, a file of tens of MB, a symlink loop: one line each, serially and on
    2 ranks; a path with spaces is an ordinary path."""
    (tmp_path / "bin.toml").write_bytes(GOOD.encode() + b"\n# \xff\xfe\x00\x01\n")
    _assert_one_line(run_cli(["bin.toml"], tmp_path, mpi), "not a text", mpi)
    with open(tmp_path / "big.toml", "w") as fh:
        fh.write(GOOD)
        fh.write(("# " + "x" * 98 + "\n") * 300_000)           # 30 MB of comments
    _assert_one_line(run_cli(["big.toml"], tmp_path, mpi), "is not a case file", mpi)
    os.symlink("loop_b.toml", tmp_path / "loop_a.toml")
    os.symlink("loop_a.toml", tmp_path / "loop_b.toml")
    _assert_one_line(run_cli(["loop_a.toml"], tmp_path, mpi), "loop_a.toml", mpi)
    spaced = tmp_path / "a folder with spaces"
    spaced.mkdir()
    (spaced / "my case.toml").write_text(GOOD.replace("t_end = 0.06", "t_end = 0.002"))
    res = run_cli([str(spaced / "my case.toml"), "-o", str(spaced / "out put.h5"), "-q"],
                  tmp_path, mpi, timeout=120)
    assert res.returncode == 0 and (spaced / "out put.h5").is_file(), res.stderr


# One case of the corpus per place in the case reader that raises (TOML, tables and keys, each
# kind of value check, the geometry / time checks, the body motion checks, a file it opens).
# Every case of the corpus ends in the same CaseError handler of cli.main, before MPI starts
# and with the rank taken from the environment, so under mpirun they take one path; the text
# of each message is checked case by case, serially, above.
UNDER_MPI = ("not_toml", "empty", "duplicate_table", "typo_key", "typo_table", "missing_table",
             "missing_key", "water_plain_table", "string_number", "nan_literal",
             "huge_integer", "bad_choice", "angle_range", "wedge_outside", "water_overlap",
             "dt_cfl", "wedge_hits_bottom", "free_heave_too_light", "table_missing_file")


def test_malformed_corpus_under_mpi_one_line_each_no_hang(tmp_path):
    """The corpus under mpirun -n 2, a case from each place that raises: each case gives its
    one line once (rank 0) and all ranks exit (the timeout would catch a hang)."""
    for name in UNDER_MPI:
        text, fragment = CORPUS[name]
        (tmp_path / "bad.toml").write_text(text)
        res = run_cli(["bad.toml"], tmp_path, mpi=2, timeout=60)
        assert res.returncode == 2, (name, res.returncode, res.stderr)
        lines = [ln for ln in res.stderr.splitlines() if ln.startswith("parmps: error:")]
        assert len(lines) == 1 and fragment in lines[0], (name, res.stderr)
        assert "Traceback" not in res.stderr, name
