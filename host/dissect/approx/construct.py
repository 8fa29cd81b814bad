"""Constructed shape pairs that have an exact K-piece dissection (for tests and the benchmark).

Pieces are triangles with wavy edges; in each arrangement they are glued edge to edge
along a tree of edge pairs (a glued pair's waves are each other's reverse, so they fit
flush), and arrangement 2 is turned and moved as a whole.  The union of each arrangement
is a target shape; the pieces are an exact K-piece dissection of the two targets.
"""
import math

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union


def _triangle(a, b, gamma):
    """CCW triangle with edge 0 of length a, edge 1 of length b and interior angle gamma between them."""
    v0 = np.array([0.0, 0.0])
    v1 = np.array([a, 0.0])
    v2 = v1 + b * np.array([math.cos(math.pi - gamma), math.sin(math.pi - gamma)])
    return [v0, v1, v2]


def _profile(rng, amp):
    k = rng.integers(1, 4)
    ph = rng.uniform(0, 2 * math.pi)
    c = rng.uniform(-1, 1, size=2)
    return lambda s: amp * (c[0] * np.sin(math.pi * s) + c[1] * np.sin(k * math.pi * s + 0 * ph) * np.sin(math.pi * s))


def _wavy_polygon(verts, profiles, n_sub):
    pts = []
    for i in range(3):
        p, q = verts[i], verts[(i + 1) % 3]
        d = q - p
        L = np.linalg.norm(d)
        nrm = np.array([d[1], -d[0]]) / L  # outward for a CCW polygon
        s = np.linspace(0, 1, n_sub, endpoint=False)
        off = profiles[i](s) * L
        pts.extend(p + np.outer(s, d) + np.outer(off, nrm))
    return np.array(pts)


def _fit(src_a, src_b, dst_a, dst_b):
    """Rigid motion taking segment src_a→src_b onto dst_a→dst_b (equal lengths)."""
    ang = math.atan2(*(dst_b - dst_a)[::-1]) - math.atan2(*(src_b - src_a)[::-1])
    R = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    return lambda P: (np.asarray(P) - src_a) @ R.T + dst_a


def exact_pair(K=2, seed=0, size=60.0, amp=0.12, n_sub=16, gluing="strip"):
    """(shape_a, shape_b, pieces) with an exact K-piece dissection, K ≥ 2.

    Shapes are kerf.shape-like dicts with 'outline' arrays; pieces are the K local outlines.
    gluing: "strip" (every seed of one K glues its triangles alike: only the geometry differs) or
    "random" (each new triangle goes onto a free edge of an earlier one drawn at random in each
    arrangement, so the seeds also differ in connectivity)."""
    return exact_pair_layout(K, seed, size, amp, n_sub, gluing)[:3]


def _edge_length(tri, e):
    return float(np.linalg.norm(tri[(e + 1) % 3] - tri[e]))


def exact_pair_layout(K=2, seed=0, size=60.0, amp=0.12, n_sub=16, gluing="strip"):
    """exact_pair's (shape_a, shape_b, pieces) and the answer's layout: {"glue": per arrangement the
    (piece, edge) pairs glued to each other, "vertices": per arrangement each piece's three corners in
    that shape's coordinates}.  Piece k's edge e runs from corner e to corner e + 1 (counter-clockwise);
    an edge glued in no pair lies on the shape's boundary.  For tests that follow the exact answer
    through the search."""
    if K < 2:
        raise ValueError(f"an exact pair needs at least 2 pieces, got K={K}")
    if gluing not in ("strip", "random"):
        raise ValueError(f"gluing must be 'strip' or 'random', got {gluing!r}")
    rng = np.random.default_rng(seed)
    for _ in range(200):
        a, b, c_ang = size * rng.uniform(0.7, 1.0), size * rng.uniform(0.6, 0.9), rng.uniform(0.9, 1.6)
        P = _triangle(a, b, c_ang)
        Q = _triangle(a, b, c_ang + rng.uniform(0.4, 0.8) * rng.choice([-1, 1]))
        tris = [P, Q]
        # glue: (piece, edge) pairs per arrangement
        glue1 = [((0, 0), (1, 0))]
        glue2 = [((0, 1), (1, 1))]
        # piece k's edge 0 is glued to a free edge in arrangement 1 and its edge 1 to one in arrangement 2:
        # with "strip" piece k-1's edge 2 and piece k-2's edge 2 (both still free there)
        free = [[(0, 1), (0, 2), (1, 1), (1, 2)], [(0, 0), (0, 2), (1, 0), (1, 2)]]
        for k in range(2, K):
            if gluing == "strip":
                h1, h2 = (k - 1, 2), (k - 2, 2)
            else:
                h1, h2 = (f[int(rng.integers(len(f)))] for f in free)
            tris.append(_triangle(_edge_length(tris[h1[0]], h1[1]), _edge_length(tris[h2[0]], h2[1]),
                                  rng.uniform(0.8, 1.8)))
            glue1.append((h1, (k, 0)))
            glue2.append((h2, (k, 1)))
            free[0] = [x for x in free[0] if x != h1] + [(k, 1), (k, 2)]
            free[1] = [x for x in free[1] if x != h2] + [(k, 0), (k, 2)]
        if any(min(_edge_length(t, i) for i in range(3)) < 0.3 * size for t in tris):
            continue
        profiles = [[_profile(rng, amp) for _ in range(3)] for _ in tris]
        for (pa, ea), (pb, eb) in glue1 + glue2:
            f = profiles[pa][ea]
            profiles[pb][eb] = (lambda f: (lambda s: -f(1 - s)))(f)
        local = [_wavy_polygon(t, pr, n_sub) for t, pr in zip(tris, profiles)]
        shapes, corners, ok = [], [], True
        for arr, glue in enumerate((glue1, glue2)):
            placed = {0: local[0]}
            vert_pos = {0: tris[0]}
            for (pa, ea), (pb, eb) in glue:
                va = vert_pos[pa]
                src = tris[pb]
                # piece pb's edge eb (v_eb -> v_eb+1) lies on pa's edge ea reversed
                m = _fit(src[eb], src[(eb + 1) % 3], va[(ea + 1) % 3], va[ea])
                placed[pb] = m(local[pb])
                vert_pos[pb] = [m(v) for v in src]
            polys = [Polygon(placed[k]) for k in range(K)]
            if not all(p.is_valid for p in polys):
                ok = False
                break
            tot = sum(p.area for p in polys)
            u = unary_union([p.buffer(1e-7) for p in polys]).buffer(-1e-7)
            if u.geom_type != "Polygon" or len(u.interiors) or abs(u.area - tot) > 1e-4 * tot:
                ok = False
                break
            out = np.array(u.exterior.coords[:-1])
            Rm, off = np.eye(2), np.zeros(2)
            if arr == 1:
                th = rng.uniform(0, 2 * math.pi)
                Rm = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
                off = np.array([2 * size, 0.0])
                out = out @ Rm.T + off
            corners.append([np.asarray(vert_pos[k], float) @ Rm.T + off for k in range(K)])
            shapes.append({"name": f"exact{K}_{seed}_{'ab'[arr]}", "outline": Polygon(out).simplify(1e-6).exterior.coords[:-1],
                           "holes": []})
        if ok:
            for s in shapes:
                pts = np.array(s["outline"])
                if not Polygon(pts).exterior.is_ccw:
                    pts = pts[::-1]
                s["outline"] = pts
            return shapes[0], shapes[1], local, {"glue": (glue1, glue2), "vertices": corners}
    raise RuntimeError("could not construct a non-overlapping exact pair")


def exact_triple(seed=0, K=2, size=60.0, amp=0.1, n_sub=16):
    """(shapes, groups): three shapes with an exact K-piece dissection (K in {2, 3}), and its
    connection constraints.

    Pieces P and Q are one triangle with wavy edges, Q's waves the reverse of P's (-f(1-s)),
    so that Q turned by 180° fits flush onto P along any edge; R (K = 3) is a copy of P.
    Arrangement α glues P to Q along edge α and R to Q along edge α+2 (mod 3): three
    different shapes (wavy parallelograms for K = 2, three quarters of a big triangle for
    K = 3).  Edge e of all pieces forms one group: its members are the copies of edge e on
    the boundary of each shape, reversed relative to P's for Q (model.py); with K = 2 two
    dissection intervals adjacent in arrangement e join four members, with K = 3 a path of
    three (P–Q in arrangement e, Q–R in e+1) joins five.
    groups: per group, members (shape, start point, end point, rev) along the shape's
    counter-clockwise boundary, the first member the root; `groups_at` turns them into
    segment intervals of resampled outlines."""
    if K not in (2, 3):
        raise ValueError(f"exact_triple makes 2 or 3 pieces, not {K}")
    rng = np.random.default_rng(seed)
    for _ in range(200):
        a, b, gam = size * rng.uniform(0.7, 1.0), size * rng.uniform(0.6, 0.9), rng.uniform(1.0, 1.9)
        tri = _triangle(a, b, gam)
        if min(_edge_length(tri, i) for i in range(3)) < 0.5 * size:
            continue
        prof_p = [_profile(rng, amp) for _ in range(3)]
        prof_q = [(lambda f: (lambda s: -f(1 - s)))(f) for f in prof_p]
        local = [_wavy_polygon(tri, prof_p, n_sub), _wavy_polygon(tri, prof_q, n_sub)][:K]
        if K == 3:
            local.append(local[0])
        shapes, outside, ok = [], [], True
        for alpha in range(3):
            # (piece, edge) glued to (piece, edge) in this arrangement: P–Q on α, Q–R on α+2
            glue = [((0, alpha), (1, alpha))] + ([((1, (alpha + 2) % 3), (2, (alpha + 2) % 3))] if K == 3 else [])
            verts = {0: list(tri)}
            moves = {0: (lambda P: np.asarray(P))}
            for (pa, ea), (pb, eb) in glue:
                va = verts[pa]
                moves[pb] = _fit(tri[eb], tri[(eb + 1) % 3], va[(ea + 1) % 3], va[ea])
                verts[pb] = [moves[pb](v) for v in tri]
            polys = [Polygon(moves[k](local[k])) for k in range(K)]
            u = unary_union([p.buffer(1e-7) for p in polys]).buffer(-1e-7)
            tot = sum(p.area for p in polys)
            if not all(p.is_valid for p in polys) or u.geom_type != "Polygon" or abs(u.area - tot) > 1e-4 * tot:
                ok = False
                break
            th = rng.uniform(0, 2 * math.pi)
            Rm = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
            move = (lambda Rm, off: (lambda P: np.asarray(P) @ Rm.T + off))(Rm, np.array([2.5 * size * alpha, 0.0]))
            out = move(np.array(u.simplify(1e-6).exterior.coords[:-1]))  # without the buffers' near-duplicate points
            if not Polygon(out).exterior.is_ccw:
                out = out[::-1]
            shapes.append({"name": f"triple{K}_{seed}_{'abc'[alpha]}", "outline": out, "holes": []})
            glued = {x for pair in glue for x in pair}
            outside.append({(k, e): (move(verts[k][e]), move(verts[k][(e + 1) % 3]))
                            for k in range(K) for e in range(3) if (k, e) not in glued})
        if ok:
            groups = [[(alpha, *outside[alpha][(k, e)], k == 1) for alpha in range(3) for k in range(K)
                       if (k, e) in outside[alpha]] for e in range(3)]
            # the root first: a P edge (never reversed)
            return shapes, [sorted(g, key=lambda m: m[3]) for g in groups]
    raise RuntimeError("could not construct a non-overlapping exact triple")


def mirror_shape(shape):
    """The shape reflected in x, its outline turned back to counter-clockwise: the same pieces form it
    only when every one is turned over (the cases for --allow-flip)."""
    return dict(shape, outline=(np.asarray(shape["outline"], float) * [-1.0, 1.0])[::-1])


def ellipse_and_egg(n=400):
    """Two smooth shapes alike, with no exact dissection known (tests and the benchmark): an ellipse of 72 × 50 and
    an egg of about the same area."""
    t = np.linspace(0, 2 * math.pi, n, endpoint=False)
    ell = np.c_[36 * np.cos(t), 25 * np.sin(t)]
    egg = np.c_[30 * np.cos(t) * (1 + 0.15 * np.sin(t)), 38 * np.sin(t)]
    return [{"name": name, "outline": o, "holes": []} for name, o in (("ellipse", ell), ("egg", egg))]


def warp_shape(shape, amount):
    """The shape stretched by 1 ± amount along x and y and bent by a smooth wave of amount/2 of its
    radius: a pair (A, warp_shape(B)) of an exact pair has no exact dissection any more, but one
    close to it (the case of real drawings; 0.04 on exact_pair(3, 0): best 2.4°)."""
    o = np.asarray(shape["outline"], float)
    c = o.mean(0)
    d = o - c
    r = float(np.hypot(*d.T).max())
    bend = np.column_stack([np.sin(2 * d[:, 1] / r), np.sin(3 * d[:, 0] / r)])
    return dict(shape, outline=c + d * np.array([1 + amount, 1 - amount]) + 0.5 * amount * r * bend)


def groups_at(points, groups):
    """exact_triple's groups as model.py groups on resampled outlines `points` (per shape): each
    member from the sample nearest its start point to the sample nearest its end point."""
    out = []
    for members in groups:
        ms = []
        for shape, p, q, rev in members:
            pts = np.asarray(points[shape], float)
            s = int(np.argmin(np.linalg.norm(pts - p, axis=1)))
            t = int(np.argmin(np.linalg.norm(pts - q, axis=1)))
            ms.append({"shape": shape, "start": s, "len": (t - s) % len(pts), "rev": rev, "mir": False})
        out.append({"members": ms, "q": 0.0})
    return out
