"""Reading and writing the plant trace (CONTRACTS §6): `t_s,x_mm,y_mm,z_mm,power,state` rows."""

import numpy as np

from host.errors import InputError

HEADER = ["t_s", "x_mm", "y_mm", "z_mm", "power", "state"]
COLUMNS = HEADER[:5]


def parse_trace(text, source="trace"):
    """A trace's text -> {'t_s', 'x_mm', 'y_mm', 'z_mm', 'power': float arrays, 'state': list of str}."""
    lines = text.splitlines()
    if not lines or [h.strip() for h in lines[0].split(",")] != HEADER:
        raise InputError(source, "line 1", f"expected the header {','.join(HEADER)}")
    rows, states = [], []
    for n, line in enumerate(lines[1:], 2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != 6:
            raise InputError(source, f"line {n}", f"expected 6 fields, got {len(fields)}")
        try:
            rows.append([float(f) for f in fields[:5]])
        except ValueError:
            raise InputError(source, f"line {n}", "a number field is not a number") from None
        states.append(fields[5].strip())
    arr = np.array(rows, dtype=np.float64).reshape(-1, 5)
    bad_rows = ~np.all(np.isfinite(arr), axis=1) | (arr[:, 4] < 0) | (arr[:, 4] > 1)
    if np.any(bad_rows):
        k = int(np.argmax(bad_rows))
        what = "power must be from 0 to 1 (CONTRACTS §6)" if np.all(np.isfinite(arr[k])) else "a number is not finite"
        raise InputError(source, f"line {_line_of(lines, k)}", what)
    if arr.size and np.any(np.diff(arr[:, 0]) < 0):
        bad = int(np.argmax(np.diff(arr[:, 0]) < 0)) + 1
        raise InputError(source, f"line {_line_of(lines, bad)}", "time goes backwards")
    out = {name: arr[:, k].copy() for k, name in enumerate(COLUMNS)}
    out["state"] = states
    return out


def _line_of(lines, row):
    """The file's line number of data row `row` (blank lines are skipped)."""
    seen = -1
    for n, line in enumerate(lines[1:], 2):
        if line.strip():
            seen += 1
            if seen == row:
                return n
    return len(lines)


def read_trace(path):
    from host.fileio import read_text

    return parse_trace(read_text(path, encoding="ascii", what="a trace CSV"), str(path))


def format_trace(trace):
    """The trace dict as CSV text (the inverse of parse_trace)."""
    out = [",".join(HEADER)]
    for k in range(len(trace["t_s"])):
        out.append("%.6f,%.4f,%.4f,%.4f,%.4f,%s" % (trace["t_s"][k], trace["x_mm"][k], trace["y_mm"][k],
                                                   trace["z_mm"][k], trace["power"][k], trace["state"][k]))
    return "\n".join(out) + "\n"


def synthetic_trace(path_xy, feed_mm_min, power, dt=0.001, z=0.0, t0=0.0, state="Run"):
    """A constant-speed trace along a polyline, one row per dt (the firmware's row rate) —
    for material calibration and tests that must not depend on the planner's acceleration."""
    pts = np.asarray(path_xy, dtype=float)
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    s_total = float(lengths.sum())
    v = feed_mm_min / 60.0
    n = max(1, int(np.ceil(s_total / v / dt)))
    s = np.linspace(0.0, s_total, n + 1)
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    x = np.interp(s, cum, pts[:, 0])
    y = np.interp(s, cum, pts[:, 1])
    t = t0 + s / v
    p = np.full_like(t, power)
    p[-1] = 0.0  # the tool goes off at the end of the path
    return {"t_s": t, "x_mm": x, "y_mm": y, "z_mm": np.full_like(t, z), "power": p, "state": [state] * len(t)}


def concat_traces(*traces):
    out = {k: np.concatenate([tr[k] for tr in traces]) for k in COLUMNS}
    out["state"] = [s for tr in traces for s in tr["state"]]
    return out
