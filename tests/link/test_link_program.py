"""The sender's view of a program: cleaning lines, modal state, journal bookkeeping, resume planning."""
import pytest

from host.errors import InputError
from gcode import modal
from host.link import grbl
from host.link.journal import ACKED, DONE, SENT, Journal
from host.link.resume import continuation, locate, plan_resume


def test_program_lines_strip_comments_and_refuse_long_lines(tmp_path):
    lines = grbl.program_lines("G21 (mm)\n; only a comment\n\ng0 x1 y2 ; go\n")
    assert lines == [(1, "G21"), (4, "G0X1Y2")]
    with pytest.raises(InputError) as e:
        grbl.program_lines("G1X" + "1" * 130, source="job.nc")
    assert "job.nc: line 1" in str(e.value) and "receive buffer" in str(e.value)


def test_parse_status_fields():
    st = grbl.parse_status("<Hold:1|MPos:1.000,-2.500,0.000|Bf:15,128|FS:500,800|Ln:99|Ov:100,100,100>")
    assert st["state"] == "Hold" and st["substate"] == "1"
    assert st["MPos"] == [1.0, -2.5, 0.0] and st["Bf"] == [15, 128] and st["Ln"] == [99]


def test_modal_tracks_position_units_and_tool():
    texts = ["G21G90", "M4S800", "G0X10Y10", "G1X20F400", "G91", "G1Y5", "G20", "G1X1", "M5"]
    tr = modal.states(texts)
    after = [t for _, t in tr]
    assert (after[3].x, after[3].y, after[3].feed) == (20, 10, 400)
    assert (after[5].x, after[5].y) == (20, 15)          # incremental
    assert after[7].x == pytest.approx(20 + 25.4)         # inches, incremental
    assert after[6].spindle == "M4" and after[8].spindle == "M5" and after[8].s == 800


def test_arc_centre_radius_form_matches_ij_form():
    a = modal.states(["G0X0Y0", "G2X10Y0I5J0"])[1][1]
    b = modal.states(["G0X0Y0", "G2X10Y0R5"])[1][1]
    assert a.arc == pytest.approx(b.arc)


def test_locate_end_and_partial():
    texts = ["G21G90", "G0X0Y0", "M4S1000", "G1X10F600", "G1X10Y10", "G1X0Y10", "M5"]
    tr = modal.states(texts)
    assert locate((10, 0, 0), tr, 3, 6) == (3, False)
    assert locate((10, 4, 0), tr, 3, 6) == (4, True)
    assert locate((50, 50, 0), tr, 3, 6) == (None, None)


def test_continuation_of_an_arc_keeps_its_centre():
    tr = modal.states(["G0X10Y0", "G3X-10Y0I-10J0"])
    before, after = tr[1]
    line = continuation(before, after, (0, 10, 0))
    assert line.startswith("G3X-10Y0Z0") and "I0J-10" in line


def test_journal_watermark_from_planner_count(tmp_path):
    job = tmp_path / "j.nc"
    texts = ["G21", "G0X1", "G1X2F100", "G1X3", "G1X4", "G1X5", "M5"]
    job.write_text("\n".join(texts) + "\n")
    j = Journal.create(tmp_path / "j.sqlite", job, list(enumerate(texts, 1)))
    j.planner_blocks = 15
    j.mark_sent(list(range(7)))
    for k in range(7):
        j.mark_acked(k)
    # 2 blocks in use: the last two motion lines (X4, X5) plus the one running (X3) may not be done
    j.note_status({"state": "Run", "Bf": [13, 100]})
    states = {idx: st for idx, _, _, st in j.lines()}
    assert [states[k] for k in range(7)] == [DONE, DONE, DONE, ACKED, ACKED, ACKED, ACKED]
    j.note_status({"state": "Idle"})
    assert all(st == DONE for *_, st in j.lines())
    j.close()


def test_journal_refuses_another_job(tmp_path):
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    a.write_text("G0X1\n")
    b.write_text("G0X2\n")
    Journal.create(tmp_path / "a.sqlite", a, [(1, "G0X1")]).close()
    with pytest.raises(InputError) as e:
        Journal.open_for(tmp_path / "a.sqlite", b)
    assert "another job" in str(e.value)


def test_plan_resume_from_end_of_a_line(tmp_path):
    job = tmp_path / "j.nc"
    texts = ["G21G90", "M4S1000", "G0X0Y0", "G1X10F600", "X10Y10", "X0Y10", "M5"]
    job.write_text("\n".join(texts))
    j = Journal.create(tmp_path / "j.sqlite", job, list(enumerate(texts, 1)))
    j.mark_sent(list(range(6)))
    pre, start, new_texts = plan_resume(j, texts, (10, 10, 0), position_trusted=True)
    assert start == 5
    assert "M4S1000" in pre and "F600" in pre and pre[0] == "M5"
    assert new_texts[5] == "G1X0Y10"      # the motion mode the preamble's G0 replaced
    j.close()


def test_a_journal_is_written_only_over_a_journal(tmp_path):
    # `--journal` given another file had deleted it and written SQLite in its place (the job itself, once)
    job = tmp_path / "a.nc"
    job.write_text("G0X1\n")
    Journal.create(tmp_path / "a.sqlite", job, [(1, "G0X1")]).close()
    Journal.create(tmp_path / "a.sqlite", job, [(1, "G0X1")]).close()  # an earlier journal is replaced
    for victim in (job, tmp_path / "pieces.json"):
        victim.write_text(victim.read_text() if victim.exists() else '{"format": "kerf.pieces/1"}\n')
        before = victim.read_bytes()
        with pytest.raises(InputError) as e:
            Journal.create(victim, job, [(1, "G0X1")])
        assert "not a kerf job journal" in str(e.value) and victim.read_bytes() == before


@pytest.mark.parametrize("line", ["G0X5!", "!", "G1X1~", "?", "\x18", "G0\x07X1"])
def test_program_lines_refuse_real_time_bytes(line):
    # GRBL acts on `!`, `~`, `?` and 0x18 wherever they arrive: a program holding one had hung the sender (`!`) or
    # alarmed the machine (0x18); in a comment they are no command and stay allowed
    with pytest.raises(InputError) as e:
        grbl.program_lines(f"G21\n{line}\n", source="job.nc")
    assert str(e.value).startswith("job.nc: line 2: real-time or control byte")
    assert grbl.program_lines("G21 (is it on? yes!)\nG0X1 ; stop~\n") == [(1, "G21"), (2, "G0X1")]


def test_a_reset_at_the_start_of_a_closed_contour_resumes_with_the_contour():
    # a square starts and ends at one point: a controller reset there (the rapid to it done, the square not begun)
    # had been read as standing at the end of the square's last edge, and the resume skipped the whole square
    texts = ["G21G90", "M4S0", "G0X10Y10", "S1000", "G1X18F2400", "G1Y18", "G1X10", "G1Y10", "S0", "G0X30Y10"]
    tr = modal.states(texts)
    assert locate((10, 10, 0), tr, 2, 9, stopped=True) == (2, False)   # after the rapid: the square comes next
    assert locate((14, 18, 0), tr, 2, 9, stopped=True) == (6, True)
    assert locate((10, 10, 0), tr, 3, 9, stopped=True) == (2, False)   # the end of the last line done
    # without a reset the controller ran every line it had: it stands at the end of the last one ending here
    assert locate((10, 10, 0), tr, 2, 8) == (7, False)


def test_plan_resume_after_a_reset_at_the_start_of_a_square(tmp_path):
    job = tmp_path / "j.nc"
    texts = ["G21G90", "M4S0", "G0X10Y10", "S1000", "G1X18F2400", "G1Y18", "G1X10", "G1Y10", "S0", "M5"]
    job.write_text("\n".join(texts))
    j = Journal.create(tmp_path / "j.sqlite", job, list(enumerate(texts, 1)))
    j.mark_sent(list(range(10)))
    for k in range(2):
        j.mark_acked(k)
    j.mark_done_through(1)
    _, start, _ = plan_resume(j, texts, (10, 10, 0), position_trusted=True, stopped=True)
    assert start == 3   # S1000 and the four edges
    _, start, _ = plan_resume(j, texts, (10, 10, 0), position_trusted=True)
    assert start == 8   # no reset: every line it had ran, the square too
    j.close()
