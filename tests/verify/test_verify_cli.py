"""`kerf verify` on files: outputs, exit status, and one-line errors on bad input."""
import json

import cv2
import numpy as np
import pytest

from hil_sim import camera


@pytest.fixture
def files(defect_case, tmp_path):
    """The defect scene's photograph, its job and the camera profile as files."""
    (tmp_path / "job.job.json").write_text(json.dumps(defect_case["job"]))
    (tmp_path / "camera.json").write_text(json.dumps(camera.default_profile()))
    return {"photo": defect_case["image_path"], "job": tmp_path / "job.job.json", "camera": tmp_path / "camera.json",
            "dir": tmp_path}


def test_verify_writes_report_png_and_html_and_exits_1_on_failure(run_kerf, files):
    out = files["dir"] / "out" / "REPORT.json"
    r = run_kerf("verify", files["photo"], "--job", files["job"], "--camera", files["camera"], "-o", out)
    assert r.returncode == 1, r.stderr
    report = json.loads(out.read_text())
    assert report["format"] == "kerf.report/1" and report["pass"] is False
    status = {e["piece"]: e["status"] for e in report["pieces"]}
    assert status == {"p0": "pass", "p1": "pass", "clean": "pass", "notch": "fail", "bulge": "fail",
                      "corner": "fail", "hole": "fail", "moved": "pass"}
    png = cv2.imread(str(out.with_suffix(".png")))
    assert png is not None and png.shape[1] == 2000
    html = out.with_suffix(".html").read_text()
    assert "FAIL" in html and all(f">{k}<" in html for k in status)
    assert (out.parent / "REPORT-notch.png").exists()
    assert "notch: fail" in r.stdout and "p0: pass" in r.stdout


def test_verify_exits_0_when_every_piece_passes(run_kerf, files):
    job = json.loads(files["job"].read_text())
    job["placements"] = [p for p in job["placements"] if p["piece"] in ("p0", "p1", "clean", "moved")]
    (files["dir"] / "good.job.json").write_text(json.dumps(job))
    out = files["dir"] / "R.json"
    r = run_kerf("verify", files["photo"], "--job", files["dir"] / "good.job.json", "-o", out)
    assert r.returncode == 0, (r.stdout, r.stderr)
    report = json.loads(out.read_text())
    assert report["pass"] is True
    # the defective pieces that are not in this job are seen, and reported as fragments
    frags = [p for p in report["problems"] if p["kind"] == "unexpected-fragment"]
    assert len([p for p in frags if p["area_mm2"] > 1000]) == 4          # the four defective squares
    assert len([p for p in frags if p["area_mm2"] < 120]) == 4           # and the slugs of their holes


def _bad(run_kerf, tmp_path, *args):
    out = tmp_path / "R.json"
    r = run_kerf("verify", *args, "-o", out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not out.exists() and not out.with_suffix(".png").exists()
    return r.stderr


def test_missing_and_unreadable_image(run_kerf, files, tmp_path):
    err = _bad(run_kerf, tmp_path, tmp_path / "nope.png", "--job", files["job"])
    assert "nope.png" in err and "no such file" in err
    (tmp_path / "broken.png").write_bytes(b"not an image at all")
    err = _bad(run_kerf, tmp_path, tmp_path / "broken.png", "--job", files["job"])
    assert "broken.png" in err and "cannot read the image" in err


def test_profile_for_another_resolution(run_kerf, files, tmp_path):
    prof = camera.default_profile()
    prof["image_size"] = [2000, 1500]
    (tmp_path / "small.json").write_text(json.dumps(prof))
    err = _bad(run_kerf, tmp_path, files["photo"], "--job", files["job"],
               "--camera", tmp_path / "small.json")
    assert "small.json" in err and "2000x1500" in err and "4000x3000" in err


def test_too_few_markers_names_the_ones_found(run_kerf, files, tmp_path):
    img = cv2.imread(str(files["photo"]), cv2.IMREAD_GRAYSCALE)
    keep = img.copy()
    img[:] = 20
    # Keep only the two bottom-left markers (ids 0 and 1) visible.
    img[2400:, :1900] = keep[2400:, :1900]
    cv2.imwrite(str(tmp_path / "covered.png"), img)
    err = _bad(run_kerf, tmp_path, tmp_path / "covered.png", "--job", files["job"])
    assert "covered.png" in err and "found 2 of the 10 bed markers" in err and "ids found: 0, 1" in err


def test_job_that_does_not_match_the_image(run_kerf, files, tmp_path):
    job = json.loads((files["job"]).read_text())
    # a piece where the photograph shows the bare bed, beside the sheet (pieces off the camera's view
    # are refused before the photograph is looked at: test_verify_bad_input.py)
    job["placements"] = [{"piece": "elsewhere", "outline": [[15, 60], [25, 60], [25, 80], [15, 80]], "holes": []}]
    (tmp_path / "other.job.json").write_text(json.dumps(job))
    err = _bad(run_kerf, tmp_path, files["photo"], "--job", tmp_path / "other.job.json")
    assert "other.job.json" in err and "does not match" in err


def test_malformed_job_and_camera(run_kerf, files, tmp_path):
    (tmp_path / "bad.job.json").write_text('{"format": "kerf.job/1", "placements": [}')
    err = _bad(run_kerf, tmp_path, files["photo"], "--job", tmp_path / "bad.job.json")
    assert "bad.job.json" in err and "malformed JSON" in err
    prof = camera.default_profile()
    prof["markers"]["dictionary"] = "DICT_NOPE"
    (tmp_path / "c.json").write_text(json.dumps(prof))
    err = _bad(run_kerf, tmp_path, files["photo"], "--job", files["job"], "--camera", tmp_path / "c.json")
    assert "markers.dictionary" in err


def test_default_profile_file_is_the_built_in_one(repo_root):
    on_disk = json.loads((repo_root / "hil_sim" / "data" / "camera.json").read_text())
    assert on_disk == json.loads(json.dumps(camera.default_profile()))
    K = np.array(on_disk["camera_matrix"])
    # about 0.1 mm per pixel at the bed, 500 mm below the camera
    assert 0.09 < camera.DEFAULT_POSE["position_mm"][2] / K[0, 0] < 0.11


def test_a_failure_while_drawing_the_report_leaves_no_output(files, monkeypatch):
    # the pictures were written one by one before REPORT.json: a fault while drawing the page left them behind
    import host.verify.report as report_module
    from host.verify import write_outputs

    def broken(*args):
        raise RuntimeError("drawing failed")

    monkeypatch.setattr(report_module, "html_page", broken)  # a named fake: no real input makes the page fail
    out = files["dir"] / "out"
    out.mkdir()
    image = cv2.imread(str(files["photo"]))
    with pytest.raises(RuntimeError, match="drawing failed"):
        write_outputs(out / "REPORT.json", image, json.loads(files["job"].read_text()),
                      json.loads(files["camera"].read_text()))
    assert list(out.iterdir()) == []
