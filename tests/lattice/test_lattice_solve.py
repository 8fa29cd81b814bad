"""Solving small cases through the real CLI; every result is checked by the independent checker."""
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from lattice_checker import can_disassemble, check_dissection  # noqa: E402

REF = Path("/work/shared/reference/lattice")
HERE = Path(__file__).parent / "figures"


def flatten(nested):
    for x in nested:
        if isinstance(x, list):
            yield from flatten(x)
        else:
            yield x


def solve(run_kerf, tmp_path, figs, *extra, name="out"):
    out = tmp_path / f"{name}.json"
    r = run_kerf("dissect", "lattice", *map(str, figs), "-o", out, "--workers", "2", *extra)
    return r, out


@pytest.mark.parametrize("figs,pieces", [
    ((REF / "staircase-9x4.txt", REF / "staircase-6x6.txt"), 2),
    ((REF / "tri-square.txt", REF / "tri-roof.txt"), 2),
    ((HERE / "rect-3x4.txt", HERE / "rect-6x2.txt", HERE / "zigzag.txt"), 2),
])
def test_lattice_small_cases_are_exact(run_kerf, tmp_path, figs, pieces):
    r, out = solve(run_kerf, tmp_path, figs, "--pieces-out", tmp_path / "p.json", "--cell-size", "10")
    assert r.returncode == 0, r.stderr
    assert check_dissection(out, figs) == []
    doc = json.loads(out.read_text())
    assert doc["pieces"] == pieces
    assert doc["stats"]["exact"] is True
    assert out.with_suffix(".svg").read_text().startswith("<svg")
    assert out.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    cut = json.loads((tmp_path / "p.json").read_text())
    assert cut["format"] == "kerf.pieces/1" and len(cut["pieces"]) == pieces
    # the cut outlines add up to the first figure's area at 10 mm cells
    from shapely.geometry import Polygon
    area = sum(Polygon(p["outline"], p["holes"]).area for p in cut["pieces"])
    cells = sum(v >= 0 for v in flatten(doc["figures"][0]["labels"]))
    unit = 25.0 if doc["lattice"] == "triangle" else 100.0
    assert area == pytest.approx(cells * unit)


def test_lattice_squares_3_4_5_needs_four_pieces(run_kerf, tmp_path):
    figs = (REF / "squares-3-4.txt", REF / "squares-5.txt")
    r, out = solve(run_kerf, tmp_path, figs, "--seed", "3")
    assert r.returncode == 0, r.stderr
    assert check_dissection(out, figs) == []
    doc = json.loads(out.read_text())
    # 4 is also the lower bound (the 5-square's corners are 4 apart, more than the 4-square holds)
    assert doc["pieces"] == doc["stats"]["lower_bound"] == 4
    assert "the fewest possible" in r.stdout


def test_lattice_small_cubic_case(run_kerf, tmp_path):
    import trimesh

    figs = (HERE / "cube-2.txt", HERE / "tower-2x1x4.txt")
    r, out = solve(run_kerf, tmp_path, figs, "--cell-size", "3", "--pieces-out", tmp_path / "layers.json")
    assert r.returncode == 0, r.stderr
    assert check_dissection(out, figs) == []
    doc = json.loads(out.read_text())
    assert doc["pieces"] == 2 and doc["stats"]["interlocked"] is False
    assert can_disassemble(doc)
    stls = sorted((tmp_path / "out-stl").glob("p*.stl"))
    assert len(stls) == 2
    volume = 0.0
    for path in stls:
        mesh = trimesh.load(path)
        assert mesh.is_watertight
        volume += mesh.volume
    assert volume == pytest.approx(8 * 27.0)
    layers = json.loads((tmp_path / "layers.json").read_text())
    assert {p["id"].split("-")[1] for p in layers["pieces"]} == {"z0", "z1"}


def test_lattice_limit_reached_writes_best_and_exits_1(run_kerf, tmp_path):
    figs = (REF / "squares-3-4.txt", REF / "squares-5.txt")
    r, out = solve(run_kerf, tmp_path, figs, "--max-pieces", "2", "--restarts", "60")
    assert r.returncode == 1
    assert "mismatch" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    doc = json.loads(out.read_text())
    assert doc["stats"]["exact"] is False and doc["stats"]["mismatch"] > 0
    problems = check_dissection(out, figs)
    assert problems and not any("not connected" in p or "differ" in p for p in problems)


def test_lattice_same_seed_same_labels(run_kerf, tmp_path):
    figs = (REF / "squares-3-4.txt", REF / "squares-5.txt")
    runs = []
    for name in ("a", "b"):
        r, out = solve(run_kerf, tmp_path, figs, "--seed", "7", "--restarts", "60", "--max-pieces", "3",
                       name=name)
        assert r.returncode in (0, 1), r.stderr
        runs.append([f["labels"] for f in json.loads(out.read_text())["figures"]])
    assert runs[0] == runs[1]
