"""Resuming interrupted jobs: the trace shows every cut made once, none missing."""
import signal
import subprocess
import sys
import threading
import time

import pytest

from hil_sim.safety import cut_coverage, violations
from hil_sim.trace import read_trace
from host.link.journal import Journal, journal_path_for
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


def configure(c, *lines):
    """Send setting lines ($21=1, $H, …) to Controller c, each accepted."""
    from host.link import grbl
    from host.link.preflight import collect_answer

    link = grbl.connect(c.port)
    try:
        for line in lines:
            link.write(line.encode() + b"\n")
            assert collect_answer(link, timeout=120)[-1] == "ok", line
    finally:
        link.close()


def once_after(lines, c, command):
    """A progress callback that sends `command` on c's control channel once `lines` lines are answered."""
    sent = []

    def progress(done, total, status):
        if done >= lines and not sent:
            sent.append(c.command(command))
    return progress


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


def kill_9_sender(job, c, after):
    """`kerf send job` to Controller c in its own process, killed with SIGKILL once `after` lines are acknowledged."""
    p = subprocess.Popen([sys.executable, "-m", "host.cli", "send", str(job), "--port", c.port, "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    jpath = journal_path_for(job)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and acked(jpath) < after:
        time.sleep(0.05)
    assert p.poll() is None, p.stderr.read()
    p.send_signal(signal.SIGKILL)
    p.wait()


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
        kill_9_sender(job, c, after=25)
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
        with pytest.raises((MachineFault, JobFailed)) as e:
            send_job(job, c.port, progress=once_after(30, c, "reset"))   # the reset button, mid-job
        assert "reset" in str(e.value) or "ALARM" in str(e.value)
        r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
        assert r.returncode == 0, r.stderr
        # without homing the position GRBL kept is trusted, and the operator is told so
        assert "ALARM:3" in str(e.value) and "reset while moving (ALARM:3); its position is trusted" in r.stderr
    finally:
        c.stop()
    assert_cut_once(c.trace, job.read_text())


def test_a_resume_after_a_hard_limit_is_refused_without_homing(tmp_path, run_kerf, realtime_controller):
    # GRBL halts at once on a hard limit and cannot vouch for its position (ALARM:1); the resume had trusted it
    from host.errors import JobFailed

    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    c = realtime_controller
    configure(c, "$21=1")  # hard limits on (off by default, as in GRBL)
    with pytest.raises(JobFailed, match="ALARM:1"):
        send_job(job, c.port, progress=once_after(30, c, "limit x 1"))
    c.command("limit x 0")
    r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
    assert r.returncode == 3 and "stopped on a hard limit (ALARM:1)" in r.stderr and "$22=0" in r.stderr, r.stderr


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


def test_a_resume_after_a_reset_in_motion_homes_first_where_homing_is_enabled(tmp_path, run_kerf, realtime_controller):
    # ALARM:3: GRBL keeps its position but cannot vouch for it; with homing on ($22=1) the resume homes and takes the
    # stop point from the journal's last status report (polled at 5 Hz, so before the real stop): a stretch may be cut
    # again, nothing is skipped
    import math
    import re

    from gcode import modal
    from host.errors import JobFailed
    from host.link import grbl
    from host.link.resume import locate

    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    c = realtime_controller
    configure(c, "$22=1", "$X", "$H")
    with pytest.raises(JobFailed, match="ALARM:3"):
        send_job(job, c.port, progress=once_after(30, c, "reset"))
    r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
    assert r.returncode == 0 and "position is trusted" not in r.stderr, r.stderr
    c.stop()  # the trace is complete once the firmware has quit
    trace = read_trace(c.trace)
    assert violations(trace, job.read_text()) == []
    states = trace["state"]
    homes = [k for k in range(1, len(states)) if states[k] == "Home" != states[k - 1]]
    alarm = states.index("Alarm")
    assert len(homes) == 2 and homes[0] < alarm < homes[1], (homes, alarm)  # before the job, and by the resume
    # the line the reset stopped on, and the one the resume continued (the partial line before its first whole one)
    texts = [t for _, t in grbl.program_lines(job.read_text())]
    stop = (trace["x_mm"][alarm], trace["y_mm"][alarm], trace["z_mm"][alarm])
    k_stop, _ = locate(stop, modal.states(texts), 0, len(texts) - 1)
    resumed = int(re.search(r"resumed from line (\d+)", r.stdout).group(1)) - 1
    assert k_stop is not None and resumed - 1 <= k_stop, (resumed, k_stop)
    assert (trace["x_mm"][-1], trace["y_mm"][-1]) == (0.0, 0.0) and states[-1] == "Idle"  # to the job's end
    # after the second homing the beam is on only on the program's cuts, and every cut from the resumed one on is cut
    # (the coverage check matches rows to lines in order, which the homing run back across the bed confuses)
    from hil_sim.safety import program_moves

    cuts = [m for m in program_moves(texts) if not m.rapid]
    on = [(trace["x_mm"][k], trace["y_mm"][k], 0.0) for k in range(homes[1], len(states)) if trace["power"][k] > 0]
    assert on and all(min(modal.distance_to_move(p, m.before, m.after) for m in cuts) < 0.02 for p in on[::10])
    for m in cuts:
        if m.index >= resumed:
            mid = ((m.before.x + m.after.x) / 2, (m.before.y + m.after.y) / 2, 0.0)
            assert min(math.dist(mid, p) for p in on) < 0.1, m.index


def test_an_alarm_after_the_last_line_is_answered_is_recorded_for_the_resume(tmp_path, run_kerf, realtime_controller):
    # every line answered, the last cut still running when the hard limit trips: the alarm comes while the sender
    # waits for Idle, which had not recorded it, so the resume trusted the position
    from host.errors import JobFailed

    job = tmp_path / "line.nc"
    job.write_text("G21G90\nM4S1000\nG0X10Y10\nG1X60F600\n")  # no M5 after it: M5 waits for the cut to end
    c = realtime_controller
    configure(c, "$21=1")
    threading.Timer(1.5, lambda: c.command("limit x 1")).start()
    with pytest.raises(JobFailed, match="ALARM:1.*at the end of the job"):
        send_job(job, c.port)
    c.command("limit x 0")
    r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
    assert r.returncode == 3 and "stopped on a hard limit (ALARM:1)" in r.stderr, r.stderr


def test_an_alarm_while_no_sender_ran_is_not_trusted_silently(tmp_path, run_kerf, realtime_controller):
    # the sender killed (-9), then the reset button while the controller still runs the lines it had buffered: ALARM:3
    # with nobody to record it; the resume had found the journal without an alarm and trusted the position silently
    job = tmp_path / "grid.nc"
    job.write_text(grid_job())
    c = realtime_controller
    kill_9_sender(job, c, after=25)
    c.command("reset")
    r = run_kerf("send", job, "--port", c.port, "--resume", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "the controller was in alarm and the journal does not say why" in r.stderr, r.stderr
    c.stop()
    trace = read_trace(c.trace)
    assert "Alarm" in trace["state"]  # the reset came while it moved
    assert_cut_once(c.trace, job.read_text())
