"""Inputs: SVG, DXF, lattice and approximate dissections; bad input gives one line and exit 2."""
import json

import numpy as np
import pytest
from shapely.geometry import Polygon

from gcode.inputs import read_parts
from host.errors import InputError

SVG = """<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="60mm" viewBox="0 0 100 60">
 <g transform="translate(5,5)">
  <path d="M0 0 H40 V40 H0 Z M10 10 V30 H30 V10 Z"/>
  <circle cx="70" cy="20" r="15"/>
  <g id="engrave-text"><path d="M60 20 L80 20" stroke="black"/></g>
 </g>
</svg>"""


def _area(p):
    return Polygon(p["outline"], p["holes"]).area


def test_svg_outlines_holes_engraving_units(tmp_path):
    f = tmp_path / "a.svg"
    f.write_text(SVG)
    parts = read_parts(f, tolerance=0.01)
    frame = next(p for p in parts if p["holes"])
    disc = next(p for p in parts if not p["holes"])
    assert _area(frame) == pytest.approx(1600 - 400, abs=1e-6)            # viewBox units are mm here
    assert _area(disc) == pytest.approx(3.14159265 * 225, rel=2e-3)        # flattened within 0.01 mm
    assert len(disc["engrave"]) == 1 and not frame["engrave"]
    # y flipped: the disc (drawn right of the frame, same height) keeps its place
    assert Polygon(disc["outline"]).centroid.x == pytest.approx(75, abs=1e-3)
    assert Polygon(disc["outline"]).centroid.y == pytest.approx(60 - 25, abs=1e-3)


def test_dxf_bulges_arcs_inserts_splines(tmp_path):
    import ezdxf
    d = ezdxf.new()
    d.header["$INSUNITS"] = 4
    m = d.modelspace()
    m.add_lwpolyline([(0, 0, 0), (40, 0, 1), (40, 20, 0), (0, 20, 0)], format="xyb", close=True)  # bulge: half disc
    m.add_circle((10, 10), 4)                                         # a hole in it
    for a, b in (((60, 0), (90, 0)), ((90, 0), (90, 30)), ((60, 30), (60, 0))):
        m.add_line(a, b)
    m.add_arc((75, 30), 15, 0, 180)                                    # closes the LINE/ARC outline
    blk = d.blocks.new("B")
    blk.add_circle((0, 0), 5)
    m.add_blockref("B", (120, 10), dxfattribs={"xscale": 2, "yscale": 2})
    m.add_spline([(100, 50), (110, 60), (120, 50), (110, 40), (100, 50)])
    f = tmp_path / "a.dxf"
    d.saveas(f)
    parts = read_parts(f, tolerance=0.01)
    areas = sorted(round(_area(p)) for p in parts)
    pi = 3.14159265
    assert len(parts) == 4
    assert round(800 + pi * 100 / 2 - pi * 16) in areas                 # bulged slab minus its hole
    assert round(900 + pi * 225 / 2) in areas                          # lines + arc
    assert round(pi * 100) in areas                                    # the block reference, scaled 2x
    assert sum(len(p["holes"]) for p in parts) == 1


def test_lattice_dissection_needs_cell_size(tmp_path):
    doc = {"format": "kerf.lattice-dissection/1", "lattice": "square", "pieces": 2,
           "figures": [{"name": "r", "labels": [[0, 0, 1], [0, -1, 1]]}, {"name": "s", "labels": [[0]]}]}
    f = tmp_path / "d.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="--cell-size"):
        read_parts(f)
    parts = read_parts(f, cell_size=10)
    assert [p["id"] for p in parts] == ["p0", "p1"] and [p["label"] for p in parts] == ["A", "B"]
    assert [round(_area(p)) for p in parts] == [300, 200]
    assert len(parts[0]["outline"]) == 6                                # L-tromino: merged, collinear points gone


def test_triangle_lattice_and_approx(tmp_path):
    tri = {"format": "kerf.lattice-dissection/1", "lattice": "triangle", "pieces": 2,
           "figures": [{"name": "t", "labels": [[[0, 0, 1, 1]]]}]}
    f = tmp_path / "t.json"
    f.write_text(json.dumps(tri))
    parts = read_parts(f, cell_size=20)
    assert [round(_area(p)) for p in parts] == [200, 200]
    approx = {"format": "kerf.approx-dissection/1", "targets": [], "arrangements": [],
              "pieces": [{"id": 0, "outline": [[0, 0], [10, 0], [0, 10]]}, {"id": 1, "outline": [[0, 0], [5, 0], [5, 5]]}]}
    g = tmp_path / "a.json"
    g.write_text(json.dumps(approx))
    assert [p["id"] for p in read_parts(g)] == ["p0", "p1"]


def _pieces(tmp_path, pieces, units="mm"):
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"format": "kerf.pieces/1", "units": units, "pieces": pieces}))
    return f


BOWTIE = [[0, 0], [20, 20], [20, 0], [0, 20]]


@pytest.mark.parametrize("case,needle", [
    ("open-svg", "open path"),
    ("self-intersecting", "Self-intersection"),
    ("larger-than-bed", "larger than the 400 x 300 mm bed"),
    ("unknown-units", "unknown units"),
    ("empty-doc", "no pieces"),
    ("empty-svg", "empty document"),
    ("profile-range", "out of range"),
    ("unknown-profile", "unknown profile"),
])
def test_bad_input_one_line_exit_2(capsys, tmp_path, case, needle):
    """In-process through the real entry point (host.cli.main); test_gcode_job runs it as a subprocess."""
    from host.cli import main
    args = []
    if case == "open-svg":
        src = tmp_path / "o.svg"
        src.write_text('<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L10 0 L10 10"/></svg>')
    elif case == "empty-svg":
        src = tmp_path / "e.svg"
        src.write_text('<svg xmlns="http://www.w3.org/2000/svg"></svg>')
    elif case == "self-intersecting":
        src = _pieces(tmp_path, [{"id": "bow", "outline": BOWTIE}])
    elif case == "larger-than-bed":
        src = _pieces(tmp_path, [{"id": "big", "outline": [[0, 0], [500, 0], [500, 10], [0, 10]]}])
    elif case == "unknown-units":
        src = _pieces(tmp_path, [{"id": "a", "outline": [[0, 0], [5, 0], [0, 5]]}], units="furlong")
    elif case == "empty-doc":
        src = _pieces(tmp_path, [])
    else:
        src = _pieces(tmp_path, [{"id": "a", "outline": [[0, 0], [5, 0], [0, 5]]}])
        prof = tmp_path / "bad.toml"
        text = (__import__("gcode.profile", fromlist=["x"]).PROFILE_DIR / "grbl-laser.toml").read_text()
        prof.write_text(text.replace("max_s = 1000", "max_s = -5") if case == "profile-range" else text)
        args = ["--profile", prof if case == "profile-range" else "laser-9000"]
    out = tmp_path / "out" / "j.nc"
    status = main(["gcode", str(src), *map(str, args), "-o", str(out)])
    err = capsys.readouterr().err
    assert status == 2, err
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    if case == "larger-than-bed":
        assert err.startswith(f"kerf: {src}: piece big: "), err  # the file named too (it had been left out)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_repair_fixes_self_intersection(tmp_path):
    from gcode.api import make_job
    src = _pieces(tmp_path, [{"id": "bow", "outline": BOWTIE}])
    with pytest.raises(InputError, match="--repair"):
        make_job(src, "grbl-laser", tmp_path / "j.nc", preview=False)
    job = make_job(src, "grbl-laser", tmp_path / "j.nc", preview=False, repair=True)
    assert Polygon(job["placements"][0]["outline"]).is_valid


def test_inch_units_are_converted(tmp_path):
    parts = read_parts(_pieces(tmp_path, [{"id": "a", "outline": [[0, 0], [1, 0], [1, 1], [0, 1]]}], units="in"))
    assert _area(parts[0]) == pytest.approx(25.4 ** 2)


RECT = '<rect x="10" y="10" width="50" height="20"/>'


@pytest.mark.parametrize("root, size", [
    ('width="200mm" viewBox="0 0 100 50"', (100, 40)),        # a width alone: the height by the viewBox's aspect
    ('height="100mm" viewBox="0 0 100 50"', (100, 40)),       # (before: 13.2 x 5.3, and 50 x 20)
    ('width="100%" height="100%" viewBox="0 0 100 50"', (50, 20)),  # a percentage is no size: user unit mm
    ('width="100mm" height="40mm" viewBox="0 0 100 40"', (50, 20)),
    ('width="100mm" height="50mm"', (13.229, 5.292)),          # no viewBox: user unit px (CSS), as before
])
def test_svg_document_size_as_svg_defines_it(tmp_path, root, size):
    from gcode.vector import read_svg

    f = tmp_path / "d.svg"
    f.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" {root}>{RECT}</svg>')
    pts = np.vstack([np.asarray(p["outline"]) for p in read_svg(f)["pieces"]])
    assert np.allclose(pts.max(0) - pts.min(0), size, atol=2e-3), pts.max(0) - pts.min(0)


def test_svg_size_is_the_root_elements_not_a_comments_or_a_nested_svgs(tmp_path):
    # a regex over the whole text had read `width="1in"` out of the comment (12.7 instead of 100 mm)
    from gcode.vector import read_svg

    f = tmp_path / "c.svg"
    f.write_text('<!-- exported from <svg width="1in"> tool -->\n<svg:svg xmlns:svg="http://www.w3.org/2000/svg" '
                 'width="200mm" height="200mm" viewBox="0 0 100 100"><svg:rect x="0" y="0" width="50" height="20"/>'
                 '</svg:svg>')
    pts = np.vstack([np.asarray(p["outline"]) for p in read_svg(f)["pieces"]])
    assert np.allclose(pts.max(0) - pts.min(0), (100, 40), atol=2e-3)


def test_svg_use_elements_are_cut_where_they_are_placed(tmp_path):
    # a <use> (of a <defs> shape or a <symbol>) had been dropped without a word
    from gcode.vector import read_svg

    f = tmp_path / "u.svg"
    f.write_text('<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="100mm" '
                 'height="100mm" viewBox="0 0 100 100"><defs><rect id="sq" width="10" height="10"/>'
                 '<symbol id="dot"><circle cx="5" cy="5" r="5"/></symbol></defs>'
                 '<use xlink:href="#sq" x="20" y="20"/><use xlink:href="#dot" x="60" y="20"/></svg>')
    pieces = read_svg(f)["pieces"]
    boxes = sorted(tuple(np.round(np.r_[np.min(p["outline"], 0), np.max(p["outline"], 0)], 2)) for p in pieces)
    assert len(boxes) == 2 and boxes[0] == (20, 70, 30, 80), boxes  # y flipped: 100 - 30 .. 100 - 20
    assert np.allclose(boxes[1], (60, 70, 70, 80), atol=0.05), boxes


@pytest.mark.parametrize("element, place", [('<path d="M 10 10 L NaN 20 L 30 30 Z"/>', "line 1, d"),
                                            ('<polygon points="10,10 nan,20 30,30"/>', "line 1, points"),
                                            ('<rect width="10" height="10" transform="scale(NaN)"/>', "line 1, transform"),
                                            ('<path d="M 10 10 L 1e400 20 L 30 30 Z"/>', "line 1, d"),
                                            ('<circle cx="50" cy="50" r="1e300"/>', "line 1, r")])
def test_svg_geometry_that_is_not_finite_is_named(tmp_path, element, place):
    # svgelements had dropped such an element without a word (or ignored the transform), or emptied the document
    from gcode.vector import read_svg

    f = tmp_path / "n.svg"
    f.write_text(f'<svg xmlns="http://www.w3.org/2000/svg"><rect width="20" height="20"/>{element}</svg>')
    with pytest.raises(InputError) as e:
        read_svg(f)
    # r="1e300" had emptied the document ("no closed contour")
    assert e.value.place == place and ("not finite" in e.value.problem or "beyond 1e+09" in e.value.problem), \
        e.value.line()
    f.write_text('<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L 1e2 0 L 0 1.5e+1 Z"/></svg>')
    assert len(read_svg(f)["pieces"]) == 1  # exponents that are finite are numbers


def test_text_and_other_shapes_kerf_does_not_cut_are_named_in_a_warning(tmp_path, capsys):
    # SVG <text> and <image>, DXF TEXT and POINT had been dropped without a word: a label meant to be engraved vanished
    import ezdxf

    svg = tmp_path / "label.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">'
                   '<rect x="10" y="10" width="30" height="20"/><text x="10" y="50">kerf</text>'
                   '<image x="0" y="60" width="5" height="5" href="data:,"/></svg>')
    assert len(read_parts(svg)) == 1
    assert capsys.readouterr().err == (f"kerf: warning: {svg}: 1 image, 1 text elements are not cut or engraved (draw "
                                       "text as paths, other shapes as lines or curves)\n")
    d = ezdxf.new(units=4)
    d.modelspace().add_lwpolyline([(0, 0), (10, 0), (10, 10), (0, 10)], close=True)
    d.modelspace().add_text("kerf")
    dxf = tmp_path / "label.dxf"
    d.saveas(dxf)
    assert len(read_parts(dxf)) == 1
    assert capsys.readouterr().err == (f"kerf: warning: {dxf}: 1 TEXT entity is not cut or engraved (draw text as "
                                       "paths, other shapes as lines or curves)\n")


def test_dxf_layers_that_are_off_frozen_or_not_plotted_are_not_cut(tmp_path, capsys):
    # a reference frame on a layer turned off had been cut as a part (CAD shows and plots none of it)
    import ezdxf

    d = ezdxf.new(units=4)
    for name in ("REF", "Frozen", "NoPlot", "Blocks"):
        d.layers.add(name)
    d.layers.get("REF").off()
    d.layers.get("Frozen").freeze()
    d.layers.get("NoPlot").dxf.plot = 0
    d.layers.get("Blocks").freeze()
    m = d.modelspace()
    m.add_lwpolyline([(0, 0), (40, 0), (40, 20), (0, 20)], close=True)
    m.add_lwpolyline([(-10, -10), (100, -10), (100, 100), (-10, 100)], close=True, dxfattribs={"layer": "REF"})
    m.add_circle((60, 60), 5, dxfattribs={"layer": "frozen"})  # layer names compare without case, as in CAD
    m.add_circle((80, 80), 5, dxfattribs={"layer": "NoPlot"})
    blk = d.blocks.new("B")
    blk.add_circle((0, 0), 5)
    m.add_blockref("B", (60, 20), dxfattribs={"layer": "Blocks"})  # the whole block is on a frozen layer
    m.add_blockref("B", (60, 40))
    dxf = tmp_path / "layers.dxf"
    d.saveas(dxf)
    parts = read_parts(dxf)
    assert sorted(_area(p) for p in parts) == pytest.approx([3.14159265 * 25, 800], rel=2e-3)
    assert capsys.readouterr().err == (f"kerf: warning: {dxf}: 4 entities on layers 'Blocks', 'NoPlot', 'REF', 'frozen' "
                                       "not cut or engraved: those layers are off, frozen or set not to plot\n")


def test_svg_elements_that_are_not_drawn_are_not_cut(tmp_path, capsys):
    # visibility: hidden (inherited, and overridden by a child) had been cut; display: none is left out by svgelements
    svg = tmp_path / "hidden.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">'
                   '<rect x="10" y="10" width="30" height="20"/>'
                   '<g visibility="hidden"><rect x="70" y="70" width="10" height="10"/>'
                   '<rect x="50" y="50" width="10" height="10" visibility="visible"/></g>'
                   '<rect x="50" y="10" width="10" height="10" style="visibility:hidden"/>'
                   '<g style="display:none"><rect x="80" y="80" width="5" height="5"/></g></svg>')
    assert sorted(round(_area(p)) for p in read_parts(svg)) == [100, 600]
    assert capsys.readouterr().err == (f"kerf: warning: {svg}: 2 hidden elements are not cut or engraved "
                                       "(visibility: hidden)\n")
