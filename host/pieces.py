"""kerf.pieces/1: the one reader and writer of cuttable piece outlines (CONTRACTS §4).

Every room that produces pieces (lattice, approximate, planar) writes them through
`pieces_doc`, and every room that consumes them reads them through `read_pieces`, so
orientation (outlines counter-clockwise, holes clockwise, first point not repeated)
and validation live in one place.
"""
from shapely.geometry import LinearRing, Polygon

from host.errors import InputError
from host.fileio import check_format, finite_number, read_json

FORMAT = "kerf.pieces/1"


def _ring(points, ccw):
    pts = [(float(x), float(y)) for x, y in points]
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts = pts[:-1]
    if len(pts) >= 3 and LinearRing(pts).is_ccw != ccw:
        pts = pts[::-1]
    return [list(p) for p in pts]


def piece(pid, outline, holes=(), engrave=(), label=None):
    """One piece entry with normalised orientation."""
    p = {"id": str(pid), "outline": _ring(outline, True), "holes": [_ring(h, False) for h in holes],
         "engrave": [[[float(x), float(y)] for x, y in line] for line in engrave]}
    if label is not None:
        p["label"] = str(label)
    return p


def pieces_doc(pieces, units="mm", **extra):
    return {"format": FORMAT, "units": units, **extra, "pieces": list(pieces)}


def polygon(p):
    """The shapely Polygon of a piece entry."""
    return Polygon(p["outline"], p.get("holes") or [])


ZERO_WIDTH = 1e-7  # of a polygon's size: narrower than this a spike or sliver is floating-point noise, not material


def zero_width_at(poly):
    """A point of a valid polygon's boundary where it has no width — a spike out and back along one line, or the whole
    polygon a sliver of no area — or None.  Floating-point noise keeps such a polygon valid, until a rotation (nesting)
    makes it cross itself; snapped to a grid of ZERO_WIDTH of its size, such parts vanish."""
    import shapely

    x0, y0, x1, y1 = poly.bounds
    grid = ZERO_WIDTH * max(x1 - x0, y1 - y0, 1e-300)
    snapped = shapely.set_precision(poly, grid)
    if snapped.is_empty or snapped.area <= 0:
        return poly.representative_point() if not poly.is_empty else None
    lost = poly.boundary.difference(snapped.boundary.buffer(10 * grid))
    if lost.length <= 100 * grid:
        return None
    return lost.representative_point()


def repair_piece(p):
    """The piece with a self-intersecting outline made valid (shapely make_valid), keeping the largest
    polygon of the result; its holes come along.  Used by `kerf gcode --repair`."""
    from shapely.validation import make_valid

    fixed = make_valid(polygon(p))
    polys = [g for g in getattr(fixed, "geoms", [fixed]) if g.geom_type == "Polygon" and g.area > 0]
    polys += [q for g in getattr(fixed, "geoms", []) if g.geom_type == "MultiPolygon" for q in g.geoms]
    if not polys:
        return None
    best = max(polys, key=lambda g: g.area)
    out = dict(p)
    out["outline"] = _ring(best.exterior.coords, True)
    out["holes"] = [_ring(h.coords, False) for h in best.interiors]
    return out


def json_point(value, path, place):
    """An [x, y] point of a JSON document as two finite floats; anything else is an InputError at `place`."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise InputError(path, place, "expected an [x, y] point of two numbers")
    return finite_number(value[0], path, place), finite_number(value[1], path, place)


def json_points(value, path, place, fewest):
    """A JSON list of at least `fewest` [x, y] points as (x, y) float pairs; a bad point is named by its index."""
    if not isinstance(value, list):
        raise InputError(path, place, "expected a list of [x, y] points")
    pts = [json_point(v, path, f"{place}[{k}]") for k, v in enumerate(value)]
    if len(pts) < fewest:
        raise InputError(path, place, f"needs at least {fewest} points, has {len(pts)}")
    return pts


def _json_list(p, key, path, where):
    """p[key] as a list (absent or null: empty)."""
    value = p.get(key)
    if value is None:
        return []
    if not isinstance(value, list):
        raise InputError(path, f"{where}.{key}", f"expected a list, got {type(value).__name__}")
    return value


def piece_id(p, i, path, where):
    """A JSON piece's id as text (its index when absent).  Strings or integers only: a list or an object has no
    one spelling to name the piece by (and cannot be a key of the job's tables)."""
    pid = p.get("id", i)
    if isinstance(pid, bool) or not isinstance(pid, (str, int)):
        raise InputError(path, f"{where}.id", f"expected a string or an integer, got {type(pid).__name__}")
    return str(pid)


def piece_rings(p, path, where):
    """(outline, holes) of a JSON piece object as lists of (x, y) floats: rings of at least 3 finite points."""
    outline = json_points(p["outline"], path, f"{where}.outline", 3)
    holes = [json_points(h, path, f"{where}.holes[{k}]", 3) for k, h in enumerate(_json_list(p, "holes", path, where))]
    return outline, holes


def _check_marks(p, path, where):
    """engrave: polylines of at least 2 finite points; label: text (it is printed on the previews)."""
    for k, line in enumerate(_json_list(p, "engrave", path, where)):
        json_points(line, path, f"{where}.engrave[{k}]", 2)
    if p.get("label") is not None and not isinstance(p["label"], str):
        raise InputError(path, f"{where}.label", f"expected a string, got {type(p['label']).__name__}")


def validate_pieces(doc, path, repair=False):
    """Check a kerf.pieces/1 document; raise InputError naming the piece and the problem.

    With repair=True an invalid (self-intersecting) piece is repaired in place instead."""
    check_format(doc, path, "kerf.pieces")
    if doc.get("units", "mm") not in ("mm", "in"):
        raise InputError(path, "units", f"unknown units {doc.get('units')!r} (expected 'mm' or 'in')")
    pieces = doc.get("pieces")
    if not isinstance(pieces, list) or not pieces:
        raise InputError(path, "pieces", "no pieces in the document")
    seen = set()
    for i, p in enumerate(pieces):
        where = f"pieces[{i}]"
        if not isinstance(p, dict) or "outline" not in p:
            raise InputError(path, where, "a piece needs an 'outline'")
        pid = piece_id(p, i, path, where)
        if pid in seen:
            raise InputError(path, where, f"duplicate piece id {pid!r}")
        seen.add(pid)
        piece_rings(p, path, where)
        _check_marks(p, path, where)
        poly = polygon(p)
        if not poly.is_valid:
            fixed = repair_piece(p) if repair else None
            if fixed is not None:
                pieces[i] = fixed
                continue
            from shapely.validation import explain_validity
            raise InputError(path, f"{where} (id {pid})", f"invalid outline: {explain_validity(poly)}")
        at = zero_width_at(poly)
        if at is not None:  # (it had been nested and cut, and its job's sidecar then refused by verification)
            raise InputError(path, f"{where} (id {pid})", f"the outline has a part of no width (a spike or a sliver) "
                             f"at ({at.x:.6g}, {at.y:.6g})")
    return doc


def read_pieces(path, repair=False):
    doc = read_json(path)
    return validate_pieces(doc, path, repair=repair)
