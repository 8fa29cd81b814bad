"""Following a G-code program's modal state line by line: kerf's one G-code interpreter.

`step(state, text)` gives the state after a line: position in work coordinates (mm), motion
mode, distance and units modes, plane, coordinate system, feed mode, feed, tool (M3/M4/M5 and
S), coolant and the centre of an arc line.  The sender follows a job with it (what a resume
must restore, host/link/), the laser-safety check matches traces to its moves (hil_sim/), and
`gcode.reader` turns its states into motion segments.

Two readings of a line: the sender's (`words`: lines kerf already cleaned; anything it does not
know is left alone) and the reader's (`strict_words` + `step(..., lineno=N)`: a word or code
outside what `gcode.reader` can follow raises GcodeError naming the line).
"""
import math
import re
from dataclasses import dataclass, replace

_WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")

# what the strict reading follows: G4/G17/G40/G49/G54/G61/G64/G94 and M0–M2/M6/M30/M84/M400
# change nothing a motion segment records; G18/G19, G53, G55–G59, G93 and probing would
# change positions or feeds in ways gcode.reader does not model, so they are refused there
_READ_G = {0, 1, 2, 3, 4, 17, 20, 21, 40, 49, 54, 61, 64, 90, 91, 94}
_READ_M = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 30, 84, 400}
_READ_LETTERS = set("GMXYZIJFSPTR")


class GcodeError(ValueError):
    def __init__(self, line, problem):
        self.line, self.problem = line, problem
        super().__init__(f"line {line}: {problem}")


@dataclass(frozen=True)
class Modal:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    motion: str = "G0"
    distance: str = "G90"
    units: str = "G21"
    plane: str = "G17"
    wcs: str = "G54"
    feed_mode: str = "G94"
    feed: float = 0.0
    spindle: str = "M5"
    s: float = 0.0
    mist: bool = False
    flood: bool = False
    arc: tuple | None = None  # (cx, cy) of the last arc line, work mm


def strip_comments(line):
    line = re.sub(r"\([^)]*\)", " ", line)
    return line.split(";", 1)[0].strip()


def words(text):
    """(letter, value) pairs of a cleaned line; anything else is skipped."""
    return [(m.group(1).upper(), float(m.group(2))) for m in _WORD.finditer(text)]


def strict_words(text, lineno):
    """(letter, value) pairs of a comment-free line in any case and spacing, without its line
    number (N) words; text that is not a word raises GcodeError."""
    out = []
    pos = 0
    text = text.replace(" ", "").replace("\t", "")
    for m in _WORD.finditer(text):
        if m.start() != pos:
            raise GcodeError(lineno, f"cannot read {text[pos:m.start()]!r}")
        out.append((m.group(1).upper(), float(m.group(2))))
        pos = m.end()
    if pos != len(text):
        raise GcodeError(lineno, f"cannot read {text[pos:]!r}")
    return [w for w in out if w[0] != "N"]


def _refuse_unreadable(w, lineno):
    for letter, val in w:
        if letter not in _READ_LETTERS:
            raise GcodeError(lineno, f"unsupported word {letter}")
        if letter == "G" and round(val, 1) not in _READ_G:
            raise GcodeError(lineno, f"unsupported G{val:g}")
        if letter == "M" and int(val) not in _READ_M:
            raise GcodeError(lineno, f"unsupported M{int(val)}")


def step(state, text, lineno=None):
    """The modal state after executing line `text` (a string, or its (letter, value) words) from
    `state`.  With `lineno`, the line is held to what gcode.reader follows (GcodeError if not)."""
    w = words(text) if isinstance(text, str) else list(text)
    if lineno is not None:
        _refuse_unreadable(w, lineno)
    scale = 25.4 if state.units == "G20" else 1.0
    new = {}
    axes = {}
    ij = {}
    r = None
    nonmodal_g53 = False
    for letter, val in w:
        if letter == "G":
            code = f"G{val:g}"
            if code in ("G0", "G1", "G2", "G3", "G38.2", "G38.3", "G38.4", "G38.5", "G80"):
                new["motion"] = code
            elif code in ("G90", "G91"):
                new["distance"] = code
            elif code in ("G20", "G21"):
                new["units"] = code
                scale = 25.4 if code == "G20" else 1.0
            elif code in ("G17", "G18", "G19"):
                new["plane"] = code
            elif code in ("G54", "G55", "G56", "G57", "G58", "G59"):
                new["wcs"] = code
            elif code in ("G93", "G94"):
                new["feed_mode"] = code
            elif code == "G53":
                nonmodal_g53 = True
        elif letter == "M":
            code = f"M{int(val)}"
            if code in ("M3", "M4", "M5"):
                new["spindle"] = code
            elif code == "M7":
                new["mist"] = True
            elif code == "M8":
                new["flood"] = True
            elif code == "M9":
                new["mist"] = new["flood"] = False
            elif code in ("M2", "M30"):
                new.update(spindle="M5", mist=False, flood=False, motion="G1", distance="G90", plane="G17",
                           wcs="G54", feed_mode="G94")
        elif letter == "F":
            new["feed"] = val * scale
        elif letter == "S":
            new["s"] = val
        elif letter in "XYZ":
            axes[letter] = val * scale
        elif letter in "IJK":
            ij[letter] = val * scale
        elif letter == "R":
            r = val * scale
    s = replace(state, **new)
    if axes and not nonmodal_g53:
        rel = s.distance == "G91"
        x = state.x + axes["X"] if rel and "X" in axes else axes.get("X", state.x)
        y = state.y + axes["Y"] if rel and "Y" in axes else axes.get("Y", state.y)
        z = state.z + axes["Z"] if rel and "Z" in axes else axes.get("Z", state.z)
        arc = None
        if s.motion in ("G2", "G3"):
            if lineno is not None and not ij and r is None:
                raise GcodeError(lineno, f"{s.motion} needs I/J or R")
            arc = arc_centre(state.x, state.y, x, y, ij, r, s.motion)
        s = replace(s, x=x, y=y, z=z, arc=arc)
    return s


def arc_centre(x0, y0, x1, y1, ij, r, motion):
    if ij:
        return (x0 + ij.get("I", 0.0), y0 + ij.get("J", 0.0))
    # radius form: the centre on the side GRBL picks (negative R: the long way round)
    dx, dy = x1 - x0, y1 - y0
    d = math.hypot(dx, dy)
    h = math.sqrt(max(r * r - d * d / 4, 0.0))
    sign = -1.0 if (motion == "G2") == (r > 0) else 1.0
    mx, my = (x0 + x1) / 2, (y0 + y1) / 2
    return (mx - sign * h * dy / d, my + sign * h * dx / d) if d else (x0, y0)


def states(lines):
    """[(state before line k, state after line k)] for every line text."""
    out = []
    s = Modal()
    for text in lines:
        t = step(s, text)
        out.append((s, t))
        s = t
    return out


def distance_to_segment(p, a, b):
    ax, ay = a
    bx, by = b
    px, py = p
    vx, vy = bx - ax, by - ay
    L2 = vx * vx + vy * vy
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * vx + (py - ay) * vy) / L2))
    return math.hypot(px - (ax + t * vx), py - (ay + t * vy))


def distance_to_move(p, before, after):
    """How far point p (x, y, z) is from the path of the move before → after."""
    if after.motion in ("G2", "G3") and after.arc:
        cx, cy = after.arc
        r = math.hypot(before.x - cx, before.y - cy)
        ang = lambda x, y: math.atan2(y - cy, x - cx)
        a0, a1, ap = ang(before.x, before.y), ang(after.x, after.y), ang(p[0], p[1])
        ccw = after.motion == "G3"
        span = (a1 - a0) % (2 * math.pi) if ccw else (a0 - a1) % (2 * math.pi)
        off = (ap - a0) % (2 * math.pi) if ccw else (a0 - ap) % (2 * math.pi)
        radial = abs(math.hypot(p[0] - cx, p[1] - cy) - r)
        if span == 0 or off <= span:
            return math.hypot(radial, p[2] - before.z)
        return min(math.dist(p, (before.x, before.y, before.z)), math.dist(p, (after.x, after.y, after.z)))
    a = (before.x, before.y, before.z)
    b = (after.x, after.y, after.z)
    d_xy = distance_to_segment(p[:2], a[:2], b[:2])
    return math.hypot(d_xy, min(abs(p[2] - a[2]), abs(p[2] - b[2])) if a[2] != b[2] else p[2] - a[2])
