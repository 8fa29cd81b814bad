"""The `kerf` command as a whole: help, usage errors, and the checks every writing command makes first."""
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PIECES = REPO / "examples" / "staircase.pieces.json"
SHAPES = [REPO / "examples" / "shapes" / f for f in ("dog_head.json", "bone.json")]


def test_every_subcommand_has_help(run_kerf):
    for cmd in (["dissect", "lattice"], ["dissect", "approx"], ["planar"], ["gcode"], ["sim"], ["send"],
                ["verify"], ["calibrate"], ["run"]):
        r = run_kerf(*cmd, "--help")
        assert r.returncode == 0, (cmd, r.stderr)
        assert "usage: kerf" in r.stdout


def test_unknown_command_is_usage_error(run_kerf):
    r = run_kerf("frobnicate")
    assert r.returncode == 2
    assert "invalid choice" in r.stderr



def _one_line(r):
    return r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


@pytest.mark.parametrize("argv", [["gcode", PIECES, "-o", "x.nc", "--spacing", "abc"], ["frobnicate"],
                                  ["dissect", "approx", *SHAPES, "-k", "2"], ["send", "job.nc"]])
def test_usage_errors_are_one_line(run_kerf, argv):
    # argparse had printed its usage block first (4–10 lines)
    r = run_kerf(*argv)
    assert _one_line(r) and "--help" in r.stderr, r.stderr


@pytest.mark.parametrize("argv", [["gcode", PIECES, "-o", "{tmp}/j.nc"], ["dissect", "approx", *SHAPES, "-k", "2",
                                                                         "-o", "{tmp}/d.json"],
                                  ["planar", "design.json", "-o", "{tmp}/p"], ["run", "r.toml"], ["sim", "--stdio"]])
def test_a_negative_seed_is_a_usage_error(run_kerf, tmp_path, argv):
    # numpy's "expected non-negative integer" had ended them in a traceback
    r = run_kerf(*[str(a).format(tmp=tmp_path) for a in argv], "--seed", "-1")
    assert _one_line(r) and "--seed" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_gcode_does_not_write_over_its_input_or_into_a_file(run_kerf, tmp_path):
    src = tmp_path / "p.json"
    src.write_bytes(PIECES.read_bytes())
    r = run_kerf("gcode", src, "-o", src)
    assert _one_line(r) and "is also an input" in r.stderr, r.stderr
    assert src.read_bytes() == PIECES.read_bytes()
    (tmp_path / "afile").write_text("x")
    r = run_kerf("gcode", src, "-o", tmp_path / "afile" / "j.nc")
    assert _one_line(r) and "cannot make its folder" in r.stderr, r.stderr  # before: FileExistsError traceback
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "j.job.json").mkdir()  # the sidecar's name taken by a folder
    r = run_kerf("gcode", src, "-o", tmp_path / "out" / "j.nc")
    assert _one_line(r) and "is a folder" in r.stderr, r.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["j.job.json"]  # before: j.nc was left


def test_dissect_approx_checks_its_outputs_and_limits_before_searching(run_kerf, tmp_path):
    shape = tmp_path / "a.json"
    shape.write_bytes(SHAPES[0].read_bytes())
    for argv, complaint in [(["-o", shape], "is also an input"), (["-o", tmp_path / "d.json", "--refine-factor", "1000"],
                                                                  "at most 8"),
                            (["-o", tmp_path / "d.json", "--interval-min", "50", "--interval-max", "2"],
                             "above --interval-max")]:
        r = run_kerf("dissect", "approx", shape, SHAPES[1], "-k", "2", "--time-limit", "5", *argv)
        assert _one_line(r) and complaint in r.stderr, (argv, r.stderr)  # before: 1000 ended in a segfault
    assert shape.read_bytes() == SHAPES[0].read_bytes() and sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


def test_gcode_check_uses_the_default_profiles_bed(run_kerf, tmp_path):
    # with no profile named anywhere the check had had no bed and said "ok" to a move 500 mm off it
    nc = tmp_path / "off.nc"
    nc.write_text("G21 G90\nG0 X-500 Y-500\n")
    r = run_kerf("gcode", "--check", nc)
    assert r.returncode == 1 and "outside-bed" in r.stdout, r.stdout + r.stderr


def test_a_fault_in_kerf_itself_is_one_line_with_the_traceback_kept(monkeypatch, capsys):
    # Named fake: a command that fails with an exception kerf does not expect (there is no input that makes one
    # on purpose).  Before, Python's traceback was the whole message
    import re

    import host.run
    from host.cli import main

    def broken(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(host.run, "run", broken)
    assert main(["run", "x.toml"]) == 1
    err = capsys.readouterr().err
    m = re.fullmatch(r"kerf: internal error: ZeroDivisionError: division by zero \(.*traceback in (\S+)\)\n", err)
    assert m, err
    kept = Path(m.group(1))
    assert "Traceback" in kept.read_text() and "broken" in kept.read_text()
    kept.unlink()
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "run", "x.toml"])


def test_a_terminated_worker_of_a_search_pool_prints_nothing():
    # kerf turns SIGTERM into KeyboardInterrupt (a sender stops the machine first); the searches' forked pool workers
    # inherited that, and Pool.terminate() made each print a KeyboardInterrupt traceback at the end of a dissection
    import subprocess
    import sys

    code = ("import multiprocessing as mp, os, signal, time, host.cli as c\n"
            "c._MAIN_PID = os.getpid()  # as c.main() does\n"
            "signal.signal(signal.SIGTERM, c._interrupted)\n"
            "pool = mp.get_context('fork').Pool(2)\n"
            "pool.map_async(time.sleep, [30, 30])\n"
            "time.sleep(0.5)\n"
            "pool.terminate()\n"
            "pool.join()\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_write_files_is_all_or_nothing(tmp_path):
    from host.errors import InputError
    from host.fileio import write_files

    (tmp_path / "a.txt").write_text("old")
    with pytest.raises(InputError, match="is a folder"):
        write_files({tmp_path / "a.txt": "new", tmp_path / "b.bin": b"\x00", tmp_path: "a folder cannot be a file"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"] and (tmp_path / "a.txt").read_text() == "old"
    write_files({tmp_path / "a.txt": "new", tmp_path / "b.bin": b"\x00"})
    assert (tmp_path / "a.txt").read_text() == "new" and (tmp_path / "b.bin").read_bytes() == b"\x00"
