"""From ordered contours to machine moves (a small list of plain tuples) and to G-code text.

Moves (`program_moves`), all coordinates in mm, machine frame:
  ("comment", text)
  ("tool_on", s)          laser: M3/M4 S (power in the controller's S units); router: spindle on, S rpm
  ("tool_off",)           M5
  ("power", s)            laser: change S while moving (0 across a bridge)
  ("air", on)             M8 / M9 (air assist, coolant)
  ("dwell", seconds)      G4
  ("rapid", x, y, z)      G0 (z None: unchanged)
  ("line", x, y, z, f)    G1 at feed f mm/min (x, y or z None: unchanged)
  ("arc", x, y, z, cx, cy, cw, f)   G2 (cw) / G3 about centre (cx, cy)

A careful sender's laser sequence: `M5` before every rapid, `M4 S…` only once at the
contour's entry, S0 across a bridge, air assist on for the whole job.
`render(moves, profile)` writes the dialect's text (grbl, marlin, linuxcnc).
"""
import math

from gcode.arcs import fit_arcs
from gcode.toolpath import split_runs


def _cut_run(moves, pts, z, feed, tol):
    """Line/arc moves along pts (pts[0] is where the tool already is)."""
    for el in fit_arcs(pts, tol):
        if el[0] == "line":
            moves.append(("line", float(el[1][0]), float(el[1][1]), z, feed))
        else:
            _, end, centre, cw = el
            moves.append(("arc", float(end[0]), float(end[1]), z, float(centre[0]), float(centre[1]), cw, feed))


def laser_contour(moves, c, profile):
    mat, cam = profile["material"], profile["cam"]
    engrave = c["kind"] == "engrave"
    s = mat["engrave_power_s"] if engrave else mat["power_s"]
    feed = mat["engrave_feed_mm_min"] if engrave else mat["feed_mm_min"]
    passes = 1 if engrave else int(mat["passes"])
    power_cmd = profile["tool"].get("power_mode", "M4")
    for k in range(passes):
        moves.append(("comment", f"{c['kind']} of {c['piece']}" + (f", pass {k + 1}/{passes}" if passes > 1 else "")))
        moves.append(("tool_off",))
        moves.append(("rapid", *map(float, c["entry"]), None))
        moves.append(("tool_on", s, power_cmd))
        if c["lead_in"] is not None:
            moves.append(("line", float(c["path"][0][0]), float(c["path"][0][1]), None, feed))
        power = s
        for cutting, pts in split_runs(c["path"], c["gaps"]):
            want = s if cutting else 0.0
            if want != power:
                moves.append(("power", want))
                power = want
            _cut_run(moves, pts, None, feed, float(cam["arc_tolerance_mm"]))
        if power != s:
            moves.append(("power", s))
        if c["lead_out"] is not None:
            moves.append(("line", float(c["lead_out"][0]), float(c["lead_out"][1]), None, feed))
    moves.append(("tool_off",))


def router_contour(moves, c, profile, thickness):
    mat, cam = profile["material"], profile["cam"]
    safe, feed, plunge = float(cam["safe_z_mm"]), mat["feed_mm_min"], mat["plunge_mm_min"]
    tab_top = -(thickness - float(cam["tab_height_mm"]))
    depths = [float(mat.get("engrave_depth_mm", 0.3))] if c["kind"] == "engrave" else mat["pass_depths_mm"]
    if not c["gaps"]:
        tab_top = -math.inf
    tol = float(cam["arc_tolerance_mm"])
    for k, depth in enumerate(depths):
        z = -depth
        moves.append(("comment", f"{c['kind']} of {c['piece']}, pass {k + 1}/{len(depths)} at Z{z:g}"))
        moves.append(("rapid", None, None, safe))
        moves.append(("rapid", *map(float, c["entry"]), None))
        moves.append(("line", None, None, z, plunge))
        if c["lead_in"] is not None:
            moves.append(("line", float(c["path"][0][0]), float(c["path"][0][1]), None, feed))
        runs = split_runs(c["path"], c["gaps"]) if z < tab_top else [(True, c["path"])]
        for cutting, pts in runs:
            if not cutting:                          # over a tab: lift to its top, cross, go back down
                moves.append(("line", None, None, tab_top, plunge))
                _cut_run(moves, pts, None, feed, tol)
                moves.append(("line", None, None, z, plunge))
            else:
                _cut_run(moves, pts, None, feed, tol)
        if c["lead_out"] is not None:
            moves.append(("line", float(c["lead_out"][0]), float(c["lead_out"][1]), None, feed))
        moves.append(("rapid", None, None, safe))


def program_moves(contours, profile, thickness, header=()):
    """The whole program's moves for contours already in cutting order."""
    kind = profile["tool"]["kind"]
    mat = profile["material"]
    moves = [("comment", line) for line in header]
    moves.append(("tool_off",))
    if kind == "router":
        moves.append(("rapid", None, None, float(profile["cam"]["safe_z_mm"])))
        moves.append(("tool_on", float(mat["rpm"]), "M3"))
        moves.append(("dwell", float(profile["tool"].get("spindle_wait_s", 3.0))))
    if mat.get("air_assist") or mat.get("coolant"):
        moves.append(("air", True))
    for c in contours:
        if kind == "laser":
            laser_contour(moves, c, profile)
        else:
            router_contour(moves, c, profile, thickness)
    moves.append(("tool_off",))
    if mat.get("air_assist") or mat.get("coolant"):
        moves.append(("air", False))
    if kind == "router":
        moves.append(("rapid", None, None, float(profile["cam"]["safe_z_mm"])))
    moves.append(("rapid", 0.0, 0.0, None))
    return drop_redundant_off(moves)


def drop_redundant_off(moves):
    """The moves without `tool_off` where the tool is already off (a careful M5 before each rapid stays)."""
    out, on = [], True           # unknown state at the start: the first M5 is kept
    for m in moves:
        if m[0] == "tool_off":
            if not on:
                continue
            on = False
        elif m[0] == "tool_on":
            on = True
        out.append(m)
    return out


def framing_moves(bounds, profile):
    """Trace the job's bounding box (x0, y0, x1, y1) with the laser off or at the framing power."""
    x0, y0, x1, y1 = bounds
    s = float(profile["material"].get("frame_power_s", 0.0)) if profile["tool"]["kind"] == "laser" else 0.0
    feed = float(profile["machine"]["rapid_mm_min"])
    moves = [("comment", "framing: the job's bounding box" + (f" at S{s:g}" if s else " with the tool off")),
             ("tool_off",)]
    if profile["tool"]["kind"] == "router":
        moves.append(("rapid", None, None, float(profile["cam"]["safe_z_mm"])))
    moves.append(("rapid", x0, y0, None))
    if s > 0:
        moves.append(("tool_on", s, "M4"))
        for x, y in ((x1, y0), (x1, y1), (x0, y1), (x0, y0)):
            moves.append(("line", x, y, None, feed))
        moves.append(("tool_off",))
    else:
        for x, y in ((x1, y0), (x1, y1), (x0, y1), (x0, y0)):
            moves.append(("rapid", x, y, None))
    moves.append(("rapid", 0.0, 0.0, None))
    return moves


# ---------------------------------------------------------------- text per dialect

def number(v, digits):
    """v with at most `digits` decimals, no trailing zeros, never "-0"."""
    s = f"{v:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _comment(text, dialect):
    text = " ".join(str(text).split())
    if dialect == "linuxcnc":
        return "(" + text.replace("(", "[").replace(")", "]") + ")"
    return "; " + text


def _coords(words, x, y, z, k, digits):
    for name, v in (("X", x), ("Y", y), ("Z", z)):
        if v is not None:
            words.append(name + number(v * k, digits))


def preamble(profile):
    dialect, units = profile["dialect"], profile.get("units", "mm")
    g_units = "G20" if units == "in" else "G21"
    if dialect == "linuxcnc":
        lines = [f"G17 {g_units} G90 G94 G40 G49 G64 P0.01"]     # the opening % is written first
        if profile["tool"]["kind"] == "router":
            lines.append(f"T{int(profile['tool'].get('tool_number', 1))} M6")
        return lines
    if dialect == "marlin":
        return [f"{g_units} G90", "M5"]
    return [f"{g_units} G90 G94 G17"]


def postamble(profile):
    dialect = profile["dialect"]
    if dialect == "linuxcnc":
        return ["M2", "%"]
    if dialect == "marlin":
        return ["M400", "M5"]
    return [profile["machine"].get("program_end", "M2")]


def render(moves, profile):
    """G-code text of the moves in the profile's dialect and units."""
    dialect = profile["dialect"]
    inch = profile.get("units", "mm") == "in"
    k, digits = (1 / 25.4, 5) if inch else (1.0, 3)
    laser = profile["tool"]["kind"] == "laser"
    header_done = False
    out = ["%"] if dialect == "linuxcnc" else []
    last_f = None
    pos = [0.0, 0.0]
    for m in moves:
        op = m[0]
        if op != "comment" and not header_done:
            out.extend(preamble(profile))
            header_done = True
        if op == "comment":
            out.append(_comment(m[1], dialect))
        elif op == "tool_on":
            cmd = m[2] if laser else "M3"
            out.append(f"{cmd} S{number(m[1], 3)}")
        elif op == "tool_off":
            out.append("M5")
        elif op == "power":
            out.append(f"S{number(m[1], 3)}")
        elif op == "air":
            out.append("M8" if m[1] else "M9")
        elif op == "dwell":
            out.append(f"G4 P{number(m[1] * 1000, 0)}" if dialect == "marlin" else f"G4 P{number(m[1], 3)}")
        elif op == "rapid":
            words = ["G0"]
            _coords(words, m[1], m[2], m[3], k, digits)
            out.append(" ".join(words))
            pos = [m[1] if m[1] is not None else pos[0], m[2] if m[2] is not None else pos[1]]
        elif op == "line":
            words = ["G1"]
            _coords(words, m[1], m[2], m[3], k, digits)
            if m[4] != last_f:
                words.append("F" + number(m[4] * k, 1 if not inch else 3))
                last_f = m[4]
            out.append(" ".join(words))
            pos = [m[1] if m[1] is not None else pos[0], m[2] if m[2] is not None else pos[1]]
        elif op == "arc":
            _, x, y, z, cx, cy, cw, f = m
            words = ["G2" if cw else "G3"]
            _coords(words, x, y, z, k, digits)
            words += ["I" + number((cx - pos[0]) * k, digits), "J" + number((cy - pos[1]) * k, digits)]
            if f != last_f:
                words.append("F" + number(f * k, 1 if not inch else 3))
                last_f = f
            out.append(" ".join(words))
            pos = [x, y]
        else:
            raise ValueError(f"unknown move {op!r}")
    if not header_done:
        out.extend(preamble(profile))
    out.extend(postamble(profile))
    return "\n".join(out) + "\n"


def cut_and_travel_lengths(moves):
    """(cut mm, rapid travel mm in XY) of a move list."""
    x = y = 0.0
    cut = rapid = 0.0
    for m in moves:
        if m[0] == "rapid" and (m[1] is not None or m[2] is not None):
            nx, ny = m[1] if m[1] is not None else x, m[2] if m[2] is not None else y
            rapid += math.hypot(nx - x, ny - y)
            x, y = nx, ny
        elif m[0] in ("line", "arc") and (m[1] is not None or m[2] is not None):
            nx, ny = m[1] if m[1] is not None else x, m[2] if m[2] is not None else y
            if m[0] == "arc":
                r = math.hypot(x - m[4], y - m[5])
                a0, a1 = math.atan2(y - m[5], x - m[4]), math.atan2(ny - m[5], nx - m[4])
                sw = (a0 - a1) % (2 * math.pi) if m[6] else (a1 - a0) % (2 * math.pi)
                cut += r * sw
            else:
                cut += math.hypot(nx - x, ny - y)
            x, y = nx, ny
    return cut, rapid
