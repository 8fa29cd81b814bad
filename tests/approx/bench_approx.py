"""`make bench-approx`: IoU, max angular error, wall time and pruning speed-up of approximate dissection.

Cases: the constructed exact 2-piece pair (bar ↔ square, M = 4) with its known correspondences,
and the constructed exact pairs K = 3 seed 1 and K = 4 seed 0 through the whole pipeline, each
searched with and without the pruning tests (the speed-up, to the exact answer or to the time
limit: then the ratio is a lower bound); constructed exact pairs K = 2-5 through the whole pipeline
(correspondence search included; K = 3 seed 11 and K = 4 seeds 6 and 12 among them, whose true intervals round
unequally at 96 segments); two pairs whose second shape is warped (construct.warp_shape: no
exact answer, the case of real drawings); an ellipse ↔ an egg (K = 3, 4: shapes alike); the two naturalistic
pairs of examples/shapes; classic polygon dissections written down by hand (polygon_pairs; --polygons runs only
those).  Prints a markdown table and writes out/bench-approx.json.
Usage: bench_approx.py [--quick] [--polygons] [--workers N] [--natural-time S] [--polygon-time S]
"""
import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from host.dissect.approx.construct import ellipse_and_egg, exact_pair, mirror_shape, warp_shape  # noqa: E402
from host.dissect.approx.dissect import dissect  # noqa: E402
from host.dissect.approx.shapes import read_shape  # noqa: E402
from host.errors import JobFailed  # noqa: E402

BAR = {"name": "bar", "outline": np.array([[0, 0], [40, 0], [40, 10], [0, 10]], float), "holes": []}
SQUARE = {"name": "square", "outline": np.array([[0, 0], [20, 0], [20, 20], [0, 20]], float), "holes": []}
TRUE = [((0, 18, 6), (1, 14, 6), 0.0, False), ((0, 8, 6), (1, 6, 6), 0.0, False),
        ((0, 14, 4), (0, 4, 4), 0.0, False), ((1, 4, 2), (1, 12, 2), 0.0, False)]


def polygon(name, pts):
    return {"name": name, "outline": np.array(pts, float), "holes": []}


def polygon_pairs():
    """Classic straight-edged dissections, written down by hand, and construct.py's pairs with straight edges:
    (name, shapes, K)."""
    def rect(w, h):
        return polygon(f"{w:g}x{h:g}", [[0, 0], [w, 0], [w, h], [0, h]])
    tri = polygon("equilateral", [[0, 0], [60, 0], [30, 30 * math.sqrt(3)]])
    return [("9 × 4 ↔ 6 × 6 (one-step staircase)", [rect(9, 4), rect(6, 6)], 2),
            ("16 × 9 ↔ 12 × 12 (two-step staircase)", [rect(16, 9), rect(12, 12)], 2),
            ("12 × 3 ↔ 6 × 6", [rect(12, 3), rect(6, 6)], 2),
            ("40 × 10 ↔ 20 × 20", [rect(40, 10), rect(20, 20)], 2),
            ("right triangle 8, 6, 10 ↔ 4 × 6", [polygon("right", [[0, 0], [8, 0], [0, 6]]), rect(4, 6)], 2),
            ("right trapezoid ↔ 10 × 1.5", [polygon("trapezoid", [[0, 0], [6, 0], [4, 3], [0, 3]]), rect(10, 1.5)], 2),
            ("parallelogram ↔ 6 × 3", [polygon("parallelogram", [[0, 0], [6, 0], [8, 3], [2, 3]]), rect(6, 3)], 2),
            ("isosceles triangle ↔ parallelogram (cut at a leg's middle)",
             [polygon("isosceles", [[0, 0], [4, 0], [2, 2]]), polygon("parallelogram", [[0, 0], [4, 0], [5, 1], [1, 1]])], 2),
            ("right trapezoid (0,0), (4,0), (2,2), (0,2) ↔ 3 × 2", [polygon("trapezoid", [[0, 0], [4, 0], [2, 2], [0, 2]]),
                                                                   rect(3, 2)], 2),
            ("isosceles triangle ↔ 4 × 1 (both legs' middles)", [polygon("isosceles", [[0, 0], [4, 0], [2, 2]]), rect(4, 1)], 3),
            ("equilateral triangle ↔ 2 × √3/2 (quarter edges)", [polygon("equilateral", [[0, 0], [2, 0], [1, math.sqrt(3)]]),
                                                                rect(2, math.sqrt(3) / 2)], 3),
            ("isosceles triangle (0,0), (2,0), (1,4) ↔ 2 × 2 (the square's quarters)",
             [polygon("tall", [[0, 0], [2, 0], [1, 4]]), rect(2, 2)], 3),
            ("3 × 2 ↔ square", [rect(3, 2), rect(math.sqrt(6), math.sqrt(6))], 3),
            ("equilateral triangle ↔ square (Dudeney)", [tri, rect(1, 1)], 4),
            ("straight triangles, exact_pair K=3 seed 0 (amp=0)", list(exact_pair(3, 0, amp=0.0)[:2]), 3),
            ("straight triangles, exact_pair K=4 seed 0 (amp=0)", list(exact_pair(4, 0, amp=0.0)[:2]), 4)]


def run(name, shapes, K, **kw):
    t0 = time.monotonic()
    cpu0 = time.process_time()
    try:
        doc = dissect(shapes, K, **kw)
        st = doc["stats"]
        row = {"case": name, "K": K, "iou": [round(v, 4) for v in st["iou"]],
               "max_angle_deg": round(st["max_angle_error_deg"], 3), "M": st["connection_constraints"],
               "search": [{k: s.get(k) for k in ("frontier", "frontier_kept", "nodes", "mip", "nlp", "pruned_mip",
                                                  "pruned_nlp", "leaves", "near_exact_found", "near_exact_seconds")}
                          for s in st["search"]]}
    except JobFailed as e:
        row = {"case": name, "K": K, "failed": str(e)}
    row["wall_s"] = round(time.monotonic() - t0, 1)
    row["cpu_s_main"] = round(time.process_time() - cpu0, 1)
    print(json.dumps(row), flush=True)
    return row


def speedup(rows, name, shapes, K, time_limit, **kw):
    """The same search with and without the pruning tests; appends both rows, returns (without/with wall time, rows)."""
    p = run(f"{name}, pruning", shapes, K, time_limit=time_limit, **kw)
    q = run(f"{name}, no pruning", shapes, K, time_limit=time_limit, prune=False, **kw)
    rows.extend([p, q])
    return q["wall_s"] / max(p["wall_s"], 1e-9), p, q


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--natural-time", type=float, default=300)
    ap.add_argument("--pipeline-time", type=float, default=120)
    ap.add_argument("--speedup-time", type=float, default=300)
    ap.add_argument("--k4-time", type=float, default=300)
    ap.add_argument("--polygon-time", type=float, default=60)
    ap.add_argument("--polygons", action="store_true", help="only the classic polygon pairs")
    a = ap.parse_args()
    rows, ratios = [], []
    polygons = [] if a.quick and not a.polygons else [run(name, shapes, K, time_limit=a.polygon_time, workers=a.workers)
                                                      for name, shapes, K in polygon_pairs()]
    if a.polygons:
        return report(polygons, [], "bench-approx-polygons.json")
    ratios.append(("bar-square (M = 4)",) + speedup(rows, "bar-square, given correspondences", [BAR, SQUARE], 2, 600,
                                                    segments=36, correspondences=[TRUE]))
    if not a.quick:
        sa, sb, _ = exact_pair(3, 1)
        ratios.append(("constructed K=3 seed 1, full pipeline",) + speedup(
            rows, "constructed exact pair K=3 seed 1, full pipeline", [sa, sb], 3, a.speedup_time, workers=a.workers))
        sa, sb, _ = exact_pair(4, 0)
        ratios.append(("constructed K=4 seed 0, full pipeline",) + speedup(
            rows, "constructed exact pair K=4 seed 0, full pipeline", [sa, sb], 4, a.speedup_time, workers=a.workers))
    rows.append(run("bar-square, full pipeline", [BAR, SQUARE], 2, segments=36, time_limit=a.pipeline_time,
                    workers=a.workers))
    for K, seed in ([(2, 0)] if a.quick else [(2, 0), (2, 1), (3, 0), (3, 2)]):
        sa, sb, _ = exact_pair(K, seed)
        rows.append(run(f"constructed exact pair K={K} seed={seed}, full pipeline", [sa, sb], K,
                        time_limit=a.pipeline_time, workers=a.workers))
    for seed in ([] if a.quick else range(1, 4)):
        sa, sb, _ = exact_pair(4, seed)
        rows.append(run(f"constructed exact pair K=4 seed={seed}, full pipeline", [sa, sb], 4, time_limit=a.k4_time,
                        workers=a.workers))
    for K, seed in ([] if a.quick else [(3, 11), (4, 6), (4, 12)]):
        # their true intervals round to unequal segment counts at 96 segments (dissect.ALT_SEGMENTS)
        sa, sb, _ = exact_pair(K, seed)
        rows.append(run(f"constructed exact pair K={K} seed={seed}, full pipeline (another segment total)", [sa, sb], K,
                        time_limit=a.pipeline_time, workers=a.workers))
    if not a.quick:
        for seed in (0, 1, 3):
            sa, sb, _ = exact_pair(5, seed)
            rows.append(run(f"constructed exact pair K=5 seed={seed}, full pipeline", [sa, sb], 5, time_limit=a.k4_time,
                            workers=a.workers))
        for K, seed in [(3, 0), (3, 1), (3, 3), (4, 0), (4, 1), (4, 2), (4, 3), (5, 0), (5, 1), (5, 2), (5, 3)]:
            # every seed above glues its pieces alike (construct.exact_pair); these are glued otherwise
            sa, sb, _ = exact_pair(K, seed, gluing="random")
            rows.append(run(f"constructed exact pair K={K} seed={seed}, random gluing, full pipeline", [sa, sb], K,
                            time_limit=a.pipeline_time if K < 5 else a.k4_time, workers=a.workers))
        for seed in (0, 2):
            # no exact answer: the near-exact pass finds nothing and the paper's schedule gets the time left
            sa, sb, _ = exact_pair(3, seed)
            rows.append(run(f"constructed pair K=3 seed={seed}, second shape warped 4 % (no exact answer)",
                            [sa, warp_shape(sb, 0.04)], 3, time_limit=a.pipeline_time, workers=a.workers))
        for K in (3, 4):
            # smooth shapes alike: the first partitions are of few pairs, their trees end at once and partitions of
            # more pairs are searched (dissect.CURVE_WIDER_SECONDS)
            rows.append(run("ellipse ↔ egg (shapes alike, no exact answer)", ellipse_and_egg(), K,
                            time_limit=a.pipeline_time, workers=a.workers))
    sa, sb, _ = exact_pair(2, 0)
    rows.append(run("constructed exact pair K=2 seed=0, second shape mirrored, --allow-flip", [sa, mirror_shape(sb)], 2,
                    time_limit=a.pipeline_time, workers=a.workers, allow_flip=True))
    if not a.quick:
        ex = REPO / "examples" / "shapes"
        for x, y, K in (("dog_head", "bone", 6), ("apple", "snake", 6)):
            shapes = [read_shape(ex / f"{x}.json"), read_shape(ex / f"{y}.json")]
            rows.append(run(f"{x}-{y}", shapes, K, time_limit=a.natural_time, workers=a.workers))
    rows.extend(polygons)
    report(rows, ratios, "bench-approx.json")


def report(rows, ratios, name):
    """out/<name> and the markdown tables."""
    out = REPO / "out"
    out.mkdir(exist_ok=True)
    (out / name).write_text(json.dumps(rows, indent=1) + "\n")
    print("\n| case | K | IoU (A, B) | max angle ° | wall s |\n|---|---|---|---|---|")
    for r in rows:
        iou = ", ".join(f"{v:.3f}" for v in r["iou"]) if "iou" in r else "— (" + r["failed"][:60] + ")"
        ang = f"{r['max_angle_deg']:.2f}" if "max_angle_deg" in r else "—"
        print(f"| {r['case']} | {r['K']} | {iou} | {ang} | {r['wall_s']} |")
    if ratios:
        print("\n| pruning speed-up: tree | with s | without s | without / with |\n|---|---|---|---|")
    for case, ratio, p, q in ratios:
        def cell(r):
            return f"{r['wall_s']}" + (f" ({r['max_angle_deg']:.2f}°)" if "max_angle_deg" in r else " (none found)")
        if "iou" in p and "iou" in q:
            r = f"{ratio:.2f}×"
        elif "iou" in p:
            r = f"≥ {ratio:.1f}× (without pruning: none within its time limit)"
        else:
            r = "— (the pruned search found none)"
        print(f"| {case} | {cell(p)} | {cell(q)} | {r} |")


if __name__ == "__main__":
    main()
