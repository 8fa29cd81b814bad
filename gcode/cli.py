"""`kerf gcode`: nest pieces on a sheet and write G-code plus the job sidecar; `--check` reads G-code back."""
import argparse

from host.argtypes import cell_size_mm, nonneg_float, nonneg_int, positive_float, positive_int


def _sheet_size(text):
    try:
        vals = [float(v) for v in text.lower().split("x")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH or WxHxT in mm, got {text!r}") from None
    if len(vals) not in (2, 3) or any(not v > 0 for v in vals):
        raise argparse.ArgumentTypeError(f"expected WxH or WxHxT with positive mm values, got {text!r}")
    return vals


def _pair(text):
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in mm, got {text!r}") from None
    return [x, y]


def register(subparsers):
    p = subparsers.add_parser(
        "gcode", help="nest pieces on a sheet and write G-code plus the job sidecar",
        description="Nest the pieces (kerf.pieces/1, a dissection output, SVG or DXF) on a sheet and write "
                    "JOB.nc plus JOB.job.json (kerf.job/1) and a preview; or, with --check, check a G-code file.")
    p.add_argument("input", metavar="PIECES", help="kerf.pieces/1, kerf.lattice-dissection/1 (with --cell-size), "
                   "kerf.approx-dissection/1, .svg or .dxf; with --check: the G-code file to check")
    p.add_argument("--profile", default=None, help="machine profile: shipped name (grbl-laser, grbl-router, "
                   "linuxcnc-router, marlin-laser) or a .toml file (default grbl-laser)")
    p.add_argument("-o", "--output", metavar="JOB.nc", help="G-code file to write (the sidecar is JOB.job.json)")
    p.add_argument("--material", help="material from the library (or a .toml file) instead of the profile's")
    p.add_argument("--sheet", type=_sheet_size, metavar="WxH[xT]", help="sheet size in mm (default: the profile's)")
    p.add_argument("--sheet-origin", type=_pair, metavar="X,Y", help="sheet's front-left corner on the bed")
    p.add_argument("--cell-size", type=cell_size_mm, metavar="MM", help="cell side for a lattice dissection input")
    p.add_argument("--no-compensation", action="store_true", help="cut on the nominal outline (no kerf offset)")
    p.add_argument("--repair", action="store_true", help="repair self-intersecting outlines instead of failing")
    p.add_argument("--nest", choices=("nfp", "shelf", "none"), default="nfp", help="nesting: no-fit-polygon "
                   "bottom-left with order search (default), bounding-box rows, or none (keep the pieces where "
                   "they are, in sheet coordinates)")
    p.add_argument("--rotation-step", type=positive_float, metavar="DEG", help="rotation step for nesting (default 90)")
    p.add_argument("--spacing", type=nonneg_float, metavar="MM", help="space between parts (>= kerf)")
    p.add_argument("--passes", type=positive_int, help="laser passes (overrides the material)")
    p.add_argument("--bridges", type=nonneg_int, metavar="N", help="laser bridges per outline")
    p.add_argument("--tabs", type=nonneg_int, metavar="N", help="router tabs per outline")
    p.add_argument("--direction", choices=("climb", "conventional"), help="cut direction")
    p.add_argument("--nest-rounds", type=nonneg_int, metavar="N", help="order-search improvement rounds")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the nesting order search")
    p.add_argument("--frame", action="store_true", help="also write JOB.frame.nc tracing the job's bounding box")
    p.add_argument("--no-preview", action="store_true", help="do not write JOB.preview.svg/png")
    p.add_argument("--check", action="store_true", help="check the G-code file PIECES instead (laser off on "
                   "rapids, inside the bed, closed contours, compensation side, nothing cut twice)")
    p.add_argument("--job", metavar="JOB.job.json", help="with --check: the job sidecar to check against")
    p.set_defaults(func=run)


def _overrides(args):
    ov = {}
    if args.spacing is not None:
        ov.setdefault("cam", {})["spacing_mm"] = args.spacing
    if args.rotation_step is not None:
        ov.setdefault("cam", {})["rotation_step_deg"] = args.rotation_step
    if args.bridges is not None:
        ov.setdefault("cam", {})["bridges"] = args.bridges
    if args.tabs is not None:
        ov.setdefault("cam", {})["tabs"] = args.tabs
    if args.direction is not None:
        ov.setdefault("cam", {})["direction"] = args.direction
    if args.nest_rounds is not None:
        ov.setdefault("cam", {})["nest_rounds"] = args.nest_rounds
    if args.passes is not None:
        ov.setdefault("material", {})["passes"] = args.passes
    return ov


def run(args):
    from host.errors import InputError

    if args.check:
        from gcode.check import check_file
        return check_file(args.input, job_path=args.job, profile=args.profile)
    if not args.output:
        raise InputError(None, "-o", "give the G-code file to write with -o JOB.nc")
    from gcode.api import make_job
    from gcode.profile import DEFAULT_PROFILE

    sheet = {}
    if args.sheet:
        sheet.update(dict(zip(("width", "height", "thickness"), args.sheet)))
    if args.sheet_origin:
        sheet["origin"] = args.sheet_origin
    job = make_job(args.input, args.profile or DEFAULT_PROFILE, args.output, sheet=sheet or None,
                   compensate=not args.no_compensation, material=args.material, cell_size=args.cell_size,
                   repair=args.repair, nest_method=args.nest, seed=args.seed, preview=not args.no_preview,
                   frame=args.frame, overrides=_overrides(args))
    st = job["stats"]
    u = st["utilisation"]
    print(f"{args.output}: {len(job['placements'])} pieces on sheet 1 of {u['sheets']}, "
          f"utilisation {100 * u['utilisation']:.1f} %, cut {st['cut_mm']:.0f} mm, "
          f"travel {st['travel_mm']:.0f} mm, estimated {st['estimated_s']:.0f} s")
    return 0
