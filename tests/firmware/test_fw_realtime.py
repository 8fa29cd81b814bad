"""Real-time bytes, alarms and their recovery, safety inputs — on the real sim port."""
import time

import pytest


def test_fw_feed_hold_and_resume(make_sim):
    s = make_sim(speed="1")
    s.ok("G1X40F1200S800M3")
    s.wait_state("Run")
    s.write(b"!")
    st = s.wait_state("Hold:0", timeout_s=5)
    x_hold = float(st.split("MPos:")[1].split(",")[0])
    time.sleep(0.2)
    assert float(s.status().split("MPos:")[1].split(",")[0]) == x_hold   # stopped
    s.write(b"~")
    s.wait_state("Run")
    s.wait_state("Idle", timeout_s=10)
    assert "MPos:40.000" in s.status()
    s.close()
    rows = s.trace_rows()
    held = [r for r in rows if r["state"] == "Hold"]
    assert held and all(r["power"] == 0.0 for r in held)           # laser off in hold
    assert any(r["power"] > 0 for r in rows if r["state"] == "Run")


def test_fw_feed_hold_of_an_m4_cut_cuts_to_the_stop_and_leaves_no_gap(make_sim):
    # the beam had gone out at once in any hold, so the line's deceleration distance (2.4 mm at 2 400 mm/min)
    # stayed uncut after the resume; in M4 the power follows the speed down to the stop (GRBL) and goes out there
    from hil_sim.safety import cut_coverage, violations

    program = "G21G90\nM4S1000\nG1X60F2400\nM5\n"
    s = make_sim(speed="1")
    for line in program.splitlines():
        s.ok(line)
        if line.startswith("G1"):
            s.wait_state("Run")
            time.sleep(0.3)
            s.write(b"!")
            st = s.wait_state("Hold:0", timeout_s=5)
            assert "MPos:60.000" not in st                             # held part way along the line
            time.sleep(0.2)
            s.write(b"~")
            s.wait_state("Idle", timeout_s=10)
    s.close()
    rows = s.trace_rows()
    trace = {k: [r[k] for r in rows] for k in ("t_s", "x_mm", "y_mm", "z_mm", "power", "state")}
    held = [r for r in rows if r["state"] == "Hold"]
    assert any(r["power"] > 0 for r in held)                           # slowing down, still cutting
    assert any(0 < r["power"] < 0.5 for r in held) and held[-1]["power"] == 0.0   # power follows the speed down
    # and goes out at the stop (within the standing-still rule's 20 ms: the last step segment's time)
    assert violations(trace, program) == []
    [(_, length, cut, twice)] = cut_coverage(trace, program)
    assert length == 60.0 and cut > 59.95 and twice < 0.05, (cut, twice)


def test_fw_soft_reset_in_motion_alarm_3(sim):
    sim.ok("G1X50F600")
    sim.write(b"\x18")
    assert sim.expect("ALARM:") == "ALARM:3"
    assert sim.expect("Grbl 1.1").startswith("Grbl 1.1")
    assert sim.status().startswith("<Alarm")
    sim.ok("$X")
    assert sim.status().startswith("<Idle")


def test_fw_soft_reset_idle_no_alarm(sim):
    sim.write(b"\x18")
    sim.expect("Grbl 1.1")
    assert sim.status().startswith("<Idle")


def test_fw_safety_door_byte_and_input(make_sim):
    s = make_sim(speed="1")
    s.ok("G1X30F1200S1000M3")
    s.wait_state("Run")
    s.write(b"\x84")
    assert s.expect("[MSG:") == "[MSG:Check Door]"
    st = s.wait_state("Door:0", timeout_s=5)     # 0x84 has no pin: the door reads closed again
    s.write(b"~")
    s.wait_state("Idle", timeout_s=10)
    # the door input: stays in Door:1 until it closes; cycle start then resumes
    s.ok("G1X0F1200")
    s.wait_state("Run")
    s.control("door 1")
    st = s.wait_state("Door:1", timeout_s=5)
    assert "Pn:D" in st
    s.write(b"~")
    time.sleep(0.2)
    assert s.status().startswith("<Door:1")      # no resume while open
    s.control("door 0")
    s.wait_state("Door:0", timeout_s=5)
    s.write(b"~")
    s.wait_state("Idle", timeout_s=10)
    assert "MPos:0.000" in s.status()
    s.close()
    rows = s.trace_rows()
    door = [r for r in rows if r["state"] == "Door"]
    assert door and all(r["power"] == 0.0 for r in door)


def test_fw_door_cuts_laser_within_one_tick(make_sim):
    s = make_sim(speed="1")
    s.ok("G1X30F600S1000M3")
    s.wait_state("Run")
    reply = s.control("door 1")
    t_open = float(reply.split("t=")[1])
    s.wait_state("Door:1", timeout_s=5)
    s.close()
    rows = s.trace_rows()
    # rows of one instant keep their order: the last row at t_open already has the laser off
    upto = [r for r in rows if r["t_s"] <= t_open + 1e-7]
    after = [r for r in rows if r["t_s"] > t_open + 1e-7]
    assert any(r["power"] == 1.0 for r in upto[-5:])      # it was cutting just before
    assert upto[-1]["power"] == 0.0 and abs(upto[-1]["t_s"] - t_open) < 1e-6   # same instant
    assert after and all(r["power"] == 0.0 for r in after)


def test_fw_jog_and_jog_cancel(make_sim):
    s = make_sim(speed="1")
    s.ok("$J=G91X50F600")
    st = s.wait_state("Jog")
    s.write(b"\x85")
    s.wait_state("Idle", timeout_s=5)
    x = float(s.status().split("MPos:")[1].split(",")[0])
    assert 0 < x < 50
    _, final = s.send("G1X0F600")          # the parser position followed the cancelled jog
    assert final == "ok"
    s.wait_state("Idle", timeout_s=10)
    assert "MPos:0.000" in s.status()


def test_fw_slow_long_jog_keeps_the_main_loop_alive(make_sim):
    # 51 899 mm at 1 mm/min: one segment time moves the head less than float resolution at that
    # distance from the block's end; segment preparation used to loop there for ever (fuzz finding)
    s = make_sim(speed="1")
    s.ok("$J=G91X51899F1")
    s.wait_state("Jog", timeout_s=5)
    time.sleep(0.5)
    x = float(s.status().split("MPos:")[1].split(",")[0])
    assert 0 < x < 0.1                      # moving, at its feed
    s.write(b"\x85")
    s.wait_state("Idle", timeout_s=5)
    s.ok("G1X-51899F1")                     # the same in a cut move: answered, then reset
    s.wait_state("Run", timeout_s=5)
    s.write(b"\x18")
    assert s.expect("ALARM:") == "ALARM:3"


def test_fw_overrides(make_sim):
    s = make_sim(speed="1")
    for _ in range(12):                     # clear the Ov refresh counter
        s.status()
    s.write(bytes([0x91, 0x91, 0x93]))      # +10 +10 +1 feed
    s.write(bytes([0x96]))                  # rapid 50 %
    s.write(bytes([0x9B, 0x9D]))            # spindle -10 -1
    time.sleep(0.1)
    st = s.status()
    assert "|Ov:121,50,89" in st, st
    s.write(bytes([0x90, 0x95, 0x99]))
    time.sleep(0.1)
    assert "|Ov:100,100,100" in s.status()
    for _ in range(30):
        s.write(bytes([0x92]))              # clamps at 10 %
    time.sleep(0.1)
    assert "|Ov:10,100,100" in s.status()
    # feed override changes the actual speed during motion
    s.write(bytes([0x90]))
    s.ok("G1X100F3000")
    s.wait_state("Run")
    time.sleep(0.3)
    fs_full = int(s.status().split("FS:")[1].split(",")[0])
    s.write(bytes([0x92] * 5))              # 50 %
    time.sleep(0.5)
    fs_half = int(s.status().split("FS:")[1].split(",")[0])
    assert fs_full == 3000 and fs_half == 1500, (fs_full, fs_half)
    s.write(b"\x18")


def test_fw_coolant_toggle_bytes(sim):
    for _ in range(12):
        sim.status()
    sim.write(bytes([0xA0]))
    time.sleep(0.1)
    st = [sim.status() for _ in range(2)]
    assert any("|A:F" in x for x in st), st
    out, _ = sim.send("$G")
    assert "M8" in out[0]


def test_fw_alarm_1_hard_limit(sim):
    sim.ok("$21=1")
    sim.ok("G1X-5F1000")                     # X's switch is 1 mm below 0
    assert sim.expect("ALARM:") == "ALARM:1"
    assert sim.expect("[MSG:") == "[MSG:Reset to continue]"
    st = sim.status()
    assert st.startswith("<Alarm") and "Pn:X" in st
    sim.write(b"\x18")
    sim.expect("Grbl 1.1")
    sim.ok("$21=0")
    sim.ok("$X")
    sim.ok("G0X5")


def test_fw_alarm_2_soft_limit_and_homing(sim):
    sim.ok("$22=1")
    sim.ok("$20=1")
    sim.ok("$H", timeout=60)
    assert "MPos:0.000,0.000,0.000" in sim.status()
    sim.ok("G0X10")
    sim.wait_state("Idle")
    sim.write("G0X-10\n")
    assert sim.expect("ALARM:") == "ALARM:2"
    sim.write(b"\x18")
    sim.expect("Grbl 1.1")
    sim.ok("$X")
    assert "MPos:10.000" in sim.status()     # position kept (soft limit stops before moving)


def test_fw_alarm_4_and_5_probe(sim):
    sim.control("probe 1")
    sim.write("G38.2Z-5F500\n")
    assert sim.expect("ALARM:") == "ALARM:4"
    sim.write(b"\x18")
    sim.expect("Grbl 1.1")
    sim.control("probe 0")
    sim.ok("$X")
    sim.write("G38.2Z-2F500\n")
    assert sim.expect("ALARM:") == "ALARM:5"
    sim.write(b"\x18")
    sim.expect("Grbl 1.1")
    sim.ok("$X")
    sim.ok("G0Z0")
    # a probe plate at Z=-1.5: found, reported with [PRB:...:1]
    sim.control("probe-plate -1.5")
    out, final = sim.send("G38.2Z-5F300", timeout=30)
    prb = [l for l in out if l.startswith("[PRB:")]
    assert final == "ok" and prb and prb[0].endswith(":1]"), out
    z = float(prb[0].split(",")[2].split(":")[0])
    assert abs(z + 1.5) <= 1 / 400 + 1e-6
    # G38.3 (no error) away from nothing: no alarm
    sim.control("probe-plate off")
    out, final = sim.send("G38.3Z-2F300", timeout=30)
    assert final == "ok" and any(l.endswith(":0]") for l in out), out


def test_fw_alarm_6_reset_during_homing(make_sim):
    s = make_sim(speed="1")
    s.ok("$22=1")
    s.write("$H\n")
    s.wait_state("Home")
    s.write(b"\x18")
    assert s.expect("ALARM:") == "ALARM:6"


def test_fw_alarm_7_door_during_homing(make_sim):
    s = make_sim(speed="1")
    s.ok("$22=1")
    s.write("$H\n")
    s.wait_state("Home")
    s.control("door 1")
    assert s.expect("ALARM:") == "ALARM:7"


def test_fw_alarm_8_pulloff_fails(sim):
    sim.ok("$22=1")
    sim.control("limit x 1")                 # a stuck X switch
    sim.write("$H\n")
    assert sim.expect("ALARM:", timeout=60) == "ALARM:8"


def test_fw_alarm_9_switch_not_found(sim):
    sim.ok("$22=1")
    sim.ok("$132=0.5")                       # search 0.75 mm, Z switch 1 mm away
    sim.write("$H\n")
    assert sim.expect("ALARM:", timeout=60) == "ALARM:9"


def test_fw_alarm_10_estop(make_sim):
    s = make_sim(speed="1")
    s.ok("G1X30F600S1000M3")
    s.wait_state("Run")
    reply = s.control("estop 1")
    t_stop = float(reply.split("t=")[1])
    assert s.expect("ALARM:") == "ALARM:10"
    st = s.status()
    assert st.startswith("<Alarm") and "Pn:E" in st
    s.write(b"\x18")
    s.expect("Grbl 1.1")
    _, final = s.send("$X")
    assert final != "ok"                      # locked while the e-stop is pressed
    s.control("estop 0")
    s.ok("$X")
    s.close()
    rows = s.trace_rows()
    upto = [r for r in rows if r["t_s"] <= t_stop + 1e-7]
    after = [r for r in rows if r["t_s"] > t_stop + 1e-7]
    assert upto[-1]["power"] == 0.0 and all(r["power"] == 0.0 for r in after)
    xs = {r["x_mm"] for r in after} | {upto[-1]["x_mm"]}
    assert len(xs) == 1                       # motion stopped at once


def test_fw_sleep(sim):
    out, final = sim.send("$SLP")
    assert final == "ok"
    assert sim.expect("[MSG:") == "[MSG:Sleeping]"
    sim.write(b"\x18")
    sim.expect("Grbl 1.1")
    assert sim.status().startswith("<Alarm")


def test_fw_line_number_field(make_sim):
    s = make_sim(speed="1")
    s.ok("N42G1X20F600")
    st = s.wait_state("Run")
    assert "|Ln:42|" in st, st
    s.write(b"\x18")
