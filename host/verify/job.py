"""Checking the job document (kerf.job/1, CONTRACTS §5) for what the verifier reads from it.

Every field the verifier reads is checked here, so that bad input gives one InputError
naming the file, the place in it and the problem (CONTRACTS §1) instead of a traceback
or, worse, a wrong verdict (a NaN tolerance passes every piece; an outline far off the
bed "passes" by matching a piece somewhere else).
"""
import shapely

# The same limits `kerf gcode` applied when it resolved the profile the job carries.
from gcode.profile import RANGES, VERIFY_DEFAULTS
from host.errors import InputError
from host.fileio import as_finite, shown
from host.pieces import json_points

DEFAULT_KERF_MM = 0.2
KERF_SECTIONS = ("tool", "material")   # where a resolved profile keeps kerf_mm, in the order read
EDGE_SLACK_MM = 1e-6                   # an outline exactly on the edge of an area is inside it


def _table(doc, key, file, place):
    """doc[key] when it is an object; {} when it is missing (null too)."""
    value = doc.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise InputError(file, place, f"must be an object, got {shown(value)}")
    return value


def _profile(job_doc, file):
    return _table(job_doc, "profile", file, "profile")


def _ranged(section, key, value, file):
    """A profile value, checked against gcode/profile.py's range for ([section], key)."""
    place = f"profile.{section}.{key}"
    f = as_finite(value)
    if f is None:
        raise InputError(file, place, f"expected a finite number, got {shown(value)}")
    lo, hi = RANGES[(section, key)]
    if (lo is not None and f < lo) or (hi is not None and f > hi):
        raise InputError(file, place, f"value {f:g} out of range [{lo:g}, {hi:g}]")
    return f


def tolerances_of(job_doc, file="job"):
    """The verifier's tolerances: the job's profile.verify over the defaults, each checked."""
    given = _table(_profile(job_doc, file), "verify", file, "profile.verify")
    return {k: _ranged("verify", k, given[k], file) if k in given else float(v) for k, v in VERIFY_DEFAULTS.items()}


def kerf_of(job_doc, file="job"):
    """The cut width (tool.kerf_mm, else material.kerf_mm, else the default), checked."""
    prof = _profile(job_doc, file)
    tables = [_table(prof, s, file, f"profile.{s}") for s in KERF_SECTIONS]
    for section, table in zip(KERF_SECTIONS, tables):
        if "kerf_mm" in table:
            return _ranged(section, "kerf_mm", table["kerf_mm"], file)
    return DEFAULT_KERF_MM


def bed_of(job_doc, file="job"):
    """(0, 0, width, height) of the job's bed (origin front-left), or None when the job gives none."""
    bed = _table(_profile(job_doc, file), "machine", file, "profile.machine").get("bed_mm")
    if bed is None:
        return None
    size = [as_finite(v) for v in bed] if isinstance(bed, (list, tuple)) and len(bed) == 2 else [None]
    if any(v is None or v <= 0 for v in size):
        raise InputError(file, "profile.machine.bed_mm", f"expected [width, height] in mm, got {shown(bed)}")
    return (0.0, 0.0, size[0], size[1])


def _holes(p, file, place):
    holes = p.get("holes")
    if holes is None:
        return []
    if not isinstance(holes, (list, tuple)):
        raise InputError(file, f"{place}.holes", f"must be a list of rings [[x, y], …], got {shown(holes)}")
    return [json_points(h, file, f"{place}.holes[{i}]", 3) for i, h in enumerate(holes)]


def _piece_id(p, file, place):
    pid = p.get("piece")
    if isinstance(pid, bool) or not isinstance(pid, (str, int)) or pid == "":
        raise InputError(file, f"{place}.piece", f"needs a piece id (a string or an integer), got {shown(pid)}")
    return pid


def _check_inside(outline, pid, areas, file, place):
    """Refuse an outline not wholly inside each area: off the bed it cannot have been cut, outside
    what the camera sees it cannot be measured (and would "match" some other piece instead)."""
    xs, ys = [x for x, _ in outline], [y for _, y in outline]
    for what, (x0, y0, x1, y1) in areas:
        s = EDGE_SLACK_MM
        if min(xs) < x0 - s or min(ys) < y0 - s or max(xs) > x1 + s or max(ys) > y1 + s:
            raise InputError(file, f"{place}.outline", f"piece {pid} is not inside {what}, "
                             f"x {x0:g}…{x1:g} y {y0:g}…{y1:g} mm: it cannot be verified")


def _check_polygon(outline, holes, file, place):
    """The outline a simple polygon of non-zero area; each hole one inside it."""
    shell = shapely.Polygon(outline)
    if not shell.is_valid or shell.area <= 0:
        raise InputError(file, f"{place}.outline", f"not a simple polygon of non-zero area "
                         f"({shapely.is_valid_reason(shell) if not shell.is_valid else 'zero area'})")
    for i, h in enumerate(holes):
        hole = shapely.Polygon(h)
        if not hole.is_valid or hole.area <= 0 or not shell.contains(hole):
            raise InputError(file, f"{place}.holes[{i}]", "not a simple polygon of non-zero area inside the outline")
    if not shapely.Polygon(outline, holes).is_valid:
        raise InputError(file, f"{place}.holes", "the holes overlap or touch each other")


def check_placement(p, file, place, areas=()):
    """One placement: its piece id, outline and holes; returns the piece id."""
    if not isinstance(p, dict):
        raise InputError(file, place, f"must be an object {{piece, outline, holes}}, got {shown(p)}")
    pid = _piece_id(p, file, place)
    outline = json_points(p.get("outline"), file, f"{place}.outline", 3)
    holes = _holes(p, file, place)
    _check_inside(outline, pid, areas, file, place)    # before shapely: no 1e300 geometry reaches it
    _check_polygon(outline, holes, file, place)
    return pid


def check_job(job_doc, file, view=None):
    """The job's placements, with every field the verifier reads checked; InputError naming the place.

    `view`: (x0, y0, x1, y1), the bed area in mm the camera sees (from its bed markers)."""
    tolerances_of(job_doc, file)
    kerf_of(job_doc, file)
    bed = bed_of(job_doc, file)
    areas = [a for a in [("the job's bed", bed), ("the area the camera sees (its bed markers' area)", view)]
             if a[1] is not None]
    placements = job_doc.get("placements")
    if not isinstance(placements, list) or not placements:
        raise InputError(file, "placements", "missing or empty: nothing to verify")
    first_of = {}   # piece id as the report and its pictures name it -> its placement's index
    for k, p in enumerate(placements):
        pid = check_placement(p, file, f"placements[{k}]", areas)
        if str(pid) in first_of:
            raise InputError(file, f"placements[{k}].piece", f"piece id {pid!r} is also "
                             f"placements[{first_of[str(pid)]}]'s: each piece needs its own id "
                             "(its report entry and picture are named by it)")
        first_of[str(pid)] = k
    return placements
