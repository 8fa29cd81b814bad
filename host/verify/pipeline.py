"""The verification pipeline: photograph + camera profile + job -> kerf.report/1.

photograph ─ bed markers ─► homography ─► ortho view (bed mm) ─► local levels ─►
material regions ─► sub-pixel outlines ─► match to the job's pieces ─► align ─►
deviations, area error, places ─► pass / fail per piece.

The verifier sees only the photograph, the camera profile and the job.
"""
import cv2
import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment

from hil_sim.camera import MARKER_PLATE_MARGIN_MM, intrinsics
from host.errors import InputError
from host.verify import markers, measure, rectify, segment
from host.verify.job import check_job, kerf_of, tolerances_of
from host.verify.profile import check_camera

ORTHO_MM_PER_PX = 0.1
AREA_MATCH_RANGE = (0.6, 1.4)
SHEET_AREA_FACTOR = 1.5
BRIDGE_STEP_MM = 0.2
SEPARATION_LEVEL = 0.8
MAX_VIEW_PER_PHOTO_PX = 4     # ortho view pixels per photograph pixel, at most


def to_gray(image, image_name):
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY)
    if img.ndim != 2:
        raise InputError(image_name, None, f"not a grey or colour image (array shape {img.shape})")
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    return img


def check_size(gray, camera_doc, image_name, camera_name):
    _, _, (w, h) = intrinsics(camera_doc)
    if gray.shape != (h, w):
        raise InputError(camera_name, "image_size", f"profile is for {w}x{h} images but {image_name} is "
                         f"{gray.shape[1]}x{gray.shape[0]}: a profile for another camera or resolution")


def view_area(camera_doc):
    """(x0, y0, x1, y1) bed mm of the ortho view: the bed markers' area and their plates."""
    c = np.array([p for m in camera_doc["markers"]["bed"] for p in m["corners_mm"]], np.float64)
    m = MARKER_PLATE_MARGIN_MM + 2.0
    return (float(c[:, 0].min() - m), float(c[:, 1].min() - m), float(c[:, 0].max() + m), float(c[:, 1].max() + m))


def view_grid(camera_doc, mm_per_px, camera_name="camera"):
    """The ortho view's grid; InputError when the markers spread so far that the view would hold
    many times the photograph's pixels: the photograph cannot resolve it, and it would not fit in memory."""
    x0, y0, x1, y1 = view_area(camera_doc)
    grid = rectify.grid_over(x0, y0, x1, y1, mm_per_px)
    _, _, (w, h) = intrinsics(camera_doc)
    if grid.rows * grid.cols > MAX_VIEW_PER_PHOTO_PX * w * h:
        raise InputError(camera_name, "markers.bed", f"the bed markers span {x1 - x0:.0f} x {y1 - y0:.0f} mm: too far "
                         f"apart for one {w}x{h} photograph to measure at {mm_per_px} mm per pixel")
    return grid


def blank_marker_plates(binary, camera_doc, grid):
    m = MARKER_PLATE_MARGIN_MM + 1.5
    for mk in camera_doc["markers"]["bed"]:
        c = np.asarray(mk["corners_mm"], np.float64)
        lo, hi = c.min(axis=0) - m, c.max(axis=0) + m
        quad = grid.to_px([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        cv2.fillPoly(binary, [np.round(quad).astype(np.int32)], 0)


def shape_signature(poly):
    """(area, perimeter, normalized second moment): cheap, stable under rotation and flip.

    (Higher Hu moments are avoided: for symmetric pieces they are ~0 and their logarithms
    are noise.)"""
    pts = np.asarray(poly.exterior.coords, np.float32)
    m = cv2.moments(pts)
    hu0 = (m["nu20"] + m["nu02"]) if m["m00"] else 0.0
    return np.array([poly.area, poly.length, hu0])


def match_components(placements, comps):
    """Hungarian assignment of job pieces to candidate regions by area, perimeter, second
    moment and distance from the nominal place (pieces settle near where they were cut).

    Returns {placement index: component index} and the sheet component indices."""
    nominal = [measure.nominal_polygon(p) for p in placements]
    areas = np.array([p.area for p in nominal])
    sheet = [k for k, c in enumerate(comps) if c["area_mm2"] > SHEET_AREA_FACTOR * areas.max()]
    cand = [k for k in range(len(comps)) if k not in sheet]
    if not cand:
        return {}, sheet
    cost = np.full((len(placements), len(cand)), 1e6)
    sig_n = [shape_signature(p) for p in nominal]
    for j, k in enumerate(cand):
        c = comps[k]
        sig_c = shape_signature(c["polygon"])
        for i, p in enumerate(nominal):
            ratio = c["area_mm2"] / areas[i]
            if not (AREA_MATCH_RANGE[0] <= ratio <= AREA_MATCH_RANGE[1]):
                continue
            rel = np.abs(sig_c / np.maximum(sig_n[i], 1e-12) - 1.0)
            dist = float(np.linalg.norm(np.array(c["centroid_mm"]) - np.array(p.centroid.coords[0])))
            cost[i, j] = 5.0 * float(rel.sum()) + dist / 50.0
    rows, cols = linear_sum_assignment(cost)
    return {int(i): cand[j] for i, j in zip(rows, cols) if cost[i, j] < 1e6}, sheet


def nominal_mask_fraction(binary, labels, poly, grid):
    """(fraction of light pixels inside poly, the most common light label there)."""
    ring = grid.to_px(np.asarray(poly.exterior.coords))
    x0, y0 = np.floor(ring.min(axis=0)).astype(int) - 1
    x1, y1 = np.ceil(ring.max(axis=0)).astype(int) + 2
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, binary.shape[1]), min(y1, binary.shape[0])
    if x1 <= x0 or y1 <= y0:
        return 0.0, 0
    mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillPoly(mask, [np.round(ring - [x0, y0]).astype(np.int32)], 1)
    for h in poly.interiors:
        cv2.fillPoly(mask, [np.round(grid.to_px(np.asarray(h.coords)) - [x0, y0]).astype(np.int32)], 0)
    inside = mask.astype(bool)
    if not inside.any():
        return 0.0, 0
    lab = labels[y0:y1, x0:x1][inside]
    light = lab[lab > 0]
    frac = float(binary[y0:y1, x0:x1][inside].mean())
    return frac, (int(np.bincount(light).argmax()) if len(light) else 0)


def bridges(binary, placement, kerf, grid):
    """Places along the middle of the kerf around a piece where material still joins it to the sheet."""
    poly = measure.nominal_polygon(placement)
    path = poly.buffer(kerf / 2.0, join_style="round").exterior
    pts = np.array([path.interpolate(d).coords[0] for d in np.arange(0, path.length, BRIDGE_STEP_MM)])
    px = np.round(grid.to_px(pts)).astype(int)
    ok = (px[:, 0] >= 0) & (px[:, 1] >= 0) & (px[:, 0] < binary.shape[1]) & (px[:, 1] < binary.shape[0])
    light = np.zeros(len(pts), bool)
    light[ok] = binary[px[ok, 1], px[ok, 0]] > 0
    devs = np.where(light, 1.0, 0.0)
    found = measure.places(pts, devs, 0.5, lambda p: p)
    # A single light sample is noise at a corner of the kerf; a bridge spans at least two.
    return [{"at_mm": f["at_mm"], "length_mm": f["length_mm"]} for f in found if f["length_mm"] >= BRIDGE_STEP_MM]


def check_job_matches(pieces, problems, placements, comps, job_name, image_name):
    """InputError when the photograph is not of this job: no piece of the job was found,
    and either nothing lies where its pieces should be or the cut regions seen are not its pieces."""
    if any(e["status"] in ("pass", "fail") for e in pieces):
        return
    smallest = min(measure.nominal_polygon(p).area for p in placements)
    unexplained = [p for p in problems if p["kind"] == "unexpected-fragment" and p["area_mm2"] >= max(10.0, 0.02 * smallest)]
    if all(e["status"] == "missing" for e in pieces) or unexplained:
        areas = ", ".join(f"{c['area_mm2']:.0f}" for c in comps[:8]) or "none"
        raise InputError(job_name, "placements", f"does not match {image_name}: none of its {len(pieces)} pieces is "
                         f"in the image (material regions seen, mm²: {areas})")


def material_regions(ortho, camera_doc, grid):
    """Light regions of the ortho view with their sub-pixel outlines.

    Regions are separated at a higher level than edges are measured at: a piece that
    settled against the sheet leaves a gap narrower than the blur, whose valley does not
    reach halfway down but still parts the two.  Returns (regions, label image, binary at
    the edge level, level stats)."""
    (level, level_hi), levels = segment.level_field(ortho, valid=ortho > 0, fractions=(0.5, SEPARATION_LEVEL))
    binary = (ortho > level).astype(np.uint8)
    blank_marker_plates(binary, camera_doc, grid)
    cores = (ortho > level_hi).astype(np.uint8)
    blank_marker_plates(cores, camera_doc, grid)
    comps, labels = segment.components(cores, grid)
    out = []
    for c in comps:
        c["rings"] = segment.outline_of(c, labels, ortho, level, grid, valley_level=level_hi)
        if c["rings"]["outline"] is None or len(c["rings"]["outline"]) < 8:
            continue
        c["polygon"] = segment.polygon_of(c["rings"])
        if c["polygon"].is_empty:
            continue
        c["area_mm2"] = float(c["polygon"].area)      # the measured outline's area, not the core's pixel count
        c["centroid_mm"] = list(c["polygon"].centroid.coords[0])
        out.append(c)
    return out, labels, binary, levels


def unmatched_entry(placement, binary, labels, comps, sheet, kerf, grid):
    """Report entry and problem of a piece no region matched: not cut free, or missing."""
    label_of = {c["label"]: k for k, c in enumerate(comps)}
    frac, lab = nominal_mask_fraction(binary, labels, measure.nominal_polygon(placement), grid)
    not_free = frac > 0.8 and lab in label_of and label_of[lab] in sheet
    pid = placement["piece"]
    entry = {"piece": pid, "status": "not-free" if not_free else "missing", "hausdorff_mm": None,
             "mean_deviation_mm": None, "area_error_mm2": None}
    if not not_free:
        return entry, {"kind": "missing", "piece": pid, "message": f"piece {pid} was not found"}
    entry["bridges"] = bridges(binary, placement, kerf, grid)
    where = "; ".join(f"({b['at_mm'][0]:.1f}, {b['at_mm'][1]:.1f})" for b in entry["bridges"][:5])
    return entry, {"kind": "not-free", "piece": pid,
                   "message": f"piece {pid} is not cut free" + (f": still joined at {where} mm" if where else "")}


def leftovers(comps, matched, sheet, placements):
    """Regions that are neither pieces nor the sheet: (unexpected-fragment problems, hole-slug scrap)."""
    hole_slots = [shapely.Polygon(h) for p in placements for h in (p.get("holes") or [])]
    problems, scrap = [], []
    for k, c in enumerate(comps):
        if k in matched or k in sheet:
            continue
        at = [round(v, 2) for v in c["centroid_mm"]]
        centre = shapely.Point(c["centroid_mm"])
        if any(h.contains(centre) and c["polygon"].area < h.area for h in hole_slots):
            # The slug cut out of a piece's hole: expected scrap, where the hole was cut.
            scrap.append({"kind": "hole-slug", "at_mm": at, "area_mm2": round(c["area_mm2"], 2)})
            continue
        problems.append({"kind": "unexpected-fragment", "at_mm": at, "area_mm2": round(c["area_mm2"], 2),
                         "message": f"unexpected fragment of {c['area_mm2']:.1f} mm² at ({at[0]:.1f}, {at[1]:.1f}) mm"})
    return problems, scrap


def inspect(image, job_doc, camera_doc, image_name="image", job_name="job", camera_name="camera",
            mm_per_px=ORTHO_MM_PER_PX, seed=0):
    """Verify one photograph.  Returns (kerf.report/1 document, details for the pictures)."""
    check_camera(camera_doc, camera_name)   # again: `kerf run` and API callers pass the profile straight in
    grid = view_grid(camera_doc, mm_per_px, camera_name)
    placements = check_job(job_doc, job_name, view_area(camera_doc))
    tol = tolerances_of(job_doc, job_name)
    kerf = kerf_of(job_doc, job_name)
    gray = to_gray(image, image_name)
    check_size(gray, camera_doc, image_name, camera_name)
    reg = markers.register_bed(gray, camera_doc, image_name)
    ortho = rectify.ortho(gray, grid, camera_doc, reg["H"])
    comps, labels, binary, levels = material_regions(ortho, camera_doc, grid)
    assignment, sheet = match_components(placements, comps)
    pieces, problems, details = [], [], {"pieces": {}, "H": reg["H"], "grid": grid, "markers": reg["found"]}
    for i, p in enumerate(placements):
        if i in assignment:
            c = comps[assignment[i]]
            entry, details["pieces"][str(p["piece"])] = measure.piece_result(p, c["rings"], c["polygon"], tol, seed=seed)
            problems += [{"kind": "out-of-tolerance", "piece": entry["piece"], "message": r} for r in entry["reasons"]]
        else:
            entry, problem = unmatched_entry(p, binary, labels, comps, sheet, kerf, grid)
            problems.append(problem)
        pieces.append(entry)
    fragments, scrap = leftovers(comps, set(assignment.values()), sheet, placements)
    problems += fragments
    check_job_matches(pieces, problems, placements, comps, job_name, image_name)
    report = {"format": "kerf.report/1", "pass": all(e["status"] == "pass" for e in pieces), "pieces": pieces,
              "problems": problems, "scrap": scrap, "tolerances": tol,
              "registration": {"markers_found": reg["found"], "rms_mm": round(reg["rms_mm"], 4)},
              "levels": {k: round(v, 1) for k, v in levels.items()}}
    details["sheet"] = [comps[k]["rings"] for k in sheet]
    details["placements"] = {str(p["piece"]): p["outline"] for p in placements}
    return report, details


def verify_image(image, job_doc, camera_doc, **names):
    """kerf.report/1 of one photograph (array, grey or BGR) against the job, with the camera profile."""
    return inspect(image, job_doc, camera_doc, **names)[0]
