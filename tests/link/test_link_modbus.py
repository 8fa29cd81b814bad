"""A job through the controller's Modbus G-code mailbox, pymodbus over the sim port's second pty."""
import subprocess

import pytest

from hil_sim.firmware import find_firmware
from host.errors import InputError
from hil_sim.safety import cut_coverage, violations
from hil_sim.trace import read_trace

from .test_link_stream import SQUARE

REMOTE_SETTING = "$40"   # remote control over Modbus (docs/modbus.md)


@pytest.fixture
def modbus_controller(tmp_path):
    trace = tmp_path / "trace.csv"
    control = tmp_path / "control.sock"
    p = subprocess.Popen([str(find_firmware()), "--pty", "--modbus-pty", "--speed", "max", "--trace", str(trace),
                          "--control", str(control)], stdout=subprocess.PIPE, text=True)
    port = p.stdout.readline().split(":", 1)[1].strip()
    mb = p.stdout.readline().split(":", 1)[1].strip()
    def stop():
        quit_firmware(control)
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    yield port, mb, trace, stop
    stop()


def quit_firmware(control):
    import socket
    try:
        with socket.socket(socket.AF_UNIX) as s:
            s.connect(str(control))
            s.sendall(b"quit\n")
            s.recv(100)
    except OSError:
        pass


def set_remote(port, value):
    from host.link import grbl
    link = grbl.connect(port)
    try:
        link.write(f"{REMOTE_SETTING}={value}\n".encode())
        assert link.next_response(3) == "ok"
    finally:
        link.close()


def test_job_over_the_mailbox_is_refused_without_remote_control(tmp_path, modbus_controller, run_kerf):
    port, mb, trace, _ = modbus_controller
    job = tmp_path / "sq.nc"
    job.write_text(SQUARE)
    r = run_kerf("send", job, "--modbus", f"rtu://{mb}", "--quiet")
    assert r.returncode == 3 and "refuses remote control" in r.stderr


def test_job_over_the_mailbox_cuts_like_the_serial_one(tmp_path, modbus_controller, run_kerf):
    port, mb, trace, stop = modbus_controller
    set_remote(port, 1)
    job = tmp_path / "sq.nc"
    job.write_text(SQUARE)
    r = run_kerf("send", job, "--modbus", f"rtu://{mb}", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "over Modbus" in r.stdout
    bad = tmp_path / "bad.nc"
    bad.write_text("G21\nG99\n")          # unsupported command: error:20 through the mailbox too
    r = run_kerf("send", bad, "--modbus", f"rtu://{mb}", "--quiet")
    assert r.returncode == 1 and "error:20" in r.stderr
    stop()
    tr = read_trace(trace)
    assert violations(tr, SQUARE) == []
    cov = cut_coverage(tr, SQUARE)
    assert len(cov) == 4 and all(cut > length - 0.05 and twice < 0.05 for _, length, cut, twice in cov)


def test_unreachable_modbus_endpoints(tmp_path, run_kerf):
    job = tmp_path / "sq.nc"
    job.write_text(SQUARE)
    r = run_kerf("send", job, "--modbus", "rtu:///dev/nonexistent-tty", "--quiet")
    assert r.returncode == 2 and "no such serial port" in r.stderr
    r = run_kerf("send", job, "--modbus", "tcp://127.0.0.1:1", "--quiet")
    assert r.returncode == 2 and "refused" in r.stderr
    r = run_kerf("send", job, "--modbus", "ftp://x", "--quiet")
    assert r.returncode == 2 and "scheme" in r.stderr


@pytest.mark.parametrize("url, place", [("tcp://127.0.0.1:abc", None), ("rtu:///dev/ttyUSB0?baud=abc", "baud"),
                                        ("tcp://127.0.0.1:502?unit=999", "unit"), ("tcp://127.0.0.1:502?unit=x", "unit")])
def test_a_bad_modbus_url_is_named(url, place):
    # urllib's and int()'s own errors had ended `kerf send --modbus` in a traceback
    from host.link.modbus import parse_url

    with pytest.raises(InputError) as e:
        parse_url(url)
    assert e.value.file == url and e.value.place == place
