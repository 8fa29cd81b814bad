"""Golden G-code per dialect (the shipped profiles) on a small set: a framed square with a hole and an
engraving, a disc (arcs) and an L.  Regenerate after an intended change with KERF_UPDATE_GOLDEN=1."""
import os
from pathlib import Path

import pytest

from gcode import modal
from gcode.check import check_program
from gcode.reader import GcodeError, cutting, read_program

HERE = Path(__file__).parent
PIECES = HERE / "data" / "golden.pieces.json"
PROFILES = ["grbl-laser", "marlin-laser", "grbl-router", "linuxcnc-router"]


def _job(tmp_path, profile):
    from gcode.api import make_job
    out = tmp_path / f"{profile}.nc"
    job = make_job(PIECES, profile, out, preview=False, seed=0)
    return out.read_text(), job


@pytest.mark.parametrize("profile", PROFILES)
def test_golden(tmp_path, profile):
    text, job = _job(tmp_path, profile)
    golden = HERE / "golden" / f"{profile}.nc"
    if os.environ.get("KERF_UPDATE_GOLDEN"):
        golden.parent.mkdir(exist_ok=True)
        golden.write_text(text)
    assert text == golden.read_text(), f"{profile} output changed; compare with {golden}"
    assert check_program(text, job=job) == []


def test_grbl_laser_dialect(tmp_path):
    text, job = _job(tmp_path, "grbl-laser")
    lines = text.splitlines()
    assert "G21 G90 G94 G17" in lines and lines[-1] == "M2"
    assert "M8" in lines and "M9" in lines                       # air assist on plywood
    segs = read_program(text)
    assert any(s["motion"] in ("G2", "G3") for s in segs)        # the disc is cut as arcs
    # engraving at engrave power, cutting at full power, M4 dynamic power throughout
    powers = sorted({s["s"] for s in segs if cutting(s)})
    assert powers == [200.0, 1000.0] and all(s["mode"] == "M4" for s in segs if cutting(s))
    # every rapid is preceded by M5 since the last cut (a careful sender's M5 before G0)
    for k, line in enumerate(lines):
        if line.startswith("G0"):
            prev = [l for l in lines[:k] if l.startswith(("M4", "M5", "M3"))]
            assert not prev or prev[-1] == "M5", (k, line)


def test_marlin_laser_dialect(tmp_path):
    text, _ = _job(tmp_path, "marlin-laser")
    lines = text.splitlines()
    assert lines[-2:] == ["M400", "M5"] and "G21 G90" in lines
    assert max(s["s"] for s in read_program(text)) == 255         # Marlin PWM255 power scale


@pytest.mark.parametrize("profile", ["grbl-router", "linuxcnc-router"])
def test_router_dialects(tmp_path, profile):
    text, job = _job(tmp_path, profile)
    lines = text.splitlines()
    segs = read_program(text)
    depths = sorted({round(s["end"][2], 4) for s in segs if s["motion"] == "G1" and s["end"][2] < 0})
    assert depths[0] == pytest.approx(-(job["sheet"]["thickness"] + 0.2))      # through the sheet
    step = job["profile"]["material"]["step_down_mm"]
    passes = job["profile"]["material"]["pass_depths_mm"]
    assert all(b - a <= step + 1e-9 for a, b in zip([0] + passes[:-1], passes))
    assert any(l.startswith("M3 S") for l in lines) and any(l.startswith("G4 P") for l in lines)
    # rapids only above the sheet; tabs: on the deepest pass the outline rises to the tab top
    assert all(min(s["start"][2], s["end"][2]) >= 0 for s in segs if s["motion"] == "G0"
               and s["start"][:2] != s["end"][:2])
    tab_top = -(job["sheet"]["thickness"] - job["profile"]["cam"]["tab_height_mm"])
    assert any(abs(s["end"][2] - tab_top) < 1e-6 and s["start"][2] < tab_top for s in segs)
    if profile == "linuxcnc-router":
        assert lines[0] == "%" and lines[-1] == "%" and "T1 M6" in lines
        assert all(not l.startswith(";") for l in lines) and any(l.startswith("(") for l in lines)


@pytest.mark.parametrize("profile", PROFILES)
def test_reader_and_sender_follow_the_same_program(tmp_path, profile):
    # one interpreter: the reader's segment ends are the positions the sender's states give
    text, _ = _job(tmp_path, profile)
    segs = read_program(text)
    lines = text.splitlines()
    after = {k + 1: t for k, (_, t) in enumerate(modal.states([modal.strip_comments(l).upper().replace(" ", "")
                                                                 for l in lines]))}
    assert segs and all(s["end"] == pytest.approx((after[s["line"]].x, after[s["line"]].y, after[s["line"]].z))
                        for s in segs)


def test_reader_reads_radius_arcs_and_refuses_what_it_cannot_follow():
    ij = read_program("G21\nG0X0Y0\nM3S100\nG2X10Y0I5J0F300\n")[-1]
    r = read_program("G21\nG0X0Y0\nM3S100\nG2X10Y0R5F300\n")[-1]
    assert r["centre"] == pytest.approx(ij["centre"]) and r["points"] == pytest.approx(ij["points"])
    for bad, what in (("G55\nG1X1F100", "line 1: unsupported G55"), ("G0X0\nG1X1K2F100", "line 2: unsupported word K"),
                      ("G0X0\nG2X1F100", "line 2: G2 needs I/J or R"), ("G1X1Q", "line 1: cannot read 'Q'")):
        with pytest.raises(GcodeError) as e:
            read_program(bad)
        assert str(e.value) == what
