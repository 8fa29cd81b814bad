"""Resuming interrupted jobs: the trace shows every cut made once, none missing."""
import signal
import subprocess
import sys
import threading
import time

import pytest

from hil_sim.safety import cut_coverage, violations
from hil_sim.trace import read_trace
from host.link.journal import DONE, Journal, journal_path_for
from host.link.send import send_job

from .conftest import Controller


def grid_job(n=8, feed=2400):
    """Many short cuts with rapids between them: a job that is still running when interrupted."""
    out = ["G21G90", "M4S0"]
    for k in range(n):
        x, y = 10 + 12 * (k % 4), 10 + 12 * (k // 4)
        out += [f"G0X{x}Y{y}", "S1000", f"G1X{x + 8}F{feed}", f"G1Y{y + 8}", f"G1X{x}", f"G1Y{y}", "S0"]
    out += ["M5", "G0X0Y0"]
    return "\n".join(out) + "\n"


def assert_cut_once(trace_path, program):
    trace = read_trace(trace_path)
    assert violations(trace, program) == []
    cov = cut_coverage(trace, program)
    assert len(cov) == 4 * 8
    for line, length, cut, twice in cov:
        assert cut >= length - 0.05, f"line {line + 1}: only {cut:.3f} of {length:.3f} mm cut"
        assert twice <= 0.05, f"line {line + 1}: {twice:.3f} mm cut twice"


def acked(jpath):
    """Lines acknowledged so far, read from the sender's journal as another process would."""
    import sqlite3
    try:
        db = sqlite3.connect(f"file:{jpath}?mode=ro", uri=True)
        try:
            return db.execute("SELECT count(*) FROM line WHERE state >= 2").fetchone()[0]
        finally:
            db.close()
    except sqlite3.Error:
        return 0


class Interrupt(Exception):
    pass


def test_resume_after_the_host_went_away(tmp_path, run_kerf):
    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    c = Controller(tmp_path, "--speed", "1").start()
    try:
        def stop_at(done, total, status):
            if done >= 30:
                raise Interrupt()
        with pytest.raises(Interrupt):
            send_job(job, c.port, progress=stop_at)
        j = Journal(journal_path_for(job))
        counts = j.counts()
        assert counts.get("pending", 0) > 0 and counts.get("acked", 0) + counts.get("done", 0) >= 30
        j.close()
        r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
        assert r.returncode == 0, r.stderr
        assert "resumed from line" in r.stdout
    finally:
        c.stop()
    assert_cut_once(c.trace, job.read_text())


def test_resume_after_kill_9_of_the_sender(tmp_path, run_kerf):
    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    c = Controller(tmp_path, "--speed", "1").start()
    try:
        p = subprocess.Popen([sys.executable, "-m", "host.cli", "send", str(job), "--port", c.port, "--quiet"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        jpath = journal_path_for(job)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and acked(jpath) < 25:
            time.sleep(0.05)
        assert p.poll() is None, p.stderr.read()
        p.send_signal(signal.SIGKILL)
        p.wait()
        r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
        assert r.returncode == 0, r.stderr
    finally:
        c.stop()
    assert_cut_once(c.trace, job.read_text())


def test_resume_refuses_a_journal_of_another_job(tmp_path, controller, run_kerf):
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    a.write_text("G21G90\nG0X1\n")
    b.write_text("G21G90\nG0X2\n")
    assert run_kerf("send", a, "--port", controller.port, "--quiet").returncode == 0
    r = run_kerf("send", b, "--port", controller.port, "--resume", "--journal", str(journal_path_for(a)), "--quiet")
    assert r.returncode == 2 and "another job" in r.stderr


def test_resume_after_a_controller_reset_mid_cut(tmp_path, run_kerf):
    from host.errors import MachineFault, JobFailed

    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    c = Controller(tmp_path, "--speed", "1").start()
    try:
        pressed = []

        def reset_at(done, total, status):
            if done >= 30 and not pressed:
                pressed.append(c.command("reset"))   # the reset button, mid-job
        with pytest.raises((MachineFault, JobFailed)) as e:
            send_job(job, c.port, progress=reset_at)
        assert "reset" in str(e.value) or "ALARM" in str(e.value)
        r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
        assert r.returncode == 0, r.stderr
    finally:
        c.stop()
    assert_cut_once(c.trace, job.read_text())


def test_resume_after_a_reset_where_a_later_rapid_crosses_the_stop_point(tmp_path, run_kerf):
    # reset on a square's bottom edge, which the rapid to the next square (already sent) runs along too: the resume
    # had taken the latest line through the stop point, the rapid, and skipped the rest of the square (five lines)
    from host.errors import MachineFault, JobFailed

    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    c = Controller(tmp_path, "--speed", "1").start()
    try:
        def reset_on_the_third_bottom_edge():
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                st = dict(w.split("=", 1) for w in c.command("status").split()[1:])
                if 36 < float(st["x"]) < 40 and abs(float(st["y"]) - 10) < 1e-6 and float(st["power"]) > 0:
                    c.command("reset")
                    return
                time.sleep(0.002)
        presser = threading.Thread(target=reset_on_the_third_bottom_edge)
        presser.start()
        with pytest.raises((MachineFault, JobFailed)):
            send_job(job, c.port)
        presser.join()
        where = c.command("status")
        r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
        assert r.returncode == 0, r.stderr
    finally:
        c.stop()
    x, y = (float(w[2:]) for w in where.split()[1:3])
    assert y == pytest.approx(10.0) and 34 < x < 42, where  # on line 19, G1X42 from (34, 10), crossed by line 24
    assert_cut_once(c.trace, job.read_text())
