"""The cell process — the real firmware sim port behind a relayed pty, its trace, the cell I/O — and each
scenario fault with what the firmware and the host do about it."""
import os
import time

import numpy as np
import pytest

from host.errors import JobFailed, MachineFault
from host.link import grbl
from hil_sim.cell import SimCell
from hil_sim.safety import violations
from hil_sim.trace import read_trace
from sim_testkit import CUT_END_S, CUT_START_S, FAULT_AT_S, event_time, power_at, rows, send

STEP_TICK_S = 1 / (400 / 60 * 80)  # one step at F400 and 80 steps/mm ($100): 1.875 ms


def test_sim_cell_runs_a_job_and_leaves_a_complete_trace(square_job, tmp_path):
    trace = tmp_path / "trace.csv"
    with SimCell(trace=trace) as cell:
        assert cell.port.startswith("/dev/pts/") and cell.cell_io[0] == "127.0.0.1"
        result = send(square_job, cell.port, tmp_path, sim=cell)
    assert result.final_status["state"] == "Idle"
    r = rows(trace)
    t = np.array([x[0] for x in r])
    assert np.all(np.diff(t) >= 0) and r[-1][5] == "Idle"
    on = [x for x in r if x[4] > 0]
    assert CUT_START_S - 0.1 < on[0][0] and on[-1][0] < CUT_END_S + 0.1
    for _, x, y, _, _, _ in on:  # the laser is on only on the square, never on the rapids
        assert min(abs(x - 60), abs(x - 80)) < 0.02 or min(abs(y - 60), abs(y - 80)) < 0.02


def test_sim_door_opened_mid_cut_laser_off_within_a_step_tick_host_holds_and_resumes(square_job, tmp_path, scenario_file):
    # open for a simulated second: while the machine waits in Door that is a wall second too, long
    # enough for the host's 10 Hz cell I/O poll to see it even on a loaded machine
    scen = scenario_file(f'[[fault]]\nat = {FAULT_AT_S}\nkind = "door-open"\nduration = 1.0\n')
    trace = tmp_path / "trace.csv"
    with SimCell(trace=trace, scenario=scen) as cell:
        result = send(square_job, cell.port, tmp_path, sim=cell, cell="%s:%d" % cell.cell_io, auto_resume_s=0.1)
        t_door = event_time(cell, "door-open")
    assert CUT_START_S < t_door < CUT_END_S
    kinds = [k for _, k, _ in result.cell_events]
    assert "hold" in kinds and "resume" in kinds            # host: feed hold, cycle start after the door closed
    seen = {k: t for t, k, _ in result.cell_events}
    # the door stays open for its second from when it opened (the undo once came 2 ms after a late door-open)
    assert seen["clear"] - seen["hold"] > 0.5
    r = rows(trace)
    assert power_at(r, t_door - 0.01) > 0                  # it was cutting
    assert power_at(r, t_door + STEP_TICK_S) == 0          # and the laser is off within one step tick
    door_rows = [x for x in r if x[5] == "Door"]
    assert door_rows and all(x[4] == 0 for x in door_rows)
    assert any(x[4] > 0 for x in r if x[0] > door_rows[-1][0])   # the cut went on after the resume
    assert r[-1][5] == "Idle" and result.lines_acked == result.lines_sent


def test_sim_estop_kills_the_laser_alarms_and_the_host_stops(square_job, tmp_path, scenario_file):
    scen = scenario_file(f'[[fault]]\nat = {FAULT_AT_S}\nkind = "estop"\n')
    trace = tmp_path / "trace.csv"
    with SimCell(trace=trace, scenario=scen) as cell:
        with pytest.raises((MachineFault, JobFailed), match="(?i)e-stop|alarm"):
            send(square_job, cell.port, tmp_path, sim=cell, cell="%s:%d" % cell.cell_io)
        t_stop = event_time(cell, "estop")
    r = rows(trace)
    assert power_at(r, t_stop - 0.01) > 0 and power_at(r, t_stop + STEP_TICK_S) == 0
    assert all(x[4] == 0 for x in r if x[0] > t_stop)
    assert any(x[5] == "Alarm" for x in r if x[0] >= t_stop)


def test_sim_limit_hit_with_hard_limits_alarms_and_the_host_stops(square_job, tmp_path, scenario_file):
    scen = scenario_file(f'[[fault]]\nat = {FAULT_AT_S}\nkind = "limit"\naxis = "x"\n')
    trace = tmp_path / "trace.csv"
    with SimCell(trace=trace, scenario=scen) as cell:
        link = grbl.connect(cell.port)
        try:
            link.write(b"$21=1\n")                     # hard limits on (the sim default is off, as GRBL's)
            assert link.next_response(2.0) == "ok"
        finally:
            link.close()
        with pytest.raises(JobFailed, match="(?i)ALARM:1|hard limit"):
            send(square_job, cell.port, tmp_path, sim=cell)
        t_hit = event_time(cell, "limit")
    r = rows(trace)
    assert power_at(r, t_hit + STEP_TICK_S) == 0 and all(x[4] == 0 for x in r if x[0] > t_hit)
    assert any(x[5] == "Alarm" for x in r if x[0] >= t_hit)


def test_sim_firmware_reset_mid_job_the_host_reports_the_reset(square_job, tmp_path, scenario_file):
    scen = scenario_file(f'[[fault]]\nat = {FAULT_AT_S}\nkind = "reset"\n')
    trace = tmp_path / "trace.csv"
    with SimCell(trace=trace, scenario=scen) as cell:
        with pytest.raises((MachineFault, JobFailed), match="(?i)reset|alarm"):
            send(square_job, cell.port, tmp_path, sim=cell)
        t_reset = event_time(cell, "reset")
    r = rows(trace)
    assert power_at(r, t_reset + STEP_TICK_S) == 0 and all(x[4] == 0 for x in r if x[0] > t_reset)
    assert max(x[0] for x in r) < CUT_END_S  # the cut never finished


def test_sim_power_loss_restarts_the_firmware_with_its_store(square_job, tmp_path, scenario_file):
    scen = scenario_file(f'[[fault]]\nat = {FAULT_AT_S}\nkind = "power-loss"\noff_s = 0.1\n')
    trace = tmp_path / "trace.csv"
    with SimCell(trace=trace, scenario=scen, nvs=tmp_path / "nvs.bin") as cell:
        link = grbl.connect(cell.port)
        try:
            link.write(b"$110=5000\n")                 # a setting to find again after the power comes back
            assert link.next_response(2.0) == "ok"
        finally:
            link.close()
        with pytest.raises(MachineFault, match="(?i)reset|lost"):
            send(square_job, cell.port, tmp_path, sim=cell)
        link = grbl.connect(cell.port)
        try:
            link.write(b"$$\n")
            got = []
            while not got or got[-1] not in ("ok", None):
                got.append(link.next_response(2.0))
        finally:
            link.close()
        t_off = event_time(cell, "power-loss")
    assert "$110=5000.000" in got or "$110=5000" in got
    r = rows(trace)
    t = np.array([x[0] for x in r])
    assert np.all(np.diff(t) >= 0)
    off = [x for x in r if x[5] == "Off"]
    assert len(off) == 1 and off[0][4] == 0 and abs(off[0][0] - t_off) < 0.05
    assert any(x[0] > off[0][0] for x in r)          # the second power-on's trace follows


def test_sim_serial_corruption_the_firmware_rejects_a_line_and_the_host_stops(square_job, tmp_path, scenario_file):
    scen = scenario_file('[[fault]]\nat = 0\nkind = "serial-noise"\ncorrupt_rate = 0.25\ndirection = "to_fw"\n')
    with SimCell(trace=tmp_path / "trace.csv", scenario=scen, seed=3) as cell:
        link = grbl.connect(cell.port)   # the welcome comes back clean: only bytes to the firmware are hit
        try:
            # a lost line end merges two lines and one `ok` never comes: the streamer gives up after 2 s
            with pytest.raises((JobFailed, MachineFault)) as err:
                grbl.stream(link, grbl.program_lines(square_job.read_text()), response_timeout=2.0)
        finally:
            link.close()
        assert cell.relay.bytes["to_fw"] > 0
    # A flipped bit makes a line the firmware rejects (error:N), or even a real-time byte: 0x38 '8'
    # becomes 0x18, a soft reset. Either way the host stops the job and says why.
    assert any(w in str(err.value).lower() for w in ("rejected", "error", "reset", "alarm", "stopped answering"))


def test_sim_answers_lost_on_the_way_to_the_host_stop_the_job_at_once_and_say_so(square_job, tmp_path, scenario_file):
    # lost `ok`s had kept the sender waiting the full 60 s response timeout, and it then said the controller had
    # stopped answering, though its status reports came all along: an Idle controller has parsed all it received
    scen = scenario_file('[[fault]]\nat = 0.3\nkind = "serial-noise"\ndrop_rate = 0.05\ndirection = "to_host"\n')
    with SimCell(trace=tmp_path / "trace.csv", scenario=scen, seed=1) as cell:
        link = grbl.connect(cell.port)
        try:
            t0 = time.monotonic()
            with pytest.raises(MachineFault, match="Idle but [0-9]+ line\\(s\\) sent were never answered") as err:
                grbl.stream(link, grbl.program_lines(square_job.read_text()))
            waited = time.monotonic() - t0
        finally:
            link.close()
    assert waited < 20, (waited, str(err.value))
    assert "kerf send --resume" in str(err.value)


def test_a_dwell_is_not_taken_for_lost_answers():
    assert grbl.dwell_seconds("G4P2.5") == 2.5 and grbl.dwell_seconds("G04P10") == 10.0
    assert grbl.dwell_seconds("G1X4P2") == 0.0 and grbl.dwell_seconds("G40") == 0.0 and grbl.dwell_seconds("G4") == 0.0


def test_sim_serial_damage_is_seeded_and_independent_of_read_chunking():
    from hil_sim.relay import damage

    data = bytes(range(256)) * 40
    a = damage(data, 0.01, 0.01, key=7)
    split = damage(data[:1000], 0.01, 0.01, key=7) + damage(data[1000:], 0.01, 0.01, key=7, start=1000)
    other = damage(data, 0.01, 0.01, key=8)
    assert a == split and a != other
    assert 0.97 * len(data) < len(a) < 0.999 * len(data)
    assert damage(data, 0.0, 0.0, key=7) == data


def test_sim_disconnect_the_host_loses_the_link_and_a_new_port_appears(square_job, tmp_path, scenario_file):
    scen = scenario_file(f'[[fault]]\nat = {FAULT_AT_S}\nkind = "disconnect"\nduration = 0.3\n')
    trace = tmp_path / "trace.csv"
    with SimCell(trace=trace, scenario=scen) as cell:
        with pytest.raises(MachineFault, match="(?i)lost|write failed|stopped answering"):
            send(square_job, cell.port, tmp_path, sim=cell)
        deadline = time.monotonic() + 10
        # the cell records the undo just after plugging the relay back in: wait for both (waiting for the
        # link alone failed 1 run in 5 on the record)
        while not (cell.relay.connected and len(cell.events) >= 2) and time.monotonic() < deadline:
            time.sleep(0.02)
        # plugged back in: a new pty (the kernel may hand out the freed number again), and the
        # stable link follows it
        assert cell.relay.connected and [w for _, w in cell.events] == ["disconnect", "undo disconnect"]
        assert os.path.realpath(cell.port_link) == cell.port
        link = grbl.connect(cell.port)                # plugged back in: the controller still answers
        try:
            assert link.poll_status(2.0)["state"] in ("Idle", "Run", "Hold")
        finally:
            link.close()
    r = rows(trace)
    assert r[-1][4] == 0


# The host watches the cell I/O in wall-clock time (10 Hz polls, 1 s read timeout, 1 s stale
# heartbeat), so this runs the cell at twice real time; durations are simulated seconds.
def test_sim_cell_io_faults_hold_the_job_and_it_resumes(square_job, tmp_path, scenario_file):
    scen = scenario_file("""
[[fault]]
at = 1.5
kind = "extraction-fail"
duration = 2.0
[[fault]]
at = 4.0
kind = "modbus-freeze"
duration = 4.0
[[fault]]
at = 9.0
kind = "modbus-silent"
duration = 6.0
""")
    trace = tmp_path / "trace.csv"
    with SimCell(trace=trace, scenario=scen, speed=2) as cell:
        result = send(square_job, cell.port, tmp_path, sim=cell, cell="%s:%d" % cell.cell_io, auto_resume_s=0.1)
        applied = [what for _, what in cell.events]
    assert applied[:3] == ["extraction-fail", "undo extraction-fail", "modbus-freeze"]
    holds = [detail for _, kind, detail in result.cell_events if kind == "hold"]
    assert any("extraction" in h for h in holds)
    assert any("heartbeat" in h for h in holds)
    assert any("answering" in h for h in holds)
    assert sum(kind == "resume" for _, kind, _ in result.cell_events) == 3
    r = rows(trace)
    # extraction: a feed hold (an M4 cut slows to the stop with its power following the speed); the cell I/O frozen
    # or silent: the safety-door command, the laser off at once
    held, door = [x for x in r if x[5] == "Hold"], [x for x in r if x[5] == "Door"]
    assert held and door and all(x[4] == 0 for x in door)
    assert violations(read_trace(trace), square_job.read_text()) == []
    assert r[-1][5] == "Idle" and result.lines_acked == result.lines_sent


def test_sim_probe_plate_stops_a_probing_move_at_its_height(tmp_path):
    with SimCell(trace=tmp_path / "trace.csv", probe_plate_z=-2.0) as cell:
        link = grbl.connect(cell.port)
        try:
            link.write(b"G38.2 Z-10 F100\n")
            assert link.next_response(3.0) == "[PRB:0.000,0.000,-2.000:1]"
            assert link.next_response(3.0) == "ok"
        finally:
            link.close()
    r = rows(tmp_path / "trace.csv")
    assert -2.2 < min(x[3] for x in r) <= -2.0   # the move stopped at the plate (decelerating past it)
