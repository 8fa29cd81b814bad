"""Bad pieces, lattice and drawing inputs of `kerf gcode`: one InputError naming the place, exit 2, nothing written."""
import copy
import json

import numpy as np
import pytest

from gcode.inputs import read_parts
from host.errors import InputError

SQUARE = [[0.0, 0.0], [40.0, 0.0], [40.0, 40.0], [0.0, 40.0]]
GOOD_PIECE = {"id": "p0", "outline": SQUARE, "holes": [[[10, 10], [10, 20], [20, 20], [20, 10]]],
              "engrave": [[[25, 25], [35, 25]], [[25, 30], [30, 35], [35, 30]]], "label": "A"}


def _write(tmp_path, doc, name="p.json"):
    f = tmp_path / name
    f.write_text(json.dumps(doc))
    return f


def _pieces_file(tmp_path, change):
    """A kerf.pieces/1 file of GOOD_PIECE with `change(piece)` applied."""
    p = copy.deepcopy(GOOD_PIECE)
    change(p)
    return _write(tmp_path, {"format": "kerf.pieces/1", "units": "mm", "pieces": [p]})


def _set(key, value):
    return lambda p: p.__setitem__(key, value)


def _set_point(key, value, ring=None):
    """Replace the y of point 1 of p[key] (of its ring `ring`, for holes and engrave)."""
    def change(p):
        points = p[key] if ring is None else p[key][ring]
        points[1] = [points[1][0], value]
    return change


def _tiny_outline(p):
    """A triangle with 1e-9 mm sides in place of the square (and nothing inside it)."""
    p.update(outline=[[0, 0], [1e-9, 0], [0, 1e-9]], holes=[], engrave=[])


BIG_INT = 10 ** 400  # json.dumps writes it out in full; float() of it raises OverflowError


@pytest.mark.parametrize("change, place, problem", [
    (_set("engrave", 5), "pieces[0].engrave", "expected a list"),
    (_set_point("engrave", 1e400, ring=1), "pieces[0].engrave[1][1]", "finite"),       # 1e400 is inf in JSON
    (_set_point("engrave", "3", ring=1), "pieces[0].engrave[1][1]", "expected a number"),
    (_set("engrave", [[[1, 2]]]), "pieces[0].engrave[0]", "at least 2 points"),
    (_set("engrave", [[1, 2], [3, 4]]), "pieces[0].engrave[0][0]", "[x, y] point"),   # one polyline, unwrapped
    (_set_point("outline", BIG_INT), "pieces[0].outline[1]", "finite"),
    (_set_point("holes", BIG_INT, ring=0), "pieces[0].holes[0][1]", "finite"),
    (_set_point("outline", "0.0"), "pieces[0].outline[1]", "expected a number"),
    (_set_point("outline", False), "pieces[0].outline[1]", "expected a number"),
    (_set("holes", 5), "pieces[0].holes", "expected a list"),
    (_set("id", [1]), "pieces[0].id", "string or an integer"),
    (_set("id", True), "pieces[0].id", "string or an integer"),
    (_set("label", {"a": 1}), "pieces[0].label", "expected a string"),
])
def test_bad_piece_fields_are_named(tmp_path, change, place, problem):
    with pytest.raises(InputError) as e:
        read_parts(_pieces_file(tmp_path, change))
    assert e.value.place == place and problem in e.value.problem, e.value.line()


def test_good_piece_with_holes_and_engraving_is_read(tmp_path):
    parts = read_parts(_pieces_file(tmp_path, _set("id", 7)))
    assert parts[0]["id"] == 7 and len(parts[0]["engrave"]) == 2 and len(parts[0]["holes"]) == 1


@pytest.mark.parametrize("change, place", [
    (_tiny_outline, "pieces[0].outline (id p0)"),
    (_set("holes", [[[10, 10], [10, 10 + 1e-9], [10 + 1e-9, 10]]]), "pieces[0].holes[0] (id p0)"),
])
def test_ring_smaller_than_the_tolerance_is_refused(tmp_path, change, place):
    with pytest.raises(InputError) as e:
        read_parts(_pieces_file(tmp_path, change), tolerance=0.02)
    assert e.value.place == place and "smaller than the 0.02 mm" in e.value.problem


def test_tiny_outline_exits_2_without_output(run_kerf, tmp_path):
    """A 1e-9 mm triangle reached gcode/toolpath.py and raised 'A linearring requires at least 4 coordinates'."""
    src = _pieces_file(tmp_path, _tiny_outline)
    r = run_kerf("gcode", src, "-o", tmp_path / "out" / "job.nc")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "pieces[0].outline" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_infinite_engraving_exits_2_without_output(run_kerf, tmp_path):
    """Engraving was never checked: 1e400 (inf) became Xinf in the G-code."""
    src = _pieces_file(tmp_path, _set_point("engrave", 1e400, ring=0))
    r = run_kerf("gcode", src, "-o", tmp_path / "out" / "job.nc")
    assert r.returncode == 2 and "pieces[0].engrave[0][1]" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


# ---------------------------------------------------------------- approximate dissections

def _approx_file(tmp_path, piece):
    return _write(tmp_path, {"format": "kerf.approx-dissection/1", "targets": [], "arrangements": [],
                             "pieces": [piece, {"id": 1, "outline": [[0, 0], [5, 0], [5, 5]]}]}, "a.json")


@pytest.mark.parametrize("piece, place", [
    ({"id": 0, "outline": [[0, 0], [BIG_INT, 0], [0, 10]]}, "pieces[0].outline[1]"),
    ({"id": 0, "outline": [[0, 0], [10, 0], [0, 10]], "holes": 5}, "pieces[0].holes"),
    ({"id": [1], "outline": [[0, 0], [10, 0], [0, 10]]}, "pieces[0].id"),
])
def test_bad_approx_pieces_are_named(tmp_path, piece, place):
    with pytest.raises(InputError) as e:
        read_parts(_approx_file(tmp_path, piece))
    assert e.value.place == place, e.value.line()


# ---------------------------------------------------------------- lattice dissections

def _lattice_file(tmp_path, figure0, lattice="square"):
    return _write(tmp_path, {"format": "kerf.lattice-dissection/1", "lattice": lattice, "pieces": 2,
                             "figures": [figure0, {"name": "s", "labels": [[0, 1]]}]}, "l.json")


@pytest.mark.parametrize("figure0, lattice, place", [
    (5, "square", "figures[0]"),
    ({"labels": 5}, "square", "figures[0].labels"),
    ({"labels": [[0, 0, 0], [0]]}, "square", "figures[0].labels[1]"),            # ragged rows
    ({"labels": [[0, -5]]}, "square", "figures[0].labels[0][1]"),
    ({"labels": [[0, 0.5]]}, "square", "figures[0].labels[0][1]"),
    ({"labels": [[[0.5, 0, 0, 0]]]}, "triangle", "figures[0].labels[0][0][0]"),
    ({"labels": [[[0, 0, True, 0]]]}, "triangle", "figures[0].labels[0][0][2]"),
    ({"labels": [[["a", 0, 0, 0]]]}, "triangle", "figures[0].labels[0][0][0]"),
])
def test_bad_lattice_labels_are_named(tmp_path, figure0, lattice, place):
    with pytest.raises(InputError) as e:
        read_parts(_lattice_file(tmp_path, figure0, lattice), cell_size=10)
    assert e.value.place == place, e.value.line()


def test_good_triangle_lattice_is_read(tmp_path):
    parts = read_parts(_lattice_file(tmp_path, {"labels": [[[0, 0, 0, 0], [1, 1, -1, 1]]]}, "triangle"), cell_size=10)
    assert [p["id"] for p in parts] == ["p0", "p1"]


# ---------------------------------------------------------------- drawings

ZERO_AREA_SVG = ('<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">'
                 '<path d="M10,10 L30,10 L60,10 Z"/></svg>')
BOWTIE_SVG = ('<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">'
              '<path d="M10,10 L60,60 L60,10 L10,60 Z"/></svg>')


@pytest.mark.parametrize("repair", [False, True])
def test_contour_enclosing_no_area_is_refused_even_with_repair(tmp_path, repair):
    """With --repair it was max() of an empty sequence in gcode/vector.py."""
    f = tmp_path / "zero.svg"
    f.write_text(ZERO_AREA_SVG)
    with pytest.raises(InputError) as e:
        read_parts(f, repair=repair)
    assert e.value.place == "contour near (10.00, 90.00)" and "no area" in e.value.problem


def test_self_intersecting_drawing_is_still_repaired(tmp_path):
    f = tmp_path / "bow.svg"
    f.write_text(BOWTIE_SVG)
    with pytest.raises(InputError, match="--repair"):
        read_parts(f)
    assert len(read_parts(f, repair=True)) == 1


def test_zero_length_drawn_engraving_is_named_by_position(tmp_path):
    """A blue stroke of one point reached validate_pieces, which named it pieces[0].engrave[0]: no place in an SVG."""
    f = tmp_path / "dot.svg"
    f.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">'
                 '<path d="M10,10 L60,10 L60,50 L10,50 Z"/><path stroke="#0000ff" d="M20,20 L20,20"/>'
                 '<path stroke="#0000ff" d="M20,30 L40,30"/></svg>')
    with pytest.raises(InputError) as e:
        read_parts(f)
    assert e.value.place == "engraving at (20.00, 80.00)" and "zero length" in e.value.problem
    f.write_text(f.read_text().replace('<path stroke="#0000ff" d="M20,20 L20,20"/>', ""))
    assert len(read_parts(f)[0]["engrave"]) == 1


@pytest.mark.parametrize("kind", ["polyface", "polymesh"])
def test_dxf_mesh_is_refused_naming_the_entity(tmp_path, kind):
    """make_path raised 'TypeError: Unsupported DXF type PolyMesh or PolyFaceMesh'."""
    import ezdxf

    d = ezdxf.new()
    m = d.modelspace()
    m.add_lwpolyline([(0, 0), (40, 0), (40, 40), (0, 40)], close=True)
    if kind == "polyface":
        mesh = m.add_polyface(dxfattribs={"layer": "MESH"})
        mesh.append_face([(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 0)])
    else:
        mesh = m.add_polymesh((2, 2), dxfattribs={"layer": "MESH"})
        for i, (x, y) in enumerate([(0, 0), (0, 10), (10, 0), (10, 10)]):
            mesh.set_mesh_vertex((i // 2, i % 2), (x, y, 0))
    f = tmp_path / "mesh.dxf"
    d.saveas(f)
    with pytest.raises(InputError) as e:
        read_parts(f)
    assert e.value.place == f"POLYLINE entity {mesh.dxf.handle} on layer 'MESH'" and "not supported" in e.value.problem


@pytest.mark.parametrize("count, problem", [(1, "says 1, but figures[0].labels hold 2 pieces"),
                                            (3, "says 3, but figures[0].labels hold 2 pieces"),
                                            ("2", "expected the number of pieces, got '2'")])
def test_a_lattice_document_whose_piece_count_is_not_its_labels_is_refused(tmp_path, count, problem):
    # `"pieces": 1` over two labelled pieces had been cut as two
    f = _lattice_file(tmp_path, {"name": "r", "labels": [[0, 1]]})
    doc = json.loads(f.read_text())
    doc["pieces"] = count
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError) as e:
        read_parts(f, cell_size=10)
    assert e.value.place == "pieces" and e.value.problem == problem, e.value.line()
    doc["pieces"] = 2
    f.write_text(json.dumps(doc))
    assert len(read_parts(f, cell_size=10)) == 2


def test_dxf_with_a_nan_point_is_named(tmp_path):
    # a NaN vertex had reached GEOS: "internal error: GEOSException … orientationIndex encountered NaN/Inf"
    import ezdxf

    from gcode.vector import read_dxf

    d = ezdxf.new()
    d.modelspace().add_lwpolyline([(0, 0), (10, 0), (float("nan"), 10), (0, 10)], close=True)
    f = tmp_path / "nan.dxf"
    d.saveas(f)
    with pytest.raises(InputError) as e:
        read_dxf(f)
    assert e.value.place.startswith("LWPOLYLINE entity ") and "not a finite number" in e.value.problem, e.value.line()


@pytest.mark.parametrize("draw, problem", [
    (lambda m: m.add_spline([(0, 0), (10, 0), (float("nan"), 10), (0, 10), (0, 0)]), "not a finite number"),
    (lambda m: m.add_circle((float("nan"), 0), 5), "not a finite number"),
    (lambda m: m.add_arc((0, 0), 5, float("inf"), 90), "not a finite number"),
    (lambda m: m.add_circle((0, 0), 1e300), "beyond 10 km"),
])
def test_dxf_numbers_are_checked_before_the_curves_are_flattened(tmp_path, draw, problem):
    # ezdxf's flattening came first: a NaN spline control point was an internal error (LinAlgError), and a circle
    # with a NaN centre or a 1e300 radius never ended
    import ezdxf

    from gcode.vector import read_dxf

    d = ezdxf.new()
    draw(d.modelspace())
    f = tmp_path / "bad.dxf"
    d.saveas(f)
    with pytest.raises(InputError) as e:
        read_dxf(f)
    assert " entity " in e.value.place and "on layer '0'" in e.value.place and problem in e.value.problem, e.value.line()


def test_a_dxf_block_inserted_as_an_array_gives_every_copy(tmp_path):
    # MINSERT, rows × columns: only the first copy had been cut
    import ezdxf

    from gcode.vector import read_dxf

    d = ezdxf.new()
    d.header["$INSUNITS"] = 4  # mm
    block = d.blocks.new("SQ")
    block.add_lwpolyline([(0, 0), (10, 0), (10, 10), (0, 10)], close=True)
    d.modelspace().add_blockref("SQ", (0, 0)).grid(size=(2, 3), spacing=(20, 20))
    d.modelspace().add_blockref("SQ", (100, 0))
    f = tmp_path / "grid.dxf"
    d.saveas(f)
    pieces = read_dxf(f)["pieces"]
    corners = sorted(tuple(np.round(np.min(p["outline"], 0), 3)) for p in pieces)
    assert corners == [(0, 0), (0, 20), (20, 0), (20, 20), (40, 0), (40, 20), (100, 0)], corners


@pytest.mark.parametrize("outline, at", [
    ([[0, 0], [40, 0], [40, -20], [40 + 1e-13, 0], [40, 40], [0, 40]], "(40, -20)"),   # a spike out and back
    ([[0, 0], [1e-15, 20], [0, 40], [-1e-15, 20]], "(")])                                # a sliver of area 1e-14
def test_a_piece_with_a_part_of_no_width_exits_2(run_kerf, tmp_path, outline, at):
    # floating-point noise keeps such outlines valid: an approximate dissection wrote one, `kerf gcode` nested and cut
    # it, and verification then refused the job's own sidecar (the rotated outline crossed itself)
    from shapely.geometry import Polygon

    assert Polygon(outline).is_valid
    src = _pieces_file(tmp_path, lambda p: p.update(outline=outline, holes=[], engrave=[]))
    r = run_kerf("gcode", src, "-o", tmp_path / "out" / "job.nc")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "pieces[0] (id p0): the outline has a part of no width (a spike or a sliver) at " + at in r.stderr, r.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
