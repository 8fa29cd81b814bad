"""Reading kerf.planar-design/1 (CONTRACTS §4b) into pieces, and generating designs from a mesh alone
(orthogonal grid slices, radial slices)."""
import math
from pathlib import Path

import numpy as np

from host.errors import InputError
from host.fileio import finite_number, read_format
from host.planar.geometry import (make_piece, piece_outline_3d, plane_frame, recentre, section_piece, to_2d,
                                  unit)

FORMAT = "kerf.planar-design/1"


def load_mesh(path, design_file=None, place="volume"):
    import trimesh

    p = Path(path)
    if not p.exists():
        raise InputError(design_file or p, place, f"mesh file {str(path)!r} not found")
    try:
        mesh = trimesh.load(str(p), force="mesh")
    except Exception as e:  # trimesh raises many kinds for unreadable files
        raise InputError(design_file or p, place, f"cannot read mesh {p.name}: {e}") from None
    if not hasattr(mesh, "faces") or len(mesh.faces) == 0:
        raise InputError(design_file or p, place, f"mesh {p.name} has no triangles")
    return mesh


def _vec3(v, path, place):
    if not isinstance(v, list) or len(v) != 3:
        raise InputError(path, place, "expected three numbers [x, y, z]")
    return np.array([finite_number(x, path, place) for x in v], float)


def _positive(doc, key, path, default=None, lo=0.0, hi=None, strict=True):
    v = doc.get(key, default)
    if v is None:
        raise InputError(path, key, "missing")
    v = finite_number(v, path, key)
    if (v <= lo if strict else v < lo) or (hi is not None and v >= hi):
        rng = f"> {lo}" if strict else f">= {lo}"
        raise InputError(path, key, f"{v} out of range (must be {rng}" + (f" and < {hi})" if hi is not None else ")"))
    return v


MAX_WEIGHT = 1e6


def _weight(pl, path, where):
    w = finite_number(pl.get("weight", 1.0), path, f"{where}.weight")
    if w <= 0:
        raise InputError(path, f"{where}.weight", f"expected a positive number, got {w:g}")
    if w > MAX_WEIGHT:  # weights are relative; 1e300 overflowed the objective and ended as "no feasible assembly"
        raise InputError(path, f"{where}.weight", f"expected at most {MAX_WEIGHT:g}, got {w:g}")
    return w


def _check_thickness(sigma, pieces, path):
    """Refuse a thickness not smaller than the design: every slit is a thickness wide, so slits as wide as the
    pieces cut them away entirely (thickness 1e6 gave stencils with million-millimetre slits and no error)."""
    extent = max(max(np.ptp(np.asarray(p["poly"].exterior.coords), axis=0)) for p in pieces)
    if sigma >= extent:
        raise InputError(path, "thickness", f"{sigma:g} mm is not smaller than the design ({extent:.3g} mm across): "
                         "its slits would be wider than the pieces")


def _coincide(a, b, tol=1e-6):
    """Whether two pieces lie in one plane and overlap there.  Coplanar pieces that do not overlap (two separate
    outlines in one plane) are allowed; overlapping ones are one piece twice, and slit into each other everywhere."""
    if np.linalg.norm(np.cross(a["normal"], b["normal"])) > tol or abs((b["point"] - a["point"]) @ a["normal"]) > tol:
        return False
    from shapely.geometry import Polygon

    b_in_a = Polygon(to_2d(a, piece_outline_3d(b)))
    return b_in_a.is_valid and b_in_a.intersection(a["poly"]).area > tol * a["poly"].area


def _check_distinct_planes(pieces, path):
    for j, b in enumerate(pieces):
        for i, a in enumerate(pieces[:j]):
            if _coincide(a, b):
                raise InputError(path, f"planes[{i}] and planes[{j}]", "the two planes coincide (same plane, "
                                 "overlapping pieces): give each plane once")


def read_design(path):
    """The design as plain data: thickness σ, t_α (radians), the volume mesh (or None) and pieces."""
    path = Path(path)
    doc = read_format(path, "kerf.planar-design")
    if doc.get("units", "mm") != "mm":
        raise InputError(path, "units", f"unsupported units {doc.get('units')!r} (expected 'mm')")
    sigma = _positive(doc, "thickness", path)
    t_alpha_deg = _positive(doc, "max_cut_angle_deg", path, default=0.0, lo=0.0, hi=90.0, strict=False)
    mesh = None
    if doc.get("volume") is not None:
        if not isinstance(doc["volume"], str):
            raise InputError(path, "volume", "expected a mesh file name")
        mesh = load_mesh(path.parent / doc["volume"], path)
    planes = doc.get("planes")
    if not isinstance(planes, list) or not planes:
        raise InputError(path, "planes", "a design needs at least one plane")
    pieces, weights, fixed = [], [], []
    for k, pl in enumerate(planes):
        where = f"planes[{k}]"
        if not isinstance(pl, dict):
            raise InputError(path, where, "expected an object with normal and point")
        if "normal" not in pl or "point" not in pl:
            raise InputError(path, where, "needs 'normal' and 'point'")
        n = _vec3(pl["normal"], path, f"{where}.normal")
        n = n / max(1.0, float(np.abs(n).max()))  # a direction: [1e308, 1e308, 0] had overflowed to "misses the volume"
        if np.linalg.norm(n) < 1e-9:
            raise InputError(path, f"{where}.normal", "degenerate normal (zero length)")
        c = _vec3(pl["point"], path, f"{where}.point")
        w = _weight(pl, path, where)
        if not isinstance(pl.get("fixed", False), bool):
            raise InputError(path, f"{where}.fixed", "expected true or false")
        piece = plane_piece(f"p{k}", n, c, pl.get("outline"), mesh, path, where)
        pieces.append(piece)
        weights.append(w)
        fixed.append(pl.get("fixed", False))
    _check_thickness(sigma, pieces, path)
    _check_distinct_planes(pieces, path)
    return {"thickness": sigma, "t_alpha": math.radians(t_alpha_deg), "max_cut_angle_deg": t_alpha_deg,
            "mesh": mesh, "pieces": pieces, "weights": weights, "fixed": fixed, "path": path}


def plane_piece(pid, n, c, outline, mesh, path, where):
    """One piece from a plane: its explicit outline, else its section with the volume."""
    n = unit(n)
    if outline is not None:
        from shapely.geometry import Polygon

        if not isinstance(outline, list):
            raise InputError(path, f"{where}.outline", "expected a list of [x, y, z] points")
        pts = np.array([_vec3(p, path, f"{where}.outline[{k}]") for k, p in enumerate(outline)], float).reshape(-1, 3)
        if len(pts) < 3:
            raise InputError(path, f"{where}.outline", "needs at least 3 points [x, y, z]")
        piece = make_piece(pid, n, c)
        off = np.abs((pts - c) @ n).max()
        scale = max(np.ptp(pts, axis=0).max(), 1e-9)
        if off > 1e-3 * scale + 1e-6:
            raise InputError(path, f"{where}.outline", f"outline is not on the plane (off by {off:.3g} mm)")
        poly = Polygon(to_2d(piece, pts))
        if not poly.is_valid or poly.area <= 0:
            raise InputError(path, f"{where}.outline", "outline is not a simple polygon")
        piece["poly"] = poly
        piece["from_volume"] = False
        return recentre(piece)
    if mesh is None:
        raise InputError(path, where, "no outline and no volume to cut it from")
    piece = section_piece(pid, mesh, n, c)
    if piece is None:
        raise InputError(path, where, "plane misses the volume (no section)")
    piece["from_volume"] = True
    return piece


# ---------- generators ----------

def grid_planes(mesh, counts=(3, 3, 3)):
    """Orthogonal slices: counts[a] evenly spaced planes normal to world axis a, inside the mesh's bounds."""
    lo, hi = mesh.bounds
    planes = []
    for axis, k in enumerate(counts):
        for i in range(int(k)):
            n = np.eye(3)[axis]
            p = (lo + hi) / 2
            p = p.copy()
            p[axis] = lo[axis] + (hi[axis] - lo[axis]) * (i + 1) / (k + 1)
            planes.append({"normal": n.tolist(), "point": p.tolist(), "weight": 1.0})
    return planes


def radial_planes(mesh, spokes=4, rings=2, axis=2):
    """Radial slices: `spokes` planes through the mesh's axis (world axis `axis` through the bounds'
    centre) at even angles over 180°, plus `rings` slices normal to the axis."""
    lo, hi = mesh.bounds
    centre = (lo + hi) / 2
    a = np.eye(3)[axis]
    u, v = plane_frame(a)
    planes = []
    for i in range(int(spokes)):
        th = math.pi * i / spokes
        n = math.cos(th) * u + math.sin(th) * v
        planes.append({"normal": n.tolist(), "point": centre.tolist(), "weight": 1.0})
    for i in range(int(rings)):
        p = centre.copy()
        p[axis] = lo[axis] + (hi[axis] - lo[axis]) * (i + 1) / (rings + 1)
        planes.append({"normal": a.tolist(), "point": p.tolist(), "weight": 1.0})
    return planes


def design_doc(planes, volume, thickness, max_cut_angle_deg):
    return {"format": FORMAT, "units": "mm", "thickness": float(thickness), "max_cut_angle_deg": float(max_cut_angle_deg),
            "volume": volume, "planes": planes}
