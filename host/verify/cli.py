"""`kerf verify` and `kerf calibrate`: camera verification of cut pieces, camera calibration."""
from host.argtypes import at_most, positive_float, positive_int


def register(subparsers):
    p = subparsers.add_parser("verify", help="camera verification of the cut pieces against their outlines",
                              description="Measure every cut piece in a photograph against its nominal outline "
                                          "from the job file; exit 1 when a piece fails.")
    p.add_argument("image", help="photograph of the bed (PNG, JPEG, TIFF…)")
    p.add_argument("--job", required=True, help="the job sidecar JOB.job.json (kerf.job/1)")
    p.add_argument("--camera", help="camera profile (kerf.camera/1); default: the simulated cell's")
    p.add_argument("-o", "--output", required=True, help="REPORT.json to write (kerf.report/1)")
    p.add_argument("--png", help="annotated photograph to write (default: beside the report, .png)")
    p.add_argument("--html", help="HTML report to write (default: beside the report, .html)")
    p.set_defaults(func=run_verify)

    c = subparsers.add_parser("calibrate", help="calibrate the camera from ChArUco images",
                              description="Intrinsics and lens distortion from photographs of the ChArUco board; "
                                          "optionally check the bed registration on a bed photograph.")
    c.add_argument("images", nargs="+", help="photographs of the ChArUco board in different poses")
    c.add_argument("-o", "--output", required=True, help="camera profile to write (kerf.camera/1)")
    c.add_argument("--board", default="8x6", help="board squares, COLSxROWS (default 8x6)")
    c.add_argument("--square-mm", type=positive_float, default=24.0, help="chessboard square side (default 24)")
    c.add_argument("--marker-mm", type=positive_float, default=18.0, help="ArUco marker side on the board (default 18)")
    c.add_argument("--board-dictionary", default="DICT_5X5_100", help="ArUco dictionary of the board")
    c.add_argument("--markers", help="bed marker layout: a kerf.camera/1 file whose markers to keep "
                                     "(default: the simulated cell's layout)")
    c.add_argument("--bed", help="a photograph of the bed to check the bed registration with")
    c.add_argument("--max-rms-px", type=positive_float, default=0.5, help="reject the set above this overall reprojection error")
    c.add_argument("--min-images", type=at_most(positive_int, 1000), default=6, help="reject the set with fewer usable images")
    c.set_defaults(func=run_calibrate)


def run_verify(args):
    from pathlib import Path

    from hil_sim.camera import default_profile
    from host.fileio import check_outputs, read_format
    from host.verify import write_outputs
    from host.verify.images import read_image
    from host.verify.profile import check_camera, read_camera

    out = Path(args.output)
    # the picture's default name is the report's with .png: `verify REPORT.png -o REPORT.json` had overwritten it
    check_outputs([out, args.png or out.with_suffix(".png"), args.html or out.with_suffix(".html")],
                  inputs=[args.image, args.job, args.camera])
    job = read_format(args.job, "kerf.job")
    camera = read_camera(args.camera) if args.camera else check_camera(default_profile(), "built-in camera profile")
    image = read_image(args.image)
    report = write_outputs(args.output, image, job, camera, html_path=args.html, png_path=args.png,
                           image_name=args.image, job_name=args.job, camera_name=args.camera or "camera profile")
    for e in report["pieces"]:
        if e.get("hausdorff_mm") is not None:
            print(f"{e['piece']}: {e['status']}  Hausdorff {e['hausdorff_mm']:.3f} mm  mean deviation "
                  f"{e['mean_deviation_mm']:.3f} mm  area error {e['area_error_mm2']:+.2f} mm²")
        else:
            print(f"{e['piece']}: {e['status']}")
    print(f"report: {args.output}  ({'PASS' if report['pass'] else 'FAIL'})")
    return 0 if report["pass"] else 1


def run_calibrate(args):
    from host.verify.calibrate import calibrate_cli

    return calibrate_cli(args)
