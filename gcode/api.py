"""`make_job`: pieces file + profile -> G-code file, job sidecar (kerf.job/1), previews.

The pipeline, each step a function on plain data:
  read_parts -> nest -> place (machine coordinates) -> part_contours -> order_contours
  -> program_moves -> render (+ estimate_seconds, preview)
Everything is computed in memory first and written at the end, each file atomically, so
a failure leaves no output behind.
"""
import contextlib
from pathlib import Path

from host.errors import InputError
from host.fileio import check_outputs, json_text, write_files
from gcode.emit import cut_and_travel_lengths, framing_moves, program_moves, render
from gcode.estimate import estimate_seconds
from gcode.geometry import transform_points
from gcode.inputs import read_parts
from gcode.nest import nest, utilisation
from gcode.profile import resolve_profile
from gcode.toolpath import part_contours
from gcode.travel import order_contours

JOB_FORMAT = "kerf.job/1"


def sheet_files(out_nc, k):
    """(G-code path, job path) of sheet k (0-based): JOB.nc / JOB.job.json, then JOB-sheet2.nc, ..."""
    out_nc = Path(out_nc)
    stem = out_nc.name[:-len(out_nc.suffix)] if out_nc.suffix else out_nc.name
    if k > 0:
        stem = f"{stem}-sheet{k + 1}"
    nc = out_nc.with_name(stem + (out_nc.suffix or ".nc"))
    return nc, nc.with_name(stem + ".job.json")


def sheet_override(sheet):
    if sheet is None:
        return {}
    allowed = {"width", "height", "thickness", "origin", "material"}
    bad = set(sheet) - allowed
    if bad:
        raise InputError(None, "sheet", f"unknown sheet field(s) {', '.join(sorted(bad))}")
    return {"sheet": dict(sheet)}


def check_sheet_on_bed(profile):
    sh, bed = profile["sheet"], profile["machine"]["bed_mm"]
    ox, oy = sh["origin"]
    if ox < 0 or oy < 0 or ox + sh["width"] > bed[0] + 1e-9 or oy + sh["height"] > bed[1] + 1e-9:
        raise InputError(profile["source"], "[sheet]", f"the {sh['width']:g} x {sh['height']:g} mm sheet at "
                         f"({ox:g}, {oy:g}) does not lie on the {bed[0]:g} x {bed[1]:g} mm bed")


def placed_parts(parts, placements, origin):
    """Placed parts in machine coordinates: {"piece", "label", "outline", "holes", "engrave", ...}."""
    out = []
    for pl in placements:
        p = parts[pl["part"]]
        off = (pl["offset"][0] + origin[0], pl["offset"][1] + origin[1])
        tr = lambda pts: transform_points(pts, pl["angle_deg"], off).round(6).tolist()  # noqa: E731
        out.append({"piece": p["id"], "label": p.get("label"), "outline": tr(p["outline"]),
                    "holes": [tr(h) for h in p.get("holes") or []], "engrave": [tr(e) for e in p.get("engrave") or []],
                    "angle_deg": pl["angle_deg"], "offset": [round(off[0], 6), round(off[1], 6)]})
    return out


def containment_depth(placed):
    """{piece: number of other placed parts it lies inside (in a hole of)}: those are cut first."""
    import shapely
    from shapely.geometry import Polygon

    shells = [Polygon(p["outline"]) for p in placed]
    points = [s.representative_point() for s in shells]
    inside, outer = shapely.STRtree(shells).query(points, predicate="within")
    depth = {p["piece"]: 0 for p in placed}
    for i, j in zip(inside, outer):
        if i != j:
            depth[placed[i]["piece"]] += 1
    return depth


def header_lines(profile, sheet_k, n_sheets, n_pieces, seconds, cut, travel, compensated, source):
    mat, tool, sh = profile["material"], profile["tool"], profile["sheet"]
    power = (f"S{mat['power_s']:g} of {tool['max_s']:g} ({mat['power_pct']:g} %), F{mat['feed_mm_min']:g}, "
             f"{mat['passes']} pass(es)" if tool["kind"] == "laser" else
             f"{mat['rpm']:g} rpm, F{mat['feed_mm_min']:g}, plunge F{mat['plunge_mm_min']:g}, "
             f"depths {', '.join(f'{d:g}' for d in mat['pass_depths_mm'])} mm")
    return [
        "kerf gcode job",
        f"source: {Path(source).name}",
        f"profile: {profile['name']} (dialect {profile['dialect']}, {profile.get('units', 'mm')}, {tool['kind']})",
        f"material: {mat['name']}: {power}; air assist {'on' if mat.get('air_assist') else 'off'}",
        f"sheet {sheet_k + 1} of {n_sheets}: {sh['width']:g} x {sh['height']:g} x {sh['thickness']:g} mm at "
        f"({sh['origin'][0]:g}, {sh['origin'][1]:g}); {n_pieces} pieces",
        f"kerf: {tool['kerf_mm']:g} mm, " + ("compensated (outlines outward, holes inward)" if compensated
                                          else "NOT compensated (cut on the nominal outline)"),
        f"estimated time: {seconds:.1f} s ({seconds / 60:.1f} min); cut {cut:.1f} mm; rapid travel {travel:.1f} mm",
    ]


def build_sheet(parts, sheet_placements, profile, kerf, source, sheet_k, n_sheets, compensated):
    """Everything about one sheet: G-code text, job doc, contours, moves, figures."""
    sh = profile["sheet"]
    placed = placed_parts(parts, sheet_placements, sh["origin"])
    contours = [c for p in placed for c in part_contours(p, kerf, profile["cam"], profile["tool"]["kind"])]
    ordered = order_contours(contours, start=(0.0, 0.0), depth=containment_depth(placed))
    body = program_moves(ordered, profile, float(sh["thickness"]))
    seconds = estimate_seconds(body, profile)
    cut, travel = cut_and_travel_lengths(body)
    header = header_lines(profile, sheet_k, n_sheets, len(placed), seconds, cut, travel, compensated, source)
    moves = [("comment", h) for h in header] + body
    text = render(moves, profile)
    job = {"format": JOB_FORMAT, "gcode": None, "profile": profile,
           "sheet": {"width": sh["width"], "height": sh["height"], "thickness": sh["thickness"],
                     "origin": list(sh["origin"]), "material": profile["material"]["name"],
                     "index": sheet_k, "count": n_sheets},
           "placements": [{"piece": p["piece"], "label": p["label"], "outline": p["outline"], "holes": p["holes"],
                           "engrave": p["engrave"], "angle_deg": p["angle_deg"], "offset": p["offset"]}
                          for p in placed],
           "compensation_mm": kerf / 2.0,
           "stats": {"estimated_s": round(seconds, 2), "cut_mm": round(cut, 2), "travel_mm": round(travel, 2),
                     "contours": len(contours)},
           "source": str(source)}
    return {"text": text, "job": job, "contours": ordered, "moves": moves, "placed": placed}


@contextlib.contextmanager
def pieces_named(pieces_path):
    """A piece the nesting or the toolpaths refuse ("piece p0: is 1000 x 1000 mm, larger than …") is named with the
    file it came from: the rooms below read parts, not files."""
    try:
        yield
    except InputError as e:
        if e.file is None and str(e.place or "").startswith("piece "):
            raise InputError(pieces_path, e.place, e.problem) from None
        raise


def make_job(pieces_path, profile, out_nc, *, sheet=None, compensate=True, material=None, cell_size=None,
             repair=False, nest_method="nfp", seed=0, preview=True, frame=False, overrides=None):
    """Nest the pieces of `pieces_path` and write `out_nc`, its `.job.json` sidecar (and previews).

    profile: a shipped profile name or a TOML path.  sheet: {"width", "height", "thickness",
    "origin", "material"} overriding the profile's sheet.  compensate=False cuts on the nominal
    outline (the job's `compensation_mm` is then 0; `profile.tool.kerf_mm` stays the real kerf).
    With several sheets, sheet k (k >= 2) goes to JOB-sheetK.nc / JOB-sheetK.job.json.
    Returns the job document of the first sheet, with `sheets` listing every sheet's files."""
    ov = {**(overrides or {})}
    for table, values in sheet_override(sheet).items():
        ov.setdefault(table, {}).update(values)
    prof = resolve_profile(profile, material=material, overrides=ov)
    check_sheet_on_bed(prof)
    parts = read_parts(pieces_path, cell_size=cell_size, repair=repair,
                       tolerance=float(prof["cam"]["flatten_tolerance_mm"]))
    kerf = float(prof["tool"]["kerf_mm"]) if compensate else 0.0
    with pieces_named(pieces_path):
        placements = nest(parts, prof["sheet"], {**prof["cam"], "kerf_mm": prof["tool"]["kerf_mm"]},
                          prof["machine"]["bed_mm"], method=nest_method, seed=seed)
        util = utilisation(placements, parts, prof["sheet"])
        n_sheets = util["sheets"]
        sheets = []
        for k in range(n_sheets):
            mine = [pl for pl in placements if pl["sheet"] == k]
            sheets.append(build_sheet(parts, mine, prof, kerf, pieces_path, k, n_sheets, compensate))
    files = [sheet_files(out_nc, k) for k in range(n_sheets)]
    for k, s in enumerate(sheets):
        s["job"]["gcode"] = files[k][0].name
        s["job"]["stats"]["utilisation"] = util
        s["job"]["sheets"] = [{"gcode": nc.name, "job": jb.name} for nc, jb in files]
    outputs = []
    for (nc, jb), s in zip(files, sheets):
        outputs.append((nc, s["text"]))
        outputs.append((jb, json_text(s["job"])))
        if preview:
            from gcode.preview import preview_png, preview_svg
            outputs.append((nc.with_name(nc.stem + ".preview.svg"), preview_svg(s, prof)))
            outputs.append((nc.with_name(nc.stem + ".preview.png"), preview_png(s, prof)))
        if frame:
            bounds = _job_bounds(s["contours"])
            outputs.append((nc.with_name(nc.stem + ".frame.nc"), render(framing_moves(bounds, prof), prof)))
    check_outputs([path for path, _ in outputs], inputs=[pieces_path, prof["source"]])
    write_files(dict(outputs))
    return sheets[0]["job"]


def _job_bounds(contours):
    """(x0, y0, x1, y1) of every tool-centre path of a sheet (what the framing program traces)."""
    import numpy as np
    pts = np.vstack([c["path"] for c in contours])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

