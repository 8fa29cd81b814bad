"""The cell's photograph: cut the job's sheet from the trace, lay out the top view, form the camera image,
and spoil it as the scenario's camera faults say (a dark frame, a blurred frame)."""
import cv2
import numpy as np

from hil_sim.cut import cut_job, job_bed
from hil_sim.scenario import load_scenario

TOP_VIEW_MM_PER_PX = 0.05


def camera_lighting(scenario):
    """Keyword arguments for hil_sim.camera.photograph from the scenario's camera faults."""
    lighting = {}
    for fault in load_scenario(scenario)["camera"]:
        if fault["kind"] == "camera-dark":
            lighting["exposure"] = fault.get("gain", 0.05)
        elif fault["kind"] == "camera-blur":
            lighting["blur_px"] = fault.get("sigma_px", 6.0)
    return lighting


def job_scene(job, trace_path, seed=0, settle=None, mm_per_px=TOP_VIEW_MM_PER_PX):
    """(top view, mm_per_px, truth) of a job's sheet after a trace — truth: {'pieces', 'state'}."""
    from hil_sim.topview import top_view

    state, pieces = cut_job(trace_path, job, seed=seed, settle=settle or None)
    view, s = top_view(state, job_bed(job), mm_per_px, pieces=pieces, seed=seed)
    return view, s, {"pieces": pieces, "state": state}


def photograph_scene(view, mm_per_px, camera_doc=None, scenario=None, seed=0):
    """The camera's image of a top view, spoilt by the scenario's camera faults."""
    from hil_sim import camera

    doc = camera_doc or camera.default_profile()
    return camera.photograph(view, mm_per_px, doc, seed, **camera_lighting(scenario))


def photograph_job(job, trace_path, camera_doc=None, scenario=None, seed=0, mm_per_px=TOP_VIEW_MM_PER_PX):
    """(uint8 image, truth) — truth: {'pieces': free pieces (hil_sim.pieces), 'state': the sheet}."""
    scen = load_scenario(scenario)
    view, s, truth = job_scene(job, trace_path, seed, scen["settle"], mm_per_px)
    return photograph_scene(view, s, camera_doc, scen, seed), truth


def capture_file(out_path, job_path, trace_path, camera=None, scenario=None, seed=0):
    from pathlib import Path

    from host.errors import InputError
    from host.fileio import atomic_write, read_format
    from host.verify.profile import read_camera

    ext = Path(out_path).suffix.lower()
    if ext not in (".png", ".tif", ".tiff", ".bmp"):
        raise InputError(out_path, None, "the image name must end in .png (or .tif, .bmp): lossless formats only")
    job = read_format(job_path, "kerf.job")
    camera_doc = read_camera(camera) if camera else None
    image, _ = photograph_job(job, trace_path, camera_doc, scenario, seed)
    ok, data = cv2.imencode(ext, np.ascontiguousarray(image))
    if not ok:
        raise InputError(out_path, None, "cannot encode the image")
    atomic_write(out_path, data.tobytes())
