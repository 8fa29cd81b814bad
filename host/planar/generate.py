"""Designs from a mesh alone: `kerf planar --generate grid|radial MESH` writes design.json first."""
import json
import math
import os
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon

from host.errors import InputError
from host.fileio import json_text
from host.planar.design import design_doc, grid_planes, load_mesh, radial_planes
from host.planar.geometry import make_piece, section_polygons, to_3d

# the most planes a generated design may have: every pair is tested for a slit and the orientation solve grows with
# their square (--counts 1000,1000,0 had run for minutes, and no one assembles 2 000 pieces)
MAX_PLANES = 64


def spoke_outline(mesh, plane, hub, axis=2):
    """A radial spoke: the plane's section kept only farther than `hub` from the axis, on the side of
    the spoke's radial direction (spokes meet the rings, not each other)."""
    n = np.asarray(plane["normal"], float)
    piece = make_piece("s", n, plane["point"])
    a = np.eye(3)[axis]
    radial = np.cross(a, n)
    polys = section_polygons(mesh, piece["point"], n, piece["u"], piece["v"])
    if not polys:
        return None
    r2 = np.array([radial @ piece["u"], radial @ piece["v"]])
    t2 = np.array([-r2[1], r2[0]])
    big = 1e6
    half = Polygon([hub * r2 - big * t2, hub * r2 + big * t2, big * r2 + big * t2, big * r2 - big * t2])
    parts = [p.intersection(half) for p in polys]
    parts = [q for p in parts for q in getattr(p, "geoms", [p]) if q.geom_type == "Polygon" and q.area > 0]
    if not parts:
        return None
    best = max(parts, key=lambda p: p.area)
    return to_3d(piece, np.asarray(best.exterior.coords)[:-1]).tolist()


def generated_design(args, tmp, out):
    mesh_path = Path(args.design)
    mesh = load_mesh(mesh_path, mesh_path, place="mesh")
    if args.thickness <= 0:
        raise InputError(None, "--thickness", "must be > 0")
    if not 0 <= args.max_cut_angle < 90:
        raise InputError(None, "--max-cut-angle", "must be in [0, 90)")
    if args.generate == "grid":
        try:
            counts = [int(c) for c in args.counts.split(",")]
        except ValueError:
            raise InputError(None, "--counts", f"expected three integers like 4,4,0, got {args.counts!r}") from None
        if len(counts) != 3 or min(counts) < 0 or sum(counts) < 2 or sum(counts) > MAX_PLANES:
            raise InputError(None, "--counts", f"expected three non-negative integers with 2 to {MAX_PLANES} slices "
                             f"in all, got {args.counts!r}")
        planes = grid_planes(mesh, counts)
    else:
        if args.spokes < 2 or args.rings < 1 or args.spokes + args.rings > MAX_PLANES:
            raise InputError(None, "--spokes/--rings", f"need at least 2 spokes and 1 ring, at most {MAX_PLANES} "
                             "pieces in all")
        lo, hi = mesh.bounds
        hub = args.hub if args.hub is not None else 0.12 * float(min(hi[0] - lo[0], hi[1] - lo[1]))
        planes = radial_planes(mesh, 0, args.rings)
        spokes = []
        centre = (lo + hi) / 2
        for k in range(args.spokes):
            th = 2 * math.pi * k / args.spokes
            radial = np.array([math.cos(th), math.sin(th), 0.0])
            n = np.cross([0, 0, 1.0], radial)
            pl = {"normal": n.tolist(), "point": centre.tolist(), "weight": 1.0}
            outline = spoke_outline(mesh, pl, hub)
            if outline is not None:
                pl["outline"] = outline
                spokes.append(pl)
        planes = spokes + planes
    rel = os.path.relpath(mesh_path.resolve(), out.resolve())
    doc = design_doc(planes, rel, args.thickness, args.max_cut_angle)
    # the design refers to the mesh relative to OUTDIR; read it from there (it is written with the rest)
    path = tmp / "design.json"
    path.write_text(json_text(doc))
    doc_for_read = dict(doc, volume=str(mesh_path.resolve()))
    read_path = tmp / ".design-read.json"
    read_path.write_text(json.dumps(doc_for_read))
    return read_path
