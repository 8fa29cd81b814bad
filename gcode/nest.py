"""Nesting: where each part goes on which sheet.

A placement is a plain dict `{"part": index, "piece": id, "sheet": k, "angle_deg": a,
"offset": [tx, ty]}` mapping a part point p to R(a)·p + offset in *sheet* coordinates
(the sheet's front-left corner is (0, 0)); `gcode.api` adds the sheet's origin on the bed.

Two packers:
- `shelf_pack`: bounding boxes in rows (next-fit decreasing height) — the simple row
  placement and the benchmark's baseline;
- `nfp_nest` (gcode.nfp): no-fit-polygon bottom-left placement with rotations and an
  order search.
"""
from host.errors import InputError
from gcode.geometry import polygon_of


def usable_box(sheet, cam):
    """(x0, y0, x1, y1) of the sheet area the parts' nominal outlines may occupy."""
    m = float(cam["edge_margin_mm"])
    return m, m, float(sheet["width"]) - m, float(sheet["height"]) - m


def check_fits(parts, sheet, cam, bed, rotations=(0.0,)):
    """Raise InputError for a part that fits neither the sheet nor the bed in any allowed rotation."""
    from gcode.geometry import transform_polygon

    x0, y0, x1, y1 = usable_box(sheet, cam)
    for i, part in enumerate(parts):
        poly = polygon_of(part)
        sizes = []
        for a in rotations:
            b = transform_polygon(poly, a, (0, 0)).bounds
            sizes.append((b[2] - b[0], b[3] - b[1]))
        if not any(w <= bed[0] and h <= bed[1] for w, h in sizes):
            w, h = sizes[0]
            raise InputError(None, f"piece {part['id']}", f"is {w:.5g} x {h:.5g} mm, larger than the "
                             f"{bed[0]:g} x {bed[1]:g} mm bed")
        if not any(w <= x1 - x0 + 1e-9 and h <= y1 - y0 + 1e-9 for w, h in sizes):
            w, h = sizes[0]
            raise InputError(None, f"piece {part['id']}", f"is {w:.5g} x {h:.5g} mm, larger than the sheet's "
                             f"usable {x1 - x0:g} x {y1 - y0:g} mm")


def shelf_pack(parts, sheet, cam):
    """Bounding-box shelf packing (next-fit, decreasing height), parts unrotated; new sheet when full."""
    x0, y0, x1, y1 = usable_box(sheet, cam)
    gap = float(cam["spacing_mm"])
    boxes = [polygon_of(p).bounds for p in parts]
    order = sorted(range(len(parts)), key=lambda i: (-(boxes[i][3] - boxes[i][1]), i))
    placements, sheet_k, x, y, shelf_h = [], 0, x0, y0, 0.0
    for i in order:
        bx0, by0, bx1, by1 = boxes[i]
        w, h = bx1 - bx0, by1 - by0
        if x + w > x1 + 1e-9:                      # next shelf
            x, y, shelf_h = x0, y + shelf_h + gap, 0.0
        if y + h > y1 + 1e-9:                      # next sheet
            sheet_k, x, y, shelf_h = sheet_k + 1, x0, y0, 0.0
        placements.append({"part": i, "piece": parts[i]["id"], "sheet": sheet_k, "angle_deg": 0.0,
                           "offset": [x - bx0, y - by0]})
        x += w + gap
        shelf_h = max(shelf_h, h)
    return sorted(placements, key=lambda p: p["part"])


def used_length(placements, parts):
    """Per sheet, the x extent used by the placed nominal outlines (for utilisation on a strip)."""
    from gcode.geometry import transform_polygon

    ext = {}
    for pl in placements:
        b = transform_polygon(polygon_of(parts[pl["part"]]), pl["angle_deg"], pl["offset"]).bounds
        ext[pl["sheet"]] = max(ext.get(pl["sheet"], 0.0), b[2])
    return ext


def utilisation(placements, parts, sheet):
    """Parts' area / area of the sheets used (the last sheet counted up to its used x extent too)."""
    area = sum(polygon_of(parts[pl["part"]]).area for pl in placements)
    ext = used_length(placements, parts)
    n = max(ext) + 1 if ext else 1
    full = (n - 1) * float(sheet["width"]) * float(sheet["height"])
    return {"sheets": n, "parts_area_mm2": round(area, 3),
            "utilisation": round(area / (n * float(sheet["width"]) * float(sheet["height"])), 4),
            "utilisation_used": round(area / (full + ext[n - 1] * float(sheet["height"])), 4) if ext else 0.0}


def rotations(step_deg):
    n = max(1, int(round(360.0 / step_deg)))
    return [round(k * 360.0 / n, 6) for k in range(n)]


def nest(parts, sheet, cam, bed, method="nfp", seed=0):
    """Placements of every part (see module docstring)."""
    rots = rotations(float(cam["rotation_step_deg"]))
    if method != "none":
        check_fits(parts, sheet, cam, bed, rots if method == "nfp" else (0.0,))
    if method == "shelf":
        return shelf_pack(parts, sheet, cam)
    if method == "none":
        return keep_in_place(parts, sheet, cam)
    if method == "nfp":
        from gcode.nfp import nfp_nest
        return nfp_nest(parts, sheet, cam, rots, seed=seed)
    raise InputError(None, "--nest", f"unknown nesting method {method!r} (expected nfp, shelf or none)")


def keep_in_place(parts, sheet, cam):
    """The parts where they are (their coordinates are sheet coordinates): a sheet laid out already.
    Every part must lie inside the usable sheet and keep the spacing from the others."""
    import shapely

    x0, y0, x1, y1 = usable_box(sheet, cam)
    polys = [polygon_of(p) for p in parts]
    for p, poly in zip(parts, polys):
        b = poly.bounds
        if b[0] < x0 - 1e-9 or b[1] < y0 - 1e-9 or b[2] > x1 + 1e-9 or b[3] > y1 + 1e-9:
            raise InputError(None, f"piece {p['id']}", f"lies outside the usable sheet ({x0:g}, {y0:g})-({x1:g}, {y1:g}) "
                             "(--nest none keeps pieces where they are)")
    tree = shapely.STRtree(polys)
    spacing = float(cam["spacing_mm"])
    for i, j in zip(*tree.query(polys, predicate="dwithin", distance=spacing - 1e-6)):
        if i < j:
            raise InputError(None, f"piece {parts[i]['id']}", f"is closer than the {spacing:g} mm spacing to piece "
                             f"{parts[j]['id']} (--nest none keeps pieces where they are)")
    return [{"part": i, "piece": p["id"], "sheet": 0, "angle_deg": 0.0, "offset": [0.0, 0.0]}
            for i, p in enumerate(parts)]


def placed_polygons(placements, parts):
    from gcode.geometry import transform_polygon
    return [transform_polygon(polygon_of(parts[pl["part"]]), pl["angle_deg"], pl["offset"]) for pl in placements]


def overlaps(placements, parts, spacing):
    """Pairs (i, j) of placements on the same sheet closer than `spacing` (should be empty)."""
    polys = placed_polygons(placements, parts)
    bad = []
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            if placements[i]["sheet"] == placements[j]["sheet"] and polys[i].distance(polys[j]) < spacing - 1e-5:
                bad.append((i, j))
    return bad

