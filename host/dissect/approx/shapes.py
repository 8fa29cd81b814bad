"""Input shapes for approximate dissection: reading, checking, equal-area scaling, resampling.

Reads SVG and DXF drawings (through the CAM room's reader, gcode.vector) and kerf.shape/1 JSON into
plain dicts ``{"name", "outline": (n,2) float array CCW, "holes": []}``.
"""
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon
from shapely.validation import explain_validity

from gcode.vector import read_dxf, read_svg
from host.errors import InputError
from host.fileio import check_format, read_json, shown
from host.pieces import json_points

SHAPE_FORMAT = "kerf.shape/1"


# The search squares lengths and areas and compares areas of areas: coordinates of 1e150 already overflow to
# inf and NaN (segment_counts' int(NaN)).  1e9 mm, a thousand kilometres, is beyond any sheet and keeps every
# such product finite with room to spare.
LARGEST_COORDINATE_MM = 1e9
DRAWING_TOLERANCE = 0.02  # mm: how far a flattened curve of an SVG or DXF drawing may stray from it


def _shape_from_drawing(path, reader):
    """The one outline of an SVG or DXF drawing, read as `kerf gcode` reads it (gcode.vector: units to mm, y up,
    curves flattened within DRAWING_TOLERANCE, open entities joined end to end); holes and more outlines are refused.

    Why the CAM room's reader: a small one of this room's own read an SVG of width="96mm" in CSS pixels (3.78
    times the size, and the pieces for cutting with it), ignored a DXF's $INSUNITS and found no outline in one
    drawn as separate LINE entities."""
    pieces = reader(path, tolerance=DRAWING_TOLERANCE, repair_hint="")["pieces"]
    if len(pieces) > 1:
        x, y = pieces[1]["outline"][0]
        raise InputError(path, f"outline near ({x:.2f}, {y:.2f})",
                         "more than one separate outline; one connected shape is expected")
    if pieces[0]["holes"]:
        raise InputError(path, "outline", "shape has a hole; holes are not supported by approximate dissection")
    return {"name": Path(path).stem, "outline": np.asarray(pieces[0]["outline"], float), "holes": []}


def _shape_from_json(path):
    doc = read_json(path)
    check_format(doc, path, "kerf.shape")
    if "outline" not in doc:
        raise InputError(path, "outline", "missing")
    outline = np.array(json_points(doc["outline"], path, "outline", 0), float).reshape(-1, 2)
    holes = doc.get("holes")
    if holes is not None and not isinstance(holes, list):
        raise InputError(path, "holes", f"expected a list of rings, got {shown(holes)}")
    if holes:
        raise InputError(path, "holes", "shape has a hole; holes are not supported by approximate dissection")
    return {"name": str(doc.get("name") or Path(path).stem), "outline": outline, "holes": []}


def read_shape(path):
    """Read one shape file; returns the checked shape dict (outline CCW, first point not repeated)."""
    path = Path(path)
    if not path.exists():
        raise InputError(path, None, "no such file")
    suffix = path.suffix.lower()
    if suffix == ".svg":
        shape = _shape_from_drawing(path, read_svg)
    elif suffix == ".dxf":
        shape = _shape_from_drawing(path, read_dxf)
    elif suffix == ".json":
        shape = _shape_from_json(path)
    else:
        raise InputError(path, None, f"unknown shape file type {suffix!r} (expected .svg, .dxf or kerf.shape/1 .json)")
    return check_outline(path, shape)


def check_outline(path, shape):
    pts = np.asarray(shape["outline"], float)
    if len(pts) > 1 and np.allclose(pts[0], pts[-1]):
        pts = pts[:-1]
    if len(pts) < 3:
        raise InputError(path, "outline", f"needs at least 3 points, has {len(pts)}")
    if not np.all(np.isfinite(pts)):
        raise InputError(path, "outline", "non-finite coordinate")
    if np.abs(pts).max() > LARGEST_COORDINATE_MM:
        raise InputError(path, "outline", f"coordinate {np.abs(pts).max():.3g} mm is beyond "
                         f"±{LARGEST_COORDINATE_MM:g} mm")
    poly = Polygon(pts)
    if not poly.is_valid:
        raise InputError(path, "outline", f"self-intersecting or invalid outline: {explain_validity(poly)}")
    if poly.area <= 0:
        raise InputError(path, "outline", "outline has zero area")
    if not poly.exterior.is_ccw:
        pts = pts[::-1].copy()
    return {**shape, "outline": pts}


def equalise_areas(shapes):
    """Scale each shape about its centroid to the mean area, only when the areas differ (CONTRACTS §4)."""
    areas = np.array([Polygon(s["outline"]).area for s in shapes])
    if np.allclose(areas, areas.mean(), rtol=1e-9, atol=0):
        return [dict(s) for s in shapes], False
    target = areas.mean()
    out = []
    for s, a in zip(shapes, areas):
        c = np.array(Polygon(s["outline"]).centroid.coords[0])
        f = np.sqrt(target / a)
        out.append({**s, "outline": c + (np.asarray(s["outline"]) - c) * f})
    return out, True


def perimeter(pts):
    return float(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1).sum())


def arc_lengths(pts):
    """Arc length from pts[0] to each vertex of the closed polygon, and to pts[0] again (n+1 values)."""
    closed = np.vstack([pts, pts[:1]])
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])


def resample(pts, n):
    """n points uniformly spaced by arc length along the closed polygon, starting at pts[0]."""
    pts = np.asarray(pts, float)
    closed = np.vstack([pts, pts[:1]])
    cum = arc_lengths(pts)
    s = np.linspace(0.0, cum[-1], n, endpoint=False)
    x = np.interp(s, cum, closed[:, 0])
    y = np.interp(s, cum, closed[:, 1])
    return np.column_stack([x, y])


def segment_counts(shapes, total):
    """Segments per shape so that every shape gets (about) the same segment length."""
    per = np.array([perimeter(s["outline"]) for s in shapes])
    h = per.sum() / total
    return [max(8, int(round(p / h))) for p in per]


def shape_doc(shape):
    return {"format": SHAPE_FORMAT, "name": shape["name"],
            "outline": [[float(x), float(y)] for x, y in shape["outline"]], "holes": []}


CORNER_TURN_DEG = 30.0  # a vertex turning more than this is a corner whatever its neighbours do
# Corners closer than this fraction of the perimeter (three segments at the default 48 per shape)
# keep only the sharpest one: every corner is a sample point, so a cluster of them (a
# hand-drawn stem or paw) would force one-segment arcs of unequal lengths that match nothing,
# while the cluster as a whole is a detail below the search resolution.  A fixed fraction and not
# the segment length, so that every resolution of one search sees the same corners.
CORNER_GAP = 1.0 / 16
MIN_CORNER_DEG = 10.0  # flatter corners: a wave vertex next to one turns as much (its place is not determined),
#                        and cut off inside a segment it costs at most half its turn on that segment
COLLINEAR_DEG = 0.5  # a polygon vertex turning less is on a straight edge (shapes.straight_edged)


def vertex_turns(pts):
    """(indices of the vertices with a non-zero edge before them, their signed turns in radians,
    their dual lengths: half the edges on either side)."""
    pts = np.asarray(pts, float)
    e = np.roll(pts, -1, axis=0) - pts
    z = e[:, 0] + 1j * e[:, 1]
    idx = np.flatnonzero(np.abs(z) > 1e-12)
    zz = z[idx]
    turn = np.angle(zz * np.conj(np.roll(zz, 1)))
    dual = 0.5 * (np.abs(zz) + np.abs(np.roll(zz, 1)))
    return idx, turn, dual


def corner_indices(pts, min_turn_deg=CORNER_TURN_DEG, max_corners=None):
    """Vertices of the closed polygon that are corners, in boundary order (at most `max_corners`,
    the sharpest).

    A vertex is a corner when it turns by more than `min_turn_deg`, or when its turn is
    concentrated at it: more than half of the turn is a jump not explained by the turning
    density of its two neighbours (a smooth curve turns at a vertex about its neighbours'
    density times its length; a corner turns that plus its tangent jump), and no neighbour
    that passes this test has the larger jump (the corner's own turn inflates its neighbours').
    The second test finds flat corners on wavy boundaries whose waves turn more per vertex than
    the corner does, which no absolute threshold separates; `MIN_CORNER_DEG` ignores noise.
    Of corners within `CORNER_GAP` of each other only the sharpest is kept; `max_corners`
    keeps the sharpest of those (the same ones at every count below the total)."""
    idx, turn, dual = vertex_turns(pts)
    if len(idx) < 3:
        return np.zeros(0, int)
    if _few_turns(turn):
        # every vertex of a polygon that turns is a corner: its edges meet there whatever the angle (a
        # shallow 20° corner of straight triangles glued edge to edge, missed, put no sample on it)
        min_turn_deg = min(min_turn_deg, COLLINEAR_DEG)
    density = turn / dual
    jump = np.abs(turn - dual * 0.5 * (np.roll(density, 1) + np.roll(density, -1)))
    cand = (jump > 0.5 * np.abs(turn)) & (np.abs(turn) > np.radians(MIN_CORNER_DEG))
    cj = np.where(cand, jump, -1.0)
    concentrated = cand & (cj >= np.roll(cj, 1)) & (cj >= np.roll(cj, -1))
    sharp = np.flatnonzero((np.abs(turn) > np.radians(min_turn_deg)) | concentrated)
    arc = arc_lengths(np.asarray(pts, float))
    total = arc[-1]
    kept = []
    # by turn: a jump is inflated next to a sharper corner
    for i in sharp[np.argsort(-np.abs(turn[sharp]), kind="stable")]:
        d = np.abs(arc[idx[i]] - arc[idx[kept]]) if kept else np.zeros(0)
        if np.all(np.minimum(d, total - d) >= CORNER_GAP * total):
            kept.append(i)
    if max_corners is not None:
        kept = kept[:max_corners]
    return idx[np.sort(np.array(kept, int))]


def straight_edged(pts, max_edges=20):
    """Whether the closed outline is a polygon of a few straight edges: 3 to `max_edges` vertices
    turn (by COLLINEAR_DEG or more; the rest are collinear with their neighbours), at least 3 of them
    by more than MIN_CORNER_DEG.  Drawn curves have many turning vertices (the bone of examples/shapes,
    simplified to 0.3 mm, turns 10°–30° at each of its 40 vertices).  Shallow corners count: straight
    triangles glued edge to edge meet the outline at corners of 2°–10°."""
    return _few_turns(vertex_turns(pts)[1], max_edges)


def _few_turns(turn, max_edges=20):
    """straight_edged from the outline's vertex turns (radians)."""
    a = np.abs(turn)
    corner = a >= np.radians(COLLINEAR_DEG)
    return 3 <= int(corner.sum()) <= max_edges and int((a > np.radians(MIN_CORNER_DEG)).sum()) >= 3


def edge_runs(pts):
    """Lengths of the straight edges of a straight-edged outline (collinear vertices merged)."""
    idx, turn, _ = vertex_turns(pts)
    corners = idx[np.abs(turn) >= np.radians(COLLINEAR_DEG)]
    cum = arc_lengths(np.asarray(pts, float))
    return np.diff(np.r_[cum[corners], cum[corners[0]] + cum[-1]])


def grid_edges(lengths, max_den=12, rtol=1e-6):
    """Which polygon edges share the segment grid: the largest class of edges whose lengths are
    small-integer multiples of one another (ratio p/q, q ≤ max_den); when no class holds two different
    lengths, the edges of one length if they are more than half of all and some edge is incommensurable
    with them; else None (then no grid is assumed and every edge counts as on it).

    Why: an exact dissection of polygons cuts an edge at sums and differences of the lengths
    commensurable with it, and an incommensurable edge (the legs of (0,0), (4,0), (2,2) against its
    4-unit base) only at its middle; a segment total can make the one kind whole, and the other is
    only ever whole by chance (at 87 segments the legs are 12.01 and the base 16.98: its middle,
    where the parallelogram (0,0), (4,0), (5,1), (1,1) is cut, fell between samples).  Equal lengths
    alone (glued edges of construct.py's straight triangles) are no grid: their ratios are all 1 — unless
    most edges have that length and the others are off it: the equilateral triangle of side 2 ↔ 2 × √3/2
    (five edges of 2, two of √3/2), where the short sides get even counts and the 2s can have whole
    quarters (correspond.polygon_ends)."""
    x = np.asarray(lengths, float)
    n = len(x)
    parent = list(range(n))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    q = np.arange(1, max_den + 1)
    for i in range(n):
        for j in range(i + 1, n):
            rq = x[i] / x[j] * q
            if np.any(np.abs(rq - np.round(rq)) <= rtol * rq):
                parent[root(i)] = root(j)
    labels = np.array([root(i) for i in range(n)])
    best = None
    for c in np.unique(labels):
        members = labels == c
        if len(np.unique(np.round(x[members] / x[members].max(), 9))) < 2:
            continue
        key = (int(members.sum()), float(x[members].sum()))
        if best is None or key > best[0]:
            best = (key, members)
    if best is None:
        counts = np.bincount(labels, minlength=n)
        c = int(np.argmax(counts))
        if 2 * counts[c] > n and counts[c] < n:
            return labels == c
    return None if best is None else best[1]


def polygon_edge_lengths(outlines):
    """Every outline's edge lengths (edge_runs), concatenated, when all are straight-edged polygons;
    None otherwise (the inputs that the polygon search of dissect.py and correspond.py is for)."""
    if not all(straight_edged(o) for o in outlines):
        return None
    return np.concatenate([edge_runs(o) for o in outlines])


def arc_counts(pts, n, corners):
    """Segments per corner-to-corner arc (largest remainder), at least one each, summing to n."""
    cum = arc_lengths(np.asarray(pts, float))
    total = cum[-1]
    c = list(corners)
    lens = np.array([(cum[c[(i + 1) % len(c)]] - cum[c[i]]) % total or total for i in range(len(c))])
    want = lens / total * n
    cnt = np.maximum(1, np.floor(want).astype(int))
    while cnt.sum() < n:
        cnt[int(np.argmax(want - cnt))] += 1
    while cnt.sum() > n:
        i = int(np.argmax(np.where(cnt > 1, cnt - want, -np.inf)))
        cnt[i] -= 1
    return cnt


def resample_at_corners(pts, n, counts=None, min_turn_deg=CORNER_TURN_DEG):
    """n points along the closed polygon, uniform between corners and with every corner a sample point.

    A corner strictly inside a segment would be cut off, and every interval holding it would then
    mismatch its true partner as much as a wrong pairing does (Q̄ could not find the true
    correspondences).  Starts at the first corner; with no corners it is `resample`.
    `counts`: segments per arc, e.g. the low-resolution counts times the refine factor, so that
    low-resolution segment i is high-resolution segments r·i … r·i+r-1.
    Returns (points, counts)."""
    pts = np.asarray(pts, float)
    # with given counts, the same (sharpest) corners as when they were computed
    corners = corner_indices(pts, min_turn_deg, max_corners=max(1, n // 3) if counts is None else len(counts))
    if counts is not None and len(counts) != len(corners):
        raise ValueError(f"{len(counts)} arc counts for {len(corners)} corners")
    if len(corners) == 0:
        return resample(pts, n), None
    if counts is None:
        counts = arc_counts(pts, n, corners)
    out = []
    for i, k in enumerate(counts):
        a, b = corners[i], corners[(i + 1) % len(corners)]
        arc = np.vstack([pts[a:b + 1]] if b > a else [pts[a:], pts[:b + 1]])
        seg = np.linalg.norm(np.diff(arc, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = np.linspace(0.0, cum[-1], int(k), endpoint=False)
        out.append(np.column_stack([np.interp(s, cum, arc[:, 0]), np.interp(s, cum, arc[:, 1])]))
    return np.vstack(out), np.asarray(counts)


def arc_positions(outline, pts):
    """Arc length (from outline[0]) of each point of `pts`, which lie on the closed outline."""
    outline = np.asarray(outline, float)
    pts = np.asarray(pts, float)
    a = outline
    d = np.roll(outline, -1, axis=0) - outline
    L2 = np.maximum((d * d).sum(1), 1e-300)
    rel = pts[:, None, :] - a[None, :, :]
    t = np.clip((rel * d[None]).sum(2) / L2[None], 0.0, 1.0)
    dist = ((rel - t[..., None] * d[None]) ** 2).sum(2)
    seg = np.argmin(dist, axis=1)
    cum = arc_lengths(outline)
    return cum[seg] + t[np.arange(len(pts)), seg] * np.sqrt(L2[seg])


def points_at(outline, positions, cum=None):
    """Points of the closed outline at the given arc lengths (taken modulo the perimeter).
    `cum`: the outline's arc_lengths, when the caller has them (snap_ends calls this in a loop)."""
    outline = np.asarray(outline, float)
    closed = np.vstack([outline, outline[:1]])
    cum = arc_lengths(outline) if cum is None else cum
    u = np.mod(np.asarray(positions, float), cum[-1])
    return np.column_stack([np.interp(u, cum, closed[:, 0]), np.interp(u, cum, closed[:, 1])])


def subdivide_positions(positions, perimeter_length, r):
    """Arc positions with every gap between consecutive (cyclic) positions split into r equal ones."""
    p = np.asarray(positions, float)
    nxt = np.roll(p, -1)
    nxt[-1] += perimeter_length
    gap = np.mod(nxt - p, perimeter_length)
    return (p[:, None] + gap[:, None] * np.arange(r)[None, :] / r).ravel()
