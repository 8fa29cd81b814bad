"""Everything `kerf gcode` accepts, turned into one list of parts (kerf.pieces/1 piece dicts, mm).

- kerf.pieces/1 (read by `host.pieces`, the one reader of that format),
- kerf.lattice-dissection/1 with a cell size: each piece's cells in the FIRST figure merged
  into one polygon (square and right-triangle lattices; a cubic lattice is not a flat part),
- kerf.approx-dissection/1: the pieces' outlines in their own coordinates,
- SVG and DXF drawings (`gcode.vector`): closed contours grouped into outlines and holes.

Every route ends in `host.pieces.validate_pieces`, so orientation and validity are
checked in one place.
"""
import math
from pathlib import Path

from shapely import set_precision, simplify

from host.errors import InputError
from host.fileio import check_format, read_json, shown
from host.pieces import piece, piece_id, piece_rings, pieces_doc, validate_pieces

FAMILIES = ("kerf.pieces", "kerf.lattice-dissection", "kerf.approx-dissection")
INCH = 25.4


def read_parts(path, cell_size=None, repair=False, tolerance=0.02):
    """The parts of any accepted input file, in mm: a list of piece dicts (id, outline, holes, engrave, label)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".svg", ".dxf"):
        from gcode import vector
        reader = vector.read_svg if suffix == ".svg" else vector.read_dxf
        doc, family = reader(path, tolerance=tolerance, repair=repair), None
    else:
        doc = read_json(path)
        family = check_format(doc, path, FAMILIES)
        if family == "kerf.lattice-dissection":
            doc = lattice_pieces(doc, path, cell_size)
        elif family == "kerf.approx-dissection":
            doc = approx_pieces(doc, path)
    if cell_size is not None and family != "kerf.lattice-dissection":
        raise InputError(path, "--cell-size", "only a kerf.lattice-dissection/1 input takes a cell size")
    try:
        validate_pieces(doc, path, repair=repair)
    except InputError as e:
        if "invalid outline" in e.problem and not repair:
            raise InputError(e.file, e.place, e.problem + " (--repair fixes it)") from None
        raise
    parts = doc["pieces"]
    if doc.get("units", "mm") == "in":
        parts = [scale_part(p, INCH) for p in parts]
    for i, p in enumerate(parts):
        for place, ring in _named_rings(p, i, drawn=family is None):
            _check_size(ring, place, path, tolerance)
    return parts


def _named_rings(p, i, drawn):
    """(place, ring) of a part's outline and holes, named as its file names them: a drawing's contours have no
    index, so by position, as gcode.vector names them."""
    rings = [("outline", p["outline"]), *((f"holes[{k}]", h) for k, h in enumerate(p.get("holes") or []))]
    for name, ring in rings:
        if drawn:
            yield f"contour near ({ring[0][0]:.2f}, {ring[0][1]:.2f})", ring
        else:
            yield f"pieces[{i}].{name} (id {p.get('id', i)})", ring


def _check_size(ring, place, path, tolerance):
    """Refuse a ring that fits in a square of the flattening tolerance: curves are only followed that closely, and
    the placed contours are rounded to 1e-6 mm, so such a ring collapses to too few points to cut."""
    xs, ys = zip(*ring)
    across = max(max(xs) - min(xs), max(ys) - min(ys))
    if across < tolerance:
        raise InputError(path, place,
                         f"is {across:.3g} mm across, smaller than the {tolerance:g} mm flattening tolerance")


def scale_part(p, k):
    q = dict(p)
    q["outline"] = [[x * k, y * k] for x, y in p["outline"]]
    q["holes"] = [[[x * k, y * k] for x, y in h] for h in p.get("holes") or []]
    q["engrave"] = [[[x * k, y * k] for x, y in line] for line in p.get("engrave") or []]
    return q


def _label_id(v, path, place):
    """One element's piece id: an integer, -1 for an empty element (CONTRACTS §3)."""
    if isinstance(v, bool) or not isinstance(v, int) or v < -1:
        raise InputError(path, place, f"expected a piece id (0, 1, …) or -1 for empty, got {v!r}")
    return v


def _label_rows(figures, path):
    """The first figure's label rows: a non-empty list of lists, all of one length (a ragged row has no
    place on the lattice: piece_polygons counts rows from the top and cells from the left)."""
    if not isinstance(figures, list) or not figures:
        raise InputError(path, "figures", "no figure with labels")
    if not isinstance(figures[0], dict) or "labels" not in figures[0]:
        raise InputError(path, "figures[0]", "expected an object with 'labels'")
    rows = figures[0]["labels"]
    if not isinstance(rows, list) or not all(isinstance(row, list) for row in rows):
        raise InputError(path, "figures[0].labels", "expected a list of rows (lists of piece ids)")
    for r, row in enumerate(rows):
        if len(row) != len(rows[0]):
            raise InputError(path, f"figures[0].labels[{r}]", f"has {len(row)} cells, row 0 has {len(rows[0])}")
    return rows


def _label_elements(labels, lattice, path):
    """(index rows, piece ids) of a figure's filled elements: (r, c) cells, or (r, c, t) triangles N,E,S,W."""
    index, ids = [], []
    for r, row in enumerate(labels):
        for c, v in enumerate(row):
            place = f"figures[0].labels[{r}][{c}]"
            if lattice == "square":
                cell = [((r, c), _label_id(v, path, place))]
            elif isinstance(v, list) and len(v) == 4:
                cell = [((r, c, t), _label_id(pid, path, f"{place}[{t}]")) for t, pid in enumerate(v)]
            else:
                raise InputError(path, place, "expected 4 ids in N,E,S,W order")
            for element, pid in cell:
                if pid >= 0:
                    index.append(element)
                    ids.append(pid)
    return index, ids


def lattice_pieces(doc, path, cell_size):
    """kerf.lattice-dissection/1 -> kerf.pieces/1: cells of each piece (first figure) merged, scaled by cell_size."""
    if cell_size is None:
        raise InputError(path, "--cell-size", "a lattice dissection needs --cell-size MM (the cell's side)")
    if not (isinstance(cell_size, (int, float)) and math.isfinite(cell_size) and cell_size > 0):
        raise InputError(None, "--cell-size", f"expected a positive number of mm, got {cell_size!r}")
    lattice = doc.get("lattice")
    if lattice == "cubic":
        raise InputError(path, "lattice", "a cubic lattice dissection is a 3D puzzle; kerf gcode cuts flat parts "
                         "(square or triangle lattices)")
    if lattice not in ("square", "triangle"):
        raise InputError(path, "lattice", f"unknown lattice {lattice!r}")
    from host.dissect.lattice.output import piece_polygons

    rows = _label_rows(doc.get("figures"), path)
    index, ids = _label_elements(rows, lattice, path)
    count = doc.get("pieces")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 1):
        raise InputError(path, "pieces", f"expected the number of pieces, got {shown(count)}")
    found = len(set(ids))
    if count is not None and found != count:  # the document is not what it says it is: cut nothing from it
        raise InputError(path, "pieces", f"says {count}, but figures[0].labels hold {found} pieces")
    out = []
    for pid, geom in piece_polygons(lattice, index, ids, len(rows)).items():
        merged = set_precision(geom, 1e-9)
        if merged.geom_type != "Polygon":
            raise InputError(path, f"figures[0] piece {pid}", "the piece's cells are not edge-connected")
        merged = simplify(merged, 0.0)
        scaled = [[x * cell_size, y * cell_size] for x, y in merged.exterior.coords]
        holes = [[[x * cell_size, y * cell_size] for x, y in h.coords] for h in merged.interiors]
        out.append(piece(f"p{pid}", scaled, holes, label=_letter(pid)))
    if not out:
        raise InputError(path, "figures[0].labels", "no filled cells")
    return pieces_doc(out, source=f"{path.name}: lattice dissection, {cell_size} mm cells")


def _letter(i):
    s = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        s = chr(65 + r) + s
    return s


def approx_pieces(doc, path):
    """kerf.approx-dissection/1 -> kerf.pieces/1: each piece's outline (and holes) as given."""
    items = doc.get("pieces")
    if not isinstance(items, list) or not items:
        raise InputError(path, "pieces", "no pieces in the document")
    out = []
    for i, p in enumerate(items):
        if not isinstance(p, dict) or "outline" not in p:
            raise InputError(path, f"pieces[{i}]", "a piece needs an 'outline'")
        outline, holes = piece_rings(p, path, f"pieces[{i}]")
        out.append(piece(f"p{piece_id(p, i, path, f'pieces[{i}]')}", outline, holes, label=_letter(i)))
    return pieces_doc(out, source=f"{path.name}: approximate dissection")
