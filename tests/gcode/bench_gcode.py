"""`make bench-gcode`: (a) rapid travel, (b) nesting utilisation, (c) 500 pieces to G-code.

(a) 200 random polyominoes scattered on a 600 x 400 mm sheet: kerf's order (cluster NN + 2-opt
    + Or-opt) vs the greedy nearest-neighbour order over single contours (what vpype's linesort
    does) vs a lower bound (MST of the minimum rapid distances).  Goal <= 0.85 x greedy.
(b) puzzle piece sets (random polyominoes of 3-7 cells, 10 or 20 mm cells) nested on a 300 x 200 mm sheet by NFP
    bottom-left with 90-degree rotations and the order search vs bounding-box shelf packing:
    utilisation = parts area / area of the rectangle from the sheet's usable corner to the far
    corner of the placed parts.  Goal >= 1.15 x shelf.
(c) a 500-piece sheet laid out already (`--nest none`) to G-code + sidecar: wall time.  Goal < 2 s.
(d) dense outlines: one wavy disc of N vertices (a traced drawing) and five squares nested and written: wall time.
"""
import json
import sys
import tempfile
import time
from pathlib import Path

from gcode.api import make_job, placed_parts
from gcode.geometry import polygon_of
from gcode.nest import nest, placed_polygons, usable_box
from gcode.profile import resolve_profile
from gcode.samples import polyomino_set, scattered
from gcode.toolpath import part_contours
from gcode.travel import greedy_order, order_contours, travel_length, travel_lower_bound


def bench_travel(n=200, seed=3):
    prof = resolve_profile("grbl-laser")
    doc = scattered(polyomino_set(n, seed=seed, cells=(2, 5), cell_mm=8.0), 600, 400, 4.0, seed=seed)
    parts = doc["pieces"]
    placed = placed_parts(parts, [{"part": i, "angle_deg": 0.0, "offset": [0, 0]} for i in range(n)], (0, 0))
    contours = [c for p in placed for c in part_contours(p, 0.2, prof["cam"], "laser")]
    fixed = [{k: v for k, v in c.items() if k != "starts"} for c in contours]
    t = time.perf_counter()
    ours = travel_length(order_contours(contours))
    t_ours = time.perf_counter() - t
    ours_fixed = travel_length(order_contours(fixed, rounds=1))
    greedy = travel_length(greedy_order(contours))
    bound_fixed = travel_lower_bound(contours, fixed_starts=True)
    bound_any = travel_lower_bound(contours)
    return {"pieces": n, "kerf_mm": round(ours, 1), "kerf_fixed_starts_mm": round(ours_fixed, 1),
            "greedy_mm": round(greedy, 1), "bound_fixed_starts_mm": round(bound_fixed, 1),
            "bound_any_start_mm": round(bound_any, 1), "ratio_vs_greedy": round(ours / greedy, 3),
            "fixed_starts_ratio_vs_greedy": round(ours_fixed / greedy, 3),
            "fixed_starts_ratio_vs_bound": round(ours_fixed / bound_fixed, 3),
            "ratio_vs_any_start_bound": round(ours / bound_any, 3), "order_s": round(t_ours, 3)}


def _used_util(placements, parts, sheet, cam):
    x0, y0, _, _ = usable_box(sheet, cam)
    polys = placed_polygons(placements, parts)
    xmax = max(p.bounds[2] for p in polys)
    ymax = max(p.bounds[3] for p in polys)
    return sum(p.area for p in polys) / ((xmax - x0) * (ymax - y0))


NEST_SETS = ((16, 11, 4.0, 10.0), (32, 13, 4.0, 10.0), (8, 21, 4.0, 20.0), (10, 22, 4.0, 20.0),
             (24, 12, 1.0, 10.0), (40, 14, 1.0, 10.0))


def bench_nesting(sets=NEST_SETS, rounds=10):
    rows = []
    for n, seed, spacing, cell in sets:
        prof = resolve_profile("grbl-laser", overrides={"cam": {"nest_rounds": rounds, "nest_time_s": 600,
                                                                "spacing_mm": spacing}})
        sheet, cam, bed = prof["sheet"], prof["cam"], prof["machine"]["bed_mm"]
        parts = polyomino_set(n, seed=seed, cell_mm=cell)["pieces"]
        t = time.perf_counter()
        nfp = nest(parts, sheet, cam, bed, method="nfp", seed=0)
        t_nfp = time.perf_counter() - t
        shelf = nest(parts, sheet, cam, bed, method="shelf")
        if max(p["sheet"] for p in nfp):
            raise SystemExit(f"set of {n} does not fit one sheet: choose a smaller set")
        u_nfp = _used_util(nfp, parts, sheet, cam)
        # shelf packing needing a second sheet: its utilisation counts the whole first sheet
        u_shelf = _used_util(shelf, parts, sheet, cam) if not max(p["sheet"] for p in shelf) else \
            sum(polygon_of(p).area for p in parts) / (2 * sheet["width"] * sheet["height"])
        rows.append({"pieces": n, "cell_mm": cell, "spacing_mm": spacing, "nfp": round(u_nfp, 3), "shelf": round(u_shelf, 3),
                     "ratio": round(u_nfp / u_shelf, 3), "nfp_s": round(t_nfp, 2), "rounds": rounds})
    return rows


def bench_500(n=500, seed=5):
    doc = scattered(polyomino_set(n, seed=seed, cells=(2, 5), cell_mm=8.0), 1490, 990, 4.0, seed=seed, margin=8.0)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "sheet.json"
        src.write_text(json.dumps(doc))
        ov = {"machine": {"bed_mm": [1600.0, 1100.0]}}
        sheet = {"width": 1500.0, "height": 1000.0, "origin": [50.0, 50.0]}
        t, c = time.perf_counter(), time.process_time()
        job = make_job(src, "grbl-laser", Path(tmp) / "big.nc", sheet=sheet, nest_method="none", preview=False,
                       overrides=ov)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        t = time.perf_counter()
        make_job(src, "grbl-laser", Path(tmp) / "big2.nc", sheet=sheet, nest_method="none", preview=True, overrides=ov)
        wall_prev = time.perf_counter() - t
        lines = (Path(tmp) / "big.nc").read_text().count("\n")
    return {"pieces": n, "seconds": round(wall, 2), "cpu_seconds": round(cpu, 2), "seconds_with_preview": round(wall_prev, 2), "lines": lines,
            "contours": job["stats"]["contours"]}


def wavy_disc(n, radius=15.0, waves=20, depth=0.3):
    """A disc outline of n vertices with `waves` bumps: concave all round, as a traced drawing is."""
    import math
    return [[20 + radius * math.cos(2 * math.pi * i / n) + depth * math.sin(2 * waves * math.pi * i / n),
             20 + radius * math.sin(2 * math.pi * i / n)] for i in range(n)]


def bench_dense(sizes=(1000, 8000, 100000)):
    rows = []
    for n in sizes:
        pieces = [{"id": "disc", "outline": wavy_disc(n), "holes": []}] + \
            [{"id": f"s{k}", "outline": [[0, 0], [10, 0], [10, 10], [0, 10]], "holes": []} for k in range(5)]
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp) / "dense.json"
            src.write_text(json.dumps({"format": "kerf.pieces/1", "units": "mm", "pieces": pieces}))
            t = time.perf_counter()
            make_job(src, "grbl-laser", Path(tmp) / "dense.nc", preview=False)
            rows.append({"vertices": n, "seconds": round(time.perf_counter() - t, 2)})
    return rows


def main():
    which = sys.argv[1:] or ["travel", "nesting", "500", "dense"]
    out = {}
    if "travel" in which:
        out["travel"] = bench_travel()
        print("travel:", out["travel"], flush=True)
    if "nesting" in which:
        out["nesting"] = bench_nesting()
        for r in out["nesting"]:
            print("nesting:", r, flush=True)
    if "500" in which:
        out["500"] = bench_500()
        print("500 pieces:", out["500"], flush=True)
    if "dense" in which:
        out["dense"] = bench_dense()
        for r in out["dense"]:
            print("dense:", r, flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
