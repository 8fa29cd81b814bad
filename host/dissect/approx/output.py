"""Writing an approximate dissection: the JSON, its pictures, edit suggestions and kerf.pieces/1."""
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union

from host import draw
from host.dissect.approx.assemble import cleaned_polygon, placed_polygon
from host.fileio import json_text, write_files
from host.pieces import piece, pieces_doc


def arrangement_panels(doc):
    """One panel per arrangement; piece k has the same colour in every panel."""
    cols = draw.palette(len(doc["pieces"]))
    local = {p["id"]: np.asarray(p["outline"], float) for p in doc["pieces"]}
    panels = []
    for arr in doc["arrangements"]:
        tgt = doc["targets"][arr["target"]]["outline"]
        panel = [draw.Shape(tgt, fill=None, stroke=(150, 150, 150), closed=True)]
        for pl in arr["placements"]:
            pts = placed_polygon(local[pl["piece"]], pl)
            panel.append(draw.Shape(pts.tolist(), fill=cols[pl["piece"]], label=str(pl["piece"])))
        panels.append(panel)
    return panels


def suggestion_panels(doc):
    """§7 edit suggestions: each input shape with the reconstructed boundary drawn over it in red."""
    local = {p["id"]: np.asarray(p["outline"], float) for p in doc["pieces"]}
    panels = []
    for arr in doc["arrangements"]:
        tgt = doc["targets"][arr["target"]]["outline"]
        union = unary_union([cleaned_polygon(Polygon(placed_polygon(local[pl["piece"]], pl))) for pl in arr["placements"]])
        rings = [g.exterior.coords for g in getattr(union, "geoms", [union]) if g.geom_type == "Polygon"]
        panel = [draw.Shape(tgt, fill=(225, 225, 225), stroke=(90, 90, 90))]
        panel += [draw.Shape([list(c) for c in r], fill=None, stroke=(220, 0, 0), stroke_width=2.0, closed=True)
                  for r in rings]
        panels.append(panel)
    return panels


def output_paths(out, pieces_out=None, pictures=True):
    """Every file write_outputs writes (checked before the search: host.fileio.check_outputs)."""
    pics = [out.with_suffix(".svg"), out.with_suffix(".png"), out.with_name(out.stem + ".suggestions.svg")]
    return [out, pieces_out, *(pics if pictures else [])]


def write_outputs(doc, out, pieces_out=None, pictures=True):
    """The dissection, its pieces and pictures, all or nothing."""
    out = Path(out)
    files = {out: json_text(doc)}
    if pieces_out:
        pdoc = pieces_doc([piece(f"p{p['id']}", p["outline"], label=f"A{p['id']}") for p in doc["pieces"]])
        files[Path(pieces_out)] = json_text(pdoc)
    if pictures:
        svg, png, suggestions = output_paths(out)[2:]
        titles = [doc["targets"][a["target"]]["name"] for a in doc["arrangements"]]
        panels = arrangement_panels(doc)
        files[svg] = draw.svg(panels, titles=titles)
        files[png] = draw.png(panels, titles=titles)
        files[suggestions] = draw.svg(suggestion_panels(doc), titles=titles)
    write_files(files)
