"""Camera calibration from ChArUco board photographs -> kerf.camera/1.

Each image: CharucoDetector finds the board's chessboard corners (sub-pixel, at the
saddle points), CharucoBoard.matchImagePoints pairs them with board millimetres;
calibrateCameraExtended fits intrinsics and OpenCV's 5-coefficient distortion and
gives per-image reprojection errors and the standard deviations of the intrinsics.
A set is rejected, with the reason, when too few images show the board, when the
overall error is too high, when the board never reached large parts of the image
(distortion there would be extrapolated), or when the focal length is not pinned down
(the board was never tilted).  The bed markers' layout is stored in the profile; a
bed photograph, when given, checks the bed registration with the new intrinsics.
"""
from pathlib import Path

import cv2
import numpy as np

from hil_sim.camera import BOARD_DICTIONARY, aruco_dictionary, default_profile
from host.errors import InputError
from host.fileio import write_json

MIN_CORNERS = 12
MIN_COVERAGE = 0.35
MAX_FOCAL_STD_REL = 0.01


def board_of(squares, square_mm, marker_mm, dictionary=BOARD_DICTIONARY):
    return cv2.aruco.CharucoBoard(tuple(squares), float(square_mm), float(marker_mm), aruco_dictionary(dictionary))


def board_points(gray, board):
    """(object points (N, 3) mm, image points (N, 2) px) of the board's corners found, or (None, reason)."""
    detector = cv2.aruco.CharucoDetector(board)
    corners, ids, _, marker_ids = detector.detectBoard(gray)
    if ids is None or len(ids) == 0:
        found = 0 if marker_ids is None else len(marker_ids)
        return None, f"no board corners found ({found} board markers seen)"
    if len(ids) < MIN_CORNERS:
        return None, f"only {len(ids)} board corners found (need {MIN_CORNERS})"
    obj, img = board.matchImagePoints(corners, ids)
    return (obj.reshape(-1, 3).astype(np.float32), img.reshape(-1, 2).astype(np.float32)), None


def coverage(image_points, size, cell=16):
    """Fraction of the image covered by the union of the board's convex hulls."""
    w, h = size
    mask = np.zeros((h // cell + 1, w // cell + 1), np.uint8)
    for pts in image_points:
        hull = cv2.convexHull((pts / cell).astype(np.float32)).astype(np.int32)
        cv2.fillConvexPoly(mask, hull, 1)
    return float(mask.mean())


def calibrate_images(named_images, board, max_rms_px=0.5, min_images=6):
    """Calibrate from [(name, grey image)…].  Returns the result dict; InputError when the set is poor."""
    first = named_images[0][0]
    size = (named_images[0][1].shape[1], named_images[0][1].shape[0])
    objs, imgs, used, unusable = [], [], [], []
    for name, gray in named_images:
        if (gray.shape[1], gray.shape[0]) != size:
            raise InputError(name, None, f"is {gray.shape[1]}x{gray.shape[0]}, the other images are {size[0]}x{size[1]}")
        pts, reason = board_points(gray, board)
        if pts is None:
            unusable.append(f"{Path(name).name} ({reason})")
            continue
        objs.append(pts[0])
        imgs.append(pts[1])
        used.append(name)
    if len(used) < min_images:
        raise InputError(first, None, f"calibration set rejected: only {len(used)} of {len(named_images)} images show the "
                         f"board well enough (need {min_images})" + (f"; unusable: {', '.join(unusable)}" if unusable else ""))
    cov = coverage(imgs, size)
    if cov < MIN_COVERAGE:
        raise InputError(first, None, f"calibration set rejected: the board covers only {100 * cov:.0f} % of the image "
                         f"(need {100 * MIN_COVERAGE:.0f} %); photograph it near the corners and edges too")
    flags = 0
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    rms, K, dist, _, _, std_int, _, per_view = cv2.calibrateCameraExtended(objs, [i.reshape(-1, 1, 2) for i in imgs],
                                                                           size, None, None, flags=flags, criteria=crit)
    per_view = per_view.ravel()
    per_image = [{"image": Path(n).name, "rms_px": round(float(e), 4), "corners": int(len(o))}
                 for n, e, o in zip(used, per_view, objs)]
    if rms > max_rms_px:
        worst = sorted(per_image, key=lambda x: -x["rms_px"])[:3]
        raise InputError(first, None, f"calibration set rejected: overall reprojection error {rms:.3f} px > {max_rms_px} px "
                         f"(worst: " + ", ".join(f"{w['image']} {w['rms_px']:.2f} px" for w in worst) + ")")
    std = std_int.ravel()
    focal_rel = float(max(std[0] / K[0, 0], std[1] / K[1, 1]))
    if focal_rel > MAX_FOCAL_STD_REL:
        raise InputError(first, None, f"calibration set rejected: focal length uncertain by ±{100 * focal_rel:.1f} % "
                         f"(limit {100 * MAX_FOCAL_STD_REL:.0f} %); tilt the board more between images")
    return {"image_size": [int(size[0]), int(size[1])], "camera_matrix": K.tolist(),
            "distortion": [float(v) for v in dist.ravel()[:5]],
            "calibration": {"images_used": len(used), "images_unusable": unusable, "rms_px": round(float(rms), 4),
                            "per_image": per_image, "coverage": round(cov, 3),
                            "focal_std_rel": round(focal_rel, 6)}}


def bed_check(gray, profile, name):
    """Bed registration on a bed photograph with the new intrinsics: markers found and residual."""
    from host.verify.markers import register_bed

    if (gray.shape[1], gray.shape[0]) != tuple(profile["image_size"]):
        raise InputError(name, None, "the bed photograph has another size than the calibration images")
    reg = register_bed(gray, profile, name)
    return {"image": Path(name).name, "markers_found": reg["found"], "rms_mm": round(reg["rms_mm"], 4),
            "homography_px_to_mm": reg["H"].tolist(),
            "note": "undistorted pixels -> bed mm on this photograph; kerf verify re-registers every image"}


def calibrate_cli(args):
    from host.verify.images import read_image
    from host.verify.pipeline import to_gray
    from host.verify.profile import read_camera

    if args.marker_mm >= args.square_mm:
        raise InputError(None, "--marker-mm", f"{args.marker_mm:g} mm: a board's markers lie inside its squares "
                         f"(--square-mm {args.square_mm:g})")
    try:
        cols, rows = (int(v) for v in args.board.lower().split("x"))
        if not (2 <= cols <= 100 and 2 <= rows <= 100):  # OpenCV raised SystemError below 2, and took minutes at 1000
            raise ValueError(f"{cols} x {rows} squares, expected 2 to 100 each way")
        board = board_of((cols, rows), args.square_mm, args.marker_mm, args.board_dictionary)
    except (ValueError, cv2.error) as e:
        raise InputError(None, "--board", f"expected COLSxROWS with marker smaller than square and a known dictionary ({e})") from None
    images = [(p, to_gray(read_image(p), p)) for p in args.images]
    result = calibrate_images(images, board, args.max_rms_px, args.min_images)
    markers = (read_camera(args.markers) if args.markers else default_profile())["markers"]
    profile = {"format": "kerf.camera/1", "image_size": result["image_size"], "camera_matrix": result["camera_matrix"],
               "distortion": result["distortion"], "markers": markers, "calibration": result["calibration"]}
    profile["calibration"]["board"] = {"squares": [cols, rows], "square_mm": args.square_mm, "marker_mm": args.marker_mm,
                                       "dictionary": args.board_dictionary}
    if args.bed:
        profile["registration"] = bed_check(to_gray(read_image(args.bed), args.bed), profile, args.bed)
    write_json(args.output, profile)
    c = profile["calibration"]
    print(f"calibrated from {c['images_used']} images: reprojection error {c['rms_px']:.3f} px, "
          f"coverage {100 * c['coverage']:.0f} %")
    for pi in c["per_image"]:
        print(f"  {pi['image']}: {pi['rms_px']:.3f} px ({pi['corners']} corners)")
    if "registration" in profile:
        r = profile["registration"]
        print(f"bed registration: markers {r['markers_found']}, residual {r['rms_mm']:.4f} mm")
    print(f"camera profile: {args.output}")
    return 0
