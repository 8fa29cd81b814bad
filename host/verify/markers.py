"""Bed registration from the ArUco bed markers: image pixels -> bed millimetres.

Markers are found with OpenCV's ArucoDetector; their corners are then re-measured
precisely: each of the four border edges is located sub-pixel along its normal at
many places, the points are undistorted with the lens model, a straight line is
fitted to each side (straight only after undistortion) and adjacent lines are
intersected.  The homography from undistorted pixels to bed mm is fitted by least
squares over all corners of all markers found.
"""
import cv2
import numpy as np

from hil_sim.camera import aruco_dictionary, intrinsics, undistort_points
from host.errors import InputError
from host.verify import edges

MIN_MARKERS = 4
SIDE_SAMPLES = 48


def detect(gray, dictionary_name):
    """ArUco detections: {id: (4, 2) distorted pixel corners in OpenCV's order}."""
    params = cv2.aruco.DetectorParameters()
    detector = cv2.aruco.ArucoDetector(aruco_dictionary(dictionary_name), params)
    corners, ids, _ = detector.detectMarkers(gray)
    if ids is None:
        return {}
    return {int(i): c.reshape(4, 2).astype(np.float64) for c, i in zip(corners, ids.ravel())}


def side_edge_points(image, a, b, centre):
    """Sub-pixel points of the marker border edge between rough corners a and b."""
    t = np.linspace(0.12, 0.88, SIDE_SAMPLES)
    pts = a[None, :] + t[:, None] * (b - a)[None, :]
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([d[1], -d[0]])
    if np.dot(n, 0.5 * (a + b) - centre) < 0:   # normals point out, onto the white plate
        n = -n
    normals = np.broadcast_to(n, pts.shape)
    side = np.linalg.norm(b - a)
    hw = max(3.0, min(8.0, side / 14.0))          # stays inside the one-cell black border
    vals, offs = edges.profiles(image, pts, normals, hw)
    k = max(2, len(offs) // 6)
    level = 0.5 * (vals[:, :k].mean(axis=1) + vals[:, -k:].mean(axis=1))
    off, found = edges.crossings(vals, offs, level)
    return (pts + normals * off[:, None])[found]


def refine_corners(image, rough, K, dist):
    """Corners of one marker in undistorted pixel coordinates (camera matrix K), (4, 2)."""
    centre = rough.mean(axis=0)
    lines = []
    for k in range(4):
        p = side_edge_points(image, rough[k], rough[(k + 1) % 4], centre)
        if len(p) < 8:
            return None
        lines.append(edges.fit_line(undistort_points(p, K, dist, K)))
    out = [edges.intersect_lines(*lines[(k - 1) % 4], *lines[k]) for k in range(4)]
    return np.array(out)


def register_bed(gray, camera_doc, image_name="image", min_markers=MIN_MARKERS):
    """Find the bed markers and the homography undistorted pixel -> bed mm.

    Returns {"H": 3x3, "found": [ids], "rms_mm": residual, "corners_px": {id: (4,2) undistorted}}.
    Raises InputError naming the markers found when too few are visible."""
    K, dist, _ = intrinsics(camera_doc)
    expected = {int(m["id"]): np.asarray(m["corners_mm"], np.float64) for m in camera_doc["markers"]["bed"]}
    detections = {i: c for i, c in detect(gray, camera_doc["markers"]["dictionary"]).items() if i in expected}
    image = gray.astype(np.float32)
    refined = {}
    for i, rough in sorted(detections.items()):
        c = refine_corners(image, rough, K, dist)
        if c is not None:
            refined[i] = c
    if len(refined) < min_markers:
        found = ", ".join(map(str, sorted(refined))) or "none"
        raise InputError(image_name, "bed markers",
                         f"found {len(refined)} of the {len(expected)} bed markers (ids found: {found}; "
                         f"expected ids {min(expected)}..{max(expected)}); need at least {min_markers}")
    src = np.vstack([refined[i] for i in sorted(refined)])
    dst = np.vstack([expected[i] for i in sorted(refined)])
    H, _ = cv2.findHomography(src, dst, 0)
    if H is None or not np.all(np.isfinite(H)):   # e.g. a camera matrix that maps every corner to nonsense
        raise InputError(image_name, "bed markers", f"the {len(refined)} bed markers found cannot be mapped onto the "
                         "camera profile's marker layout: is the profile (camera_matrix, distortion) for this camera?")
    mapped = cv2.perspectiveTransform(src.reshape(-1, 1, 2), H).reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum((mapped - dst) ** 2, axis=1))))
    return {"H": H, "found": sorted(refined), "rms_mm": rms, "corners_px": refined}
