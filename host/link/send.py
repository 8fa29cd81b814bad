"""`kerf send`: one job from file to controller — checks, journal, interlocks, streaming."""
import contextlib
from pathlib import Path

from host.errors import InputError, JobFailed, MachineFault
from host.fileio import read_text
from host.link import grbl, preflight
from host.link.journal import Journal, check_replaceable, journal_path_for


def read_program(job_path, rx_size=grbl.RX_BUFFER):
    text = read_text(job_path, encoding="ascii", what="an ASCII G-code file")
    lines = grbl.program_lines(text, source=str(job_path), rx_size=rx_size)
    if not lines:
        raise InputError(job_path, None, "no G-code lines in the file")
    return lines


def send_job(job_path, port, baud=115200, *, check=False, send_response=False, cell=None, journal_path=None,
             progress=None, poll_hz=5.0, need_air=True, timeout=5.0, auto_resume_s=None, keys=False):
    """Stream a G-code file to the GRBL controller at `port`; returns grbl.StreamResult."""
    from host.link.cellio import cell_monitor
    from host.link.cellio import preflight as cell_preflight

    src = read_program(job_path)
    journal_file = Path(journal_path) if journal_path else journal_path_for(job_path)
    check_replaceable(journal_file)  # before the controller is touched
    link = grbl.connect(port, baud, timeout)
    try:
        rx = link.info.get("rx_size", grbl.RX_BUFFER)
        src = read_program(job_path, rx)
        texts = [t for _, t in src]
        if link.status is None or link.status.get("state") not in ("Idle", "Alarm"):
            link.poll_status(1.0)
        settings = preflight.read_settings(link)
        preflight.check_bounds(texts, settings, str(job_path))
        if check:
            preflight.check_mode_pass(link, texts, str(job_path))
        if cell:
            cell_preflight(cell, need_air=need_air)
        journal = Journal.create(journal_file, job_path, src)
        journal.planner_blocks = link.info.get("planner_blocks")
        monitor = cell_monitor(cell, link, need_air, auto_resume_s, progress)
        from host.link.keys import KeyReader

        key_reader = KeyReader(link) if keys else contextlib.nullcontext()
        try:
            with monitor, key_reader:
                result = grbl.stream(link, list(enumerate(texts)), rx_size=rx, poll_hz=poll_hz, progress=progress,
                                     send_response=send_response, journal=journal,
                                     source=(str(job_path), [n for n, _ in src]))
        except (JobFailed, MachineFault) as e:
            if cell and monitor.estop:
                raise MachineFault(f"cell e-stop: the controller was reset and the job stopped ({e})") from None
            raise
        finally:
            if cell:
                for _, kind, detail in monitor.events:
                    journal.event(kind, detail)
            journal.close()
        result.cell_events = monitor.events if cell else []
        return result
    finally:
        link.close()


REALTIME = {"hold": grbl.FEED_HOLD, "resume": grbl.CYCLE_START, "reset": grbl.SOFT_RESET}


def machine_command(port, baud, command, timeout=5.0):
    """One operator command to an idle or held controller: hold, resume, reset or unlock; returns its status."""
    import time

    link = grbl.connect(port, baud, timeout)
    try:
        if command == "unlock":
            link.write(b"$X\n")
            answer = preflight.collect_answer(link, timeout)[-1]  # after [MSG:Caution: Unlocked]
            if answer != "ok":
                from host.errors import JobFailed
                raise JobFailed(f"{port}: unlock refused: {answer}")
        else:
            link.write(REALTIME[command])
            time.sleep(0.2)
        return link.poll_status(timeout)
    finally:
        link.close()
