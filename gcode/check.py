"""The G-code checker: `check_program(text, job=None, profile=None) -> list of findings`.

A finding is `{"rule": name, "line": source line or None, "message": text}`.  Rules:
  syntax          the program cannot be read (an unknown word, an arc whose radii differ)
  rapid-tool-on   a G0 while the laser fires (M3/M4 with S > 0); router: a G0 in XY below the sheet top
  outside-bed     a move leaves the bed (0..bed width, 0..bed depth)
  power-range     S above the tool's maximum
  open-contour    a cut contour (feed moves between rapids, engraving excluded) that does not close
  cut-twice       a stretch cut more often than the job's passes (parallel overlap at one Z)
  compensation    (with a job) a contour on the wrong side of its nominal outline/hole, or off by more
                  than 0.02 mm from the job's `compensation_mm`
  missing-contour (with a job) a placed outline or hole that no contour cuts
  hole-order      (with a job) a hole cut after its piece's outline
Engraving is told apart from cutting by power (laser: S below the program's cutting S) or,
for a router, by an open contour that stays within 0.5 mm of the top.
"""
import math
import re

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from gcode.reader import GcodeError, cutting, read_program

CLOSE_TOL = 0.01      # mm: a contour closes when it comes back within this of a point it passed
OVERLAP_TOL = 0.01    # mm: two cut stretches closer than this, and parallel, are the same cut
COMP_TOL = 0.02       # mm: allowed error of the compensation offset


def _finding(rule, line, message):
    return {"rule": rule, "line": line, "message": message}


def header_info(text):
    """(profile name, passes) from kerf's header comment, when present."""
    name = passes = None
    m = re.search(r"profile: ([\w.-]+)", text[:4000])
    if m:
        name = m.group(1)
    m = re.search(r"(\d+) pass\(es\)", text[:4000])
    if m:
        passes = int(m.group(1))
    return name, passes


def contours_of(segs, laser):
    """Lists of consecutive feed segments between rapids that cut something."""
    out, cur = [], []
    for s in segs:
        if s["motion"] == "G0":
            if any(cutting(c, laser) for c in cur):
                out.append(cur)
            cur = []
        else:
            cur.append(s)
    if any(cutting(c, laser) for c in cur):
        out.append(cur)
    return out


def _polyline(contour, laser):
    pts = [contour[0]["points"][0]]
    for s in contour:
        pts.extend(s["points"][1:])
    return np.asarray(pts, float)


def closed_loop(pts, max_leftover):
    """(i, j) with pts[i] ≈ pts[j] enclosing the longest loop, if what lies outside it is at most
    max_leftover long (lead-in and lead-out); None when the contour is open."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s_at = np.concatenate([[0.0], np.cumsum(seg)])
    keys = {}
    best = None
    for k, p in enumerate(np.round(pts / CLOSE_TOL).astype(np.int64)):
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                first = keys.get((p[0] + dx, p[1] + dy))
                if first is not None and np.hypot(*(pts[k] - pts[first])) <= CLOSE_TOL \
                        and s_at[k] - s_at[first] > 4 * CLOSE_TOL:
                    if best is None or s_at[k] - s_at[first] > s_at[best[1]] - s_at[best[0]]:
                        best = (first, k)
        keys.setdefault((p[0], p[1]), k)
    if best is None:
        return None
    leftover = s_at[-1] - (s_at[best[1]] - s_at[best[0]])
    return best if leftover <= max_leftover + 1e-9 else None


def _is_engraving(contour, laser, cut_s):
    if laser:
        return max(s["s"] for s in contour if cutting(s, laser)) < cut_s - 1e-9
    zmin = min(min(s["start"][2], s["end"][2]) for s in contour)
    return zmin > -0.5


def check_rapids_and_bed(segs, laser, bed, max_s):
    out = []
    for s in segs:
        if s["motion"] == "G0":
            if laser and s["tool_on"] and s["s"] > 0:
                out.append(_finding("rapid-tool-on", s["line"], f"G0 with the laser on ({s['mode']} S{s['s']:g})"))
            if not laser and min(s["start"][2], s["end"][2]) < -1e-9 and \
                    np.hypot(s["end"][0] - s["start"][0], s["end"][1] - s["start"][1]) > 1e-9:
                out.append(_finding("rapid-tool-on", s["line"], f"G0 across the sheet below its top (Z{s['end'][2]:g})"))
        pts = s["points"]
        if bed is not None and (pts[:, 0].min() < -1e-6 or pts[:, 1].min() < -1e-6 or
                                pts[:, 0].max() > bed[0] + 1e-6 or pts[:, 1].max() > bed[1] + 1e-6):
            out.append(_finding("outside-bed", s["line"], f"move to X{s['end'][0]:.3f} Y{s['end'][1]:.3f} leaves "
                                f"the {bed[0]:g} x {bed[1]:g} mm bed"))
        if max_s is not None and laser and s["s"] > max_s + 1e-9:
            out.append(_finding("power-range", s["line"], f"S{s['s']:g} above the maximum S{max_s:g}"))
    return out


def check_overlaps(segs, laser, passes):
    """Parallel stretches at one Z cut more than `passes` times."""
    chords, lines = [], []
    crossing = set() if laser else tab_crossings(segs)
    for n, s in enumerate(segs):
        if not cutting(s, laser) or n in crossing:
            continue
        pts = s["points"]
        step = max(1, (len(pts) - 1) // 8)
        for k in range(0, len(pts) - 1, step):
            a, b = pts[k], pts[min(k + step, len(pts) - 1)]
            if np.hypot(*(b - a)) > 4 * OVERLAP_TOL:
                chords.append((a, b, s["end"][2] if s["start"][2] == s["end"][2] else None))
                lines.append(s["line"])
    if not chords:
        return []
    geoms = np.array([LineString([a, b]) for a, b, _ in chords], dtype=object)
    tree = shapely.STRtree(geoms)
    mids = shapely.points([(a + b) / 2 for a, b, _ in chords])
    src, hit = tree.query(mids, predicate="dwithin", distance=OVERLAP_TOL)
    dirs = np.array([(b - a) / np.hypot(*(b - a)) for a, b, _ in chords])
    z = np.array([np.nan if c[2] is None else c[2] for c in chords])
    parallel = np.abs(dirs[src, 0] * dirs[hit, 1] - dirs[src, 1] * dirs[hit, 0]) < math.sin(math.radians(5))
    same_z = np.isclose(z[src], z[hit]) & ~np.isnan(z[src])
    keep = parallel & same_z
    counts = np.bincount(src[keep], minlength=len(chords))
    out, seen = [], set()
    for k in np.nonzero(counts > passes)[0]:
        if lines[k] in seen:
            continue
        seen.add(lines[k])
        out.append(_finding("cut-twice", lines[k], f"cut {counts[k]} times (allowed {passes}) near "
                            f"X{(chords[k][0][0] + chords[k][1][0]) / 2:.3f} Y{(chords[k][0][1] + chords[k][1][1]) / 2:.3f}"))
    return out


def _pure_z(s):
    return s["motion"] != "G0" and s["start"][:2] == s["end"][:2] and s["start"][2] != s["end"][2]


def tab_crossings(segs):
    """Indexes of router moves crossing a tab: after a feed lift (Z up, no XY) and before the feed
    back down.  Later passes cross a tab again at its top through already-cut space, so these do not
    count as cutting twice."""
    out, lifted = set(), False
    for n, s in enumerate(segs):
        if s["motion"] == "G0":
            lifted = False
        elif _pure_z(s):
            lifted = s["end"][2] > s["start"][2] and min(s["start"][2], s["end"][2]) < 0
        elif lifted:
            out.add(n)
    return out


def check_job(loops, job):
    """Compensation side and size, missing contours, holes before outlines."""
    out = []
    comp = float(job.get("compensation_mm", float(job["profile"]["tool"]["kerf_mm"]) / 2))
    rings = []
    for pl in job["placements"]:
        rings.append((pl["piece"], "outline", Polygon(pl["outline"])))
        for h in pl.get("holes") or []:
            rings.append((pl["piece"], "hole", Polygon(h)))
    cut_at = {}
    tree = shapely.STRtree([r[2].exterior for r in rings])
    for idx, (line, loop) in enumerate(loops):
        lp = LineString(loop)
        near = np.atleast_1d(tree.query_nearest(lp, all_matches=True))
        ring = int(min(near, key=lambda r: lp.hausdorff_distance(rings[r][2].exterior)))
        pid, kind, nominal = rings[ring]
        cut_at.setdefault((pid, kind, ring), idx)
        samples = [lp.interpolate(t) for t in np.linspace(0, lp.length, 64, endpoint=False)]
        d = np.array([nominal.exterior.distance(p) for p in samples])
        inside = np.array([nominal.contains(p) for p in samples])
        wrong = (inside if kind == "outline" else ~inside) & (d > COMP_TOL / 4)
        if comp > 0 and wrong.mean() > 0.02:
            out.append(_finding("compensation", line, f"contour of {kind} of {pid} runs on the wrong side "
                                f"({'inside' if kind == 'outline' else 'outside'} the nominal {kind})"))
        elif abs(float(np.median(d)) - comp) > COMP_TOL:
            out.append(_finding("compensation", line, f"contour of {kind} of {pid} is {np.median(d):.3f} mm from "
                                f"the nominal {kind}, expected {comp:.3f} mm"))
    for r, (pid, kind, _) in enumerate(rings):
        if (pid, kind, r) not in cut_at:
            out.append(_finding("missing-contour", None, f"no contour cuts the {kind} of {pid}"))
    outline_at = {pid: i for (pid, kind, _), i in cut_at.items() if kind == "outline"}
    for (pid, kind, _), i in cut_at.items():
        if kind == "hole" and pid in outline_at and i > outline_at[pid]:
            out.append(_finding("hole-order", loops[i][0], f"a hole of {pid} is cut after its outline"))
    return out


def check_program(text, job=None, profile=None):
    """Findings of a G-code program (see module docstring); empty when it passes every rule.

    job: a kerf.job/1 dict (its profile gives bed, tool and passes); profile: a resolved profile
    dict used when there is no job."""
    try:
        segs = read_program(text)
    except GcodeError as e:
        return [_finding("syntax", e.line, e.problem)]
    prof = job["profile"] if job else profile
    name, header_passes = header_info(text)
    if prof is None:
        from gcode.profile import DEFAULT_PROFILE, resolve_profile
        try:
            prof = resolve_profile(name or DEFAULT_PROFILE)
        except Exception:         # an unknown profile name in a comment: the default's bed and rules
            prof = resolve_profile(DEFAULT_PROFILE)
    laser = (prof["tool"]["kind"] == "laser") if prof else True
    bed = prof["machine"]["bed_mm"] if prof else None
    max_s = prof["tool"].get("max_s") if prof and laser else None
    passes = int(prof["material"].get("passes", 1)) if prof and laser else (header_passes or 1)
    if not job and header_passes:
        passes = header_passes               # the program's own header knows a --passes override
    if prof and not laser:
        passes = 1                           # step-down passes are at different depths
    findings = check_rapids_and_bed(segs, laser, bed, max_s)
    contours = contours_of(segs, laser)
    cut_s = max((s["s"] for c in contours for s in c if cutting(s, laser)), default=0.0)
    if job:
        cut_s = float(job["profile"]["material"].get("power_s", cut_s)) if laser else cut_s
    cam = prof["cam"] if prof else {}
    max_leftover = float(cam.get("lead_in_mm", 5.0)) + float(cam.get("lead_out_mm", 5.0)) + 0.1
    loops = []
    for c in contours:
        if _is_engraving(c, laser, cut_s):
            continue
        pts = _polyline(c, laser)
        ij = closed_loop(pts, max_leftover)
        if ij is None:
            findings.append(_finding("open-contour", c[0]["line"], f"contour starting at X{pts[0][0]:.3f} "
                                     f"Y{pts[0][1]:.3f} does not close (ends at X{pts[-1][0]:.3f} Y{pts[-1][1]:.3f})"))
        elif laser or min(s["end"][2] for s in c) <= min(s["end"][2] for s in segs) + 1e-9:
            loops.append((c[0]["line"], pts[ij[0]:ij[1] + 1]))
    findings += check_overlaps(segs, laser, passes)
    if job:
        findings += check_job(_last_pass(loops), job)
    return findings


def _last_pass(loops):
    """One loop per distinct closed path (passes repeat the same loop)."""
    out, seen = [], []
    for line, loop in loops:
        key = (round(float(loop[:, 0].mean()), 3), round(float(loop[:, 1].mean()), 3), len(loop))
        if key in seen:
            continue
        seen.append(key)
        out.append((line, loop))
    return out


def check_file(path, job_path=None, profile=None):
    """`kerf gcode --check FILE [--job JOB]`: print findings; 0 when none, 1 otherwise."""
    from pathlib import Path

    from host.errors import InputError
    from host.fileio import read_format

    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, None, "no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(path, None, f"cannot read: {e}") from None
    if not text.strip():
        raise InputError(path, None, "empty G-code file")
    job = read_format(job_path, "kerf.job") if job_path else None
    prof = None
    if profile and not job:
        from gcode.profile import resolve_profile
        prof = resolve_profile(profile)
    findings = check_program(text, job=job, profile=prof)
    if findings and findings[0]["rule"] == "syntax":
        raise InputError(path, f"line {findings[0]['line']}", findings[0]["problem"] if "problem" in findings[0]
                         else findings[0]["message"])
    for f in findings:
        where = f"line {f['line']}: " if f["line"] else ""
        print(f"{path}: {where}{f['rule']}: {f['message']}")
    n = len(findings)
    print(f"{path}: {'ok' if n == 0 else f'{n} finding(s)'}")
    return 0 if n == 0 else 1

