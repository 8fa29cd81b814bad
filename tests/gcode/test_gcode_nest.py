"""Nesting (NFP bottom-left, rotations, order search, several sheets) and travel ordering."""
import json

import pytest
from shapely.geometry import Polygon, box

from gcode.nest import nest, overlaps, placed_polygons, shelf_pack, usable_box
from gcode.profile import resolve_profile
from gcode.samples import polyomino_set, scattered


def _prof(**cam):
    return resolve_profile("grbl-laser", overrides={"cam": {"nest_rounds": 3, **cam}})


def test_nfp_no_overlap_inside_sheet_with_rotations():
    prof = _prof()
    parts = polyomino_set(12, seed=4, cell_mm=15.0)["pieces"]
    pl = nest(parts, prof["sheet"], prof["cam"], prof["machine"]["bed_mm"], seed=1)
    assert [p["part"] for p in pl] == list(range(12)) and {p["sheet"] for p in pl} == {0}
    assert overlaps(pl, parts, prof["cam"]["spacing_mm"]) == []
    area = box(*usable_box(prof["sheet"], prof["cam"])).buffer(1e-6)
    assert all(area.contains(p) for p in placed_polygons(pl, parts))
    assert {p["angle_deg"] for p in pl} <= {0.0, 90.0, 180.0, 270.0}
    # rigid: areas kept
    for p, poly in zip(parts, placed_polygons(pl, parts)):
        assert poly.area == pytest.approx(Polygon(p["outline"]).area)
    # same seed, same layout
    again = nest(parts, prof["sheet"], prof["cam"], prof["machine"]["bed_mm"], seed=1)
    assert again == pl


def test_fine_rotation_steps():
    prof = _prof(rotation_step_deg=15)
    parts = polyomino_set(5, seed=2, cell_mm=15.0)["pieces"]
    pl = nest(parts, prof["sheet"], prof["cam"], prof["machine"]["bed_mm"])
    assert all(abs(p["angle_deg"] / 15 - round(p["angle_deg"] / 15)) < 1e-9 for p in pl)
    assert overlaps(pl, parts, prof["cam"]["spacing_mm"]) == []


def test_nfp_beats_shelf_packing_on_puzzle_pieces():
    prof = _prof()
    parts = polyomino_set(8, seed=21, cell_mm=20.0)["pieces"]

    def used(pl):
        x0, y0, _, _ = usable_box(prof["sheet"], prof["cam"])
        polys = placed_polygons(pl, parts)
        return sum(p.area for p in polys) / ((max(p.bounds[2] for p in polys) - x0) * (max(p.bounds[3] for p in polys) - y0))

    nfp = nest(parts, prof["sheet"], prof["cam"], prof["machine"]["bed_mm"])
    shelf = shelf_pack(parts, prof["sheet"], prof["cam"])
    assert used(nfp) >= 1.15 * used(shelf)


def test_small_part_goes_into_a_hole_and_is_cut_first(tmp_path):
    from gcode.api import make_job
    doc = {"format": "kerf.pieces/1", "units": "mm", "pieces": [
        {"id": "frame", "outline": [[0, 0], [120, 0], [120, 185], [0, 185]],       # as tall as the sheet
         "holes": [[[10, 10], [10, 175], [110, 175], [110, 10]]]},
        {"id": "small", "outline": [[0, 0], [30, 0], [30, 30], [0, 30]]}]}
    src = tmp_path / "p.json"
    src.write_text(json.dumps(doc))
    job = make_job(src, "grbl-laser", tmp_path / "j.nc", preview=False, overrides={"cam": {"nest_rounds": 0}})
    frame, small = (Polygon(p["outline"], p["holes"]) for p in job["placements"])
    hole = Polygon(job["placements"][0]["holes"][0])
    assert hole.contains(small) and not frame.intersects(small)
    comments = [l for l in (tmp_path / "j.nc").read_text().splitlines() if l.startswith(("; outline of", "; hole of"))]
    assert comments[:3] == ["; outline of small", "; hole of frame", "; outline of frame"]


def test_several_sheets(tmp_path):
    from gcode.api import make_job
    from gcode.check import check_program
    doc = {"format": "kerf.pieces/1", "units": "mm",
           "pieces": [{"id": f"r{k}", "outline": [[0, 0], [130, 0], [130, 90], [0, 90]]} for k in range(6)]}
    src = tmp_path / "p.json"
    src.write_text(json.dumps(doc))
    job = make_job(src, "grbl-laser", tmp_path / "j.nc", preview=False, overrides={"cam": {"nest_rounds": 0}})
    assert job["sheet"]["count"] == 2 and job["stats"]["utilisation"]["sheets"] == 2
    assert [s["gcode"] for s in job["sheets"]] == ["j.nc", "j-sheet2.nc"]
    second = json.loads((tmp_path / "j-sheet2.job.json").read_text())
    assert len(job["placements"]) + len(second["placements"]) == 6
    assert check_program((tmp_path / "j-sheet2.nc").read_text(), job=second) == []


def test_travel_order_beats_greedy_and_respects_holes():
    from gcode.api import placed_parts
    from gcode.toolpath import part_contours
    from gcode.travel import greedy_order, order_contours, travel_length, travel_lower_bound
    prof = _prof()
    doc = polyomino_set(60, seed=9, cells=(2, 4), cell_mm=8.0)
    doc["pieces"][0]["holes"] = []
    sc = scattered(doc, 300, 200, 4.0, seed=9)
    placed = placed_parts(sc["pieces"], [{"part": i, "angle_deg": 0.0, "offset": [0, 0]} for i in range(60)], (0, 0))
    contours = [c for p in placed for c in part_contours(p, 0.2, prof["cam"], "laser")]
    ours = order_contours(contours)
    assert sorted(id(c["piece"]) for c in ours) == sorted(id(c["piece"]) for c in contours)
    assert len(ours) == len(contours)
    greedy = greedy_order(contours)
    assert travel_length(ours) < 0.9 * travel_length(greedy)
    assert travel_length(ours) >= travel_lower_bound(contours) - 1e-6


def test_holes_before_outlines_in_every_piece(tmp_path):
    from gcode.api import make_job
    pieces = []
    for k in range(5):
        pieces.append({"id": f"f{k}", "outline": [[0, 0], [40, 0], [40, 30], [0, 30]],
                       "holes": [[[5, 5], [5, 12], [12, 12], [12, 5]], [[25, 15], [25, 25], [35, 25], [35, 15]]]})
    src = tmp_path / "p.json"
    src.write_text(json.dumps({"format": "kerf.pieces/1", "units": "mm", "pieces": pieces}))
    make_job(src, "grbl-laser", tmp_path / "j.nc", preview=False, overrides={"cam": {"nest_rounds": 0}})
    seen = []
    for line in (tmp_path / "j.nc").read_text().splitlines():
        if line.startswith(("; hole of", "; outline of")):
            kind, pid = line[2:].split(" of ")
            assert pid not in seen, "a hole after its outline"
            if kind == "outline":
                seen.append(pid)
    assert len(seen) == 5


@pytest.mark.parametrize("n", [400, 3000])
def test_convex_pieces_cover_a_dense_wavy_outline_exactly(n):
    # the NFPs are built from these; merging had restarted after every merge (cubic: a 1 000-point outline took
    # 205 s to nest; `make bench-gcode` measures it now)
    import math

    from shapely.ops import unary_union

    from gcode.nfp import convex_pieces

    ring = [(15 * math.cos(2 * math.pi * i / n) + 0.3 * math.sin(40 * math.pi * i / n), 15 * math.sin(2 * math.pi * i / n))
            for i in range(n)]
    poly = Polygon(ring, [[(-3, -3), (-3, 3), (3, 3), (3, -3)]])  # with a hole
    pieces = convex_pieces(poly)
    assert all(abs(p.convex_hull.area - p.area) <= 1e-9 * p.area for p in pieces)
    assert abs(sum(p.area for p in pieces) - poly.area) <= 1e-9 * poly.area        # no overlap between pieces
    assert unary_union(pieces).symmetric_difference(poly).area <= 1e-9 * poly.area  # and nothing outside or missing
    # Hertel–Mehlhorn: at most four times the fewest convex pieces, which is at least half the reflex corners + 1
    coords = list(poly.exterior.coords)[:-1]
    turns = [(b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
             for a, b, c in zip(coords[-1:] + coords[:-1], coords, coords[1:] + coords[:1])]
    r = sum(1 for t in turns if t < 0) + 4  # the hole's four corners are reflex in the region
    assert len(pieces) <= 2 * r + 4, (len(pieces), r)
