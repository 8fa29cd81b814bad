"""`kerf dissect approx A B [C …] --pieces K -o OUT.json`: approximate dissection (Duncan et al. 2017)."""
import sys

from host.argtypes import at_most, nonneg_float, nonneg_int, positive_float, positive_int

# the largest search resolution and refinement the command accepts: eq. 1 at 1 000 segments × 1 000 had nlopt
# allocate until it crashed; 96 × 2 is the default, ×8 is already finer than any outline here is drawn
MAX_SEGMENTS = 1024
MAX_REFINE_FACTOR = 8


def register(subparsers):
    p = subparsers.add_parser("approx", help="approximate dissection of naturalistic shapes (Duncan et al.)",
                              description="Find K pieces whose arrangements approximate each input shape.")
    p.add_argument("shapes", nargs="+", metavar="SHAPE",
                   help="two or more SVG, DXF or kerf.shape/1 JSON files (one arrangement each)")
    p.add_argument("--pieces", "-k", type=int, required=True, metavar="K", help="number of pieces")
    p.add_argument("-o", "--output", required=True, metavar="OUT.json", help="kerf.approx-dissection/1 output")
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--workers", type=positive_int, default=1, help="processes expanding the search tree")
    p.add_argument("--time-limit", type=positive_float, default=540.0, metavar="S",
                   help="time limit of the whole run in seconds (search and refinement)")
    p.add_argument("--allow-flip", action="store_true", help="pieces may be mirrored between arrangements")
    p.add_argument("--weights", metavar="W.json", help="kerf.approx-weights/1 salient regions for refinement (§7)")
    p.add_argument("--pieces-out", metavar="PIECES.json", help="also write the pieces as kerf.pieces/1")
    p.add_argument("--kerf", type=nonneg_float, default=0.2, metavar="MM",
                   help="kerf width; no piece may have a sliver thinner than 3 kerf widths (default 0.2)")
    p.add_argument("--segments", type=at_most(positive_int, MAX_SEGMENTS), default=None,
                   help="boundary segments (all shapes together) in the search; default 96 (curved outlines also try "
                        "88-104 when 96 gives no exact partition), or up to 128 to make straight-edged polygons' "
                        "edges whole numbers of segments")
    p.add_argument("--refine-factor", type=at_most(positive_int, MAX_REFINE_FACTOR), default=2, help="final resolution as a multiple of the search's")
    p.add_argument("--interval-min", type=positive_int, default=None, metavar="SEG", help="minimum interval length (segments)")
    p.add_argument("--interval-max", type=positive_int, default=None, metavar="SEG", help="maximum interval length (segments)")
    p.add_argument("--correspondence-sets", type=positive_int, default=4, help="how many best partitions (eq. 2) to search")
    p.add_argument("--no-prune", action="store_true", help="disable the pruning tests (for measurement)")
    p.add_argument("--no-pictures", action="store_true", help="do not write the pictures")
    p.add_argument("--verbose", "-v", action="store_true")
    p.set_defaults(func=run)


def _read_weights(path, n_shapes):
    from host.errors import InputError
    from host.fileio import read_format

    doc = read_format(path, "kerf.approx-weights")
    regions = doc.get("regions", [])
    if not isinstance(regions, list):
        raise InputError(path, "regions", "expected a list")
    for i, r in enumerate(regions):
        _check_weight_region(r, path, f"regions[{i}]", n_shapes)
    return doc


def _check_weight_region(r, path, where, n_shapes):
    """One painted region: a polygon of at least 3 finite points or a circle [x, y, r] of positive radius, and a
    finite weight; the bad number is named (e.g. regions[0].circle[2])."""
    from host.errors import InputError
    from host.fileio import finite_number
    from host.pieces import json_points

    if not isinstance(r, dict) or ("polygon" not in r and "circle" not in r):
        raise InputError(path, where, "a region needs 'polygon' [[x, y], …] or 'circle' [x, y, r]")
    finite_number(r.get("weight", 1.0), path, f"{where}.weight")
    target = r.get("target", 0)
    if isinstance(target, bool) or not isinstance(target, int) or not 0 <= target < n_shapes:
        # a target past the last shape had been ignored without a word
        raise InputError(path, f"{where}.target", f"expected the index of one of the {n_shapes} shapes "
                         f"(0 to {n_shapes - 1}), got {target!r}")
    if "polygon" in r:
        from shapely.geometry import Polygon

        if not Polygon(json_points(r["polygon"], path, f"{where}.polygon", 3)).is_valid:
            raise InputError(path, f"{where}.polygon", "crosses itself: a region is a simple polygon")
        return
    circle = r["circle"]
    if not isinstance(circle, list) or len(circle) != 3:
        raise InputError(path, f"{where}.circle", "expected [x, y, r]")
    _, _, radius = [finite_number(v, path, f"{where}.circle[{k}]") for k, v in enumerate(circle)]
    if radius <= 0:
        raise InputError(path, f"{where}.circle[2]", f"radius must be positive, got {radius:g}")


def run(args):
    from pathlib import Path

    from host.dissect.approx.dissect import dissect
    from host.dissect.approx.output import output_paths, write_outputs
    from host.fileio import check_outputs
    from host.dissect.approx.shapes import read_shape
    from host.errors import InputError, warn

    if args.pieces < 2:
        raise InputError(None, "--pieces", f"K must be at least 2, got {args.pieces}")
    if len(args.shapes) < 2:
        raise InputError(None, "SHAPE", "at least two shapes are needed")
    if args.workers < 1:
        raise InputError(None, "--workers", "must be at least 1")
    if args.interval_min and args.interval_max and args.interval_min > args.interval_max:
        raise InputError(None, "--interval-min", f"{args.interval_min} is above --interval-max {args.interval_max}")
    check_outputs(output_paths(Path(args.output), args.pieces_out, not args.no_pictures),
                  inputs=[*args.shapes, args.weights])
    shapes = [read_shape(p) for p in args.shapes]
    weights = _read_weights(args.weights, len(args.shapes)) if args.weights else None
    log = (lambda m: print(m, file=sys.stderr)) if args.verbose else None
    doc = dissect(shapes, args.pieces, seed=args.seed, workers=args.workers, time_limit=args.time_limit,
                  allow_flip=args.allow_flip, weights=weights, segments=args.segments,
                  refine_factor=args.refine_factor, min_width=3 * args.kerf, prune=not args.no_prune,
                  partitions=args.correspondence_sets, lmin=args.interval_min, lmax=args.interval_max, log=log)
    write_outputs(doc, Path(args.output), pieces_out=args.pieces_out, pictures=not args.no_pictures)
    st = doc["stats"]
    if not st["min_width_ok"]:  # the best found: written, but the user has to know before cutting it
        warn(Path(args.output), None, f"a piece has a part narrower than {st['min_width_mm']:g} mm (3 kerf widths of "
             f"{args.kerf:g} mm): it may break or burn away when cut")
    print(f"{args.output}: {args.pieces} pieces, max angular error {st['max_angle_error_deg']:.2f}°, "
          f"IoU {', '.join(f'{v:.3f}' for v in st['iou'])}, {st['seconds']:.1f} s")
