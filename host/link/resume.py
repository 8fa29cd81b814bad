"""Resuming an interrupted job from its journal: nothing cut twice, nothing skipped.

After a disconnect or a host crash the controller keeps its power and finishes whatever
it had received, so it ends Idle at the end of the last line it ran; after a controller
reset it stops where it was, part way along a line. Either way its position tells which
line it reached: the resume continues from exactly there — with the tool off it moves to
the stop point (a no-op when it did not move), restores the modes and the tool, finishes
the partial line from that point and streams the rest.

After a power loss, kerf's firmware has saved its position at the brown-out warning
(core/powerfail.c) and comes back with it: the resume is then exact, as after a reset. A
controller that lost its position (GRBL) is homed first when homing is enabled ($22=1); the
stop point is then only known from the journal's last status report (polled at ≤5 Hz), so
up to one poll interval of travel may be cut again. Without homing such a resume is refused.
GRBL keeps its position through ALARM:1 (a hard limit) and ALARM:3 (a reset while moving) but cannot vouch for it
(the stop was immediate; steps may be lost): the sender records the alarm in the journal, and the resume homes first
as above where homing is enabled; without homing it refuses after ALARM:1 and, after ALARM:3, trusts the position
and says so. A controller found in alarm that the journal does not name (the alarm came while no sender was running,
and GRBL prints its number only once) is treated as ALARM:3: homed first where homing is enabled, else trusted with
a warning that says the cause is unknown.
"""
import json
import math
import time

from gcode import modal
from gcode.emit import number
from host.errors import InputError, JobFailed, MachineFault, warn
from host.link import grbl
from host.link.journal import DONE, SENT, Journal, journal_path_for
from host.link.preflight import collect_answer, read_settings

UNSURE_ALARMS = ("ALARM:1", "ALARM:3")  # GRBL: "machine position is likely lost", "lost steps are likely"
END_TOL_MM = 0.005
PATH_TOL_MM = 0.02


def work_offset(link):
    """The active work-coordinate offset (G5x + G92) from `$G` and `$#`, in mm."""
    def ask(cmd):
        link.write(cmd.encode() + b"\n")
        got = collect_answer(link, timeout=3)
        if got[-1].startswith("error:"):
            raise MachineFault(f"{link.name}: {cmd} refused: {got[-1]}")
        return got[:-1]

    gc = " ".join(ask("$G"))
    wcs = next((w for w in gc.replace("[GC:", "").replace("]", "").split() if w in
                ("G54", "G55", "G56", "G57", "G58", "G59")), "G54")
    params = {}
    for line in ask("$#"):
        if line.startswith("[") and ":" in line:
            key, _, val = line[1:-1].partition(":")
            try:
                params[key] = [float(v) for v in val.split(":")[0].split(",")]
            except ValueError:
                pass
    g5x = params.get(wcs, [0.0, 0.0, 0.0])
    g92 = params.get("G92", [0.0, 0.0, 0.0])
    return [a + b for a, b in zip(g5x, g92)]


def settle(link, timeout=600.0):
    """Bring the controller to Idle without losing what it knows; returns (status, reset_seen, alarm_seen)."""
    deadline = time.monotonic() + timeout
    reset_seen = link.info and link.info.get("welcome") is not None
    alarm_seen = False
    while time.monotonic() < deadline:
        st = link.poll_status(1.0)
        if st is None:
            continue
        state = st["state"]
        if state == "Idle":
            # answers to lines the last sender left in the controller's buffer are not ours
            while link.next_response(0.1) is not None:
                pass
            return st, reset_seen, alarm_seen
        if state == "Alarm":
            reset_seen = alarm_seen = True
            link.write(b"$X\n")
            collect_answer(link)
        elif state in ("Hold", "Door") and st.get("substate") == "0":
            # a completed hold with blocks queued, or a door closed again and ready (GRBL's Door:0): let them finish
            link.write(grbl.CYCLE_START)
        elif state == "Door" and st.get("substate") != "3":  # Door:3 is restoring after the door closed
            raise MachineFault(f"{link.name}: safety door is open; close it and resume again")
        time.sleep(0.2)
    raise MachineFault(f"{link.name}: controller did not settle to Idle within {timeout:g} s")


def _ends_at(pos, state):
    return math.dist(pos, (state.x, state.y, state.z)) <= END_TOL_MM


def locate(pos, transitions, first, last, stopped=False):
    """Where a controller at work position `pos` stands in lines first..last.

    Returns (k, partial): partial False — it stopped at the end of line k (k = first-1 when
    none of them ran); partial True — it stopped part way along line k.

    `stopped`: the controller was reset (or halted) part way, so lines after its stop never ran, and of the lines
    that end or pass where it stands the earliest is taken (a wrong earliest only cuts again what was cut).  A
    closed contour ends where the rapid to it ended: a reset at the start of a square had been read as the end of
    the square's last edge, and the whole square was skipped.  Otherwise the controller ran every line it received
    and stands at the end of the last: the latest line ending here."""
    if stopped:
        if first > 0 and _ends_at(pos, transitions[first - 1][1]):
            return first - 1, False
        for k in range(first, last + 1):
            before, after = transitions[k]
            if _ends_at(pos, after):
                return k, False
            if modal.distance_to_move(pos, before, after) <= PATH_TOL_MM:
                return k, True
        return None, None
    for k in range(last, first - 1, -1):
        if _ends_at(pos, transitions[k][1]):
            # several lines may end here (non-motion lines): the first of the run that ends here
            while k > first and _ends_at(pos, transitions[k - 1][1]) and \
                    (transitions[k][0].x, transitions[k][0].y, transitions[k][0].z) == \
                    (transitions[k][1].x, transitions[k][1].y, transitions[k][1].z):
                k -= 1
            return k, False
    # part way along a line: the earliest that passes through, not the latest — the head finishes lines in order, and
    # a later line through the same point (the rapid to the next square along the edge just cut) had been taken,
    # skipping the lines between; a wrong earliest only cuts again what was cut
    for k in range(first, last + 1):
        before, after = transitions[k]
        if modal.distance_to_move(pos, before, after) <= PATH_TOL_MM:
            return k, True
    if first > 0 and _ends_at(pos, transitions[first - 1][1]):
        return first - 1, False
    return None, None


def _fmt(v):
    return number(v, 4)


def restore_lines(state, at=None):
    """Lines that bring a controller, tool off, to `at` (x, y, z; default the state's position)
    and then into `state`'s modes with the tool as it was — the preamble of a resume."""
    x, y, z = at if at is not None else (state.x, state.y, state.z)
    out = ["M5", "M9", "G21G90" + state.plane + state.wcs + "G94"]
    # raise first if the target is above, so a router does not drag through the part
    out.append(f"G0Z{_fmt(max(z, state.z))}")
    out.append(f"G0X{_fmt(x)}Y{_fmt(y)}")
    out.append(f"G0Z{_fmt(z)}")
    if state.flood:
        out.append("M8")
    if state.mist:
        out.append("M7")
    out.append(f"F{_fmt(state.feed)}")
    out.append(f"{state.spindle}S{_fmt(state.s)}" if state.spindle != "M5" else f"S{_fmt(state.s)}")
    tail = ""
    if state.units == "G20":
        tail += "G20"
    if state.distance == "G91":
        tail += "G91"
    if state.feed_mode == "G93":
        tail += "G93"
    if tail:
        out.append(tail)
    return out


def continuation(before, after, pos):
    """The rest of line (before → after) from `pos`, in absolute mm."""
    x, y, z = (_fmt(v) for v in (after.x, after.y, after.z))
    if after.motion in ("G2", "G3") and after.arc:
        cx, cy = after.arc
        return f"{after.motion}X{x}Y{y}Z{z}I{_fmt(cx - pos[0])}J{_fmt(cy - pos[1])}"
    return f"{'G0' if after.motion == 'G0' else 'G1'}X{x}Y{y}Z{z}"


def plan_resume(journal, texts, pos, position_trusted, stopped=False):
    """The lines to send to continue the job from work position `pos`, and the index resumed from.
    `stopped`: the controller was reset part way (locate)."""
    transitions = modal.states(texts)
    done = journal.last_with_state(DONE)
    sent = journal.last_with_state(SENT)
    k, partial = locate(pos, transitions, done + 1, max(sent, done + 1) if sent >= 0 else done + 1, stopped) \
        if position_trusted else (None, None)
    if k is None:
        if position_trusted:
            raise MachineFault(f"the controller is at X{pos[0]:.3f} Y{pos[1]:.3f} Z{pos[2]:.3f}, which is on none of "
                               f"the lines {done + 2}..{sent + 1} it may have reached; not resuming")
        last = json.loads(journal.meta("last_status") or "null")
        if not last or "MPos" not in last:
            raise MachineFault("position lost and no status in the journal; cannot resume safely")
        approx = tuple(last.get("WPos") or last["MPos"])
        k, partial = locate(approx, transitions, done + 1, max(sent, done + 1), stopped)
        if k is None:
            k, partial = done + 1, True
            approx = (transitions[k][0].x, transitions[k][0].y, transitions[k][0].z)
        pos = approx
    if partial:
        before, after = transitions[k]
        pre = restore_lines(replace_tool(after, before), at=pos)
        tail = pre.pop() if pre[-1].startswith(("G20", "G91", "G93")) else None
        lines = pre + [continuation(before, after, pos)] + ([tail] if tail else [])
        start = k + 1
    else:
        state = transitions[k][1] if k >= 0 else modal.Modal()
        lines = restore_lines(state, at=pos)
        start = k + 1
    # the preamble's own G0 moves change the motion mode: the first line resumed names its own
    first = modal.words(texts[start]) if start < len(texts) else []
    if any(w[0] in "XYZ" for w in first) and not any(w[0] == "G" and w[1] in (0, 1, 2, 3) for w in first):
        texts = list(texts)
        texts[start] = transitions[start][0].motion + texts[start]
    return lines, start, texts


def replace_tool(after, before):
    """The modes of the partial line, with the tool state the line ran with."""
    from dataclasses import replace
    return replace(after, x=before.x, y=before.y, z=before.z)


def resume_file(job_path, port, baud=115200, journal_path=None, progress=None, timeout=5.0, cell=None, need_air=True,
                auto_resume_s=None, **kw):
    """Continue an interrupted `kerf send` of `job_path` from its journal.

    With `cell` the cell's interlocks are checked before the controller is touched (settling sends cycle start to a
    held job) and watched while the rest is cut, as `kerf send` does: resuming had cut on with extraction failed."""
    from pathlib import Path

    from host.link.cellio import cell_monitor
    from host.link.cellio import preflight as cell_preflight

    job_path = Path(job_path)
    text = job_path.read_text(encoding="ascii") if job_path.is_file() else None
    if text is None:
        raise InputError(job_path, None, "no such file")
    journal = Journal.open_for(journal_path or journal_path_for(job_path), job_path)
    numbered = grbl.program_lines(text, source=str(job_path))
    texts = [t for _, t in numbered]
    if journal.meta("finished") is not None and journal.last_with_state(DONE) >= len(texts) - 1:
        journal.close()  # (it had ended in an IndexError)
        raise InputError(journal.path, None, "this job was sent to its end: nothing to resume")
    if cell:
        cell_preflight(cell, need_air=need_air)
    link = grbl.connect(port, baud, timeout)
    try:
        status, reset_seen, alarm_seen = settle(link)
        if link.info and link.info.get("planner_blocks"):
            journal.planner_blocks = link.info["planner_blocks"]
        wco = work_offset(link)
        mpos = status.get("MPos") or [a + b for a, b in zip(status["WPos"], wco)]
        pos = tuple(m - o for m, o in zip(mpos, wco))
        last = json.loads(journal.meta("last_status") or "null")
        position_lost = reset_seen and last and all(abs(v) < 1e-9 for v in mpos) and \
            any(abs(v) > 1e-3 for v in (last.get("MPos") or [0, 0, 0]))
        # GRBL keeps its position through ALARM:1 (hard limit) and ALARM:3 (reset while moving) but cannot vouch for
        # it: the halt was immediate and steps may have been lost. Home first where homing is enabled
        alarm = journal.meta("alarm")
        # an alarm the journal does not name came while no sender was running (killed, crashed): GRBL prints its
        # number once, so which it was is lost — a reset while finishing the buffered lines, or a hard limit
        unnamed = alarm_seen and not alarm
        halted = reset_seen and (alarm in UNSURE_ALARMS or unnamed)
        homing = homing_enabled(link) if halted or position_lost else False
        if halted and not homing and alarm == "ALARM:1":
            raise MachineFault(f"{link.name}: the job stopped on a hard limit ({alarm}); GRBL cannot keep its position "
                               "through that and homing is not enabled ($22=0): home the machine by hand, then "
                               "resume with care")
        if halted and not homing and unnamed:
            warn(journal.path, None, "the controller was in alarm and the journal does not say why (no sender was "
                 "running: a reset while moving or a hard limit); its position is trusted (no homing, $22=0): if the "
                 "machine lost steps, the rest of the job is cut out of place")
        elif halted and not homing:
            warn(journal.path, None, f"the controller was reset while moving ({alarm}); its position is trusted (no "
                 "homing, $22=0): if the machine lost steps, the rest of the job is cut out of place")
        if position_lost or (halted and homing):
            position_lost = True
            if not homing:
                raise MachineFault(f"{link.name}: the controller restarted and lost its position, and homing is "
                                   "not enabled ($22=0); home the machine by hand and resume with care")
            home(link)
            status, _, _ = settle(link)
            mpos = status.get("MPos")
            pos = tuple(m - o for m, o in zip(mpos, wco))
        pre, start, texts = plan_resume(journal, texts, pos, position_trusted=not position_lost, stopped=bool(reset_seen))
        journal.mark_done_through(start - 1)
        journal.mark_pending_from(start)
        journal.set_meta("alarm", "")  # dealt with: the next resume judges the next stop
        journal.event("resume", f"from line {start + 1} at {pos}")
        lines = [(None, t) for t in pre] + [(k, texts[k]) for k in range(start, len(texts))]
        monitor = cell_monitor(cell, link, need_air, auto_resume_s, progress)
        try:
            with monitor:
                result = grbl.stream(link, lines, rx_size=link.info.get("rx_size", grbl.RX_BUFFER) if link.info else 128,
                                     progress=progress, journal=journal,
                                     source=(str(job_path), [n for n, _ in numbered]), **kw)
        finally:
            for _, kind, detail in (monitor.events if cell else []):
                journal.event(kind, detail)
        result.cell_events = monitor.events if cell else []
        return result, start
    finally:
        journal.close()
        link.close()


def homing_enabled(link):
    return int(read_settings(link).get(22, 0)) == 1


def home(link):
    """Home the machine ($H; homing enabled, homing_enabled)."""
    link.write(b"$H\n")
    answer = collect_answer(link, timeout=120)[-1]
    if answer != "ok":
        raise JobFailed(f"{link.name}: homing failed: {answer}")
