"""Cell interlocks read over Modbus TCP (the simulated cell's pymodbus server on loopback)."""
import threading
import time

import pytest

from hil_sim.cellio import CellIOServer, CellSignals
from hil_sim.safety import cut_coverage, violations
from hil_sim.trace import read_trace
from host.errors import JobFailed, MachineFault
from host.link.send import send_job

from .test_link_resume import grid_job


@pytest.fixture
def cell():
    signals = CellSignals()
    server = CellIOServer(signals)
    yield signals, "%s:%d" % server.address
    server.close()


def test_job_does_not_start_with_the_door_open(tmp_path, controller, cell, run_kerf):
    signals, addr = cell
    signals.set(door_closed=False)
    job = tmp_path / "j.nc"
    job.write_text(grid_job(2))
    r = run_kerf("send", job, "--port", controller.port, "--cell", addr, "--quiet")
    assert r.returncode == 1 and "door closed is not good" in r.stderr


def test_door_opened_mid_job_holds_then_resumes(tmp_path, cell, realtime_controller):
    signals, addr = cell
    job = tmp_path / "j.nc"
    job.write_text(grid_job(4))
    c = realtime_controller
    try:
        threading.Timer(1.0, lambda: signals.set(door_closed=False)).start()
        threading.Timer(2.0, lambda: signals.set(door_closed=True)).start()
        result = send_job(job, c.port, cell=addr, auto_resume_s=0.5)
        kinds = [k for _, k, _ in result.cell_events]
        assert kinds[:3] == ["hold", "clear", "resume"]
    finally:
        c.stop()
    trace = read_trace(c.trace)
    # a door the host sees open is GRBL's safety-door command (beam out at once), not a feed hold, which lets an M4
    # cut go on to the stop
    assert any(s.startswith("Door") for s in trace["state"])
    assert violations(trace, job.read_text()) == []


def test_estop_resets_the_controller_and_fails_the_job(tmp_path, cell, realtime_controller):
    signals, addr = cell
    job = tmp_path / "j.nc"
    job.write_text(grid_job(4))
    c = realtime_controller
    try:
        threading.Timer(1.0, lambda: signals.set(estop_ok=False)).start()
        with pytest.raises(MachineFault) as e:
            send_job(job, c.port, cell=addr)
        assert "e-stop" in str(e.value)
    finally:
        c.stop()
    trace = read_trace(c.trace)
    assert violations(trace, job.read_text()) == []
    assert trace["power"][-1] == 0


def test_silent_cell_device_holds_the_job(tmp_path, cell, realtime_controller):
    signals, addr = cell
    job = tmp_path / "j.nc"
    job.write_text(grid_job(4))
    c = realtime_controller
    try:
        threading.Timer(1.0, lambda: signals.set(heartbeat_frozen=True)).start()
        threading.Timer(3.0, lambda: signals.set(heartbeat_frozen=False)).start()
        result = send_job(job, c.port, cell=addr, auto_resume_s=0.3)
        assert any("heartbeat" in d for _, _, d in result.cell_events)
    finally:
        c.stop()


def test_an_interrupted_sender_stops_the_machine_and_the_resume_checks_the_cell(tmp_path, cell, run_kerf):
    # SIGTERM (as Ctrl-C) had ended the sender and left the controller cutting with no one watching; and
    # `--resume --cell` had not looked at the cell at all: it cut on with extraction failed
    import signal
    import subprocess
    import sys

    from host.link.journal import journal_path_for

    from .conftest import Controller
    from .test_link_resume import acked

    signals, addr = cell
    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    c = Controller(tmp_path, "--speed", "1").start()
    try:
        sender = subprocess.Popen([sys.executable, "-m", "host.cli", "send", str(job), "--port", c.port, "--cell", addr,
                                   "--quiet"], stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30
        while acked(journal_path_for(job)) < 20 and time.monotonic() < deadline:
            time.sleep(0.05)
        sender.send_signal(signal.SIGTERM)
        err = sender.communicate(timeout=30)[1]
        assert sender.returncode == 3 and "the sender was interrupted; the machine is held" in err, err
        time.sleep(0.5)
        state = c.command("status")
        signals.set(extraction_failed=True)
        r = run_kerf("send", job, "--port", c.port, "--cell", addr, "--resume", "--quiet")
        assert r.returncode == 1 and "extraction running is not good" in r.stderr, r.stdout + r.stderr
        signals.set(extraction_failed=False)
        r = run_kerf("send", job, "--port", c.port, "--cell", addr, "--resume", "--quiet")
        assert r.returncode == 0 and "resumed from line" in r.stdout, r.stdout + r.stderr
        r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
        assert r.returncode == 2 and "nothing to resume" in r.stderr, r.stderr  # had been an IndexError
    finally:
        c.stop()
    assert "state=Hold" in state and "power=0.0000" in state, state  # held, beam off, while no sender ran
    trace = read_trace(c.trace)
    assert violations(trace, job.read_text()) == []
    # every line cut once, the one the hold stopped on too: an M4 cut goes on to the stop in a feed hold (the beam had
    # gone out at once, and the line's deceleration, 2.4 mm at 2 400 mm/min, stayed uncut)
    short = [(line, length - cut) for line, length, cut, twice in cut_coverage(trace, job.read_text())
             if cut < length - 0.05]
    assert short == [], short
    assert all(twice <= 0.05 for *_, twice in cut_coverage(trace, job.read_text()))


def test_a_quiet_send_says_as_it_happens_when_the_cell_holds_the_job_and_when_it_goes_on(tmp_path, cell,
                                                                                         realtime_controller):
    # the cell's events were printed only after the job, and with --quiet nothing said that a job was waiting; the
    # bar, fed only on answers (none come while held), kept showing Run
    import subprocess
    import sys

    from host.link.journal import journal_path_for

    from .test_link_resume import acked

    signals, addr = cell
    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    sender = subprocess.Popen([sys.executable, "-m", "host.cli", "send", str(job), "--port", realtime_controller.port,
                               "--cell", addr, "--quiet", "--auto-resume", "0.3"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while acked(journal_path_for(job)) < 12 and time.monotonic() < deadline:
            time.sleep(0.05)
        signals.set(extraction_failed=True)
        time.sleep(1.5)
        signals.set(extraction_failed=False)
        out, err = sender.communicate(timeout=60)
    finally:
        sender.kill()
    assert sender.returncode == 0, err
    lines = err.splitlines()
    i = lines.index("cell: hold: extraction stopped: feed hold")
    held = next(k for k, line in enumerate(lines) if line.startswith("controller held (feed hold): cycle start resumes"))
    assert i < held < lines.index("controller running again"), lines
    assert "cell: resume: cycle start after the interlock cleared" in lines and "cell:" not in out
