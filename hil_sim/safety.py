"""The laser-safety check of a plant trace against the program that produced it.

Three rules, checked on every job trace in the tests: the tool is never on during a rapid
(G0), never on with the safety door open (within one step tick of the door opening), and
never on while stopped in M4 (dynamic power: hold, idle, alarm, or simply standing still). An M4 cut
decelerating to a feed hold may keep its speed-scaled power until it stops; in M3 a hold is off at once.

The trace is matched to the program's moves in order: each row is placed on the current
move while it keeps progressing along it, or on the next move whose path it lies on. A
rapid that runs back over a cut is therefore still seen as a rapid.
"""
import math
from dataclasses import dataclass

from gcode import modal

ON = 1e-6


@dataclass(frozen=True)
class Move:
    index: int          # program line index
    before: modal.Modal
    after: modal.Modal

    @property
    def rapid(self):
        return self.after.motion == "G0"


def program_moves(texts):
    moves = []
    for k, (b, a) in enumerate(modal.states(texts)):
        if (b.x, b.y, b.z) != (a.x, a.y, a.z):
            moves.append(Move(k, b, a))
    return moves


def progress_along(p, move):
    """Fraction 0..1 of the way along the move nearest to p."""
    b, a = move.before, move.after
    if a.motion in ("G2", "G3") and a.arc:
        cx, cy = a.arc
        a0 = math.atan2(b.y - cy, b.x - cx)
        a1 = math.atan2(a.y - cy, a.x - cx)
        ap = math.atan2(p[1] - cy, p[0] - cx)
        if a.motion == "G3":
            span, off = (a1 - a0) % (2 * math.pi) or 2 * math.pi, (ap - a0) % (2 * math.pi)
        else:
            span, off = (a0 - a1) % (2 * math.pi) or 2 * math.pi, (a0 - ap) % (2 * math.pi)
        return min(off / span, 1.0)
    v = (a.x - b.x, a.y - b.y, a.z - b.z)
    L2 = sum(c * c for c in v)
    if L2 == 0:
        return 1.0
    return max(0.0, min(1.0, sum((p[i] - (b.x, b.y, b.z)[i]) * v[i] for i in range(3)) / L2))


def assign_rows(trace, moves, tol=0.02, window=50):
    """For each trace row, the index into `moves` it belongs to (None when on no move).

    A row stays on the current move while it progresses along it; otherwise it goes to the
    next move (within `window`) whose path it lies on; failing that, a row that lies on the
    current move behind the progress made is kept there (a re-cut, which coverage reports)."""
    out = []
    i, t_i = 0, 0.0
    for r in range(len(trace["t_s"])):
        p = (trace["x_mm"][r], trace["y_mm"][r], trace["z_mm"][r])
        if not moves:
            out.append(None)
            continue
        m = moves[i]
        on_i = modal.distance_to_move(p, m.before, m.after) <= tol
        f = progress_along(p, m) if on_i else None
        at_end = on_i and f >= 1 - 1e-9 and i + 1 < len(moves) and \
            modal.distance_to_move(p, moves[i + 1].before, moves[i + 1].after) <= tol
        if on_i and f >= t_i - 1e-6 and not at_end:
            t_i = max(t_i, f)
            out.append(i)
            continue
        found = next((j for j in range(i + 1, min(i + 1 + window, len(moves)))
                      if modal.distance_to_move(p, moves[j].before, moves[j].after) <= tol), None)
        if found is not None:
            i, t_i = found, progress_along(p, moves[found])
            out.append(i)
        elif on_i:
            out.append(i)
        else:
            out.append(None)
    return out


def violations(trace, program_text, tick_s=1e-4, tol=0.02, still_s=0.02):
    """A list of (t_s, rule, detail) for every breach of the three rules; empty when the trace is safe.

    "Standing still" is a position held for more than `still_s`: slower than one step in 20 ms
    (at 80 steps/mm, 0.6 mm/min), far below any cutting feed, while accelerating from rest the
    first steps come a few milliseconds apart. Idle, Alarm and Door must have the tool off within one
    step tick of entering them, moving or not, and so must Hold, except on an M4 move (deceleration)."""
    from host.link.grbl import program_lines

    texts = [t for _, t in program_lines(program_text, rx_size=10 ** 6)]
    moves = program_moves(texts)
    where = assign_rows(trace, moves, tol)
    t, x, y, z, power, state = (trace[k] for k in ("t_s", "x_mm", "y_mm", "z_mm", "power", "state"))
    out = []
    n = len(t)
    entered, current = None, None
    run_start = 0   # first row of the current position
    power_start = 0  # first row of the current stretch of tool-on rows
    for r in range(n):
        kind = state[r].split(":")[0]
        if kind != current:
            current, entered = kind, t[r]
        if r > 0 and (x[r], y[r], z[r]) != (x[r - 1], y[r - 1], z[r - 1]):
            run_start = r
        if power[r] <= ON:
            continue
        if r == 0 or power[r - 1] <= ON:
            power_start = r
        mi = where[r]
        spindle = moves[mi].after.spindle if mi is not None else None
        # an M4 cut decelerating in a feed hold keeps its speed-scaled power to the stop (the stop itself is
        # the standing-still rule's); M3 has no scaling and must be off in Hold at once
        slowing = kind == "Hold" and spindle == "M4"
        if kind in ("Door", "Hold", "Idle", "Alarm") and not slowing and t[r] - entered > tick_s:
            out.append((t[r], "door" if kind == "Door" else "stopped",
                        f"power {power[r]:.3f} in {state[r]} since t={entered:.4f}"))
        if mi is not None and moves[mi].rapid:
            m = moves[mi]  # the row that ends a cut at the rapid's start point belongs to the cut
            if math.dist((x[r], y[r], z[r]), (m.before.x, m.before.y, m.before.z)) > tol:
                out.append((t[r], "rapid", f"power {power[r]:.3f} on the G0 of line {m.index + 1}"))
        held = (t[r + 1] if r + 1 < n else t[r]) - t[max(run_start, power_start)]
        if held > still_s and spindle == "M4" and (r + 1 < n and (x[r + 1], y[r + 1], z[r + 1]) == (x[r], y[r], z[r])):
            out.append((t[r], "stopped", f"power {power[r]:.3f} standing still in M4 for {held:.4f} s"))
    return out


def move_length(move):
    b, a = move.before, move.after
    if a.motion in ("G2", "G3") and a.arc:
        cx, cy = a.arc
        r = math.hypot(b.x - cx, b.y - cy)
        a0, a1 = math.atan2(b.y - cy, b.x - cx), math.atan2(a.y - cy, a.x - cx)
        span = (a1 - a0) % (2 * math.pi) if a.motion == "G3" else (a0 - a1) % (2 * math.pi)
        return r * (span or 2 * math.pi)
    return math.dist((b.x, b.y, b.z), (a.x, a.y, a.z))


def cut_coverage(trace, program_text, tol=0.02):
    """For every cutting move of the program: how much of it the trace cut, and how much twice.

    Returns [(line index, length mm, cut mm, cut twice mm)]. A move whose cut is split by an
    interruption and finished after a resume counts once, as long as the two parts do not overlap."""
    from host.link.grbl import program_lines

    texts = [t for _, t in program_lines(program_text, rx_size=10 ** 6)]
    moves = program_moves(texts)
    where = assign_rows(trace, moves, tol)
    power = trace["power"]
    pieces = {}  # move -> progress intervals cut between consecutive powered rows
    for r in range(1, len(where)):
        mi = where[r]
        if mi is None or moves[mi].rapid or power[r] <= ON or power[r - 1] <= ON or where[r - 1] is None:
            continue
        p0 = (trace["x_mm"][r - 1], trace["y_mm"][r - 1], trace["z_mm"][r - 1])
        p1 = (trace["x_mm"][r], trace["y_mm"][r], trace["z_mm"][r])
        if where[r - 1] != mi and modal.distance_to_move(p0, moves[mi].before, moves[mi].after) > tol:
            continue
        f0, f1 = progress_along(p0, moves[mi]), progress_along(p1, moves[mi])
        if f1 != f0:
            pieces.setdefault(mi, []).append((min(f0, f1), max(f0, f1)))
    out = []
    for mi, m in enumerate(moves):
        if m.rapid or m.after.spindle == "M5" and m.before.spindle == "M5":
            continue
        L = move_length(m)
        iv = sorted(pieces.get(mi, []))
        union, twice, hi = 0.0, 0.0, 0.0
        for lo, up in iv:
            if up <= hi:
                twice += up - lo
                continue
            twice += max(0.0, hi - lo)
            union += up - max(lo, hi)
            hi = up
        out.append((m.index, L, union * L, twice * L))
    return out
