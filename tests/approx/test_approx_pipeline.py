"""The whole pipeline (§5.1 correspondence search included, nothing given) on constructed exact pairs and a polygon pair.

`exact_pair(2, 1)` is two wavy triangles glued along different edges: a 2-piece dissection of
the two unions exists exactly.  The correspondence search has to find the boundary intervals
and their pairing on its own (corners on sample points, equal segment counts for equal arcs),
then the tree search and eq. 1 have to reproduce both arrangements."""
import math
import re

import numpy as np
import pytest

from host.dissect.approx.construct import ellipse_and_egg, exact_pair, mirror_shape, warp_shape
from host.dissect.approx.dissect import aligned_segments, dissect, interval_limits, polygon_feature
from host.dissect.approx.shapes import straight_edged
from host.errors import JobFailed


def test_whole_pipeline_reproduces_a_constructed_exact_pair():
    a, b, _ = exact_pair(2, seed=1)
    doc = dissect([a, b], 2, segments=64, partitions=2, time_limit=120, seed=0, workers=1)
    st = doc["stats"]
    assert len(st["iou"]) == 2
    assert all(v >= 0.97 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 1.0
    assert len(doc["pieces"]) == 2


def test_whole_pipeline_reproduces_an_exact_pair_glued_otherwise():
    # every exact_pair seed of one K glues its triangles alike; this one puts piece 2 on piece 0 in the first
    # arrangement, where the strip puts it on piece 1
    a, b, _ = exact_pair(3, 1, gluing="random")
    _reproduced_exactly([a, b], 3, time_limit=120, workers=1)


def _reproduced_exactly(shapes, K, **kw):
    """The pipeline's dissection of an exact pair (seed 0): IoU ≥ 0.99 with each target, under 0.1°, K pieces."""
    doc = dissect(shapes, K, seed=0, **kw)
    st = doc["stats"]
    assert all(v >= 0.99 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 0.1
    assert len(doc["pieces"]) == K


def test_a_failed_search_says_what_it_met():
    # exact_pair(3, 0) has no 2-piece answer: its one set of correspondences (M = 5) is searched to the end in under a
    # second, and then the one of the most pairs that two pieces allow (2K + 2 = 6)
    a, b, _ = exact_pair(3, 0)
    with pytest.raises(JobFailed) as e:
        dissect([a, b], 2, time_limit=15, seed=0, workers=1)
    m = re.search(r"no 2-piece dissection found within the limits \(time limit 15 s\): (\d+) search nodes over 2 sets "
                  r"of correspondences; no complete solution under the pruning threshold$", str(e.value))
    assert m and int(m.group(1)) > 0, str(e.value)


def test_the_time_limit_bounds_the_refinement_too():
    # no exact answer: the search takes its whole share, and the high-resolution refinement after it (1.9 s) used
    # to run past the limit (16.9 s on 15 s).  What may still pass it: the pruning test under way at the deadline
    # and writing the answer (15.53 s once in CI beside another test)
    a, b, _ = exact_pair(3, 0)
    doc = dissect([a, warp_shape(b, 0.04)], 3, time_limit=15, seed=0, workers=1)
    st = doc["stats"]
    assert st["seconds"] <= 16.0, st["seconds"]
    assert st["refine_factor"] in (1, 2) and min(st["iou"]) > 0.9, st


@pytest.mark.slow
def test_five_pieces_glued_at_random_under_a_cut_frontier():
    # exact_pair(5, 2) glued at random: the depth-M/2 level is too large, so the frontier is cut at depth 2 (94 nodes
    # with hundreds of children each) and the answer lies under its 2nd node.  With the walker walking its share
    # first (the even nodes) the search needed 286–472 s; walking the cut frontier in order, 47–59 s on 2 cores
    a, b, _ = exact_pair(5, 2, gluing="random")
    _reproduced_exactly([a, b], 5, time_limit=240, workers=2)


def test_allow_flip_solves_a_mirrored_exact_pair():
    # the second shape reflected: the same two pieces form it only when both are turned over.  The
    # wavy edges are near-symmetric bumps, whose mirror image and reversal fit alike (Q̄ ties), so
    # the search has to decide the flips
    a, b, _ = exact_pair(2, seed=0)
    doc = dissect([a, mirror_shape(b)], 2, time_limit=120, seed=0, workers=1, allow_flip=True)
    st = doc["stats"]
    assert all(v >= 0.97 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 1.0
    assert st["flipped_pieces"] == [0, 1]
    assert [[p["mirrored"] for p in arr["placements"]] for arr in doc["arrangements"]] == [[False, False], [True, True]]


def _poly(name, pts):
    return {"name": name, "outline": np.array(pts, float), "holes": []}


def _rect(name, w, h):
    return _poly(name, [[0, 0], [w, 0], [w, h], [0, h]])


def test_one_step_staircase_is_found_with_the_default_resolution():
    # 9 × 4 ↔ 6 × 6: two staircase pieces with 2-unit and 3-unit steps.  At the old fixed 96 segments
    # (h = 0.52) the steps were no whole number of segments and shorter than the minimum interval, so
    # no partition held the true pairs (no dissection in 60 s); aligned_segments picks 100 (h = 0.5)
    doc = dissect([_rect("r94", 9, 4), _rect("s6", 6, 6)], 2, time_limit=120, seed=0, workers=1)
    st = doc["stats"]
    assert sum(st["segments"]) == 100
    assert all(v >= 0.99 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 0.1
    # each piece is a one-step staircase: six corners, not the 2 × 50 samples of the search's segments
    assert sorted(len(p["outline"]) for p in doc["pieces"]) == [6, 6], [len(p["outline"]) for p in doc["pieces"]]


def test_polygon_resolution_and_interval_minimum():
    r94, s6 = _rect("r94", 9, 4)["outline"], _rect("s6", 6, 6)["outline"]
    assert straight_edged(r94) and not straight_edged(exact_pair(2, seed=1)[0]["outline"])
    assert aligned_segments([r94, s6]) == 100
    assert polygon_feature([r94, s6], 0.5) == 4.0  # 6 - 4 = 2 units: the staircase's step
    wavy = [s["outline"] for s in exact_pair(2, seed=1)[:2]]
    assert aligned_segments(wavy) == 96 and polygon_feature(wavy, 1.0) is None
    # the minimum interval comes down to the polygon's feature, never below 2, never up
    assert interval_limits([52, 48], 2)[0] == 6
    assert interval_limits([52, 48], 2, feature=4.0)[0] == 4
    assert interval_limits([52, 48], 2, feature=1.2)[0] == 2
    assert interval_limits([52, 48], 2, feature=9.0)[0] == 6


def test_right_triangle_and_rectangle_are_ranked_early_by_their_hinges():
    # every pairing of straight intervals has Q̄ = 0: ranked by pair counts alone, the true partition (both legs,
    # the hypotenuse and the rectangle's side cut in half: hinges, correspond.is_hinge) was not among the first
    # screen's 32 partitions, only in the wider §5.1 search's (rank 260 of 401 there).  The hinge ranking,
    # screened in turn with the plain one, has it first
    tri = _poly("right", [[0, 0], [8, 0], [0, 6]])
    doc = dissect([tri, _rect("r46", 4, 6)], 2, time_limit=120, seed=0, workers=1)
    st = doc["stats"]
    assert all(v >= 0.99 for v in st["iou"]), st["iou"]
    assert st["correspondence_set"] == 1  # the second screened: the hinge ranking's first


def test_shallow_polygon_corners_are_corners():
    # straight triangles glued edge to edge (exact_pair with amp=0) meet the outline at corners of
    # 2.8°–26°: under 30° corner_indices found none of them, so no sample sat on them and no pair was exact
    from host.dissect.approx.shapes import corner_indices, vertex_turns

    a = exact_pair(3, seed=1, amp=0.0)[0]["outline"]
    turns = np.degrees(np.abs(vertex_turns(a)[1]))
    assert turns.min() < 3.0 and straight_edged(a)
    assert len(corner_indices(a)) == len(a)
    # a drawn outline keeps the old rule: its flat vertices are no corners
    wavy = exact_pair(3, seed=1)[0]["outline"]
    assert not straight_edged(wavy) and len(corner_indices(wavy)) < len(wavy) // 4


@pytest.mark.parametrize("seed", [0, 1])
def test_straight_edged_exact_pair_of_three_pieces(seed):
    # before: seed 0 no dissection in 90 s, seed 1 IoU 0.77 / 0.78 at 12.3°
    a, b, _ = exact_pair(3, seed=seed, amp=0.0)
    doc = dissect([a, b], 3, time_limit=120, seed=0, workers=1)
    st = doc["stats"]
    assert all(v >= 0.99 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 0.1


def test_right_trapezoid_and_rectangle_with_a_slanted_edge():
    # the √13 slanted edge makes no segment total align every edge and half edge; at the old fallback
    # of 96 no dissection in 60 s.  At 79 all but it and the 0.75 halves are whole: cut at half height,
    # the top turned 180° about the slanted edge's middle
    trap = _poly("trap", [[0, 0], [6, 0], [4, 3], [0, 3]])
    flat = _rect("r10", 10, 1.5)
    assert aligned_segments([trap["outline"], flat["outline"]]) == 79
    doc = dissect([trap, flat], 2, time_limit=120, seed=0, workers=1)
    assert all(v >= 0.99 for v in doc["stats"]["iou"]), doc["stats"]["iou"]


def test_two_step_staircase_needs_chains_of_six():
    # 16 × 9 ↔ 12 × 12: each of the two steps is glued to the next in a chain of 6 intervals; with chains
    # of at most 4 the search returned an approximation (IoU 0.891) instead
    doc = dissect([_rect("r169", 16, 9), _rect("s12", 12, 12)], 2, time_limit=120, seed=0, workers=1)
    assert all(v >= 0.99 for v in doc["stats"]["iou"]), doc["stats"]["iou"]
    assert doc["stats"]["max_angle_error_deg"] < 0.1


def test_grid_edges_are_the_commensurable_ones():
    from host.dissect.approx.shapes import grid_edges

    r = math.sqrt(2)
    # triangle (0,0), (4,0), (2,2) and parallelogram (0,0), (4,0), (5,1), (1,1): the √2 edges are the larger class
    assert grid_edges([4, 2 * r, 2 * r, 4, r, 4, r]).tolist() == [False, True, True, False, True, False, True]
    assert grid_edges([9, 4, 9, 4, 6, 6, 6, 6]).all()
    assert grid_edges([6, math.sqrt(13), 4, 3, 10, 1.5, 10, 1.5]).tolist() == [True, False] + [True] * 6
    assert grid_edges([3.17, 5.23, 3.17, 4.4]) is None  # equal lengths alone are no grid
    s = math.sqrt(3) / 2  # unless most edges have them and the rest are off them: equilateral side 2 ↔ 2 × s
    assert grid_edges([2, 2, 2, 2, s, 2, s]).tolist() == [True] * 4 + [False, True, False]
    assert grid_edges([2, 2, s, s]) is None


def _iso_and_parallelogram():
    tri = _poly("iso", [[0, 0], [4, 0], [2, 2]])
    par = _poly("par", [[0, 0], [4, 0], [5, 1], [1, 1]])
    return tri, par


def test_edges_off_the_grid_get_an_even_count():
    from host.dissect.approx.dissect import discretise

    tri, par = _iso_and_parallelogram()
    n = aligned_segments([tri["outline"], par["outline"]])
    _, _, arcs = discretise([tri, par], n)
    # the 4-unit edges are 16.98 segments at this total: 17 put no sample at the middle where the cut meets them
    assert n == 87 and [int(c) for c in arcs[0]] == [16, 12, 12] and [int(c) for c in arcs[1]] == [16, 6, 16, 6]


def test_isosceles_triangle_and_parallelogram_are_cut_at_an_edge_middle():
    # the top of the triangle turned half a turn about a leg's middle; before even_off_grid: no dissection in 60 s
    tri, par = _iso_and_parallelogram()
    doc = dissect([tri, par], 2, time_limit=120, seed=0, workers=1)
    assert all(v >= 0.99 for v in doc["stats"]["iou"]), doc["stats"]["iou"]
    assert doc["stats"]["max_angle_error_deg"] < 0.1


def test_polygon_partitions_are_screened_one_per_process_with_the_same_answer():
    # two workers screen two partitions at a time (dissect._screen_one); the first hit in rank order wins either way
    tri, par = _iso_and_parallelogram()
    docs = [dissect([tri, par], 2, time_limit=120, seed=0, workers=w) for w in (1, 2)]
    for doc in docs:
        assert all(v >= 0.99 for v in doc["stats"]["iou"]), doc["stats"]["iou"]
        screened = [s for s in doc["stats"]["search"] if s.get("partition") == "screened (near-exact pass)"]
        assert screened and screened[0]["count"] >= 1
    assert docs[0]["stats"]["correspondence_set"] == docs[1]["stats"]["correspondence_set"]
    assert docs[0]["pieces"] == docs[1]["pieces"]


def _pairs_at(shapes, spec, quarters=False):
    """Correspondences given as arc positions ((shape, from, to), (shape, from, _)), as dissect's
    `correspondences` in samples of the resolution dissect picks for these shapes (`quarters`: with three
    pieces or more)."""
    from host.dissect.approx.dissect import discretise
    from host.dissect.approx.shapes import arc_lengths

    n = aligned_segments([s["outline"] for s in shapes], quarters=quarters)
    pts, _, _ = discretise(shapes, n)
    cum = [arc_lengths(p) for p in pts]  # sample i at cum[i]; cum[-1] the perimeter

    def at(s, u):
        return int(np.argmin(np.abs(cum[s][:-1] - u % cum[s][-1])))

    out = []
    for (a, u0, u1), (b, v0, _) in spec:
        i, L = at(a, u0), (at(a, u1) - at(a, u0)) % len(pts[a])
        out.append(((a, i, L), (b, at(b, v0), L), 0.0, False))
    return n, out


# the isosceles triangle (0,0), (4,0), (2,2) ↔ 4 × 1 in three pieces: cut at half height, the top halves turned
# about the legs' middles (four hinges among six pairs), as _pairs_at's arc positions
_R2 = math.sqrt(2)
ISO_41_CUTS = [((0, 0, 4), (1, 0, 4)), ((0, 4, 4 + _R2), (0, 4 + _R2, 0)),
               ((0, 4 + 2 * _R2, 4 + 3 * _R2), (0, 4 + 3 * _R2, 0)),
               ((1, 4, 5), (1, 9, 0)), ((1, 5, 6), (1, 6, 0)), ((1, 7, 8), (1, 8, 0))]


def test_isosceles_triangle_and_rectangle_with_the_true_correspondences():
    # the legs (16.7 segments) had 17 and the halves 8 and 9: 0.940 / 0.965 IoU.  Ranked by pair counts the
    # §5.1 search does not find these correspondences (rank 2 780 of 7 430 partitions, every pair Q̄ = 0), by
    # hinges it does (next test): docs/performance.md
    tri, _ = _iso_and_parallelogram()
    flat = _rect("r41", 4, 1)
    n, pairs = _pairs_at([tri, flat], ISO_41_CUTS)
    doc = dissect([tri, flat], 3, segments=n, correspondences=[pairs], time_limit=60, seed=0, workers=1)
    assert all(v >= 0.999 for v in doc["stats"]["iou"]), doc["stats"]["iou"]


def test_isosceles_triangle_and_rectangle_in_three_pieces():
    # the whole pipeline finds ISO_41_CUTS' dissection through the hinge ranking (before it: none in 540 s)
    doc = dissect([_iso_and_parallelogram()[0], _rect("r41", 4, 1)], 3, time_limit=120, seed=0, workers=1)
    st = doc["stats"]
    assert all(v >= 0.999 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 0.1 and len(doc["pieces"]) == 3


def test_hinge_credit_ranks_the_isosceles_triangles_true_partition_among_the_first():
    from host.dissect.approx.correspond import best_partitions, edge_vectors, is_hinge, partition_key as key
    from host.dissect.approx.dissect import HINGE_CREDIT, POLYGON_PARTITIONS, POLYGON_PARTNERS, discretise

    corners = np.zeros(56, bool)
    corners[[0, 30]] = True
    assert is_hinge(0, 10, 0, 14, 4, 56, corners) and is_hinge(0, 54, 0, 2, 4, 56, corners)  # also across the seam
    assert not is_hinge(0, 10, 0, 15, 4, 56, corners) and not is_hinge(0, 10, 1, 14, 4, 56, corners)
    assert not is_hinge(0, 26, 0, 30, 4, 56, corners) and not is_hinge(0, 52, 0, 0, 4, 56, corners)  # at a corner
    shapes = [_iso_and_parallelogram()[0], _rect("r41", 4, 1)]
    n, pairs = _pairs_at(shapes, ISO_41_CUTS)
    pts, h, _ = discretise(shapes, n)
    edges = [edge_vectors(p) / h for p in pts]
    outlines = [s["outline"] for s in shapes]
    lo, hi = interval_limits([len(p) for p in pts], 3, feature=polygon_feature(outlines, h))

    kw = dict(max_pairs=8, pair_cost=0.3, keep=POLYGON_PARTITIONS, node_limit=200_000, max_partners=POLYGON_PARTNERS)
    plain = [key(p) for p in best_partitions(edges, lo, hi, 1.0, **kw)]
    hinged = [key(p) for p in best_partitions(edges, lo, hi, 1.0, hinge_credit=HINGE_CREDIT, **kw)]
    assert key(pairs) not in plain  # behind every partition of four and five pairs
    assert key(pairs) in hinged and hinged.index(key(pairs)) < 20


def test_parallelogram_and_rectangle():
    # (0,0), (6,0), (8,3), (2,3) ↔ 6 × 3: the slanted √13 edges made no segment total align every edge, and the
    # total picked for them (124) left the vertical cut off the grid: no dissection in 60 s.  With the segment
    # total for the 6- and 3-unit edges alone (shapes.grid_edges) it is found
    # in the wider §5.1 search's partitions, past the first screen's (at most 2 × 32)
    par = _poly("par", [[0, 0], [6, 0], [8, 3], [2, 3]])
    doc = dissect([par, _rect("r63", 6, 3)], 2, time_limit=120, seed=0, workers=1)
    st = doc["stats"]
    assert all(v >= 0.99 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 0.1
    assert st["correspondence_set"] >= 64
    screen = [s for s in st["search"] if s["partition"] == "screened (near-exact pass)"]
    assert screen and screen[0]["count"] > 64


def test_right_trapezoid_turned_about_its_slanted_edges_middle():
    # (0,0), (4,0), (2,2), (0,2) ↔ 3 × 2: the corner triangle turned half a turn about the √8 edge's middle.
    # The minimum interval came from 3 − 2√2 (2 segments), a difference of incommensurable edges, and the
    # true pair of the rectangle's right side was 16th of 24 partners, past the 16 the wider screen tried
    trap = _poly("trap", [[0, 0], [4, 0], [2, 2], [0, 2]])
    flat = _rect("r32", 3, 2)
    n = aligned_segments([trap["outline"], flat["outline"]])
    h = (4 + 2 * math.sqrt(2) + 2 + 2 + 10) / n  # both perimeters over the segment total
    assert polygon_feature([trap["outline"], flat["outline"]], h) > 5.0  # one unit, not 3 − 2√2 (1.03)
    doc = dissect([trap, flat], 2, time_limit=120, seed=0, workers=1)
    assert all(v >= 0.99 for v in doc["stats"]["iou"]), doc["stats"]["iou"]


# the equilateral triangle of side 2 ↔ 2 × √3/2 in three pieces: cut at half height, the top corner halved down
# its altitude and the halves turned about the sides' middles; they meet the rectangle's top a quarter of the way
# along, where the trapezoid's top is cut in the triangle (six pairs, four hinges), as _pairs_at's arc positions
_S3 = math.sqrt(3) / 2
EQ_CUTS = [((0, 0, 2), (1, 0, 0)), ((0, 2, 3), (0, 3, 0)), ((0, 4, 5), (0, 5, 0)), ((1, 2, 2 + _S3), (1, 4 + _S3, 0)),
           ((1, 2 + _S3, 2.5 + _S3), (1, 2.5 + _S3, 0)), ((1, 3.5 + _S3, 4 + _S3), (1, 3 + _S3, 0))]


def _equilateral_and_rectangle():
    return _poly("eq", [[0, 0], [2, 0], [1, 2 * _S3]]), _rect("r", 2, _S3)


def test_equilateral_triangle_and_rectangle_are_cut_at_quarter_edges():
    from host.dissect.approx.correspond import best_partitions, edge_vectors, partition_key as key
    from host.dissect.approx.dissect import HINGE_CREDIT, POLYGON_PARTITIONS, POLYGON_PARTNERS, discretise

    shapes = _equilateral_and_rectangle()
    outlines = [s["outline"] for s in shapes]
    # the sides of 2 are the grid (the √3/2 ones even, 6 segments): 16 segments a side, whole quarters (at 82, 14)
    assert aligned_segments(outlines) == 94
    n, pairs = _pairs_at(shapes, EQ_CUTS)
    pts, h, arcs = discretise(shapes, n)
    assert [int(c) for c in arcs[0]] == [16, 16, 16] and [int(c) for c in arcs[1]] == [16, 6, 16, 6]
    edges = [edge_vectors(p) / h for p in pts]
    lo, hi = interval_limits([len(p) for p in pts], 3, feature=polygon_feature(outlines, h))
    kw = dict(max_pairs=8, pair_cost=0.3, keep=POLYGON_PARTITIONS, node_limit=200_000, max_partners=POLYGON_PARTNERS,
              hinge_credit=HINGE_CREDIT)
    quarters = [key(p) for p in best_partitions(edges, lo, hi, 1.0, halvings=2, **kw)]
    halves = [key(p) for p in best_partitions(edges, lo, hi, 1.0, **kw)]
    assert key(pairs) in quarters and quarters.index(key(pairs)) < 100
    assert key(pairs) not in halves  # no interval may end a quarter of the way along the rectangle's top


def test_equilateral_triangle_and_rectangle_with_the_true_correspondences():
    shapes = _equilateral_and_rectangle()
    n, pairs = _pairs_at(shapes, EQ_CUTS)
    doc = dissect(list(shapes), 3, segments=n, correspondences=[pairs], time_limit=60, seed=0, workers=1)
    assert all(v >= 0.999 for v in doc["stats"]["iou"]), doc["stats"]["iou"]
    assert doc["stats"]["max_angle_error_deg"] < 0.1


# the isosceles triangle (0,0), (2,0), (1,4) ↔ 2 × 2 in three pieces, cut as the equilateral one: the square's top
# meets the cuts a quarter of the way along, where the base and the square's sides (the length most edges have)
# need whole quarters
_Q17 = math.sqrt(17)
TALL_CUTS = [((0, 0, 2), (1, 0, 0)), ((0, 2, 2 + _Q17 / 2), (0, 2 + _Q17 / 2, 0)),
             ((0, 2 + _Q17, 2 + 1.5 * _Q17), (0, 2 + 1.5 * _Q17, 0)),
             ((1, 2, 4), (1, 6, 0)), ((1, 4, 4.5), (1, 4.5, 0)), ((1, 5, 5.5), (1, 5.5, 0))]


def _tall_triangle_and_square():
    return _poly("tall", [[0, 0], [2, 0], [1, 4]]), _rect("s", 2, 2)


def test_tall_triangle_and_square_get_whole_quarters_with_three_pieces():
    from host.dissect.approx.correspond import best_partitions, edge_vectors, partition_key as key
    from host.dissect.approx.dissect import HINGE_CREDIT, POLYGON_PARTITIONS, POLYGON_PARTNERS, discretise, quartered

    shapes = _tall_triangle_and_square()
    outlines = [s["outline"] for s in shapes]
    assert sorted(quartered([2, 2, 2, 2, 2, _Q17, _Q17])) == [2] * 5
    assert len(quartered([3, 3, 1, 1])) == 0  # two lengths as common: no quarters
    # without quarters the sides of 2 are 10 segments (quarters 2.5); with them 8
    assert aligned_segments(outlines) == 91
    n, pairs = _pairs_at(shapes, TALL_CUTS, quarters=True)
    assert n == 73
    pts, h, arcs = discretise(shapes, n)
    assert [int(c) for c in arcs[0]] == [8, 16, 16] and [int(c) for c in arcs[1]] == [8, 8, 8, 8]
    lo, hi = interval_limits([len(p) for p in pts], 3, feature=polygon_feature(outlines, h, quarters=True))
    assert lo == 2 and min(a[2] for a, _, _, _ in pairs) == 2  # the quarters' pairs are 2 segments long
    assert polygon_feature(outlines, h) > 2.0
    edges = [edge_vectors(p) / h for p in pts]
    ranked = best_partitions(edges, lo, hi, 1.0, max_pairs=8, pair_cost=0.3, keep=POLYGON_PARTITIONS,
                             node_limit=200_000, max_partners=POLYGON_PARTNERS, hinge_credit=HINGE_CREDIT, halvings=2)
    assert key(pairs) in [key(p) for p in ranked]


def test_tall_triangle_and_square_with_the_true_correspondences():
    shapes = _tall_triangle_and_square()
    n, pairs = _pairs_at(shapes, TALL_CUTS, quarters=True)
    doc = dissect(list(shapes), 3, segments=n, correspondences=[pairs], time_limit=60, seed=0, workers=1)
    assert all(v >= 0.999 for v in doc["stats"]["iou"]), doc["stats"]["iou"]
    assert doc["stats"]["max_angle_error_deg"] < 0.1


# the trapezoid (0,0), (6,0), (5,2), (1,2) ↔ 5 × 2 in three pieces: the corners (0,0)–(0.5,0)–(0.5,1) and
# (5.5,0)–(6,0)–(5.5,1) turned half a turn about the slanted sides' middles; eight pairs, four of them hinges, and
# the base's ends half a unit long (2 segments, under the pipeline's minimum interval of 3: docs/performance.md)
_S5 = math.sqrt(5)
TRAPEZOID_CUTS = [((0, 0.5, 5.5), (1, 0, 0)), ((0, 6 + _S5, 10 + _S5), (1, 7.5, 0)), ((0, 5.5, 6), (1, 7, 0)),
                  ((0, 0, 0.5), (1, 11.5, 0)), ((0, 6, 6 + _S5 / 2), (0, 6 + _S5 / 2, 0)),
                  ((0, 10 + _S5, 10 + 1.5 * _S5), (0, 10 + 1.5 * _S5, 0)), ((1, 5, 6), (1, 6, 0)),
                  ((1, 12, 13), (1, 13, 0))]


def test_trapezoid_and_rectangle_with_the_true_correspondences():
    shapes = _poly("trapezoid", [[0, 0], [6, 0], [5, 2], [1, 2]]), _rect("r52", 5, 2)
    n, pairs = _pairs_at(shapes, TRAPEZOID_CUTS, quarters=True)
    assert len(pairs) == 8 and min(a[2] for a, _, _, _ in pairs) == 2
    doc = dissect(list(shapes), 3, segments=n, correspondences=[pairs], time_limit=60, seed=0, workers=1)
    assert all(v >= 0.999 for v in doc["stats"]["iou"]), doc["stats"]["iou"]
    assert doc["stats"]["max_angle_error_deg"] < 0.1


def test_the_two_polygon_rankings_side_by_side_equal_them_one_after_the_other():
    from host.dissect.approx.correspond import edge_vectors
    from host.dissect.approx.dissect import HINGE_CREDIT, _rankings, discretise

    shapes = _equilateral_and_rectangle()
    pts, h, _ = discretise(shapes, 94)
    edges = [edge_vectors(p) / h for p in pts]
    jobs = [dict(edges=edges, lmin=3, lmax=37, h=1.0, max_pairs=8, pair_cost=0.3, keep=32, node_limit=20000,
                 max_partners=6, hinge_credit=credit, halvings=2) for credit in (0.0, HINGE_CREDIT)]
    both = _rankings(jobs, 2)
    assert [len(r) for r in both] == [32, 32] and both[0] != both[1]
    assert both == _rankings(jobs, 1)


def test_partitions_that_use_their_first_look_up_are_screened_again(monkeypatch):
    # with no time for a first look every partition uses it up, and the exact answer comes from the second
    # screen, without the look (no wider §5.1 search here).  Not a short look instead: the staircase's true
    # partitions need 2 nodes, and a look of 0.02 s found one at once under -n 2 (the test then failed)
    import re

    import host.dissect.approx.dissect as D

    monkeypatch.setattr(D, "POLYGON_LOOK_SECONDS", 0.0)
    monkeypatch.setattr(D, "POLYGON_WIDER_SECONDS", math.inf)
    searched = []
    doc = dissect([_rect("r94", 9, 4), _rect("s6", 6, 6)], 2, time_limit=120, seed=0, workers=1,
                  log=lambda m: searched.extend(re.findall(r"^correspondences (\d+) \(near\)", m)))
    st = doc["stats"]
    assert all(v >= 0.99 for v in st["iou"]), st["iou"]
    assert searched.count(str(st["correspondence_set"])) == 2  # its first look, then the search that found it


def test_partition_room_for_pieces():
    from host.dissect.approx.model import MAX_CHAIN, partition_can_make
    cross = [((0, 0, 10), (1, 0, 10), 0.0, False), ((0, 10, 10), (1, 10, 10), 0.0, False),
             ((0, 20, 10), (1, 20, 10), 0.0, False)]
    # two pairs across the shapes hold at most 3 + 3 intervals: not two each for four pieces
    assert not partition_can_make(cross[:2], 4, MAX_CHAIN) and partition_can_make(cross, 4, MAX_CHAIN)
    assert partition_can_make(cross[:2], 3, MAX_CHAIN) and not partition_can_make(cross[:2], 3, MAX_CHAIN, min_pairs=3)
    same = [((0, 0, 10), (0, 10, 10), 0.0, False), ((1, 0, 10), (1, 10, 10), 0.0, False)]
    # a pair on one shape joins pieces in the other arrangement twice as often as in its own
    assert partition_can_make(same, 3, MAX_CHAIN) and not partition_can_make(same[:1] * 2, 4, MAX_CHAIN)


def test_shapes_alike_get_partitions_of_more_pairs_when_the_trees_end():
    # the §5.1 ranking favours few pairs: an ellipse ↔ egg at K = 3 (64 segments) got only M = 2 partitions, whose
    # trees ended in 0.1 s with no dissection (the old code failed in 4 s); partitions of more pairs are searched
    # then: M = 3, 3.8°, IoU 0.94 in 17 s
    doc = dissect(ellipse_and_egg(), 3, workers=2, time_limit=90, segments=64)
    st = doc["stats"]
    first = [s["M"] for s in st["search"] if s.get("partition") == 0]
    assert first == [2] and st["connection_constraints"] > 2
    assert len(doc["pieces"]) == 3 and min(st["iou"]) > 0.9 and st["max_angle_error_deg"] < 8
    assert max(st["overlap_fraction"]) <= 0.02
    from shapely.geometry import Polygon
    assert all(Polygon(p["outline"]).is_valid for p in doc["pieces"])  # none crosses itself



def test_a_solution_eq_1_leaves_above_the_gate_is_not_written(monkeypatch):
    # the gate is the paper's 15°; no fast case has eq. 1 end a leaf above it (ellipse ↔ egg K = 3 once did, at
    # 170°, in 80 s), so the gate is lowered below the exact answer's error instead: nothing may be written then
    import host.dissect.approx.dissect as D

    a, b, _ = exact_pair(2, seed=1)
    monkeypatch.setattr(D, "DEG15", 0.0)
    with pytest.raises(JobFailed) as e:
        dissect([a, b], 2, segments=64, partitions=2, time_limit=10, seed=0, workers=1)
    m = re.search(r"eq\. 1 left each of the (\d+) found above 0° \(the best (\d+\.\d)°\)$", str(e.value))
    assert m and int(m.group(1)) >= 1 and float(m.group(2)) < 1.0, str(e.value)


def test_a_refinement_that_does_not_tile_writes_the_search_resolution_geometry(monkeypatch):
    # Named fake: the refined geometry is reported as not tiling (a piece crossing itself at full resolution:
    # ellipse ↔ egg K = 3 at 96 segments once came out so, and no fast case does).  The dissection is then
    # written as the search left it, at refine factor 1, with its own IoU and sample count
    import host.dissect.approx.dissect as D

    real, calls = D.tiles, []

    def first_refusal(simple, report):
        calls.append(simple)
        return False if len(calls) == 1 else real(simple, report)

    a, b, _ = exact_pair(2, seed=1)
    refined = dissect([a, b], 2, segments=64, partitions=2, time_limit=120, seed=0, workers=1)
    monkeypatch.setattr(D, "tiles", first_refusal)
    doc = dissect([a, b], 2, segments=64, partitions=2, time_limit=120, seed=0, workers=1)
    st = doc["stats"]
    assert len(calls) == 2 and refined["stats"]["refine_factor"] == 2 and st["refine_factor"] == 1
    assert all(v >= 0.97 for v in st["iou"]) and st["iou"] != refined["stats"]["iou"], (st["iou"], refined["stats"]["iou"])
    vertices = lambda d: sum(len(p["outline"]) for p in d["pieces"])  # noqa: E731
    assert vertices(doc) < vertices(refined), (vertices(doc), vertices(refined))
