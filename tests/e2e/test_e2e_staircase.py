"""One real job through every room: pieces → G-code → firmware on the simulated cell → trace →
photograph → verification, with the trace checked for laser safety and complete, single cuts."""
import json
from pathlib import Path

import pytest

from hil_sim.safety import cut_coverage, violations
from hil_sim.trace import read_trace

REPO = Path(__file__).resolve().parents[2]
OUTPUTS = ["job.nc", "job.job.json", "trace.csv", "camera.png", "camera.json", "REPORT.json", "report.html"]


def recipe(tmp_path, compensate=True):
    text = (REPO / "examples/staircase.toml").read_text()
    text = text.replace('file = "staircase.pieces.json"', f'file = "{REPO / "examples/staircase.pieces.json"}"')
    text = text.replace('material = "plywood-3mm"', f'material = "plywood-3mm"\ncompensate = {str(compensate).lower()}')
    path = tmp_path / f"staircase-{compensate}.toml"
    path.write_text(text)
    return path


def check_trace(out):
    trace = read_trace(out / "trace.csv")
    program = (out / "job.nc").read_text()
    assert violations(trace, program) == []
    cov = cut_coverage(trace, program)
    assert cov, "no cutting moves found in the trace"
    for line, length, cut, twice in cov:
        assert cut >= length - 0.05, f"line {line + 1}: cut {cut:.3f} of {length:.3f} mm"
        assert twice <= 0.05, f"line {line + 1}: {twice:.3f} mm cut twice"


@pytest.mark.slow
def test_staircase_job_passes_every_room(tmp_path, run_kerf):
    out = tmp_path / "out"
    r = run_kerf("run", recipe(tmp_path), "-o", out)
    assert r.returncode == 0, r.stdout + r.stderr
    for name in OUTPUTS:
        assert (out / name).is_file(), name
    report = json.loads((out / "REPORT.json").read_text())
    assert report["format"] == "kerf.report/1" and report["pass"] is True
    assert sorted(p["piece"] for p in report["pieces"]) == ["p0", "p1"]
    for p in report["pieces"]:
        assert p["status"] == "pass"
        assert p["mean_deviation_mm"] < 0.06
    assert "every piece passed" in r.stdout and "mm" in r.stdout
    check_trace(out)


@pytest.mark.slow
def test_uncompensated_job_fails_by_about_half_the_kerf(tmp_path, run_kerf):
    out = tmp_path / "out"
    r = run_kerf("run", recipe(tmp_path, compensate=False), "-o", out)
    assert r.returncode == 1, r.stdout + r.stderr
    report = json.loads((out / "REPORT.json").read_text())
    job = json.loads((out / "job.job.json").read_text())
    kerf = job["profile"].get("tool", {}).get("kerf_mm") or job["profile"]["material"]["kerf_mm"]
    assert report["pass"] is False
    for p in report["pieces"]:
        assert p["status"] == "fail"
        assert abs(p["mean_deviation_mm"] - kerf / 2) < 0.4 * kerf / 2
    check_trace(out)


def test_bad_recipe_exits_2_and_writes_nothing(tmp_path, run_kerf):
    bad = tmp_path / "bad.toml"
    bad.write_text('[pieces]\nfile = "nope.json"\n')
    out = tmp_path / "out"
    r = run_kerf("run", bad, "-o", out)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "bad.toml" in r.stderr and "nope.json" in r.stderr
    assert not out.exists()
    bad.write_text('[pieces]\nfile = "x.json"\n[cut]\nspeed = 3\n')
    r = run_kerf("run", bad, "-o", out)
    assert r.returncode == 2 and "speed" in r.stderr and not out.exists()


@pytest.mark.parametrize("line, key", [("time_limit_s = -5", "time_limit_s"), ('workers = "two"', "workers"),
                                       ("cell_size_mm = 0", "cell_size_mm"),
                                       ("cell_size_mm = 1e308", "cell_size_mm")])  # before: a temporary file named
def test_bad_dissect_number_names_the_recipe_and_key(tmp_path, run_kerf, line, key):
    # before: the usage text of `kerf dissect lattice` (nine lines, neither the recipe nor its key named)
    figures = [str(REPO / "examples" / "lattice" / f) for f in ("staircase-9x4.txt", "staircase-6x6.txt")]
    table = {"time_limit_s": "time_limit_s = 60", "workers": "workers = 1", "cell_size_mm": "cell_size_mm = 10"}
    rows = [line if k == key else v for k, v in table.items()]
    bad = tmp_path / "bad.toml"
    bad.write_text('[dissect]\nmethod = "lattice"\nfigures = ' + json.dumps(figures) + "\n" + "\n".join(rows) + "\n")
    out = tmp_path / "out"
    r = run_kerf("run", bad, "-o", out)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "bad.toml" in r.stderr and f"[dissect] {key}" in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.parametrize("table, line, place", [
    ("cut", "profile = 5", "[cut] profile"),                    # before: a traceback, exit 1
    ("cut", 'compensate = "yes"', "[cut] compensate"),          # before: taken as true
    ("cut", 'material = "balsa"', "[cut] material"),            # before: named --material
    ("cut", "sheet = { width = -5 }", "[cut] sheet.width"),     # before: named the shipped profile's file
    ("cut", "sheet = { width = 5000, height = 5000 }", "[cut] sheet"),
    ("cut", 'sheet = "big"', "[cut] sheet"),                    # before: "unknown sheet field(s) b, g, i"
    ("cell", 'speed = "warp"', "[cell] speed"),                 # before: two tracebacks, exit 1
    ("cell", "speed = -2", "[cell] speed"),                     # before: the sim port's exit, exit 3
    ("cell", 'simulated = "no"', "[cell] simulated"),           # before: taken as true, the job ran
    ("cell", "baud = 0", "[cell] baud"),
    ("recipe", 'seed = "abc"', "[recipe] seed"),                # before: a traceback, exit 1
    ("recipe", "name = 5", "[recipe] name")])
def test_bad_recipe_value_names_the_recipe_and_key(tmp_path, run_kerf, table, line, place):
    key = line.split()[0]
    rows, current = [], None
    for row in recipe(tmp_path).read_text().splitlines():
        current = row if row.startswith("[") else current
        if current != f"[{table}]" or row.split(" ")[0] != key:
            rows.append(row)
        if row == f"[{table}]":
            rows.append(line)
    bad = tmp_path / "bad.toml"
    bad.write_text("\n".join(rows) + "\n")
    assert line in bad.read_text()
    out = tmp_path / "out"
    r = run_kerf("run", bad, "-o", out)
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith(f"kerf: {bad}: {place}: "), r.stderr
    assert not out.exists()


def test_a_dissection_that_falls_short_keeps_its_outputs_and_names_outdir(tmp_path, run_kerf):
    # one piece cannot make both staircases: the lattice command writes its best and says so; the message had named
    # kerf run's temporary folder, and the files it named were then deleted with it
    figures = [str(REPO / "examples" / "lattice" / f) for f in ("staircase-9x4.txt", "staircase-6x6.txt")]
    rec = tmp_path / "short.toml"
    rec.write_text('[dissect]\nmethod = "lattice"\nfigures = ' + json.dumps(figures)
                   + "\ncell_size_mm = 10\nmax_pieces = 1\nworkers = 1\ntime_limit_s = 5\n")
    out = tmp_path / "out"
    r = run_kerf("run", rec, "-o", out)
    assert r.returncode == 1 and r.stderr.startswith(f"kerf: {out / 'dissection.json'}: no exact dissection"), r.stderr
    assert (out / "dissection.json").is_file() and not (out / "job.nc").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
