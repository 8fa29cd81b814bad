"""Reading G-code back: the dialects kerf writes (GRBL 1.1, Marlin, LinuxCNC) into motion segments.

`read_program(text)` returns a list of segment dicts, one per motion word:
  line      1-based source line number
  motion    "G0" | "G1" | "G2" | "G3"
  start, end   (x, y, z) in mm, absolute machine coordinates
  centre    (cx, cy) for arcs, else None
  feed      mm/min in effect (None before any F)
  tool_on   whether M3/M4 is active;  s: the S value in effect;  mode: "M3" | "M4" | None
  points    (K, 2) XY polyline of the move (arcs flattened to 0.05 mm chords)
The modal state is followed by gcode.modal (kerf's one interpreter): G0–G3 (arcs by I/J or
R), G90/G91, G20/G21, G17, F, S, M3/M4/M5, M7/M8/M9 (air), G4 (dwell, no motion).  Comments
`( … )` and `; …`, line numbers `N…` and `%` lines are skipped.  Words and codes outside these
raise GcodeError with the line number.
"""
import math

import numpy as np

from gcode.arcs import arc_points
from gcode.modal import GcodeError, Modal, step, strict_words, strip_comments


def read_program(text):
    """Segments of a G-code program (see module docstring)."""
    state = Modal()
    feed_given = False
    segs = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        body = strip_comments(raw)
        if not body or body == "%":
            continue
        words = strict_words(body, lineno)
        before, state = state, step(state, words, lineno)
        feed_given = feed_given or any(letter == "F" for letter, _ in words)
        has_axes = any(letter in "XYZ" for letter, _ in words)
        if any(letter == "G" and round(v) == 4 for letter, v in words) or not has_axes:
            if state.motion in ("G2", "G3") and any(letter in "IJ" for letter, _ in words):
                raise GcodeError(lineno, "arc without an end point")
            continue
        start = (before.x, before.y, before.z)
        end = (state.x, state.y, state.z)
        if state.motion in ("G2", "G3"):
            centre = state.arc
            r0 = math.hypot(start[0] - centre[0], start[1] - centre[1])
            r1 = math.hypot(end[0] - centre[0], end[1] - centre[1])
            if abs(r0 - r1) > 0.005 + 1e-3 * r0:
                raise GcodeError(lineno, f"arc radii differ: {r0:.4f} at the start, {r1:.4f} at the end")
            pts = np.vstack([start[:2], arc_points(start[:2], end[:2], centre, state.motion == "G2", max_seg=0.05)])
        else:
            centre = None
            pts = np.array([start[:2], end[:2]], dtype=float)
        tool_on = state.spindle in ("M3", "M4")
        segs.append({"line": lineno, "motion": state.motion, "start": start, "end": end, "centre": centre,
                     "feed": state.feed if feed_given else None, "tool_on": tool_on, "s": state.s,
                     "mode": state.spindle if tool_on else None, "air": state.mist or state.flood, "points": pts})
    return segs


def cutting(seg, laser=True):
    """Does this segment remove material?  Laser: a G1–G3 with M3/M4 on and S > 0.
    Router: any feed move with the spindle on below the sheet top (z < 0)."""
    if seg["motion"] == "G0" or not seg["tool_on"]:
        return False
    if laser:
        return seg["s"] > 0
    return min(seg["start"][2], seg["end"][2]) < -1e-9
