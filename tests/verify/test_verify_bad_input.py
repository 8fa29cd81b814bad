"""Bad jobs and camera profiles: one InputError naming the file, the place and the problem
(CONTRACTS §1: exit 2, one line, nothing written), never a traceback or a wrong verdict."""
import copy
import json
import math

import numpy as np
import pytest
import verify_scenes as vs

from gcode.profile import RANGES
from hil_sim import camera
from host.errors import InputError
from host.verify import pipeline, report
from host.verify.job import check_job, kerf_of, tolerances_of
from host.verify.profile import check_camera

TOLERANCE_KEYS = ["max_hausdorff_mm", "max_mean_deviation_mm", "max_area_error_rel"]
VIEW = pipeline.view_area(camera.default_profile())


def good_job():
    """The staircase on the default sheet, with a bed, as `kerf gcode` writes it."""
    job = vs.staircase_job(tolerances={"max_hausdorff_mm": 0.25, "max_mean_deviation_mm": 0.06,
                                       "max_area_error_rel": 0.01})
    job["profile"]["machine"] = {"bed_mm": [400.0, 300.0], "origin": "front-left"}
    return job


def mutated(doc, change):
    doc = copy.deepcopy(doc)
    change(doc)
    return doc


def place_of(call):
    with pytest.raises(InputError) as e:
        call()
    return e.value.place, e.value.problem


# ---------------------------------------------------------------- 1. tolerances


@pytest.mark.parametrize("key", TOLERANCE_KEYS)
@pytest.mark.parametrize("value", [math.nan, math.inf, 1e308, -1, -0.01, "abc", True, None, [0.1]])
def test_a_tolerance_that_is_not_a_sane_number_is_refused(key, value):
    job = mutated(good_job(), lambda j: j["profile"]["verify"].update({key: value}))
    place, _ = place_of(lambda: tolerances_of(job, "j.job.json"))
    assert place == f"profile.verify.{key}"


@pytest.mark.parametrize("key", TOLERANCE_KEYS)
def test_tolerances_are_limited_by_the_profile_ranges(key):
    lo, hi = RANGES[("verify", key)]
    for ok in (lo, hi):
        assert tolerances_of(mutated(good_job(), lambda j: j["profile"]["verify"].update({key: ok})))[key] == ok
    place, problem = place_of(lambda: tolerances_of(mutated(good_job(), lambda j: j["profile"]["verify"].update(
        {key: hi * 1.5}))))
    assert place == f"profile.verify.{key}" and "out of range" in problem


def test_given_tolerances_are_used_and_missing_ones_default():
    job = mutated(good_job(), lambda j: j["profile"].update({"verify": {"max_hausdorff_mm": 0.5}}))
    assert tolerances_of(job) == {"max_hausdorff_mm": 0.5, "max_mean_deviation_mm": 0.06, "max_area_error_rel": 0.01}
    assert tolerances_of({"format": "kerf.job/1"})["max_hausdorff_mm"] == 0.25


@pytest.mark.parametrize("change, where", [
    (lambda j: j.update({"profile": "abc"}), "profile"),
    (lambda j: j["profile"].update({"verify": [1]}), "profile.verify"),
])
def test_tolerance_tables_that_are_not_objects(change, where):
    place, _ = place_of(lambda: tolerances_of(mutated(good_job(), change), "j.job.json"))
    assert place == where


# ---------------------------------------------------------------- 2. the job document


def outline_plus_1000(j):
    for p in j["placements"]:
        p["outline"] = [[x + 1000, y] for x, y in p["outline"]]


BAD_JOBS = {
    "profile not an object": (lambda j: j.update({"profile": "abc"}), "profile"),
    "tool not an object": (lambda j: j["profile"].update({"tool": "x"}), "profile.tool"),
    "negative kerf": (lambda j: j["profile"]["tool"].update({"kerf_mm": -5}), "profile.tool.kerf_mm"),
    "NaN kerf": (lambda j: j["profile"]["tool"].update({"kerf_mm": math.nan}), "profile.tool.kerf_mm"),
    "bed not two numbers": (lambda j: j["profile"]["machine"].update({"bed_mm": "big"}), "profile.machine.bed_mm"),
    "piece id a list": (lambda j: j["placements"][0].update({"piece": [1]}), "placements[0].piece"),
    "piece id a bool": (lambda j: j["placements"][0].update({"piece": True}), "placements[0].piece"),
    "NaN coordinate": (lambda j: j["placements"][0]["outline"][2].__setitem__(0, math.nan), "placements[0].outline[2]"),
    "string coordinate": (lambda j: j["placements"][0]["outline"][1].__setitem__(1, "5"), "placements[0].outline[1]"),
    "integer too large for a float": (lambda j: j["placements"][1]["outline"][0].__setitem__(0, 10 ** 400),
                                      "placements[1].outline[0]"),
    "outline of two points": (lambda j: j["placements"][0].update({"outline": [[60, 60], [70, 70]]}),
                              "placements[0].outline"),
    "self-crossing outline": (lambda j: j["placements"][0].update(
        {"outline": [[60, 60], [90, 90], [90, 60], [60, 90]]}), "placements[0].outline"),
    "holes a number": (lambda j: j["placements"][0].update({"holes": 5}), "placements[0].holes"),
    "hole of NaN": (lambda j: j["placements"][0].update({"holes": [[[65, 65], [70, 65], [math.nan, 70]]]}),
                    "placements[0].holes[0][2]"),
    "hole outside its piece": (lambda j: j["placements"][0].update({"holes": [[[200, 200], [210, 200], [210, 210]]]}),
                               "placements[0].holes[0]"),
    "same piece id twice": (lambda j: j["placements"][1].update({"piece": "p0"}), "placements[1].piece"),
    "same id as integer and string": (lambda j: [j["placements"][0].update({"piece": 0}),
                                                 j["placements"][1].update({"piece": "0"})], "placements[1].piece"),
    "outline of 1e300": (lambda j: j["placements"][0].update({"outline": [[0, 0], [1e300, 0], [1e300, 1e300]]}),
                         "placements[0].outline"),
    "every outline 1000 mm off the bed": (outline_plus_1000, "placements[0].outline"),
}


@pytest.mark.parametrize("name", BAD_JOBS)
def test_a_bad_job_is_refused_naming_the_place(name):
    change, where = BAD_JOBS[name]
    place, _ = place_of(lambda: check_job(mutated(good_job(), change), "j.job.json", VIEW))
    assert place == where


def test_an_outline_off_the_bed_or_out_of_the_cameras_view_names_the_piece():
    off_bed = mutated(good_job(), outline_plus_1000)
    _, problem = place_of(lambda: check_job(off_bed, "j.job.json", VIEW))
    assert "piece p0" in problem and "bed" in problem
    no_bed = mutated(off_bed, lambda j: j["profile"].pop("machine"))   # the camera's view still bounds it
    _, problem = place_of(lambda: check_job(no_bed, "j.job.json", VIEW))
    assert "piece p0" in problem and "camera" in problem
    beyond_markers = mutated(good_job(), lambda j: j["placements"][1].update(
        {"outline": [[360, 200], [398, 200], [398, 230], [360, 230]]}))   # on the bed, beyond the markers
    place, problem = place_of(lambda: check_job(beyond_markers, "j.job.json", VIEW))
    assert place == "placements[1].outline" and "piece p1" in problem and "camera" in problem


def test_a_good_job_passes_the_checks():
    job = good_job()
    assert check_job(job, "j.job.json", VIEW) is job["placements"]
    assert kerf_of(job) == 0.2
    holed = vs.job_of([vs.placement_of("sq", vs.square_with_hole(100, 100)),
                       vs.placement_of(7, vs.square_with_hole(200, 100))])    # holes, an integer id, no bed
    assert len(check_job(holed, "j.job.json", VIEW)) == 2


# ---------------------------------------------------------------- 3. the camera profile


def set_corners(k, corners):
    return lambda c: c["markers"]["bed"][k].update({"corners_mm": corners})


BAD_CAMERAS = {
    "duplicate marker id": (lambda c: c["markers"]["bed"][1].update({"id": 0}), "markers.bed[1].id"),
    "bool marker id": (lambda c: c["markers"]["bed"][2].update({"id": True}), "markers.bed[2].id"),
    "id beyond the dictionary": (lambda c: c["markers"]["bed"][0].update({"id": 50}), "markers.bed[0].id"),
    "negative id": (lambda c: c["markers"]["bed"][0].update({"id": -1}), "markers.bed[0].id"),
    "corners all one point": (set_corners(0, [[0, 0]] * 4), "markers.bed[0].corners_mm"),
    "a corner repeated": (set_corners(1, [[132, 28], [148, 28], [148, 28], [132, 12]]), "markers.bed[1].corners_mm"),
    "corners on a line": (set_corners(2, [[0, 0], [1, 1], [2, 2], [3, 3]]), "markers.bed[2].corners_mm"),
    "corners crossing": (set_corners(2, [[252, 28], [268, 12], [268, 28], [252, 12]]), "markers.bed[2].corners_mm"),
    "corners of 1e300": (set_corners(3, [[0, 0], [1e300, 0], [1e300, 1e300], [0, 1e300]]), "markers.bed[3].corners_mm"),
    "corner integer too large": (set_corners(3, [[0, 0], [10 ** 400, 0], [1, 1], [0, 1]]), "markers.bed[3].corners_mm"),
    "fewer markers than the bed is found from": (lambda c: c["markers"].update({"bed": c["markers"]["bed"][:3]}),
                                                 "markers.bed"),
    "camera matrix bottom row": (lambda c: c["camera_matrix"].__setitem__(2, [5, 0, 1]), "camera_matrix"),
    "camera matrix below the diagonal": (lambda c: c["camera_matrix"][1].__setitem__(0, 1e6), "camera_matrix"),
    "image size of bools": (lambda c: c.update({"image_size": [True, True]}), "image_size"),
}


@pytest.mark.parametrize("name", BAD_CAMERAS)
def test_a_bad_camera_profile_is_refused_naming_the_place(name):
    change, where = BAD_CAMERAS[name]
    place, _ = place_of(lambda: check_camera(mutated(camera.default_profile(), change), "cam.json"))
    assert place == where


def test_the_built_in_camera_profile_passes_the_checks():
    assert check_camera(camera.default_profile(), "cam") == camera.default_profile()


def test_markers_too_far_apart_for_the_photograph_are_refused():
    far = mutated(camera.default_profile(), set_corners(7, [[9000, 9016], [9016, 9016], [9016, 9000], [9000, 9000]]))
    check_camera(far, "cam.json")                       # each marker is sane on its own,
    place, _ = place_of(lambda: pipeline.view_grid(far, pipeline.ORTHO_MM_PER_PX, "cam.json"))
    assert place == "markers.bed"                       # but no one photograph measures them all


# ---------------------------------------------------------------- the command, end to end


@pytest.fixture
def files(defect_case, tmp_path):
    """The defect scene's photograph (some pieces fail), its job with a bed, and the camera profile."""
    job = copy.deepcopy(defect_case["job"])
    job["profile"]["machine"] = {"bed_mm": [400.0, 300.0]}
    (tmp_path / "job.job.json").write_text(json.dumps(job))
    (tmp_path / "camera.json").write_text(json.dumps(camera.default_profile()))
    return {"photo": defect_case["image_path"], "job": job, "dir": tmp_path}


def verify(run_kerf, files, job=None, cam=None):
    d = files["dir"]
    if job is not None:
        (d / "bad.job.json").write_text(json.dumps(job, allow_nan=True))
    if cam is not None:
        (d / "bad.camera.json").write_text(json.dumps(cam, allow_nan=True))
    out = d / "out" / "R.json"
    r = run_kerf("verify", files["photo"], "--job", d / ("bad.job.json" if job is not None else "job.job.json"),
                 "--camera", d / ("bad.camera.json" if cam is not None else "camera.json"), "-o", out)
    return r, out


def assert_refused(r, out, file, place):
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert file in lines[0] and f": {place}: " in lines[0], lines[0]
    assert not out.parent.exists() or not any(out.parent.iterdir())    # nothing written


def nan_tolerances(j):
    j["profile"]["verify"] = {k: math.nan for k in TOLERANCE_KEYS}


CLI_BAD_JOBS = {
    "NaN tolerances would pass the failing pieces": (nan_tolerances, "profile.verify.max_hausdorff_mm"),
    "huge tolerances would pass the failing pieces": (lambda j: j["profile"].update(
        {"verify": {k: 1e308 for k in TOLERANCE_KEYS}}), "profile.verify.max_hausdorff_mm"),
    "string tolerance": (lambda j: j["profile"].update({"verify": {"max_hausdorff_mm": "abc"}}),
                         "profile.verify.max_hausdorff_mm"),
    "profile a string": (lambda j: j.update({"profile": "abc"}), "profile"),
    "integer too large for a float": (lambda j: j["placements"][0]["outline"][0].__setitem__(0, 10 ** 400),
                                      "placements[0].outline[0]"),
    "outline of 1e300 (the picture's labels could not be placed)": (lambda j: j["placements"][0].update(
        {"outline": [[0, 0], [1e300, 0], [1e300, 1e300]]}), "placements[0].outline"),
    "holes a number": (lambda j: j["placements"][0].update({"holes": 5}), "placements[0].holes"),
    "two placements of one piece id": (lambda j: j["placements"][1].update({"piece": "p0"}), "placements[1].piece"),
    "every outline 1000 mm off the bed": (outline_plus_1000, "placements[0].outline"),
}


@pytest.mark.parametrize("name", CLI_BAD_JOBS)
def test_verify_refuses_a_bad_job(run_kerf, files, name):
    change, where = CLI_BAD_JOBS[name]
    r, out = verify(run_kerf, files, job=mutated(files["job"], change))
    assert_refused(r, out, "bad.job.json", where)


CLI_BAD_CAMERAS = {
    "duplicate marker id": (BAD_CAMERAS["duplicate marker id"][0], "markers.bed[1].id"),
    "degenerate corners": (BAD_CAMERAS["corners all one point"][0], "markers.bed[0].corners_mm"),
    "camera matrix bottom row": (BAD_CAMERAS["camera matrix bottom row"][0], "camera_matrix"),
    "huge corners": (BAD_CAMERAS["corners of 1e300"][0], "markers.bed[3].corners_mm"),
}


@pytest.mark.parametrize("name", CLI_BAD_CAMERAS)
def test_verify_refuses_a_bad_camera_profile(run_kerf, files, name):
    change, where = CLI_BAD_CAMERAS[name]
    r, out = verify(run_kerf, files, cam=mutated(camera.default_profile(), change))
    assert_refused(r, out, "bad.camera.json", where)


def test_verify_refuses_a_camera_matrix_the_markers_cannot_be_mapped_with(run_kerf, files):
    cam = mutated(camera.default_profile(), lambda c: c["camera_matrix"][0].__setitem__(2, -1e9))
    r, out = verify(run_kerf, files, cam=cam)
    assert_refused(r, out, "defects.png", "bed markers")


def test_verify_still_judges_a_good_job(run_kerf, files):
    r, out = verify(run_kerf, files)
    assert r.returncode == 1, r.stderr                      # the defect scene: some pieces fail
    good = mutated(files["job"], lambda j: j.update(
        {"placements": [p for p in j["placements"] if p["piece"] in ("p0", "p1", "clean", "moved")]}))
    r, out = verify(run_kerf, files, job=good)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert json.loads(out.read_text())["pass"] is True


# ---------------------------------------------------------------- pictures


def test_piece_ids_alike_once_made_safe_get_pictures_of_their_own(tmp_path, monkeypatch):
    crops = {"a b": np.zeros((4, 4, 3), np.uint8), "a_b": np.full((4, 4, 3), 255, np.uint8)}
    monkeypatch.setattr(report, "piece_crops", lambda *a, **k: crops)
    rep = {"pieces": [], "problems": [], "tolerances": {k: 0.1 for k in TOLERANCE_KEYS},
           "registration": {"markers_found": [], "rms_mm": 0.0}, "pass": True}
    files = report.report_html_files(tmp_path / "r.html", None, rep, {}, None, annotated=np.zeros((4, 4, 3), np.uint8))
    assert len([p for p in files if p.name.startswith("r-a_b") and p.suffix == ".png"]) == 2
