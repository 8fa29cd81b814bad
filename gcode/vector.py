"""SVG (svgelements) and DXF (ezdxf) drawings -> kerf.pieces/1 documents.

Both readers flatten curves to polylines within `tolerance` mm, join open pieces whose ends
meet (a DXF outline is often separate LINE and ARC entities), and group the closed
contours by containment: a contour inside an even number of others is a piece outline, one
inside an odd number is a hole of the innermost outline around it (an island inside a hole
is a piece again).  Engraving: elements on a layer/group whose name contains "engrave", or
stroked pure blue (SVG #0000ff, DXF colour 5); they stay open polylines of the piece they
lie in.  What a viewer does not draw is not cut either, with a warning: SVG elements that are
hidden (display: none, visibility: hidden) and DXF entities on layers that are off, frozen or set
not to plot (a reference frame on such a layer had been cut as a part).

SVG units: svgelements resolves transforms, viewBox and units to CSS pixels at 96 per inch;
kerf converts them to mm.  A document with no width/height is taken to be drawn in mm
(its user unit is one mm).  y is flipped (SVG y runs down, kerf's up).
DXF units: $INSUNITS 0 (unitless: mm), 1 in, 2 ft, 4 mm, 5 cm, 6 m; anything else is an error.
"""
import collections
import math
import re
from pathlib import Path

import numpy as np
from shapely.geometry import Point, Polygon
from shapely.validation import explain_validity, make_valid

from host.errors import InputError, warn
from host.pieces import piece, pieces_doc

PX_MM = 25.4 / 96.0
DXF_UNITS = {0: 1.0, 1: 25.4, 2: 304.8, 4: 1.0, 5: 10.0, 6: 1000.0}


# ---------------------------------------------------------------- shared: joining and grouping

def join_open(polylines, tol):
    """(closed rings, still-open polylines): chains open polylines end to end where ends meet within tol."""
    def near(a, b):
        return np.hypot(*(a - b)) <= tol

    rings, done = [], []
    open_ = [np.asarray(p, float) for p in polylines]
    while open_:
        cur = open_.pop(0)
        while not (len(cur) > 3 and near(cur[0], cur[-1])):
            for k, o in enumerate(open_):
                if near(cur[-1], o[0]):
                    cur = np.vstack([cur, o[1:]])
                elif near(cur[-1], o[-1]):
                    cur = np.vstack([cur, o[::-1][1:]])
                elif near(cur[0], o[-1]):
                    cur = np.vstack([o, cur[1:]])
                elif near(cur[0], o[0]):
                    cur = np.vstack([o[::-1], cur[1:]])
                else:
                    continue
                open_.pop(k)
                break
            else:
                break
        if len(cur) > 3 and near(cur[0], cur[-1]):
            rings.append(cur[:-1])
        else:
            done.append(cur)
    return rings, done


REPAIR_HINT = " (--repair fixes it)"


def group_contours(rings, engraves, path, repair=False, repair_hint=REPAIR_HINT):
    """kerf.pieces/1 pieces from closed rings (outlines/holes by containment) and engrave polylines;
    `repair_hint` ends the message on a self-intersecting outline (empty where the command has no --repair)."""
    if not rings:
        raise InputError(path, None, "empty document: no closed contour to cut")
    polys = [_contour_polygon(r, path, repair, repair_hint) for r in rings]
    order = sorted(range(len(polys)), key=lambda i: -polys[i].area)
    depth, parent = {}, {}
    for n, i in enumerate(order):
        rp = polys[i].representative_point()
        inside = [j for j in order[:n] if polys[j].contains(rp)]
        depth[i] = len(inside)
        parent[i] = min(inside, key=lambda j: polys[j].area) if inside else None
    outlines = [i for i in order if depth[i] % 2 == 0]
    holes = {i: [] for i in outlines}
    for i in order:
        if depth[i] % 2 == 1:
            holes[parent[i]].append(i)
    engr = {i: [] for i in outlines}
    for line in engraves:
        if len(line) < 2:  # kerf.pieces/1 needs two points: named here, where its place in the drawing is known
            raise InputError(path, f"engraving at ({line[0][0]:.2f}, {line[0][1]:.2f})",
                             "has zero length: nothing to engrave")
        p = Point(*line[0])
        owner = [i for i in outlines if polys[i].contains(p)]
        if not owner:
            raise InputError(path, f"engraving at ({line[0][0]:.2f}, {line[0][1]:.2f})", "lies outside every piece")
        engr[min(owner, key=lambda i: polys[i].area)].append(line)
    out = []
    for k, i in enumerate(outlines):
        out.append(piece(f"p{k}", polys[i].exterior.coords, [polys[h].exterior.coords for h in holes[i]],
                         [np.asarray(e).tolist() for e in engr[i]], label=None))
    return out


def _contour_polygon(ring, path, repair, repair_hint):
    """The polygon of one closed contour (its exterior; with `repair`, the largest part of a self-intersecting one).

    A contour enclosing no area (its points on one line) is refused whether or not --repair is given:
    make_valid turns it into lines only, so there is no part to cut and nothing to repair it into."""
    poly = Polygon(ring)
    if poly.is_valid:
        return Polygon(poly.exterior)
    where = f"contour near ({ring[0][0]:.2f}, {ring[0][1]:.2f})"
    fixed = make_valid(poly)
    parts = [g for g in getattr(fixed, "geoms", [fixed]) if g.geom_type == "Polygon" and g.area > 0]
    if not parts:
        raise InputError(path, where, "encloses no area (its points lie on one line)")
    if not repair:
        raise InputError(path, where, f"self-intersecting outline: {explain_validity(poly)}{repair_hint}")
    return Polygon(max(parts, key=lambda g: g.area).exterior)


def _check_open(open_lines, path, what):
    if open_lines:
        a, b = open_lines[0][0], open_lines[0][-1]
        raise InputError(path, f"{what} from ({a[0]:.2f}, {a[1]:.2f}) to ({b[0]:.2f}, {b[1]:.2f})",
                         "open path: a cut contour must be closed")


# ---------------------------------------------------------------- SVG

def _flatten_segment(seg, tol, depth=0, t0=0.0, t1=1.0, p0=None, p1=None):
    """Points of a curved segment after its start, each chord within tol of the curve (adaptive)."""
    p0 = np.array(seg.point(t0)) if p0 is None else p0
    p1 = np.array(seg.point(t1)) if p1 is None else p1
    tm = (t0 + t1) / 2
    pm = np.array(seg.point(tm))
    q1, q3 = np.array(seg.point((t0 + tm) / 2)), np.array(seg.point((tm + t1) / 2))
    chord = p1 - p0
    L = np.hypot(*chord)

    def dev(q):
        w = q - p0
        return abs(chord[0] * w[1] - chord[1] * w[0]) / L if L > 1e-12 else np.hypot(*w)

    if depth < 16 and (depth < 2 or max(dev(pm), dev(q1), dev(q3)) > tol):
        return (_flatten_segment(seg, tol, depth + 1, t0, tm, p0, pm) +
                _flatten_segment(seg, tol, depth + 1, tm, t1, pm, p1))
    return [p1]


def _svg_subpaths(shape, tol_px):
    """[(points (K, 2) in px, closed)] of an svgelements shape, curves flattened."""
    import svgelements as se

    path = se.Path(shape)
    path.reify()
    out = []
    for sub in path.as_subpaths():
        pts, closed = [], False
        for seg in sub:
            if isinstance(seg, se.Move):
                pts = [np.array(seg.end)]
            elif isinstance(seg, se.Close):
                closed = True
            elif isinstance(seg, se.Line):
                pts.append(np.array(seg.end))
            elif seg.end is not None and seg.start is not None:
                pts.extend(_flatten_segment(seg, tol_px))
        if len(pts) >= 2:
            arr = np.asarray(pts, float)
            keep = np.concatenate([[True], np.hypot(*np.diff(arr, axis=0).T) > 1e-9])
            out.append((arr[keep], closed))
    return out


def _svg_walk(node, engrave_ctx, out, skipped):
    import svgelements as se

    for child in node:
        name = " ".join(str(child.values.get(k, "")) for k in ("id", "inkscape:label", "class", "label"))
        eng = engrave_ctx or "engrave" in name.lower()
        if isinstance(child, (se.Group, se.Use)):  # a <use> holds its reference's shapes, placed (it had been dropped)
            _svg_walk(child, eng, out, skipped)
        elif isinstance(child, se.Shape) and child.values.get("visibility") in ("hidden", "collapse"):
            skipped["hidden"] += 1  # not drawn (svgelements leaves out display: none itself); inherited from groups
        elif isinstance(child, se.Shape):
            stroke = getattr(child, "stroke", None)
            blue = stroke is not None and stroke.value is not None and str(stroke.hex).lower() in ("#0000ff", "#00f")
            out.append((child, eng or blue))
        elif isinstance(child, (se.Text, se.Image)):
            skipped["text" if isinstance(child, se.Text) else "image"] += 1


def _warn_skipped(path, skipped, one_name, many_name):
    """One warning line for elements a reader does not cut or engrave (they had gone without a word)."""
    if skipped:
        kinds = ", ".join(f"{n} {kind}" for kind, n in sorted(skipped.items()))
        one = sum(skipped.values()) == 1
        warn(path, None, f"{kinds} {one_name + ' is' if one else many_name + ' are'} not cut or engraved (draw text as paths, other "
             "shapes as lines or curves)")


_LENGTH = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?)\s*(px|mm|cm|in|pt|pc|q|%)?\s*", re.I)


_GEOMETRY = re.compile(r"\s(d|points|x|y|width|height|cx|cy|r|rx|ry|x1|y1|x2|y2|transform|viewBox)\s*=\s*"
                       r"[\"']([^\"']*)[\"']")
_NOT_A_NUMBER = re.compile(r"(?i)(?<![a-z])(nan|inf(inity)?)(?![a-z])")
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
SVG_FAR = 1e9  # user units (px: 265 km); a circle of radius 1e300 had emptied the document ("no closed contour")


def _check_geometry_numbers(masked, path):
    """No NaN, infinity, out-of-range exponent or far-off number in a geometry attribute: svgelements drops such an
    element without a word (`L NaN 20`), or lets it empty the document (`L 1e400 20`, `r="1e300"`: "no closed
    contour")."""
    for g in _GEOMETRY.finditer(masked):
        value = g.group(2)
        numbers = [float(t) for t in _NUMBER.findall(value)]
        if _NOT_A_NUMBER.search(value) or not all(math.isfinite(v) for v in numbers):
            problem = "holds a number that is not finite"
        elif any(abs(v) > SVG_FAR for v in numbers):
            problem = f"holds a number beyond {SVG_FAR:g}"
        else:
            continue
        line = masked.count("\n", 0, g.start()) + 1
        raise InputError(path, f"line {line}, {g.group(1)}", f"{value[:40]!r} {problem}")


def _sized_root(text, path):
    """(text, width) with the root <svg>'s size as SVG defines it: a percentage is no size, and with a viewBox a
    width alone gives the height by the viewBox's aspect (and a height the width).  The root tag is found outside
    comments and CDATA; a regex over the whole text had read a width from a comment or a nested <svg>, and a width
    without a height had shrunk the drawing (svgelements' default height then bound the viewBox's scale)."""
    masked = re.sub(r"<!--.*?-->|<!\[CDATA\[.*?\]\]>", lambda g: " " * len(g.group()), text, flags=re.S)
    _check_geometry_numbers(masked, path)
    tag = re.search(r"<((?:[\w.-]+:)?svg)(?=[\s/>])[^>]*>", masked)
    if tag is None:
        return text, None
    root = text[tag.start():tag.end()]
    attrs = {k: v for k, v in re.findall(r"\s(width|height|viewBox)\s*=\s*[\"']([^\"']*)[\"']", root)}
    sizes = {}
    for key in ("width", "height"):
        if key in attrs:
            g = _LENGTH.fullmatch(attrs[key])
            if g is None:
                raise InputError(path, f"svg {key}", f"unknown units in {attrs[key]!r}")
            if (g.group(2) or "") != "%":
                sizes[key] = (float(g.group(1)), g.group(2) or "")
    box = [float(v) for v in re.split(r"[\s,]+", attrs.get("viewBox", "").strip()) if v] if "viewBox" in attrs else []
    if len(box) == 4 and box[2] > 0 and box[3] > 0 and len(sizes) == 1:
        (key, (num, unit)), = sizes.items()
        other, ratio = ("height", box[3] / box[2]) if key == "width" else ("width", box[2] / box[3])
        sizes[other] = (num * ratio, unit)
    bare = re.sub(r"\s(width|height)\s*=\s*[\"'][^\"']*[\"']", "", root)
    given = "".join(f' {k}="{n!r}{u}"' for k, (n, u) in sizes.items())
    name = 1 + len(tag.group(1))
    root = bare[:name] + given + bare[name:]  # after "<svg" (or "<svg:svg")
    width = f"{sizes['width'][0]!r}{sizes['width'][1]}" if "width" in sizes else None
    return text[:tag.start()] + root + text[tag.end():], width


def read_svg(path, tolerance=0.02, repair=False, repair_hint=REPAIR_HINT):
    import svgelements as se

    from host.fileio import read_text

    path = Path(path)
    import io
    text, width = _sized_root(read_text(path, what="an SVG file"), path)
    try:
        doc = se.SVG.parse(io.StringIO(text), reify=True, ppi=96.0)
    except Exception as e:      # svgelements raises assorted errors on malformed XML
        raise InputError(path, None, f"cannot parse SVG: {e}") from None
    # user unit = mm when the document gives no size; otherwise svgelements' px, scaled so the
    # document's stated width comes out exactly (svgelements rounds its mm-per-px constant)
    k = 1.0
    if width is not None:
        num, unit = _LENGTH.fullmatch(width).groups()
        per = {"mm": 1.0, "cm": 10.0, "in": 25.4, "pt": 25.4 / 72, "pc": 25.4 / 6, "q": 0.25, "px": PX_MM, "": PX_MM}
        width_mm = float(num) * per[(unit or "").lower()]
        k = width_mm / float(doc.width) if width_mm and doc.width else PX_MM
    height = float(doc.height) * k if width is not None and doc.height else 0.0
    shapes, skipped = [], collections.Counter()
    _svg_walk(doc, False, shapes, skipped)
    hidden = skipped.pop("hidden", 0)
    _warn_skipped(path, skipped, "element", "elements")
    if hidden:
        warn(path, None, f"{hidden} hidden element{' is' if hidden == 1 else 's are'} not cut or engraved "
             "(visibility: hidden)")
    closed_rings, open_lines, engraves = [], [], []
    for shape, eng in shapes:
        for pts, closed in _svg_subpaths(shape, tolerance / k):
            mm = np.column_stack([pts[:, 0] * k, height - pts[:, 1] * k])
            if eng:
                engraves.append(mm)
            elif closed or np.hypot(*(mm[0] - mm[-1])) <= tolerance:
                ring = mm[:-1] if np.hypot(*(mm[0] - mm[-1])) <= 1e-9 else mm
                if len(ring) >= 3:
                    closed_rings.append(ring)
            else:
                open_lines.append(mm)
    joined, still_open = join_open(open_lines, max(tolerance, 1e-3))
    _check_open(still_open, path, "path")
    return pieces_doc(group_contours(closed_rings + joined, engraves, path, repair, repair_hint), source=path.name)


# ---------------------------------------------------------------- DXF

def _hidden_layers(doc):
    """Names (lower case, as DXF compares them) of the layers that are off, frozen or not plotted: CAD shows and
    plots none of their entities, and a construction or reference layer is commonly kept that way."""
    return {layer.dxf.name.lower() for layer in doc.layers
            if layer.is_off() or layer.is_frozen() or not layer.dxf.get("plot", 1)}


def _dxf_entities(msp, hidden=frozenset(), skipped=None):
    """Model-space entities with INSERTs expanded (recursively, transforms applied); those on a `hidden` layer (a
    block reference on one hides its whole block) are counted in `skipped` by layer instead."""
    for e in msp:
        layer = str(e.dxf.get("layer", "0"))
        if layer.lower() in hidden:
            if skipped is not None:
                skipped[layer] += 1
            continue
        if e.dxftype() == "INSERT":
            # a MINSERT (rows × columns of the block) had given its first copy only
            for copy in (e.multi_insert() if e.mcount > 1 else [e]):
                yield from _dxf_entities(copy.virtual_entities(), hidden, skipped)
        else:
            yield e


DXF_CONTOURS = {"LINE", "ARC", "CIRCLE", "LWPOLYLINE", "POLYLINE", "SPLINE", "ELLIPSE"}


def _refuse_dxf_mesh(e, path):
    """A POLYLINE that is a polyface or polygon mesh is a 3D surface, not a contour (ezdxf's make_path refuses it
    with a TypeError): one line naming the entity by its handle and layer."""
    if e.dxftype() == "POLYLINE" and (e.is_poly_face_mesh or e.is_polygon_mesh):
        kind = "polyface mesh" if e.is_poly_face_mesh else "polygon mesh"
        handle = e.dxf.get("handle")
        name = f"entity {handle}" if handle else "entity in a block reference"
        raise InputError(path, f"POLYLINE {name} on layer {e.dxf.get('layer', '0')!r}",
                         f"a {kind} (a 3D surface) is not supported: draw the outline as a 2D polyline")


DXF_FAR_MM = 1e7  # 10 km: no drawing for a cutting bed; a circle that size flattens into ~1e10 points


def _dxf_entity_numbers(e):
    """The real numbers an entity's geometry is made of: its DXF attributes, and its vertices, control and fit points,
    knots and weights (integers are flags and colours)."""
    def reals(v):
        if isinstance(v, float):
            yield v
        elif isinstance(v, (tuple, list)) or hasattr(v, "xyz"):
            for x in v:
                yield from reals(x)

    yield from reals(list(e.dxf.all_existing_dxf_attribs().values()))
    kind = e.dxftype()
    if kind == "LWPOLYLINE":
        yield from reals([tuple(p) for p in e.get_points()])
    elif kind == "POLYLINE":
        for v in e.vertices:
            yield from reals(list(v.dxf.all_existing_dxf_attribs().values()))
    elif kind == "SPLINE":
        yield from reals([tuple(p) for p in e.control_points] + [tuple(p) for p in e.fit_points] + list(e.knots) +
                         list(e.weights))


def _refuse_dxf_numbers(e, path, k):
    """NaN, infinite or far-off numbers in an entity, refused before ezdxf flattens it: a NaN control point had made
    the spline fit an internal error (LinAlgError), and a circle with a NaN centre or a 1e300 radius never ended."""
    handle = e.dxf.get("handle")
    where = f"{e.dxftype()} {'entity ' + handle if handle else 'entity in a block reference'} on layer " \
            f"{e.dxf.get('layer', '0')!r}"
    for x in _dxf_entity_numbers(e):
        if not math.isfinite(x):
            raise InputError(path, where, "a coordinate, radius or angle is not a finite number")
        if abs(x) * k > DXF_FAR_MM:
            raise InputError(path, where, f"a number of {x:g} lies beyond {DXF_FAR_MM / 1e6:g} km")


def read_dxf(path, tolerance=0.02, repair=False, repair_hint=REPAIR_HINT):
    import ezdxf
    from ezdxf import path as dxfpath

    path = Path(path)
    if not path.exists():
        raise InputError(path, None, "no such file")
    try:
        doc = ezdxf.readfile(str(path))
    except Exception as e:        # ezdxf raises structure, value and decode errors on a bad file
        raise InputError(path, None, f"cannot read DXF: {e}") from None
    units = int(doc.header.get("$INSUNITS", 0))
    if units not in DXF_UNITS:
        raise InputError(path, "$INSUNITS", f"unknown units code {units} (kerf reads 0, 1, 2, 4, 5, 6)")
    k = DXF_UNITS[units]
    closed_rings, open_lines, engraves = [], [], []
    skipped, hidden = collections.Counter(), collections.Counter()
    for e in _dxf_entities(doc.modelspace(), _hidden_layers(doc), hidden):
        if e.dxftype() not in DXF_CONTOURS:
            skipped[e.dxftype()] += 1
            continue
        _refuse_dxf_mesh(e, path)
        _refuse_dxf_numbers(e, path, k)
        eng = "engrave" in str(e.dxf.get("layer", "")).lower() or e.dxf.get("color", 256) == 5
        p = dxfpath.make_path(e)
        for sub in p.sub_paths():
            pts = np.array([(v.x * k, v.y * k) for v in sub.flattening(distance=tolerance / k, segments=8)], float)
            if not np.all(np.isfinite(pts)):  # from finite numbers (refused above) too: a NaN reaching GEOS is an internal error
                raise InputError(path, f"{e.dxftype()} entity {e.dxf.handle} on layer {e.dxf.get('layer', '0')!r}",
                                 "a coordinate is not a finite number")
            if len(pts) < 2:
                continue
            is_closed = np.hypot(*(pts[0] - pts[-1])) <= tolerance
            if eng:
                engraves.append(pts)
            elif is_closed and len(pts) >= 4:
                closed_rings.append(pts[:-1])
            else:
                open_lines.append(pts)
    _warn_skipped(path, skipped, "entity", "entities")
    if hidden:
        n = sum(hidden.values())
        names = ", ".join(repr(name) for name in sorted(hidden))
        many = len(hidden) > 1
        warn(path, None, f"{n} {'entity' if n == 1 else 'entities'} on layer{'s' if many else ''} {names} not cut or "
             f"engraved: {'those layers are' if many else 'the layer is'} off, frozen or set not to plot")
    joined, still_open = join_open(open_lines, max(tolerance, 1e-3))
    _check_open(still_open, path, "entity")
    return pieces_doc(group_contours(closed_rings + joined, engraves, path, repair, repair_hint), source=path.name)
