"""GRBL 1.1 protocol conformance of the real sim port over a pty (pyserial): send → expect."""
import re
import subprocess

import pytest

from fw_harness import SIM

STATUS_RE = re.compile(r"^<(Idle|Run|Hold:[01]|Jog|Alarm|Door:[0-3]|Check|Home|Sleep)\|MPos:-?\d+\.\d{3},-?\d+\.\d{3},-?\d+\.\d{3}"
                       r"(\|Bf:\d+,\d+)?(\|Ln:\d+)?\|FS:\d+,\d+(\|Pn:[PXYZDRHSE]+)?(\|WCO:[-\d.,]+)?(\|Ov:\d+,\d+,\d+)?(\|A:[SCFM]+)?>$")


def test_fw_welcome_and_idle_status(sim):
    assert sim.welcome == "Grbl 1.1h ['$' for help]"
    st = sim.status()
    assert STATUS_RE.match(st), st
    assert st.startswith("<Idle|MPos:0.000,0.000,0.000|FS:0,0")


def test_fw_ok_and_modal_report(sim):
    sim.ok("G20G91G1X1F10")
    sim.ok("G21G90")
    out, _ = sim.send("$G")
    assert out[0] == "[GC:G1 G54 G17 G21 G90 G94 M5 M9 T0 F254 S0]", out


# Each G-code error GRBL 1.1 documents, with a line that produces it (GRBL's own order of checks).
GCODE_ERRORS = [
    ("G0X1=", 1), ("G0X", 2), ("G1X1F-5", 4), ("G5", 20), ("M6", 20), ("G17G18", 21), ("M3M5", 21),
    ("G1X1", 22), ("G0.5X1", 23), ("M3.5", 23), ("G28G0X1", 24), ("G0X1X2", 25), ("G92", 26), ("G10L2P1", 26),
    ("N10000001G0X1", 27), ("G4", 28), ("G10X1", 28), ("G10L2P7X0", 29), ("G53G2X1Y0I0.5F100", 30),
    ("G80X1", 31), ("G2Z1I1F100", 32), ("G2X30Y0I1J0F100", 33), ("G2X30R2F100", 34), ("G2X30F100", 35),
    ("G0X1P1", 36), ("G43.1X1", 37), ("T300", 38),
]


@pytest.mark.parametrize("line,code", GCODE_ERRORS, ids=[f"e{c}-{l}" for l, c in GCODE_ERRORS])
def test_fw_gcode_error_codes(sim, line, code):
    out, final = sim.send(line)
    assert final == f"error:{code}", (line, out)


SYSTEM_ERRORS = [
    ("$Z=1", 2), ("$$x", 3), ("$1=2x", 3), ("$300=1", 3), ("$99=1", 3), ("$RST=Q", 3), ("$J", 3), ("$JX1", 3),
    ("$1=-1", 4), ("$H", 5), ("$0=2", 6), ("$20=1", 10), ("$110=100000", 12),
    ("$I=" + "A" * 45, 14), ("$J=G1X1F100", 16), ("$J=G4P1X1F100", 16), ("$J=X1", 22),
]


@pytest.mark.parametrize("line,code", SYSTEM_ERRORS, ids=[f"e{c}-{l[:12]}" for l, c in SYSTEM_ERRORS])
def test_fw_system_error_codes(sim, line, code):
    out, final = sim.send(line)
    assert final == f"error:{code}", (line, out)


def test_fw_error_11_line_too_long(sim):
    out, final = sim.send("G1X1" + "0" * 90)
    assert final == "error:11"
    sim.ok("G0X0")   # the next line is parsed normally


def test_fw_error_8_not_idle_and_error_9_alarm_lock(sim):
    sim.ok("$22=1")
    sim.reset()
    # homing enabled: a soft reset keeps the state; a fresh start is locked
    sim.ok("$X")
    sim.ok("G1X30F600")
    out, final = sim.send("$$")
    assert final == "error:8"
    sim.write(b"\x18")     # reset in motion: ALARM:3, locked
    assert sim.expect("ALARM:") == "ALARM:3"
    sim.expect("Grbl 1.1")
    assert sim.expect("[MSG:") == "[MSG:'$H'|'$X' to unlock]"
    _, final = sim.send("G0X1")
    assert final == "error:9"
    _, final = sim.send("$C")
    assert final == "error:8"
    out, final = sim.send("$X")
    assert out == ["[MSG:Caution: Unlocked]", "ok"]
    assert sim.status().startswith("<Idle")


def test_fw_error_13_door_open(sim):
    # In Alarm the door does not start a suspend (GRBL), so $H and $X are answered: 13.
    sim.ok("$22=1")
    sim.ok("G1X20F600")
    sim.write(b"\x18")
    assert sim.expect("ALARM:") == "ALARM:3"
    sim.expect("Grbl 1.1")
    sim.control("door 1")
    assert "Pn:D" in sim.status()
    _, final = sim.send("$H")
    assert final == "error:13"
    _, final = sim.send("$X")
    assert final == "error:13"
    sim.control("door 0")
    sim.ok("$X")


def test_fw_error_15_jog_beyond_travel(sim):
    sim.ok("$22=1")
    sim.ok("$20=1")
    sim.ok("$H", timeout=60)
    _, final = sim.send("$J=G91X-10F1000")
    assert final == "error:15"
    sim.ok("$J=G91X10F1000")
    sim.wait_state("Idle")


def test_fw_error_33_targets_beyond_step_precision(sim):
    # more than 2^23 steps out (80 steps/mm on X, 400 on Z): refused, whatever the command
    for line in ("G0X120000", "G1Z30000F100", "$J=G91X-110000F1000", "G28Z6309760", "G53G0X-110000"):
        _, final = sim.send(line)
        assert final == "error:33", line
    sim.ok("G92X100000")                    # an offset is not a target
    sim.ok("G92.1")
    sim.ok("G28")                           # the stored position (origin) is in range
    sim.wait_state("Idle")
    assert "MPos:0.000,0.000,0.000" in sim.status()


def test_fw_error_7_corrupt_coordinate_record(make_sim, tmp_path):
    s = make_sim()
    s.ok("G10L2P2X5")
    s.kill()
    nvs = bytearray((tmp_path / "nvs.bin").read_bytes())
    nvs[256 + 14 + 1] ^= 0xFF      # G55 record (second of 14-byte coordinate records)
    (tmp_path / "nvs.bin").write_bytes(bytes(nvs))
    s2 = make_sim()
    _, final = s2.send("G55")
    assert final == "error:7"


def test_fw_check_mode(sim):
    out, final = sim.send("$C")
    assert out == ["[MSG:Enabled]", "ok"]
    assert sim.status().startswith("<Check")
    sim.ok("G1X50F1000")            # parsed, not moved
    _, final = sim.send("G2X10F100")
    assert final == "error:35"      # errors still reported
    assert "MPos:0.000,0.000,0.000" in sim.status()
    sim.write("$C\n")               # leaving check mode resets, like GRBL
    assert sim.expect("[MSG:") == "[MSG:Disabled]"
    sim.expect("Grbl 1.1")
    assert sim.status().startswith("<Idle")


def test_fw_settings_listing_and_persistence(make_sim):
    s = make_sim()
    out = s.ok("$$")
    listed = dict(l[1:].split("=") for l in out[:-1])
    for n in ["0", "1", "10", "11", "12", "13", "20", "21", "22", "23", "24", "25", "26", "27", "30", "31", "32",
              "100", "101", "102", "110", "111", "112", "120", "121", "122", "130", "131", "132"]:
        assert n in listed, n
    assert listed["32"] == "1"
    s.ok("$110=4321.5")
    s.ok("$N0=G21")
    s.ok("G10L2P1X7")
    s.kill()                          # power loss
    s2 = make_sim()
    assert "$110=4321.500" in s2.ok("$$")
    assert s2.ok("$N")[0] == "$N0=G21"
    assert any(l.startswith("[G54:7.000,0.000,0.000]") for l in s2.ok("$#"))
    s2.ok("$RST=$")
    s2.expect("Grbl 1.1")
    assert "$110=6000.000" in s2.ok("$$")


def test_fw_corrupt_store_restores_defaults(make_sim, tmp_path):
    s = make_sim()
    s.ok("$110=4321")
    s.kill()
    nvs = bytearray((tmp_path / "nvs.bin").read_bytes())
    nvs[4 + 20] ^= 0x01
    (tmp_path / "nvs.bin").write_bytes(bytes(nvs))
    # --stdio: the boot output cannot be lost to a port being opened late
    run = subprocess.run([str(SIM), "--stdio", "--speed", "max", "--nvs", str(tmp_path / "nvs.bin")],
                         input=b"$$\n", capture_output=True, timeout=30)
    lines = run.stdout.decode().split("\r\n")
    assert lines[1] == "Grbl 1.1h ['$' for help]"
    assert lines[2] == "[MSG:Settings store corrupt: restored defaults]"
    assert "$110=6000.000" in lines
    assert run.returncode == 0


def test_fw_build_info_and_startup_lines(sim):
    sim.ok("$I=cell-7")
    out = sim.ok("$I")
    assert out[0] == "[VER:1.1h.kerf-20261212:CELL-7]"   # lines are upper-cased, as in GRBL
    assert out[1].startswith("[OPT:")
    sim.ok("$N1=G0X1")
    sim.wait_state("Idle")        # storing runs the line once (GRBL)
    _, final = sim.send("$N1=G5")
    assert final == "error:20"          # invalid startup lines are refused
    lines = sim.reset()
    sim.port.timeout = 5
    startup = sim.readline()
    assert startup == ">G0X1:ok"


def test_fw_help_and_parameters(sim):
    assert sim.ok("$")[0].startswith("[HLP:")
    out = sim.ok("$#")
    assert [l.split(":")[0] for l in out[:-1]] == ["[G54", "[G55", "[G56", "[G57", "[G58", "[G59", "[G28", "[G30",
                                                   "[G92", "[TLO", "[PRB"]


def test_fw_wpos_and_wco(sim):
    sim.ok("$10=0")
    sim.ok("G10L20P1X5")
    sim.reset()
    st = sim.status()
    assert "|WPos:5.000,0.000,0.000" in st and "|WCO:-5.000,0.000,0.000" in st, st
    sim.ok("$10=2")
    st = sim.status()
    assert "|Bf:15,128" in st, st


def test_fw_rx_overflow_is_reported(sim):
    sim.ok("G4P0.5")   # keep the firmware busy? it is idle again; use a dwell line
    sim.write("G4P1\n" + "(" + "x" * 300 + ")\n")
    msg = sim.expect("[MSG:RX buffer overflow", timeout=20)
    assert re.match(r"\[MSG:RX buffer overflow: \d+ bytes lost\]", msg)


def test_fw_work_offsets_and_predefined_positions(sim):
    sim.ok("G0X10Y10")
    sim.ok("G28.1")                       # store G28 here
    sim.ok("G0X30Y5")
    sim.ok("G30.1")
    sim.ok("G10L20P1X0Y0")                # G54 origin at the current point
    sim.ok("G0X5Y5")                      # G54 coordinates
    sim.wait_state("Idle")
    assert "MPos:35.000,10.000,0.000" in sim.status()
    sim.ok("G92X0Y0")                     # G92 on top
    sim.ok("G0X1")
    sim.wait_state("Idle")
    assert "MPos:36.000,10.000,0.000" in sim.status()
    sim.ok("G92.1")
    sim.ok("G53G0X1Y1")                   # machine coordinates
    sim.wait_state("Idle")
    assert "MPos:1.000,1.000,0.000" in sim.status()
    sim.ok("G28")
    sim.wait_state("Idle")
    assert "MPos:10.000,10.000,0.000" in sim.status()
    sim.ok("G30")
    sim.wait_state("Idle")
    assert "MPos:30.000,5.000,0.000" in sim.status()
    sim.ok("G43.1Z2")
    out = sim.ok("$#")
    assert "[TLO:2.000]" in out and "[G28:10.000,10.000,0.000]" in out and "[G54:30.000,5.000,0.000]" in out
    sim.ok("G49")
    sim.ok("$RST=#")
    sim.expect("Grbl 1.1")
    assert "[G54:0.000,0.000,0.000]" in sim.ok("$#")


def test_fw_program_end_and_pause(sim):
    sim.ok("G91G1X1F500M3S100")
    out = sim.ok("M2")
    assert out == ["[MSG:Pgm End]", "ok"]
    out, _ = sim.send("$G")
    assert out[0].startswith("[GC:G1 G54 G17 G21 G90 G94 M5 M9")   # modes reset by M2
    sim.write("M0\n")
    sim.wait_state("Hold:0")
    sim.write(b"~")
    assert sim.readline() == "ok"
    assert sim.status().startswith("<Idle")


def test_fw_every_setting_survives_power_loss(make_sim):
    values = {"0": "7", "1": "255", "2": "5", "3": "6", "4": "1", "5": "0", "6": "1", "10": "3", "11": "0.020",
              "12": "0.005", "13": "1", "22": "1", "20": "1", "21": "1", "23": "1", "24": "30.000", "25": "700.000",
              "26": "100", "27": "2.000", "30": "12000.000", "31": "10.000", "32": "0", "40": "1",
              "100": "100.000", "101": "90.000", "102": "300.000", "110": "5000.000", "111": "4000.000",
              "112": "900.000", "120": "800.000", "121": "700.000", "122": "100.000", "130": "350.000",
              "131": "250.000", "132": "40.000"}
    s = make_sim()
    for k, v in values.items():
        s.ok(f"${k}={v}")
    before = dict(l[1:].split("=") for l in s.ok("$$")[:-1])
    assert {k: before[k] for k in values} == values
    s.kill()
    s2 = make_sim(reset_on_open=False)
    s2.status()
    s2.port.reset_input_buffer()
    after = dict(l[1:].split("=") for l in s2.ok("$$")[:-1])
    assert after == before
