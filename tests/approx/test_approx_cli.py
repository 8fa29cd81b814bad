"""`kerf dissect approx` on bad input and on inputs in each file format."""
import json
import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from host.dissect.approx.shapes import read_shape
from host.errors import InputError

SQUARE = [[0, 0], [20, 0], [20, 20], [0, 20]]
BAR = [[0, 0], [40, 0], [40, 10], [0, 10]]


def _shape(path, outline, holes=()):
    path.write_text(json.dumps({"format": "kerf.shape/1", "name": path.stem, "outline": outline, "holes": list(holes)}))
    return path


def test_hole_is_refused(run_kerf, tmp_path):
    a = _shape(tmp_path / "a.json", SQUARE, holes=[[[5, 5], [6, 5], [6, 6]]])
    b = _shape(tmp_path / "b.json", BAR)
    out = tmp_path / "o.json"
    r = run_kerf("dissect", "approx", a, b, "--pieces", "3", "-o", out)
    assert r.returncode == 2
    assert "holes are not supported" in r.stderr and "a.json" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_svg_with_hole_is_refused(tmp_path):
    p = tmp_path / "ring.svg"
    p.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">'
                 '<path d="M10,10 L90,10 L90,90 L10,90 Z M40,40 L60,40 L60,60 L40,60 Z"/></svg>')
    with pytest.raises(InputError, match="holes are not supported"):
        read_shape(p)


def test_self_intersecting_outline_is_refused(run_kerf, tmp_path):
    a = _shape(tmp_path / "bow.json", [[0, 0], [10, 10], [10, 0], [0, 10]])
    b = _shape(tmp_path / "b.json", BAR)
    r = run_kerf("dissect", "approx", a, b, "--pieces", "2", "-o", tmp_path / "o.json")
    assert r.returncode == 2
    assert "self-intersecting" in r.stderr and "bow.json" in r.stderr


def test_fewer_than_two_pieces_is_usage_error(run_kerf, tmp_path):
    a = _shape(tmp_path / "a.json", SQUARE)
    b = _shape(tmp_path / "b.json", BAR)
    r = run_kerf("dissect", "approx", a, b, "--pieces", "1", "-o", tmp_path / "o.json")
    assert r.returncode == 2
    assert "--pieces" in r.stderr


@pytest.mark.parametrize("flag, value", [("--time-limit", "0"), ("--time-limit", "nan"), ("--workers", "0"),
                                         ("--segments", "-3"), ("--kerf", "-1"), ("--refine-factor", "0")])
def test_bad_numbers_are_usage_errors(run_kerf, tmp_path, flag, value):
    # before: --time-limit 0 ran and ended "the shapes are too unlike" (exit 1), nan ran a whole search
    a = _shape(tmp_path / "a.json", SQUARE)
    b = _shape(tmp_path / "b.json", BAR)
    out = tmp_path / "o.json"
    r = run_kerf("dissect", "approx", a, b, "--pieces", "2", "-o", out, flag, value)
    assert r.returncode == 2
    assert f"argument {flag}: expected a" in r.stderr.strip().splitlines()[-1]
    assert not out.exists()


def test_missing_and_unknown_files(run_kerf, tmp_path):
    b = _shape(tmp_path / "b.json", BAR)
    r = run_kerf("dissect", "approx", tmp_path / "nope.json", b, "--pieces", "2", "-o", tmp_path / "o.json")
    assert r.returncode == 2 and "no such file" in r.stderr
    odd = tmp_path / "a.txt"
    odd.write_text("x")
    r = run_kerf("dissect", "approx", odd, b, "--pieces", "2", "-o", tmp_path / "o.json")
    assert r.returncode == 2 and "unknown shape file type" in r.stderr


def test_shapes_too_unlike_fail_with_exit_1(run_kerf, tmp_path):
    n = 64
    saw = [[(50 + (8 if i % 2 else -8)) * math.cos(2 * math.pi * i / n),
            (50 + (8 if i % 2 else -8)) * math.sin(2 * math.pi * i / n)] for i in range(n)]
    circ = [[50 * math.cos(2 * math.pi * i / 200), 50 * math.sin(2 * math.pi * i / 200)] for i in range(200)]
    a = _shape(tmp_path / "saw.json", saw)
    b = _shape(tmp_path / "circle.json", circ)
    out = tmp_path / "o.json"
    r = run_kerf("dissect", "approx", a, b, "--pieces", "3", "-o", out, "--time-limit", "30")
    assert r.returncode == 1
    assert "too unlike" in r.stderr
    assert not out.exists()


def test_bad_weights_file(run_kerf, tmp_path):
    a = _shape(tmp_path / "a.json", SQUARE)
    b = _shape(tmp_path / "b.json", BAR)
    w = tmp_path / "w.json"
    w.write_text(json.dumps({"format": "kerf.approx-weights/1", "regions": [{"weight": 3}]}))
    r = run_kerf("dissect", "approx", a, b, "--pieces", "2", "-o", tmp_path / "o.json", "--weights", w)
    assert r.returncode == 2 and "regions[0]" in r.stderr


def test_svg_and_dxf_readers(tmp_path):
    import ezdxf

    svg = tmp_path / "s.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">'
                   '<polygon points="0,0 40,0 40,10 0,10"/></svg>')
    s = read_shape(svg)
    poly = Polygon(s["outline"])
    assert poly.area == pytest.approx(400, rel=1e-3)
    assert poly.exterior.is_ccw
    assert max(y for _, y in s["outline"]) <= 1e-9  # SVG's y-down became y-up
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4  # mm (ezdxf's new drawings are in metres)
    doc.modelspace().add_lwpolyline([(0, 0), (20, 0), (20, 20), (0, 20)], close=True)
    dxf = tmp_path / "s.dxf"
    doc.saveas(dxf)
    d = read_shape(dxf)
    assert Polygon(d["outline"]).area == pytest.approx(400, rel=1e-6)


def test_svg_reader_keeps_corners_and_samples_curves(tmp_path):
    # uniform samples along the whole path used to cut each corner off (a rectangle came back with
    # eight edges, four of them 0.2 units long)
    rect, mixed = tmp_path / "r.svg", tmp_path / "m.svg"
    rect.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">'
                    '<rect x="0" y="0" width="90" height="40"/></svg>')
    mixed.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">'
                     '<path d="M0,60 L50,60 Q80,80 50,100 L0,100 Z" transform="translate(0,0)"/></svg>')
    r = read_shape(rect)["outline"]
    assert sorted(map(tuple, r.tolist())) == [(0.0, -40.0), (0.0, 0.0), (90.0, -40.0), (90.0, 0.0)]
    m = read_shape(mixed)["outline"]
    assert len(m) > 20  # the quadratic curve is sampled, its two lines are not
    assert [0.0, -60.0] in m.tolist() and [50.0, -60.0] in m.tolist() and [50.0, -100.0] in m.tolist()
    # 50 × 40 plus the curve's bulge, 2/3 × 40 × 15 (a parabola's segment)
    assert Polygon(m).area == pytest.approx(2000 + 400, rel=2e-3)


def test_drawings_are_read_in_millimetres(tmp_path):
    # an SVG of width="96mm" was read in CSS pixels (3.78 times too large, and so were the pieces to cut)
    svg = tmp_path / "mm.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="96mm" height="50mm" viewBox="0 0 96 50">'
                   '<circle cx="40" cy="25" r="20"/></svg>')
    c = read_shape(svg)["outline"]
    assert Polygon(c).area == pytest.approx(math.pi * 400, rel=2e-3)
    assert np.allclose(c.min(axis=0), [20, 5], atol=0.05) and np.allclose(c.max(axis=0), [60, 45], atol=0.05)
    inch = tmp_path / "in.svg"
    inch.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="2in" height="1in" viewBox="0 0 2 1">'
                    '<rect x="0" y="0" width="2" height="1"/></svg>')
    assert Polygon(read_shape(inch)["outline"]).area == pytest.approx(2 * 25.4 ** 2, rel=1e-6)
    import ezdxf
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 1  # inches
    doc.modelspace().add_lwpolyline([(0, 0), (2, 0), (2, 1), (0, 1)], close=True)
    dxf = tmp_path / "in.dxf"
    doc.saveas(dxf)
    assert Polygon(read_shape(dxf)["outline"]).area == pytest.approx(2 * 25.4 ** 2, rel=1e-6)


def test_dxf_outline_of_separate_lines_and_arcs(tmp_path):
    # CAD exports often break an outline into LINE and ARC entities: they are joined end to end
    import ezdxf
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4  # mm
    msp = doc.modelspace()
    msp.add_line((0, 0), (40, 0))
    msp.add_line((0, 20), (0, 0))
    msp.add_arc((40, 10), 10, -90, 90)  # the right end rounded
    msp.add_line((40, 20), (0, 20))
    dxf = tmp_path / "lines.dxf"
    doc.saveas(dxf)
    s = read_shape(dxf)
    assert Polygon(s["outline"]).area == pytest.approx(800 + math.pi * 50, rel=2e-3)
    assert Polygon(s["outline"]).exterior.is_ccw
    doc = ezdxf.new()
    doc.modelspace().add_line((0, 0), (10, 0))
    doc.modelspace().add_line((10, 0), (10, 10))
    gap = tmp_path / "open.dxf"
    doc.saveas(gap)
    with pytest.raises(InputError, match="open path") as e:
        read_shape(gap)
    assert "entity from" in e.value.place


def test_drawn_self_intersection_names_no_flag_approx_lacks(run_kerf, tmp_path):
    bow = tmp_path / "bow.svg"
    bow.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">'
                   '<path d="M0,0 L10,10 L10,0 L0,10 Z"/></svg>')
    b = _shape(tmp_path / "b.json", BAR)
    r = run_kerf("dissect", "approx", bow, b, "--pieces", "2", "-o", tmp_path / "o.json")
    assert r.returncode == 2 and "self-intersecting" in r.stderr and "bow.svg" in r.stderr
    assert "--repair" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o.json").exists()


BIG_INT = 10 ** 400  # written out in full by json.dumps; float() of it raises OverflowError, not ValueError


@pytest.mark.parametrize("outline, place, problem", [
    ([[0, 0], [BIG_INT, 0], [10, 10], [0, 10]], "outline[1]", "finite"),
    ([["0", "0"], ["10", "0"], ["10", "10"]], "outline[0]", "expected a number"),
    ([[0, 0], [10, False], [10, 10]], "outline[1]", "expected a number"),
    ([[0, 0], [1e300, 0], [1e300, 1e300], [0, 1e300]], "outline", "beyond"),   # was int(NaN) in segment_counts
])
def test_bad_shape_numbers_are_named(tmp_path, outline, place, problem):
    with pytest.raises(InputError) as e:
        read_shape(_shape(tmp_path / "s.json", outline))
    assert e.value.place == place and problem in e.value.problem, e.value.line()


def test_shape_holes_that_are_not_a_list_are_named(tmp_path):
    # "holes": "abc" had been reported as a hole
    f = tmp_path / "s.json"
    f.write_text(json.dumps({"format": "kerf.shape/1", "outline": BAR, "holes": "abc"}))
    with pytest.raises(InputError) as e:
        read_shape(f)
    assert e.value.place == "holes" and "expected a list" in e.value.problem, e.value.line()


def test_huge_shape_exits_2_without_output(run_kerf, tmp_path):
    a = _shape(tmp_path / "huge.json", [[0, 0], [1e300, 0], [1e300, 1e300], [0, 1e300]])
    b = _shape(tmp_path / "b.json", BAR)
    out = tmp_path / "o.json"
    r = run_kerf("dissect", "approx", a, b, "--pieces", "2", "-o", out)
    assert r.returncode == 2 and "huge.json: outline:" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.parametrize("region, place", [
    ({"circle": [BIG_INT, 5, 2]}, "regions[0].circle[0]"),
    ({"circle": [5, 5, float("inf")]}, "regions[0].circle[2]"),
    ({"circle": [5, 5, -2]}, "regions[0].circle[2]"),
    ({"circle": [5, 5]}, "regions[0].circle"),
    ({"circle": [5, 5, 2], "weight": "nan"}, "regions[0].weight"),
    ({"circle": [5, 5, 2], "weight": True}, "regions[0].weight"),
    ({"circle": [5, 5, 2], "target": "x"}, "regions[0].target"),
    ({"polygon": [[0, 0], [BIG_INT, 0], [0, 5]]}, "regions[0].polygon[1]"),
    ({"polygon": [[0, 0], [5, 0]]}, "regions[0].polygon"),
    ({"circle": [5, 5, 2], "target": 2}, "regions[0].target"),               # past the two shapes: had been ignored
    ({"polygon": [[0, 0], [5, 5], [5, 0], [0, 5]]}, "regions[0].polygon"),  # a bow tie: had been taken
])
def test_bad_weight_regions_are_named(tmp_path, region, place):
    from host.dissect.approx.cli import _read_weights

    w = tmp_path / "w.json"
    w.write_text(json.dumps({"format": "kerf.approx-weights/1", "regions": [region]}))
    with pytest.raises(InputError) as e:
        _read_weights(w, 2)
    assert e.value.place == place, e.value.line()


def test_good_weight_regions_are_read(tmp_path):
    from host.dissect.approx.cli import _read_weights

    regions = [{"circle": [5, 5, 2], "weight": 10, "target": 1}, {"polygon": [[0, 0], [5, 0], [0, 5]]}]
    w = tmp_path / "w.json"
    w.write_text(json.dumps({"format": "kerf.approx-weights/1", "regions": regions}))
    assert _read_weights(w, 2)["regions"] == regions


def test_a_written_dissection_with_a_piece_too_thin_to_cut_says_so(tmp_path, run_kerf):
    # the best found is written when no answer keeps every piece 3 kerf widths wide, and that had gone unsaid
    paths = []
    for name, outline in (("L", [[0, 0], [30, 0], [30, 10], [10, 10], [10, 20], [0, 20]]),
                          ("bar", [[0, 0], [40, 0], [40, 10], [0, 10]])):
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps({"format": "kerf.shape/1", "name": name, "outline": outline}))
    args = ["dissect", "approx", *paths, "--pieces", "2", "--workers", "1", "--time-limit", "60", "--no-pictures"]
    r = run_kerf(*args, "-o", tmp_path / "thin.json", "--kerf", "4")   # 12 mm: the 10 mm wide pieces are too thin
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "thin.json").read_text())["stats"]["min_width_ok"] is False
    assert r.stderr == (f"kerf: warning: {tmp_path / 'thin.json'}: a piece has a part narrower than 12 mm (3 kerf "
                        "widths of 4 mm): it may break or burn away when cut\n")
    r = run_kerf(*args, "-o", tmp_path / "fine.json")
    assert r.returncode == 0 and r.stderr == "", r.stderr
