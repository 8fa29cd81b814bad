"""From optimised geometry to pieces and placements (CONTRACTS §4), and checks of the result.

Piece outlines come from the edge vectors of their boundary intervals in arrangement 0's
frame.  Each arrangement places piece k by p -> R(angle)·M(p) + offset; the offsets are
the least-squares fit of: adjacent intervals meeting end to end (weighted high) and
external intervals' ends lying on the target's boundary points they reconstruct.
"""
import math

import numpy as np
from shapely import make_valid
from shapely.geometry import Polygon
from shapely.ops import unary_union

from host.dissect.approx.model import mirrored, theta_index
from host.dissect.approx.optimize import _apply, _unpack, form_rows
from host.pieces import zero_width_at


def _rot(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def _beta_edges(problem, node, T, x, b, alpha):
    """Edge vectors (normalised units) of dissection interval b in arrangement alpha, in that arrangement's order."""
    E, ang, G, t = _unpack(x, T)
    c = node["betas"][b][0]
    L = problem["constraints"][c]["len"] * T["scale"]
    form = node["form"][b][alpha]
    rows = form_rows(form, T["offs"][c], L)
    row = np.array([r for r, _ in rows], int)
    sign = np.array([s for _, s in rows])
    mir = np.full(len(row), form[1], bool)
    coef = np.array(list(form[2]) + [0] * (T["n_ang"] - problem["n_theta"]), float)
    C = np.tile(coef, (len(row), 1))
    bvec, _ = _apply(E, ang, row, sign, mir, C)
    return bvec


def piece_geometry(problem, node, T, x):
    """Per piece: local vertices (arrangement-0 frame, first vertex at 0) and each interval's local start/end index."""
    out = []
    for k, plist in enumerate(node["pieces"]):
        verts, spans, p = [], {}, np.zeros(2)
        for b in plist:
            ev = _beta_edges(problem, node, T, x, b, 0)
            start = len(verts)
            for e in ev:
                verts.append(p.copy())
                p = p + e
            spans[b] = (start, len(verts))  # end index is the next interval's start (cyclic)
        out.append({"verts": np.array(verts), "spans": spans})
    return out


def place(problem, node, T, x, target_points, h):
    """Offsets per piece per arrangement (mm) by least squares; returns pieces and placements."""
    E, ang, G, t = _unpack(x, T)
    geo = piece_geometry(problem, node, T, x)
    K = len(node["pieces"])
    ivs = problem["intervals"]
    placements = []
    for alpha in range(problem["A"]):
        theta = [0.0 if alpha == 0 else float(ang[theta_index(K, k, alpha)]) for k in range(K)]
        mir = [mirrored(node, k, alpha) for k in range(K)]

        def X(k, p):
            q = np.array(p, float)
            if mir[k]:
                q = q * [-1.0, 1.0]
            return _rot(theta[k]) @ q

        def ends(b):
            k = node["betas"][b][1]
            g = geo[k]
            n = len(g["verts"])
            s, e = g["spans"][b]
            ps, pe = g["verts"][s], g["verts"][e % n]
            if mir[k]:
                ps, pe = pe, ps  # a mirrored piece runs the other way round
            return k, X(k, ps) * h, X(k, pe) * h

        rows, rhs, wts = [], [], []
        n_a = len(target_points[alpha])
        for b in range(len(node["betas"])):
            cn = node["conn"][b][alpha]
            k, ps, pe = ends(b)
            if cn[0] == "e":
                iv = ivs[cn[1]]
                s = iv["start"] * T["scale"]
                L = iv["len"] * T["scale"]
                for loc, tp in ((ps, target_points[alpha][s % n_a]), (pe, target_points[alpha][(s + L) % n_a])):
                    rows.append({k: 1.0})
                    rhs.append(tp - loc)
                    wts.append(1.0)
            elif cn[1] > b:
                k2, qs, qe = ends(cn[1])
                for loc1, loc2 in ((ps, qe), (pe, qs)):
                    rows.append({k: 1.0, k2: -1.0})
                    rhs.append(loc2 - loc1)
                    wts.append(30.0)
        A = np.zeros((len(rows), K))
        for i, r in enumerate(rows):
            for k, v in r.items():
                A[i, k] = v * wts[i]
        B = np.array(rhs) * np.array(wts)[:, None]
        off, *_ = np.linalg.lstsq(A, B, rcond=None)
        placements.append([{"theta": theta[k], "mirrored": bool(mir[k]), "origin": off[k]} for k in range(K)])
    pieces = []
    for k, g in enumerate(geo):
        verts = g["verts"] * h
        c = np.array(Polygon(verts).centroid.coords[0]) if len(verts) >= 3 and Polygon(verts).area > 0 else verts.mean(0)
        pieces.append({"local": verts - c, "centroid": c})
    arrangements = []
    for alpha in range(problem["A"]):
        pl = []
        for k in range(K):
            P = placements[alpha][k]
            cen = pieces[k]["centroid"] * ([-1.0, 1.0] if P["mirrored"] else [1.0, 1.0])
            offset = P["origin"] + _rot(P["theta"]) @ cen
            pl.append({"piece": k, "angle_deg": math.degrees(P["theta"]), "offset": offset, "mirrored": P["mirrored"]})
        arrangements.append(pl)
    return pieces, arrangements


def placed_polygon(local, placement):
    q = np.asarray(local, float)
    if placement["mirrored"]:
        q = q * [-1.0, 1.0]
    return q @ _rot(math.radians(placement["angle_deg"])).T + np.asarray(placement["offset"], float)


def cleaned_polygon(poly):
    """The polygon's area as a valid geometry: buffer(0), or make_valid where GEOS's buffer(0) of a
    self-overlapping piece is itself invalid (seen on a 3 × 2 ↔ square leaf: a MultiPolygon whose
    union raised 'unable to assign free hole to a shell' and ended the search)."""
    out = poly.buffer(0)
    return out if out.is_valid else make_valid(poly)


MAX_OVERLAP = 0.02  # of a target's area: the most the placed pieces of one arrangement may overlap


def tiles(simple, report):
    """Whether an arrangement_report is a tiling: every piece simple, no arrangement overlapping more than
    MAX_OVERLAP."""
    return simple and all(q["overlap_fraction"] <= MAX_OVERLAP for q in report)


def _simple(outline):
    """A simple polygon of area with no part of no width: a sliver piece (two intervals out and back, area 1e-14) and
    a spike had passed, a T ↔ square at K = 3 had been written as its 2-piece answer plus a sliver and a spike."""
    poly = Polygon(outline)
    return poly.is_valid and poly.area > 0 and zero_width_at(poly) is None


def arrangement_report(pieces, arrangements, target_outlines):
    """IoU with each target, overlap area fraction, and whether every piece is a simple polygon."""
    simple = all(_simple(p["local"]) for p in pieces)
    stats = []
    for alpha, pl in enumerate(arrangements):
        polys = [cleaned_polygon(Polygon(placed_polygon(pieces[p["piece"]]["local"], p))) for p in pl]
        union = unary_union(polys)
        tgt = Polygon(target_outlines[alpha]).buffer(0)
        inter = union.intersection(tgt).area
        iou = inter / max(union.union(tgt).area, 1e-12)
        overlap = (sum(p.area for p in polys) - union.area) / max(tgt.area, 1e-12)
        stats.append({"iou": float(iou), "overlap_fraction": float(max(overlap, 0.0))})
    return simple, stats


def min_width_ok(pieces, width):
    """No sliver thinner than `width`: eroding by width/2 keeps each piece one non-empty part."""
    if width <= 0:
        return True
    for p in pieces:
        poly = Polygon(p["local"]).buffer(0)
        er = poly.buffer(-width / 2)
        if er.is_empty or er.geom_type != "Polygon":
            return False
        opened = er.buffer(width / 2)
        if poly.difference(opened.buffer(1e-9)).area > 0.05 * poly.area:
            return False
    return True
