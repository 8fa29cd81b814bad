"""Pictures and the human-readable page of a verification.

The annotated image is the photograph itself with, per piece: the nominal outline at
the pose where the piece was found (cyan), the measured edge coloured by its
deviation (green 0 → yellow at half the Hausdorff tolerance → red at the tolerance
and beyond), failing places circled and labelled, pieces not cut free / missing and
unexpected fragments labelled.  Drawing maps bed mm to photograph pixels with the
same homography and lens model the measurement used.
"""
import html
from pathlib import Path

import cv2
import numpy as np

from host.verify.rectify import bed_to_image

CYAN, RED, ORANGE, MAGENTA, WHITE = (255, 255, 0), (0, 0, 255), (0, 140, 255), (255, 0, 255), (255, 255, 255)
OVERVIEW_MAX_WIDTH = 2000


def deviation_colours(dev, tolerance):
    """BGR colours (N, 3) for deviations: green -> yellow -> red at `tolerance`."""
    x = np.clip(np.abs(dev) / max(tolerance, 1e-9), 0.0, 1.0)
    r = np.clip(2.0 * x, 0, 1) * 255
    g = np.clip(2.0 * (1.0 - x), 0, 1) * 255
    return np.column_stack([np.zeros_like(r), g, r]).astype(np.uint8)


def _label(img, text, xy, colour):
    x, y = int(xy[0]), int(xy[1])
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, 1.2, (0, 0, 0), 6, cv2.LINE_AA)
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, 1.2, colour, 2, cv2.LINE_AA)


def _dots(img, px, colours, radius=1):
    h, w = img.shape[:2]
    p = np.round(px).astype(int)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            x, y = p[:, 0] + dx, p[:, 1] + dy
            ok = (x >= 0) & (y >= 0) & (x < w) & (y < h)
            img[y[ok], x[ok]] = colours[ok]


def annotate(image, report, details, camera_doc):
    """The annotated photograph (BGR uint8, full resolution)."""
    img = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image[..., :3].copy()
    H = details["H"]
    to_img = lambda pts: bed_to_image(pts, camera_doc, H)  # noqa: E731
    tol = report["tolerances"]["max_hausdorff_mm"]
    for entry in report["pieces"]:
        det = details["pieces"].get(str(entry["piece"]))
        if det is not None:
            for ring in det["nominal_bed"]:
                cv2.polylines(img, [np.round(to_img(ring) * 4).astype(np.int32)], True, CYAN, 1, cv2.LINE_AA, shift=2)
            _dots(img, to_img(det["edge_bed"]), deviation_colours(det["edge_dev"], tol))
            centre = to_img(np.mean(det["nominal_bed"][0], axis=0, keepdims=True))[0]
            colour = (0, 200, 0) if entry["status"] == "pass" else RED
            _label(img, f"{entry['piece']} {entry['status']} H={entry['hausdorff_mm']:.3f}mm", centre - [120, 0], colour)
            for k, place in enumerate(p for p in entry.get("places", []) if p.get("fails")):
                c = to_img([place["at_mm"]])[0]
                cv2.circle(img, (int(c[0]), int(c[1])), 40, RED, 3, cv2.LINE_AA)
                _label(img, f"{place['kind']} {place['depth_mm']:.2f}mm", c + [45, -10 + 40 * (k % 2)], RED)
        else:
            pl = details.get("placements", {}).get(str(entry["piece"]))
            if pl is not None:
                cv2.polylines(img, [np.round(to_img(np.asarray(pl)) * 4).astype(np.int32)], True, ORANGE, 2,
                              cv2.LINE_AA, shift=2)
                centre = to_img(np.mean(np.asarray(pl), axis=0, keepdims=True))[0]
                _label(img, f"{entry['piece']} {entry['status']}", centre - [100, 0], ORANGE)
            for b in entry.get("bridges", []):
                c = to_img([b["at_mm"]])[0]
                cv2.circle(img, (int(c[0]), int(c[1])), 30, ORANGE, 3, cv2.LINE_AA)
    for prob in report["problems"]:
        if prob["kind"] == "unexpected-fragment":
            c = to_img([prob["at_mm"]])[0]
            cv2.circle(img, (int(c[0]), int(c[1])), 40, MAGENTA, 3, cv2.LINE_AA)
            _label(img, f"fragment {prob['area_mm2']:.0f}mm2", c + [45, 0], MAGENTA)
    return img


def overview(img):
    f = min(1.0, OVERVIEW_MAX_WIDTH / img.shape[1])
    return cv2.resize(img, None, fx=f, fy=f, interpolation=cv2.INTER_AREA) if f < 1 else img


def png_bytes(img):
    ok, buf = cv2.imencode(".png", img)
    return buf.tobytes()


def annotated_png(image, report, details, camera_doc, annotated=None):
    """The annotated photograph (scaled to at most 2000 px wide) as PNG bytes."""
    annotated = annotate(image, report, details, camera_doc) if annotated is None else annotated
    return png_bytes(overview(annotated))


def piece_crops(annotated, report, details, camera_doc, margin_mm=4.0):
    """Full-resolution crops of the annotated photograph around each found piece: {piece: BGR}."""
    out = {}
    for entry in report["pieces"]:
        det = details["pieces"].get(str(entry["piece"]))
        if det is None:
            continue
        ring = np.asarray(det["nominal_bed"][0])
        lo, hi = ring.min(axis=0) - margin_mm, ring.max(axis=0) + margin_mm
        corners = bed_to_image([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]], camera_doc, details["H"])
        x0, y0 = np.maximum(np.floor(corners.min(axis=0)).astype(int), 0)
        x1, y1 = np.ceil(corners.max(axis=0)).astype(int)
        crop = annotated[y0:y1, x0:x1]
        if crop.size:
            out[str(entry["piece"])] = crop
    return out


def _fmt(v, spec):
    return "–" if v is None else format(v, spec)


def html_page(report, overview_name, crop_names):
    rows = []
    for e in report["pieces"]:
        cls = "pass" if e["status"] == "pass" else "fail"
        why = "; ".join(e.get("reasons", [])) or ("not cut free" if e["status"] == "not-free" else
                                                  "not found" if e["status"] == "missing" else "")
        rows.append(f"<tr class='{cls}'><td>{html.escape(str(e['piece']))}</td><td>{e['status']}</td>"
                    f"<td>{_fmt(e.get('hausdorff_mm'), '.3f')}</td><td>{_fmt(e.get('mean_deviation_mm'), '.3f')}</td>"
                    f"<td>{_fmt(e.get('p95_deviation_mm'), '.3f')}</td><td>{_fmt(e.get('area_error_mm2'), '.2f')}</td>"
                    f"<td>{_fmt(e.get('area_error_rel') and 100 * e['area_error_rel'], '+.2f')}</td>"
                    f"<td>{html.escape(why)}</td></tr>")
    t = report["tolerances"]
    problems = "".join(f"<li>{html.escape(p['message'])}</li>" for p in report["problems"]) or "<li>none</li>"
    crops = "".join(f"<figure><img src='{html.escape(n)}'><figcaption>{html.escape(k)}</figcaption></figure>"
                    for k, n in crop_names.items())
    verdict = "PASS" if report["pass"] else "FAIL"
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>kerf verification: {verdict}</title>
<style>body{{font-family:sans-serif;margin:1em}} table{{border-collapse:collapse}} td,th{{border:1px solid #999;padding:3px 8px;text-align:right}}
td:first-child,td:nth-child(2),td:last-child{{text-align:left}} tr.pass td:nth-child(2){{color:#080}} tr.fail td:nth-child(2){{color:#c00;font-weight:bold}}
img{{max-width:100%}} figure{{display:inline-block;margin:4px;vertical-align:top}} figure img{{max-width:600px}}</style></head>
<body><h1>kerf verification: {verdict}</h1>
<p>Tolerances: Hausdorff ≤ {t['max_hausdorff_mm']} mm, mean edge deviation ≤ {t['max_mean_deviation_mm']} mm,
area error ≤ {100 * t['max_area_error_rel']:.2f} %. Bed markers used: {report['registration']['markers_found']}
(registration residual {report['registration']['rms_mm']:.4f} mm).</p>
<table><tr><th>piece</th><th>status</th><th>Hausdorff mm</th><th>mean dev mm</th><th>p95 dev mm</th><th>area err mm²</th><th>area err %</th><th>why</th></tr>
{''.join(rows)}</table>
<h2>Problems</h2><ul>{problems}</ul>
<h2>Photograph</h2><p>Cyan: nominal outline where the piece was found; dots: measured edge, green → red as the deviation
approaches the Hausdorff tolerance; red circles: failing places.</p>
<img src="{html.escape(overview_name)}">
<h2>Pieces</h2>{crops}
</body></html>
"""


def report_html_files(path, image, report, details, camera_doc, annotated=None):
    """{path: data} of report.html and its pictures beside it (<stem>.png overview, <stem>-<piece>.png crops)."""
    path = Path(path)
    annotated = annotate(image, report, details, camera_doc) if annotated is None else annotated
    over_name = f"{path.stem}.png"
    files = {path.with_name(over_name): png_bytes(overview(annotated))}
    crop_names = {}
    for piece, crop in piece_crops(annotated, report, details, camera_doc).items():
        safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in piece)
        name, n = f"{path.stem}-{safe}.png", 1
        while name in crop_names.values():   # ids alike once made safe ("a b", "a_b") must not share a picture
            name, n = f"{path.stem}-{safe}-{n}.png", n + 1
        files[path.with_name(name)] = png_bytes(crop)
        crop_names[piece] = name
    files[path] = html_page(report, over_name, crop_names)
    return files
