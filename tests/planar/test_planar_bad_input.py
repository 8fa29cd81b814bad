"""Bad designs: one line on stderr naming file and place, exit 2, no output directory left behind."""
import json
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "planar"


def design(tmp_path, planes, **extra):
    d = {"format": "kerf.planar-design/1", "units": "mm", "thickness": 3.0, "max_cut_angle_deg": 0,
         "volume": str(EXAMPLES / "box.stl"), "planes": planes} | extra
    p = tmp_path / "d.json"
    p.write_text(json.dumps(d))
    return p


@pytest.mark.parametrize("planes, place, words", [
    ([{"normal": [1, 0, 0], "point": [500, 0, 0]}, {"normal": [0, 1, 0], "point": [0, 0, 0]}],
     "planes[0]", "misses the volume"),
    ([{"normal": [0, 0, 0], "point": [0, 0, 0]}, {"normal": [0, 1, 0], "point": [0, 0, 0]}],
     "planes[0].normal", "degenerate normal"),
    ([{"normal": [1, 0, 0], "point": [0, 0, 0]}, {"normal": [0, 1, "x"], "point": [0, 0, 0]}],
     "planes[1].normal", "expected a number, got 'x'"),
    # weights are relative: 1e300 had overflowed the objective (RuntimeWarnings, then "no feasible assembly", exit 1)
    ([{"normal": [1, 0, 0], "point": [0, 0, 0], "weight": 1e300}, {"normal": [0, 1, 0], "point": [0, 0, 0]}],
     "planes[0].weight", "expected at most 1e+06"),
])
def test_bad_planes(run_kerf, tmp_path, planes, place, words):
    p = design(tmp_path, planes)
    out = tmp_path / "out"
    r = run_kerf("planar", p, "-o", out)
    assert r.returncode == 2
    line = r.stderr.strip()
    assert "\n" not in line and str(p) in line and place in line and words in line, line
    assert not out.exists()


def test_a_huge_normal_is_a_direction(run_kerf, tmp_path):
    # [1e308, 1e308, 0] had overflowed its length and was reported as a plane that misses the volume
    planes = [{"normal": [1e308, 1e308, 0], "point": [0, 0, 0]}, {"normal": [0, 0, 1], "point": [0, 0, 0]}]
    p = design(tmp_path, planes)
    r = run_kerf("planar", p, "-o", tmp_path / "out")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    normal = json.loads((tmp_path / "out" / "assembly.json").read_text())["pieces"][0]["normal"]
    assert abs(abs(normal[0]) - abs(normal[1])) < 0.1 and abs(normal[2]) < 0.1, normal


def test_locked_cycle_of_fixed_pieces_is_named(run_kerf, tmp_path):
    """Three mutually crossing fixed pieces (a box corner): slit directions x, y, z, no parallel cut."""
    planes = [{"normal": n, "point": [0, 0, 0], "fixed": True} for n in ([1, 0, 0], [0, 1, 0], [0, 0, 1])]
    p = design(tmp_path, planes)
    out = tmp_path / "out"
    r = run_kerf("planar", p, "-o", out)
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert "locked" in line and "p0" in line and "p1" in line and "p2" in line and "\n" not in line
    assert not out.exists()


def test_unfixed_corner_is_repaired(run_kerf, tmp_path):
    """The same corner with free normals: the optimisation makes two slit directions parallel."""
    planes = [{"normal": n, "point": [0, 0, 0]} for n in ([1, 0, 0], [0, 1, 0], [0, 0, 1])]
    p = design(tmp_path, planes)
    out = tmp_path / "out"
    r = run_kerf("planar", p, "-o", out)
    assert r.returncode == 0, r.stderr
    asm = json.loads((out / "assembly.json").read_text())
    assert len(asm["steps"]) == 2


def test_wrong_format_and_missing_mesh(run_kerf, tmp_path):
    p = tmp_path / "d.json"
    p.write_text(json.dumps({"format": "kerf.pieces/1", "pieces": []}))
    r = run_kerf("planar", p, "-o", tmp_path / "o")
    assert r.returncode == 2 and "format" in r.stderr
    p = design(tmp_path, [{"normal": [1, 0, 0], "point": [0, 0, 0]}], volume="nope.stl")
    r = run_kerf("planar", p, "-o", tmp_path / "o")
    assert r.returncode == 2 and "volume" in r.stderr and "not found" in r.stderr


CRATE = [{"normal": [1, 0, 0], "point": [x, 0, 0]} for x in (-30, 0, 30)] + \
        [{"normal": [0, 1, 0], "point": [0, y, 0]} for y in (-22.5, 0, 22.5)]
SQUARE_IN_Z0 = [[-10, -10, 0], [10, -10, 0], [10, 10, 0], [-10, 10, 0]]


def _changed(planes, k, **fields):
    return [dict(pl, **fields) if i == k else pl for i, pl in enumerate(planes)]


@pytest.mark.parametrize("planes, extra, place, words", [
    (_changed(CRATE, 0, normal=[10 ** 400, 0, 0]), {}, "planes[0].normal", "finite"),   # OverflowError before
    (_changed(CRATE, 1, weight=True), {}, "planes[1].weight", "expected a number"),
    (_changed(CRATE, 1, weight=10 ** 400), {}, "planes[1].weight", "finite"),
    ([{"normal": [0, 0, 1], "point": [0, 0, 0], "outline": [[float("nan"), -10, 0], *SQUARE_IN_Z0[1:]]}],
     {"volume": None}, "planes[0].outline[0]", "finite"),
    ([{"normal": [0, 0, 1], "point": [0, 0, 0], "outline": [[-10, -10, "0"], *SQUARE_IN_Z0[1:]]}],
     {"volume": None}, "planes[0].outline[0]", "expected a number"),
    (CRATE, {"thickness": "3"}, "thickness", "expected a number"),
    (CRATE, {"thickness": True}, "thickness", "expected a number"),
    (CRATE, {"thickness": 10 ** 400}, "thickness", "finite"),
    (CRATE, {"thickness": 1e6}, "thickness", "not smaller than the design"),
    (CRATE + [CRATE[0]], {}, "planes[0] and planes[6]", "coincide"),
    (CRATE + [dict(CRATE[4], normal=[0, -2, 0])], {}, "planes[4] and planes[6]", "coincide"),  # flipped, scaled
])
def test_bad_design_values_are_named(tmp_path, planes, extra, place, words):
    from host.errors import InputError
    from host.planar.design import read_design

    with pytest.raises(InputError) as e:
        read_design(design(tmp_path, planes, **extra))
    assert e.value.place == place and words in e.value.problem, e.value.line()


def test_coplanar_pieces_that_do_not_overlap_are_allowed(tmp_path):
    from host.planar.design import read_design

    apart = [[x + 30, y, z] for x, y, z in SQUARE_IN_Z0]
    planes = [{"normal": [0, 0, 1], "point": [0, 0, 0], "outline": SQUARE_IN_Z0},
              {"normal": [0, 0, 1], "point": [30, 0, 0], "outline": apart}]
    d = read_design(design(tmp_path, planes, volume=None, thickness=19.0))
    assert len(d["pieces"]) == 2 and d["thickness"] == 19.0


def test_duplicated_plane_exits_2_without_output(run_kerf, tmp_path):
    p = design(tmp_path, CRATE + [CRATE[0]])
    out = tmp_path / "out"
    r = run_kerf("planar", p, "-o", out)
    assert r.returncode == 2 and "planes[0] and planes[6]" in r.stderr and "\n" not in r.stderr.strip(), r.stderr
    assert not out.exists()


@pytest.mark.parametrize("extra", [["--generate", "grid", "--counts", "1000,1000,0"],
                                   ["--generate", "radial", "--spokes", "500", "--rings", "2"]])
def test_a_generated_design_of_too_many_planes_is_refused(run_kerf, tmp_path, extra):
    # --counts 1000,1000,0 had run for minutes (and left its temporary folder behind when stopped)
    mesh = EXAMPLES / ("box.stl" if "grid" in extra else "cylinder.stl")
    r = run_kerf("planar", *extra, mesh, "-o", tmp_path / "out", timeout=60)
    assert r.returncode == 2 and ("at most 64" in r.stderr or "2 to 64" in r.stderr), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "out").exists()
