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


def exact_pair(K=2, seed=0, size=60.0, amp=0.12, n_sub=16):
    """(shape_a, shape_b, pieces) with an exact K-piece dissection, K ≥ 2.

    Shapes are kerf.shape-like dicts with 'outline' arrays; pieces are the K local outlines."""
    if K < 2:
        raise ValueError(f"an exact pair needs at least 2 pieces, got K={K}")
    rng = np.random.default_rng(seed)
    for _ in range(200):
        a, b, c_ang = size * rng.uniform(0.7, 1.0), size * rng.uniform(0.6, 0.9), rng.uniform(0.9, 1.6)
        P = _triangle(a, b, c_ang)
        Q = _triangle(a, b, c_ang + rng.uniform(0.4, 0.8) * rng.choice([-1, 1]))
        tris = [P, Q]
        # glue: (piece, edge) pairs per arrangement
        glue1 = [((0, 0), (1, 0))]
        glue2 = [((0, 1), (1, 1))]
        # piece k's edge 0 is glued to piece k-1's edge 2 in arrangement 1 (a strip) and its edge 1
        # to piece k-2's edge 2 in arrangement 2; both host edges are still free there
        for k in range(2, K):
            host1, host2 = tris[k - 1], tris[k - 2]
            tris.append(_triangle(np.linalg.norm(host1[0] - host1[2]), np.linalg.norm(host2[0] - host2[2]),
                                  rng.uniform(0.8, 1.8)))
            glue1.append(((k - 1, 2), (k, 0)))
            glue2.append(((k - 2, 2), (k, 1)))
        if any(min(np.linalg.norm(t[i] - t[(i + 1) % 3]) for i in range(3)) < 0.3 * size for t in tris):
            continue
        profiles = [[_profile(rng, amp) for _ in range(3)] for _ in tris]
        for (pa, ea), (pb, eb) in glue1 + glue2:
            f = profiles[pa][ea]
            profiles[pb][eb] = (lambda f: (lambda s: -f(1 - s)))(f)
        local = [_wavy_polygon(t, pr, n_sub) for t, pr in zip(tris, profiles)]
        shapes, ok = [], True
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
            if arr == 1:
                th = rng.uniform(0, 2 * math.pi)
                Rm = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
                out = out @ Rm.T + [2 * size, 0.0]
            shapes.append({"name": f"exact{K}_{seed}_{'ab'[arr]}", "outline": Polygon(out).simplify(1e-6).exterior.coords[:-1],
                           "holes": []})
        if ok:
            for s in shapes:
                pts = np.array(s["outline"])
                if not Polygon(pts).exterior.is_ccw:
                    pts = pts[::-1]
                s["outline"] = pts
            return shapes[0], shapes[1], local
    raise RuntimeError("could not construct a non-overlapping exact pair")
