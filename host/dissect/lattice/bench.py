"""`make bench-lattice`: every case of the reference cases.csv through `kerf dissect lattice`.

Reports pieces found against the reference count and the lower bound (bounds.py), wall
seconds, and evaluations of D per second (a separate timing of the compiled distance kernel
on random clusterings with the case's reference piece count, in process CPU time so that
other load on the machine matters less).  `--warm-up` only compiles the kernels into
numba's cache (a build step).
"""
import argparse
import csv
import os
import resource
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REFERENCE = Path("/work/shared/reference/lattice")


def warm_up():
    from host.dissect.lattice.figures import element_graph
    from host.dissect.lattice.search import make_problem, warm_up as compile_all

    occ = np.ones((2, 3), bool)
    figs = [element_graph("square", occ), element_graph("square", occ.T.copy())]
    for f in figs:
        f["name"], f["path"] = "warm-up", "-"
    compile_all(make_problem("square", figs))
    cube = [element_graph("cubic", np.ones((2, 2, 2), bool)), element_graph("cubic", np.ones((1, 2, 4), bool))]
    compile_all(make_problem("cubic", cube))


def d_rate(files, k, seconds=1.0):
    """Evaluations of D per second of CPU time on random k-clusterings of the case's figures."""
    from host.dissect.lattice import refine as R
    from host.dissect.lattice.figures import load_figures
    from host.dissect.lattice.search import make_problem

    lattice, figs = load_figures(files)
    prob = make_problem(lattice, figs)
    P = prob["packed"]
    state = np.array([np.uint64(2012)], np.uint64)
    labels = R.seed_all(P["nbrs"], P["eoff"], np.full(P["eoff"][-1], -1, np.int64), k, state)
    args = (P["coords"], P["eoff"], P["grid"], P["goff"], P["origin"], P["dims"], prob["perms"], prob["signs"],
            prob["step"], prob["counter"])
    R.match_figures(*args, labels, 0, 1, k)
    t0, n = time.process_time(), 0
    while time.process_time() - t0 < seconds:
        R.match_figures(*args, labels, 0, 1, k)
        n += 1
    return n * k * k / (time.process_time() - t0)


def _children_cpu():
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def run_case(row, workers, seed, time_limit):
    files = [REFERENCE / f for f in row["figures"].split()]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        t0 = time.time()
        cpu0 = _children_cpu()
        r = subprocess.run([sys.executable, "-m", "host.cli", "dissect", "lattice", *map(str, files), "-o", str(out),
                            "--workers", str(workers), "--seed", str(seed), "--time-limit", str(time_limit),
                            "--no-pictures"], capture_output=True, text=True)
        wall = time.time() - t0
        cpu = _children_cpu() - cpu0
        doc = json.loads(out.read_text()) if out.exists() else None
    ref = int(row["reference_pieces"]) if row["reference_pieces"].strip() else None
    pieces = doc["pieces"] if doc else None
    exact = bool(doc and doc["stats"].get("exact"))
    k = ref or (pieces if pieces else 4)
    bound = doc["stats"].get("lower_bound") if doc else None
    return {"case": row["case"], "lattice": row["lattice"], "reference": ref, "pieces": pieces, "exact": exact,
            "lower_bound": bound, "met": exact and (ref is None or pieces <= ref),
            "minimal": exact and pieces == bound, "seconds": round(wall, 1), "cpu_seconds": round(cpu, 1),
            "interlocked": doc["stats"].get("interlocked") if doc else None,
            "d_per_s": d_rate(files, k), "exit": r.returncode, "stderr": r.stderr.strip()[-200:]}


def table(results, workers):
    lines = [f"| case | lattice | reference pieces | pieces found | lower bound | exact | met | seconds ({workers} workers) "
             "| CPU seconds | D evaluations/s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        found = r["pieces"] if r["pieces"] is not None else "-"
        if r["interlocked"]:
            found = f"{found} (interlocked)"
        met = "yes" if r["met"] else ("no: the fewest possible (= lower bound)" if r["minimal"] else "no")
        lines.append(f"| {r['case']} | {r['lattice']} | {r['reference'] or '—'} | {found} | {r['lower_bound'] or '—'} | "
                     f"{'yes' if r['exact'] else 'no'} | {met} | {r['seconds']} | {r['cpu_seconds']} | "
                     f"{r['d_per_s'] / 1e6:.2f} M |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--warm-up", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cases", nargs="*", help="only these case names")
    ap.add_argument("--out", default="out/bench-lattice.md")
    args = ap.parse_args(argv)
    if args.warm_up:
        warm_up()
        return 0
    rows = list(csv.DictReader(open(REFERENCE / "cases.csv")))
    if args.cases:
        rows = [r for r in rows if r["case"] in args.cases]
    results = []
    for row in rows:
        limit = 300 if row["lattice"] == "cubic" else 60
        res = run_case(row, args.workers, args.seed, limit)
        print(json.dumps(res), flush=True)
        results.append(res)
    text = table(results, args.workers) + f"\n(load average when finished: {os.getloadavg()[0]:.1f})\n"
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
