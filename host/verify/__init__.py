"""Verification room: measure every cut piece in a photograph against its nominal outline.

Python API (plain data in and out):
- `verify_image(image, job_doc, camera_doc) -> kerf.report/1 dict`
- `inspect(image, job_doc, camera_doc, image_name=, job_name=, camera_name=) -> (report, details)`;
  `details` feeds the pictures below.
- `annotated_png(image, report, details, camera_doc) -> PNG bytes`,
  `report_html_files(path, image, report, details, camera_doc) -> {path: data}` (the page, <stem>.png and per-piece
  crops beside it).
- `write_outputs(report_path, image, job_doc, camera_doc, ...) -> report`: REPORT.json + <stem>.png + <stem>.html,
  all or nothing (host.fileio.write_files).
"""
# The heavy parts (OpenCV, SciPy) load on first use, so registering `kerf verify` keeps `kerf` quick to start.
_LAZY = {"inspect": "host.verify.pipeline", "verify_image": "host.verify.pipeline",
         "annotate": "host.verify.report", "annotated_png": "host.verify.report",
         "report_html_files": "host.verify.report"}


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'host.verify' has no attribute {name!r}")


def write_outputs(report_path, image, job_doc, camera_doc, html_path=None, png_path=None, **names):
    """Verify and write REPORT.json, the annotated PNG and the HTML page; returns the report."""
    from pathlib import Path

    from host.fileio import json_text, write_files
    from host.verify.pipeline import inspect
    from host.verify.report import annotate, annotated_png, report_html_files

    report_path = Path(report_path)
    report, details = inspect(image, job_doc, camera_doc, **names)
    png_path = Path(png_path) if png_path else report_path.with_suffix(".png")
    html_path = Path(html_path) if html_path else report_path.with_suffix(".html")
    annotated = annotate(image, report, details, camera_doc)
    files = report_html_files(html_path, image, report, details, camera_doc, annotated=annotated)
    if png_path not in files:  # by default the page's overview is the annotated PNG: encoded once
        files[png_path] = annotated_png(image, report, details, camera_doc, annotated=annotated)
    files[report_path] = json_text(report)
    write_files(files)  # the pictures had been written before REPORT.json: a failure between left them alone
    return report
