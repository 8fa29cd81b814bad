"""`kerf sim` on the command line: --pty endpoints, --capture, scenario and input errors (exit 2, one line)."""
import json
import signal
import subprocess
import sys

import cv2
import numpy as np
import pytest

from hil_sim.trace import format_trace, synthetic_trace
from sim_testkit import REPO_ROOT

JOB = {"format": "kerf.job/1", "gcode": "job.nc",
       "profile": {"machine": {"bed_mm": [400.0, 300.0]}, "tool": {"kind": "laser", "kerf_mm": 0.2},
                   "sheet": {"material": "plywood-3mm"}},
       "sheet": {"width": 300.0, "height": 200.0, "thickness": 3.0, "origin": [50.0, 50.0]},
       "placements": [{"piece": "p0", "outline": [[100, 100], [140, 100], [140, 130], [100, 130]], "holes": []}]}


@pytest.fixture
def cut_square(tmp_path):
    """A job doc and the trace of its square cut on the nominal outline's kerf-compensated path."""
    job = tmp_path / "job.job.json"
    job.write_text(json.dumps(JOB))
    trace = tmp_path / "trace.csv"
    path = [(99.9, 99.9), (140.1, 99.9), (140.1, 130.1), (99.9, 130.1), (99.9, 99.9)]
    trace.write_text(format_trace(synthetic_trace(path, 400.0, 1.0)))
    return job, trace


def test_sim_pty_prints_its_endpoints_and_serves_until_stopped(tmp_path):
    trace = tmp_path / "t.csv"
    proc = subprocess.Popen([sys.executable, "-m", "host.cli", "sim", "--pty", "--trace", str(trace)],
                            cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        port = proc.stdout.readline().strip()
        rtu = proc.stdout.readline().strip()
        cell = proc.stdout.readline().strip()
        assert port.startswith("port: /dev/pts/")
        assert rtu.startswith("modbus-rtu: /dev/pts/")
        assert cell.startswith("cell-io: 127.0.0.1:")
        from host.link import grbl

        link = grbl.connect(port.split(": ")[1])   # it greets as GRBL 1.1 (the handshake checks)
        try:
            assert link.poll_status(2.0)["state"] == "Idle"
        finally:
            link.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=15) == 0
    assert trace.read_text().startswith("t_s,x_mm,y_mm,z_mm,power,state\n")


def test_sim_capture_writes_a_photograph_of_the_cut_sheet(cut_square, tmp_path, run_kerf):
    job, trace = cut_square
    out = tmp_path / "cam.png"
    done = run_kerf("sim", "--capture", out, "--job", job, "--trace", trace, "--seed", "2")
    assert done.returncode == 0, done.stderr
    img = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert img.shape == (3000, 4000) and img.dtype == np.uint8
    assert 20 < img.mean() < 200


@pytest.mark.parametrize("text,complaint", [
    ('[[fault]]\nat = 1\nkind = "meteor"\n', "fault[0].kind: unknown fault kind 'meteor'"),
    ('[[fault]]\nat = "soon"\nkind = "door-open"\n', "fault[0].at: expected a float"),
    ('[[fault]]\nat = 1\nkind = "serial-noise"\ndrop_rate = 2\n', "fault[0].drop_rate: expected a number from 0 to 1"),
    # nan and inf are TOML numbers: each had passed (at = nan) or ended in a traceback (settle inf)
    ('[[fault]]\nat = nan\nkind = "door-open"\n', "fault[0].at: expected a number from 0 to 1e+06, got nan"),
    ('[[fault]]\nat = 1\nkind = "door-open"\nduration = inf\n', "fault[0].duration: expected a number from 0"),
    ('[[fault]]\nkind = "camera-blur"\nsigma_px = -5.0\n', "fault[0].sigma_px: expected a number from 0 to 100"),
    ('[[fault]]\nkind = "camera-dark"\ngain = -1.0\n', "fault[0].gain: expected a number from 0 to 1"),
    ('[[fault]]\nat = 1\nkind = "power-loss"\noff_s = -5.0\n', "fault[0].off_s: expected a number from 0"),
    ('[settle]\nshift_mm = inf\n', "settle.shift_mm: expected a number from 0 to 50, got inf"),
    ('[settle]\nturn_deg = nan\n', "settle.turn_deg: expected a number from 0 to 180, got nan"),
    ('seed = -1\n', "seed: expected a non-negative integer"),
    ('[[fault]\n', "malformed TOML"),
])
def test_sim_bad_scenario_is_one_line_exit_2(tmp_path, capsys, text, complaint):
    from host.cli import main

    scen = tmp_path / "s.toml"
    scen.write_text(text)
    assert main(["sim", "--pty", "--scenario", str(scen)]) == 2
    out, err = capsys.readouterr()
    assert complaint in err and len(err.strip().splitlines()) == 1
    assert out == ""


def test_sim_bad_inputs_are_one_line_exit_2(tmp_path, cut_square, capsys, run_kerf):
    from host.cli import main

    job, trace = cut_square
    done = run_kerf("sim")   # once through the installed entry point, the rest in-process
    assert done.returncode == 2 and "--stdio or --pty" in done.stderr and len(done.stderr.splitlines()) == 1
    cases = [
        (["sim", "--pty", "--scenario", tmp_path / "none.toml"], "no such file"),
        (["sim", "--capture", tmp_path / "x.png", "--job", job], "needs --job"),
        (["sim", "--capture", tmp_path / "x.jpg", "--job", job, "--trace", trace], "lossless"),
        (["sim", "--capture", tmp_path / "x.png", "--job", tmp_path / "nojob.json", "--trace", trace], "no such file"),
        (["sim", "--capture", tmp_path / "x.png", "--job", job, "--trace", tmp_path / "none.csv"], "no such file"),
    ]
    for args, complaint in cases:
        assert main([str(a) for a in args]) == 2, args
        err = capsys.readouterr().err
        assert complaint in err and len(err.strip().splitlines()) == 1, (args, err)
    assert not (tmp_path / "x.png").exists()


def test_sim_missing_firmware_is_a_machine_fault_with_the_reason(tmp_path, run_kerf):
    done = run_kerf("sim", "--pty", env={"KERF_FW_SIM": str(tmp_path / "no-such-fw")})
    assert done.returncode == 3
    assert "not an executable file" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert done.stdout == ""


def test_sim_shipped_example_scenario_reads():
    from hil_sim.scenario import KINDS, read_scenario

    scen = read_scenario(REPO_ROOT / "hil_sim" / "data" / "scenario-example.toml")
    assert [f["kind"] for f in scen["faults"]] == ["serial-noise", "door-open", "extraction-fail", "modbus-freeze"]
    assert [f["kind"] for f in scen["camera"]] == ["camera-blur"]
    assert all(f["kind"] in KINDS for f in scen["faults"] + scen["camera"])


def test_sim_nvs_is_written_only_over_a_store(tmp_path, run_kerf):
    # `kerf sim --nvs pieces.json` had made the file 2048 bytes of controller store; the sim port refuses too
    from hil_sim.firmware import find_firmware

    victim = tmp_path / "pieces.json"
    victim.write_text('{"format": "kerf.pieces/1", "pieces": []}\n')
    before = victim.read_bytes()
    done = run_kerf("sim", "--stdio", "--nvs", victim, input="")
    assert done.returncode == 2 and done.stderr.strip().endswith("not overwritten"), done.stderr
    port = subprocess.run([str(find_firmware()), "--stdio", "--nvs", str(victim)], input=b"", capture_output=True)
    assert port.returncode == 2 and b"not a controller store" in port.stderr
    assert victim.read_bytes() == before
    store = tmp_path / "nvs.bin"
    assert run_kerf("sim", "--stdio", "--nvs", store, input="").returncode == 0
    assert store.stat().st_size == 2048
    assert run_kerf("sim", "--stdio", "--nvs", store, input="").returncode == 0  # its own store again


@pytest.mark.parametrize("how", ["--pty", "--stdio"])
def test_sim_trace_that_cannot_be_written_is_refused_before_the_cell_starts(tmp_path, run_kerf, how):
    # the trace is merged into place when the cell stops: `--pty` had served the whole session and lost its trace
    blocker = tmp_path / "afile"
    blocker.write_text("")
    for trace, complaint in ((blocker / "t.csv", "cannot make its folder"), (tmp_path, "is a folder")):
        r = run_kerf("sim", how, "--trace", trace, input="", timeout=20)
        assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
        assert r.stderr.count("\n") == 1 and complaint in r.stderr and str(trace) in r.stderr, r.stderr


@pytest.mark.parametrize("rows, complaint", [
    ("0,0,0,0,0,Idle\n\n1,0,0,0,5,Run\n", "line 4: power must be from 0 to 1"),   # before: read as it stood
    ("0,0,0,0,0,Idle\n1,0,0,0,-3,Run\n", "line 3: power must be from 0 to 1"),
    ("0,0,0,0,0,Idle\n1,nan,0,0,0,Run\n", "line 3: a number is not finite"),
    ("1,0,0,0,0,Idle\n\n0,0,0,0,0,Run\n", "line 4: time goes backwards")])       # before: named line 3
def test_a_bad_trace_row_is_named_by_its_line(rows, complaint):
    from hil_sim.trace import HEADER, parse_trace
    from host.errors import InputError

    with pytest.raises(InputError) as e:
        parse_trace(",".join(HEADER) + "\n" + rows, "tr.csv")
    assert str(e.value) == f"tr.csv: {complaint}" + (" (CONTRACTS §6)" if "power" in complaint else "")
