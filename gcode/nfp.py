"""No-fit-polygon bottom-left nesting with rotations and an order search.

Geometry.  Each part is inflated by half the spacing (mitre joins), so parts whose
inflated shapes do not overlap keep at least `spacing` apart.  For a fixed part A and a
moving part B (reference point: B's own origin after rotation) the no-fit polygon
NFP(A, B) = A ⊕ (−B) is the set of offsets where B overlaps A.  It is computed exactly
for non-convex parts: A and B are cut into convex pieces (constrained Delaunay triangles
merged greedily while the union stays convex — Hertel–Mehlhorn style), and NFP is the
union of the convex hulls of the pairwise vertex differences (the Minkowski sum of
convex pieces is the hull of their vertex sums).  Holes of A stay holes of the NFP, so a
small part can be nested inside another part's hole.  NFPs are cached per (part,
rotation) pair and translated.  The inner-fit polygon (IFP) of the sheet is the
rectangle of offsets keeping B's box inside the usable sheet.  Feasible offsets are
IFP − ∪ NFP; parts are inflated 1e-6 mm short of half the spacing, so exact-contact
positions (parts touching at their inflated boundaries, e.g. interlocking puzzle pieces)
stay feasible.

Placement.  Parts go in a given order; for each part every allowed rotation is tried on
each open sheet in turn (first fit), and the candidate offset is a feasible-region vertex:
scoring "left" takes the leftmost right edge of the placed part, then the lowest top edge
("bottom-left" for a strip filled along x); scoring "bbox" takes the smallest rectangle
enclosing everything placed on the sheet so far, then the leftmost; scoring "low" (only when
asked for with `cam.nest_score`) the lowest top edge, then the leftmost (rows).  A part fitting no open
sheet opens a new one.

Order search.  The first order is first-fit-decreasing (by area), placed with both scorings
(or the profile's `cam.nest_score`); the better layout's scoring is kept.  Each improvement
round swaps one or two random pairs of the best order so far (seeded numpy Generator) and
keeps the result if it is better: fewer sheets, then a smaller used rectangle on the last
sheet, then a shorter used length.  Rounds are counted (`nest_rounds`), so the same seed gives
the same layout; `nest_time_s` only stops the search early on a slow machine.
"""
import time

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

from gcode.geometry import polygon_of, transform_polygon
from gcode.nest import usable_box

SHRINK = 1e-6


def convex_pieces(poly):
    """Convex polygons covering `poly` exactly: its constrained Delaunay triangles, merged across their shared edges
    while the union stays convex (Hertel–Mehlhorn: one look at each diagonal, at most 4× the fewest pieces).

    Each diagonal is looked at once, with the two pieces it now separates; the merge of two convex pieces can only
    turn reflex at the diagonal's ends, so only those two corners are checked.  (Merging any two pieces that shared
    an edge and restarting after each merge had been cubic in the vertices: a 1 000-point outline took 205 s to nest.)"""
    if shapely.equals(poly, poly.convex_hull):
        return [poly]
    cycles = []
    for t in shapely.constrained_delaunay_triangles(poly).geoms:
        if t.area <= 1e-12:
            continue
        c = [tuple(v) for v in t.exterior.coords[:-1]]
        cycles.append(c if t.exterior.is_ccw else c[::-1])
    side = {}  # directed edge of a counter-clockwise triangle -> the triangle
    for i, c in enumerate(cycles):
        for k in range(len(c)):
            side[(c[k], c[(k + 1) % len(c)])] = i
    parent = list(range(len(cycles)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    pieces = dict(enumerate(cycles))
    scale = max(1.0, *(abs(v) for v in poly.bounds))
    tol = 1e-12 * scale * scale
    for (u, v), i in list(side.items()):
        j = side.get((v, u))
        if j is None or u > v:  # a boundary edge, or a diagonal seen from its other side
            continue
        a, b = find(i), find(j)
        pa, pb = pieces[a], pieces[b]
        ka, kb = pa.index(u), pb.index(v)            # pa runs u → v, pb runs v → u
        ra = pa[ka + 1:] + pa[:ka + 1]               # v … u
        rb = pb[kb + 1:] + pb[:kb + 1]               # u … v
        merged = ra + rb[1:-1]                       # v … u, then pb's corners between u and v
        n = len(merged)
        ok = True
        for at in (0, len(ra) - 1):                  # the diagonal's ends: v, u
            (x0, y0), (x1, y1), (x2, y2) = merged[at - 1], merged[at], merged[(at + 1) % n]
            if (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1) < -tol:
                ok = False
                break
        if ok:
            pieces[a] = merged
            del pieces[b]
            parent[b] = a
    return [Polygon(c) for c in pieces.values()]


def _vertices(p):
    return np.asarray(p.exterior.coords, float)[:-1]


def no_fit_polygon(fixed_pieces, moving_pieces):
    """NFP of fixed ⊕ (−moving) from their convex pieces (lists of vertex arrays)."""
    pts, idx = [], []
    for a in fixed_pieces:
        for b in moving_pieces:
            diff = (a[:, None, :] - b[None, :, :]).reshape(-1, 2)
            idx.append(np.full(len(diff), len(pts)))
            pts.append(diff)
    clouds = shapely.multipoints(np.concatenate(pts), indices=np.concatenate(idx))
    return unary_union(shapely.convex_hull(clouds))


class _Shapes:
    """Per (part, rotation): inflated polygon, its convex pieces' vertices, its bounds; NFP cache."""

    def __init__(self, parts, rotations, inflate):
        self.rotations = rotations
        # each part SHRINK short of half the spacing: the NFPs come out 2·SHRINK smaller, so exact
        # contact positions keep a sliver of feasible area
        self.base = [polygon_of(p).buffer(inflate - SHRINK, join_style="mitre", mitre_limit=10.0) for p in parts]
        self.poly, self.conv, self.bounds = {}, {}, {}
        self.nfp = {}

    def get(self, i, r):
        key = (i, r)
        if key not in self.poly:
            poly = transform_polygon(self.base[i], self.rotations[r], (0.0, 0.0))
            self.poly[key] = poly
            self.conv[key] = [_vertices(c) for c in convex_pieces(poly)]
            self.bounds[key] = poly.bounds
        return self.poly[key]

    def nfp_of(self, fixed, moving):
        key = (fixed, moving)
        if key not in self.nfp:
            self.get(*fixed)
            self.get(*moving)
            self.nfp[key] = no_fit_polygon(self.conv[fixed], self.conv[moving])
        return self.nfp[key]


def _best_spot(shapes, i, r, placed, area_box, extent=None):
    """(score, offset) of the bottom-left feasible offset of part i at rotation r, or None."""
    shapes.get(i, r)
    bx0, by0, bx1, by1 = shapes.bounds[(i, r)]
    x0, y0, x1, y1 = area_box
    ifp = (x0 - bx0, y0 - by0, x1 - bx1, y1 - by1)
    if ifp[2] < ifp[0] - 1e-9 or ifp[3] < ifp[1] - 1e-9:
        return None
    ifp = (ifp[0], ifp[1], max(ifp[2], ifp[0]), max(ifp[3], ifp[1]))
    region = box(*ifp) if ifp[2] > ifp[0] and ifp[3] > ifp[1] else None
    blockers = []
    for (j, rj, off) in placed:
        nfp = shapes.nfp_of((j, rj), (i, r))
        nb = nfp.bounds
        if nb[0] + off[0] > ifp[2] or nb[2] + off[0] < ifp[0] or nb[1] + off[1] > ifp[3] or nb[3] + off[1] < ifp[1]:
            continue
        blockers.append(affinity.translate(nfp, off[0], off[1]))
    if region is None:
        pts = np.array([[ifp[0], ifp[1]]])
        if blockers and unary_union(blockers).contains(shapely.points(pts[0])):
            return None
    else:
        free = region.difference(unary_union(blockers)) if blockers else region
        if free.is_empty:
            return None
        pts = shapely.get_coordinates(free)
    right = np.round(pts[:, 0] + bx1, 6)
    top = np.round(pts[:, 1] + by1, 6)
    if extent is None:
        k = np.lexsort((top, right))[0]
        return (float(right[k]), float(top[k])), (float(pts[k, 0]), float(pts[k, 1]))
    if extent == "low":
        k = np.lexsort((right, top))[0]
        return (float(top[k]), float(right[k])), (float(pts[k, 0]), float(pts[k, 1]))
    area = np.round((np.maximum(right, extent[0]) - x0) * (np.maximum(top, extent[1]) - y0), 3)
    k = np.lexsort((top, right, area))[0]
    return (float(area[k]), float(right[k]), float(top[k])), (float(pts[k, 0]), float(pts[k, 1]))


def place_in_order(shapes, order, n_rot, area_box, score="left"):
    """Bottom-left first-fit placement in `order`: [(part, rotation index, sheet, offset)]."""
    sheets = []             # per sheet: list of (part, rot, offset)
    extents = []
    out = []
    for i in order:
        done = False
        for s, placed in enumerate(sheets + [[]]):
            best = None
            ext = "low" if score == "low" else None
            if score == "bbox":
                ext = extents[s] if s < len(extents) else (area_box[0], area_box[1])
            for r in range(n_rot):
                spot = _best_spot(shapes, i, r, placed, area_box, ext)
                if spot is not None and (best is None or spot[0] < best[0]):
                    best = (spot[0], r, spot[1])
            if best is not None:
                if s == len(sheets):
                    sheets.append(placed)
                    extents.append((area_box[0], area_box[1]))
                b = shapes.bounds[(i, best[1])]
                extents[s] = (max(extents[s][0], b[2] + best[2][0]), max(extents[s][1], b[3] + best[2][1]))
                placed.append((i, best[1], best[2]))
                out.append((i, best[1], s, best[2]))
                done = True
                break
        if not done:
            raise RuntimeError(f"part {i} fits no empty sheet (nest.check_fits should have caught this)")
    return out


def fitness(layout, shapes, origin=(0.0, 0.0)):
    """(sheets, area of the last sheet's used rectangle from the usable corner, its length): smaller
    is better."""
    last = max(s for _, _, s, _ in layout)
    xs, ys = [origin[0]], [origin[1]]
    for i, r, s, off in layout:
        if s == last:
            b = shapes.bounds[(i, r)]
            xs.append(b[2] + off[0])
            ys.append(b[3] + off[1])
    return (last + 1, round((max(xs) - origin[0]) * (max(ys) - origin[1]), 3), round(max(xs), 6))


def nfp_nest(parts, sheet, cam, rotations, seed=0):
    """Placements (see gcode.nest) of every part by NFP bottom-left with an order search."""
    spacing = float(cam["spacing_mm"])
    shapes = _Shapes(parts, rotations, spacing / 2.0)
    x0, y0, x1, y1 = usable_box(sheet, cam)
    grow = spacing / 2 - SHRINK            # as much as the parts were inflated
    area_box = (x0 - grow, y0 - grow, x1 + grow, y1 + grow)
    order = sorted(range(len(parts)), key=lambda i: (-Polygon(parts[i]["outline"]).area, i))
    scores = [cam["nest_score"]] if cam.get("nest_score") else ["left", "bbox"]
    origin = (area_box[0], area_box[1])
    tried = [(place_in_order(shapes, order, len(rotations), area_box, sc), sc) for sc in scores]
    best, score = min(tried, key=lambda t: fitness(t[0], shapes, origin))
    best_fit = fitness(best, shapes, origin)
    rng = np.random.default_rng(seed)
    rounds, budget = int(cam.get("nest_rounds", 30)), float(cam.get("nest_time_s", 10.0))
    t0 = time.monotonic()
    if len(parts) > 1:
        for _ in range(rounds):
            if time.monotonic() - t0 > budget:
                break
            cand = list(order)
            for _ in range(int(rng.integers(1, 3))):
                a, b = rng.choice(len(cand), 2, replace=False)
                cand[a], cand[b] = cand[b], cand[a]
            layout = place_in_order(shapes, cand, len(rotations), area_box, score)
            fit = fitness(layout, shapes, origin)
            if fit < best_fit:
                best, best_fit, order = layout, fit, cand
    return sorted(({"part": i, "piece": parts[i]["id"], "sheet": s, "angle_deg": rotations[r], "offset": list(off)}
                   for i, r, s, off in best), key=lambda p: p["part"])
