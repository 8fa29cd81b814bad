"""Reading and checking camera profiles (kerf.camera/1, CONTRACTS §9)."""
import numpy as np
import shapely

from host.errors import InputError
from host.fileio import check_format, read_format

DISTORTION_LENGTHS = (4, 5, 8, 12, 14)
# Largest |x| or |y| of a bed marker corner, mm.  No kerf job reaches further: gcode/profile.py accepts
# beds and sheet origins up to 10 m (its bed_mm and sheet origin limits, which are not in its RANGES).
MAX_CORNER_MM = 10000.0
MIN_CORNER_GAP_MM = 0.1      # corners closer than this are the same point


def _numbers(value, shape):
    try:
        a = np.asarray(value, np.float64)
    except (TypeError, ValueError, OverflowError):   # OverflowError: an integer like 10**400
        return None
    if a.shape != shape or not np.all(np.isfinite(a)):
        return None
    return a


def check_camera(doc, name):
    """Check a kerf.camera/1 document; InputError naming the place that is wrong."""
    check_format(doc, name, "kerf.camera")
    size = doc.get("image_size")
    pixels = lambda v: isinstance(v, int) and not isinstance(v, bool) and v > 0  # noqa: E731
    if not (isinstance(size, list) and len(size) == 2 and all(pixels(v) for v in size)):
        raise InputError(name, "image_size", "must be [width, height] in pixels")
    _check_camera_matrix(doc.get("camera_matrix"), name)
    dist = doc.get("distortion")
    if not (isinstance(dist, list) and len(dist) in DISTORTION_LENGTHS and _numbers(dist, (len(dist),)) is not None):
        raise InputError(name, "distortion", "must be OpenCV's coefficients [k1, k2, p1, p2[, k3…]] (4, 5, 8, 12 or 14 numbers)")
    mk = doc.get("markers")
    if not isinstance(mk, dict):
        raise InputError(name, "markers", "missing: the bed markers are needed to find the bed in the image")
    from hil_sim.camera import aruco_dictionary
    try:
        dictionary = aruco_dictionary(mk.get("dictionary"))
    except ValueError as e:
        raise InputError(name, "markers.dictionary", str(e)) from None
    _check_bed_markers(mk.get("bed"), dictionary.bytesList.shape[0], name)
    return doc


def _check_camera_matrix(value, name):
    """OpenCV's pinhole matrix: positive focal lengths, and the zeros and one that make it a
    projection (anything else projects to nonsense, silently)."""
    K = _numbers(value, (3, 3))
    if K is None or K[1, 0] != 0 or list(K[2]) != [0, 0, 1] or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise InputError(name, "camera_matrix", "must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")


def _check_bed_markers(bed, dictionary_size, name):
    from host.verify.markers import MIN_MARKERS

    if not isinstance(bed, list) or len(bed) < MIN_MARKERS:
        raise InputError(name, "markers.bed", f"must list the bed markers with their corners_mm: at least "
                         f"{MIN_MARKERS}, the fewest the bed is found from")
    first_of = {}   # marker id -> index of the marker that has it
    for k, m in enumerate(bed):
        if not isinstance(m, dict):
            raise InputError(name, f"markers.bed[{k}]", "needs an integer id and corners_mm: four [x, y] points")
        marker_id = _marker_id(m.get("id"), dictionary_size, name, f"markers.bed[{k}].id")
        if marker_id in first_of:
            raise InputError(name, f"markers.bed[{k}].id", f"marker id {marker_id} is also "
                             f"markers.bed[{first_of[marker_id]}]'s: each bed marker needs its own id")
        first_of[marker_id] = k
        _check_corners(m.get("corners_mm"), name, f"markers.bed[{k}].corners_mm")


def _marker_id(value, dictionary_size, name, place):
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < dictionary_size:
        raise InputError(name, place, f"must be a marker id of the dictionary: an integer 0…{dictionary_size - 1}")
    return value


def _check_corners(value, name, place):
    """Four distinct corners, within reach of any bed, forming a simple quadrilateral of non-zero area."""
    c = _numbers(value, (4, 2))
    if c is None or np.abs(c).max() > MAX_CORNER_MM:
        raise InputError(name, place, f"must be four [x, y] points in mm (finite numbers within ±{MAX_CORNER_MM:g})")
    gaps = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=2)[np.triu_indices(4, 1)]   # every pair
    quad = shapely.Polygon(c)
    if gaps.min() < MIN_CORNER_GAP_MM or not quad.is_valid or quad.area <= 0:
        raise InputError(name, place, "the four corners must be distinct and form a simple quadrilateral "
                         "(the marker's top-left, top-right, bottom-right, bottom-left)")


def read_camera(path):
    return check_camera(read_format(path, "kerf.camera"), str(path))
