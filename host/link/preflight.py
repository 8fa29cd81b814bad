"""Checks before a job cuts anything: GRBL check mode over the whole job, and bed bounds."""
import time

from host.errors import InputError, JobFailed, MachineFault
from gcode import modal
from host.link.codes import describe


def collect_answer(link, timeout=5.0):
    """The lines a command produced, through its closing ok / error:N."""
    got = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = link.next_response(0.1)
        if line is None:
            continue
        got.append(line)
        if line == "ok" or line.startswith("error:"):
            return got
    raise MachineFault(f"{link.name}: no answer within {timeout:g} s")


def read_settings(link):
    link.write(b"$$\n")
    out = {}
    for line in collect_answer(link):
        if line.startswith("$") and "=" in line:
            k, _, v = line[1:].partition("=")
            try:
                out[int(k)] = float(v.split()[0])
            except ValueError:
                pass
    return out


def check_bounds(texts, settings, source, wco=(0.0, 0.0, 0.0)):
    """Every programmed position must lie within the travel $130–$132 (machine coordinates)."""
    travel = [settings.get(130), settings.get(131), settings.get(132)]
    if None in travel:
        return
    lo = [float("inf")] * 3
    hi = [float("-inf")] * 3
    worst = None
    for k, (before, after) in enumerate(modal.states(texts)):
        p = (after.x + wco[0], after.y + wco[1], after.z + wco[2])
        for a in range(3):
            lo[a], hi[a] = min(lo[a], p[a]), max(hi[a], p[a])
        for a in range(3):
            # GRBL's machine space is [-travel, 0] after homing; kerf's profiles use [0, travel]
            inside = (-travel[a] - 1e-6 <= p[a] <= 1e-6) or (-1e-6 <= p[a] <= travel[a] + 1e-6)
            if not inside and worst is None:
                worst = (k, "XYZ"[a], p[a], travel[a])
    if worst:
        k, axis, v, t = worst
        raise InputError(source, f"G-code line {k + 1}", f"{axis}{v:.3f} is outside the machine's travel "
                         f"(${130 + 'XYZ'.index(axis)}={t:g} mm)")


def check_mode_pass(link, texts, source):
    """Run the whole job through GRBL's check mode ($C): every error reported, nothing moves."""
    link.write(b"$C\n")
    answer = collect_answer(link)
    if answer[-1] != "ok":
        raise MachineFault(f"{link.name}: cannot enter check mode: {describe(answer[-1])}")
    errors = []
    for k, text in enumerate(texts):
        link.write(text.encode("ascii") + b"\n")
        resp = collect_answer(link, timeout=10)[-1]
        if resp.startswith("error:"):
            errors.append(f"line {k + 1} ({text}): {describe(resp)}")
    link.write(b"$C\n")  # leaving check mode soft-resets GRBL
    collect_answer(link)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        st = link.poll_status(1.0)
        if st and st["state"] in ("Idle", "Alarm"):
            break
    while link.next_response(0.05) is not None:
        pass  # the welcome line after the reset
    if errors:
        raise JobFailed(f"{source}: check mode found {len(errors)} error(s); first: {errors[0]}")
