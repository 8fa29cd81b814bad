"""kerf send against the real firmware sim port over a pseudo-terminal."""
import os
import pty
import subprocess

import pytest

from hil_sim.safety import cut_coverage, violations
from hil_sim.trace import read_trace

SQUARE = """G21G90
M4S0
G0X20Y20
S1000
G1X40F1200
G1Y40
G1X20
G1Y20
M5
G0X0Y0
"""


def write_job(tmp_path, text, name="job.nc"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_stream_square_and_trace_is_safe(tmp_path, controller, run_kerf):
    job = write_job(tmp_path, SQUARE)
    r = run_kerf("send", job, "--port", controller.port, "--quiet")
    assert r.returncode == 0, r.stderr
    assert "controller Idle" in r.stdout
    controller.stop()
    trace = read_trace(controller.trace)
    assert violations(trace, SQUARE) == []
    cov = cut_coverage(trace, SQUARE)
    assert len(cov) == 4 and all(cut > length - 0.05 and twice < 0.05 for _, length, cut, twice in cov)


def test_rejected_line_stops_the_job_with_grbl_text(tmp_path, controller, run_kerf):
    job = write_job(tmp_path, "G21G90\n(a comment)\n\nG1X10\nG0X0\n")  # no feed rate yet: error:22
    r = run_kerf("send", job, "--port", controller.port, "--quiet")
    assert r.returncode == 1
    assert "error:22" in r.stderr and "Feed rate has not yet been set" in r.stderr
    assert r.stderr.count("\n") == 1
    # the job file and its own line number (the port and the 2nd line sent, before)
    assert f"{job}: line 4 (G1X10) was rejected by the controller at {controller.port}" in r.stderr, r.stderr


def test_send_response_mode_streams_the_same_job(tmp_path, controller, run_kerf):
    job = write_job(tmp_path, SQUARE)
    r = run_kerf("send", job, "--port", controller.port, "--quiet", "--send-response")
    assert r.returncode == 0, r.stderr
    controller.stop()
    assert violations(read_trace(controller.trace), SQUARE) == []


def test_check_mode_preflight_finds_errors_before_cutting(tmp_path, controller, run_kerf):
    job = write_job(tmp_path, "G21G90\nM4S1000\nG0X5Y5\nG1X10F600\nG4\nG1X0\n")  # G4 without P: error
    r = run_kerf("send", job, "--port", controller.port, "--quiet", "--check")
    assert r.returncode == 1 and "check mode found" in r.stderr
    controller.stop()
    trace = read_trace(controller.trace)
    assert float(trace["power"].max(initial=0)) == 0.0   # nothing was cut


def test_job_outside_the_travel_is_refused_before_sending(tmp_path, controller, run_kerf):
    job = write_job(tmp_path, "G21G90\nG0X5000Y5\n")
    r = run_kerf("send", job, "--port", controller.port, "--quiet")
    assert r.returncode == 2 and "outside the machine's travel" in r.stderr


def test_missing_and_busy_ports(tmp_path, controller, run_kerf):
    job = write_job(tmp_path, SQUARE)
    r = run_kerf("send", job, "--port", "/dev/nonexistent-tty", "--quiet")
    assert r.returncode == 2 and "no such serial port" in r.stderr
    import serial
    holder = serial.Serial(controller.port, exclusive=True)
    try:
        r = run_kerf("send", job, "--port", controller.port, "--quiet")
        assert r.returncode == 2 and "busy" in r.stderr
    finally:
        holder.close()


def test_silent_device_times_out_and_non_grbl_device_is_named(tmp_path, run_kerf):
    job = write_job(tmp_path, SQUARE)
    master, slave = pty.openpty()           # a line nobody answers on
    try:
        r = run_kerf("send", job, "--port", os.ttyname(slave), "--quiet", "--timeout", "1.5")
        assert r.returncode == 3 and "no answer" in r.stderr
    finally:
        os.close(master)
        os.close(slave)
    # a real program that is not GRBL: `cat` on the far end echoes whatever it is sent
    master, slave = pty.openpty()
    echo = subprocess.Popen(["cat"], stdin=master, stdout=master)
    try:
        r = run_kerf("send", job, "--port", os.ttyname(slave), "--quiet", "--timeout", "1.5")
        assert r.returncode == 2 and "does not speak GRBL" in r.stderr
    finally:
        echo.kill()
        echo.wait()
        os.close(master)
        os.close(slave)
