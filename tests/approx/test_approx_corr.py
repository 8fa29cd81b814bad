"""§5.1 inputs and correspondences: corners, the tie-break of equal Q̄, constructed pairs."""
import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from host.dissect.approx.construct import exact_pair
from host.dissect.approx.correspond import best_partitions, boundary_features, edge_vectors, loose_ends, partition_key
from host.dissect.approx.dissect import discretise, dissect, interval_limits
from host.dissect.approx.shapes import corner_indices, equalise_areas, resample

BAR = {"name": "bar", "outline": np.array([[0, 0], [40, 0], [40, 10], [0, 10]], float), "holes": []}
SQUARE = {"name": "square", "outline": np.array([[0, 0], [20, 0], [20, 20], [0, 20]], float), "holes": []}


def _circle(n, r=10.0):
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def test_corners_are_polygon_vertices_not_smooth_curve_samples():
    hexagon = _circle(6)
    assert list(corner_indices(hexagon)) == list(range(6))
    assert len(corner_indices(_circle(200))) == 0  # 1.8° per vertex, evenly spread
    # a 20° kink in the middle of a straight, densely sampled side is a corner; its neighbours are not
    side = np.column_stack([np.linspace(0, 50, 26)[:-1], np.zeros(25)])
    d = np.array([math.cos(math.radians(20)), math.sin(math.radians(20))])
    bent = np.vstack([side, [50, 0] + np.outer(np.arange(0, 25) * 2.0, d), [[0, 30]]])
    c = set(corner_indices(bent).tolist())
    assert 25 in c and 24 not in c and 26 not in c


def test_a_cluster_of_corners_below_the_search_resolution_keeps_its_sharpest():
    # a 40 mm square with a 2 mm bump on its bottom side: the bump's three corners lie within
    # CORNER_GAP of each other, only its apex (turning 90°) stays a corner
    pts = np.array([[0, 0], [19, 0], [20, 1], [21, 0], [40, 0], [40, 40], [0, 40]], float)
    assert corner_indices(pts).tolist() == [0, 2, 4, 5, 6]
    assert corner_indices(pts, max_corners=2).tolist() == [0, 2]  # all turn 90°: the first ones


def test_a_flat_corner_among_steeper_waves_is_found():
    # exact_pair(3, 0)'s second shape turns 25.8° at vertex 15, where two pieces' wavy edges meet,
    # while the waves themselves turn up to 28° per vertex (vertices 23 and 71 of the first shape)
    a, b, _ = exact_pair(3, 0)
    joints = [15, 31, 47, 63, 79]
    assert list(corner_indices(a["outline"])) == joints
    assert list(corner_indices(b["outline"])) == joints


def test_loose_ends_count_pair_ends_without_a_corner_on_either_side():
    sq = resample(SQUARE["outline"], 16)  # corners at samples 0, 4, 8, 12
    e = edge_vectors(sq)
    f = boundary_features([e])
    assert np.flatnonzero(f[0]).tolist() == [0, 4, 8, 12]
    assert loose_ends(f, 0, 0, 0, 8, 4, True) == 0  # a whole side against the opposite side
    assert loose_ends(f, 0, 1, 0, 9, 2, True) == 2  # middle thirds: both ends free
    assert loose_ends(f, 0, 0, 0, 9, 2, True) == 1  # start 0 ↔ end 11: corner on one side


def test_bar_and_square_through_the_whole_pipeline():
    # 322 partitions tie at ΣQ̄ = 0 on these straight sides; the corner-anchored ones come first
    doc = dissect([BAR, SQUARE], 2, segments=36, partitions=2, time_limit=60, seed=0, workers=1)
    st = doc["stats"]
    assert all(v >= 0.97 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 1.0
    assert st["connection_constraints"] == 4


def test_three_piece_pair_gets_its_exact_correspondences():
    # the 5 connection constraints of the construction: every interval is one wavy piece edge
    a, b, _ = exact_pair(3, 0)
    scaled, _ = equalise_areas([a, b])
    pts, h, arcs = discretise(scaled, 96)
    edges = [edge_vectors(p) / h for p in pts]
    lo, hi = interval_limits([len(p) for p in pts], 3)
    parts = best_partitions(edges, lo, hi, 1.0, max_pairs=8, keep=2, node_limit=20000)
    assert parts
    best = parts[0]
    assert len(best) == 5
    assert sum(q for _, _, q, _ in best) < 1e-6
    starts = [np.concatenate([[0], np.cumsum(c)[:-1]]).tolist() for c in arcs]
    for ia, ib, _, _ in best:
        for sh, s, _ in (ia, ib):
            assert s in starts[sh]  # intervals start at the shapes' corners


def test_a_pair_whose_true_intervals_round_unequally_gets_them_at_another_segment_total():
    # exact_pair(4, 6): two of its boundary vertices turn 2.9° and -18.8°, too flat for corners, so no sample sits
    # there; at 96 segments two true pairs cover 8 samples on one side and 9 on the other, and the best partition
    # is seven pairs 1.5 h from exact (0.92 h since snap_ends stretches the samples off one-sided corners; none in
    # 120 s); at 92 the true six pairs are exact after snapping
    from host.dissect.approx.dissect import ALT_NEAR, ALT_SEGMENTS, SEGMENTS, snapped_partitions
    from host.dissect.approx.search import EXACT

    shapes = list(exact_pair(4, 6)[:2])
    scaled = equalise_areas(shapes)[0]
    at_96 = snapped_partitions(scaled, SEGMENTS, 4, None, None, 2, False, 4, math.inf, discretise(scaled, SEGMENTS)[1])
    assert 0.5 < at_96[0][1] <= ALT_NEAR * len(at_96[0][2])  # snapped ΣQ̄, units of h: near exact, not exact
    doc = dissect(shapes, 4, seed=0, workers=1, time_limit=60)
    st = doc["stats"]
    assert min(st["iou"]) > 0.99 and st["max_angle_error_deg"] < 0.1
    assert sum(st["segments"]) in ALT_SEGMENTS
    assert st["objective"] < EXACT


def test_other_segment_totals_are_not_searched_for_shapes_far_from_exact(monkeypatch):
    # an ellipse ↔ an egg: snapped ΣQ̄ 0.65 h over two pairs at 96 segments, no other total gains anything, and the
    # four searches had taken 4.4–11.3 s each (dog ↔ bone: 18–28 s) before any tree
    from host.dissect.approx import dissect as dissect_module
    from host.dissect.approx.construct import ellipse_and_egg

    totals = []
    first_search = dissect_module.snapped_partitions

    def recorded(scaled, segments, *args, **kw):
        if len(args) == 8:  # the first §5.1 search (a wider round's also passes `usable` and a node budget)
            totals.append(segments)
        return first_search(scaled, segments, *args, **kw)

    monkeypatch.setattr(dissect_module, "snapped_partitions", recorded)
    doc = dissect(ellipse_and_egg(), 2, seed=0, workers=1, time_limit=60)
    assert totals == [dissect_module.SEGMENTS], totals
    assert min(doc["stats"]["iou"]) > 0.9


def test_six_piece_pair_gets_its_eight_pair_partition():
    # exact_pair(6, 0): piece 5's edge lies whole on both boundaries, 9 segments on each; with the budget
    # of 20 000 nodes every origin stopped at a copy that splits it in two (nine pairs, 0.3 h dearer)
    from host.dissect.approx.dissect import CURVE_PARTITION_NODES

    edges, lo, hi = _search_inputs(equalise_areas(list(exact_pair(6, 0)[:2]))[0], 6, quarters=True)
    parts = best_partitions(edges, lo, hi, 1.0, max_pairs=14, keep=4, node_limit=CURVE_PARTITION_NODES,
                            pair_cost=0.3, polygon_ends_only=False, distinct=False)
    best = parts[0]
    assert len(best) == 8
    assert {frozenset([ia, ib]) for ia, ib, _, _ in best} >= {frozenset([(0, 20, 9), (1, 9, 9)])}
    assert all(len(p) >= 8 for p in parts)


@pytest.mark.parametrize("K,gluing", [(2, "strip"), (3, "strip"), (4, "strip"), (4, "random"), (6, "random")])
def test_constructed_pairs_are_exact_dissections(K, gluing):
    for seed in range(3):
        a, b, pieces = exact_pair(K, seed, gluing=gluing)
        assert len(pieces) == K
        total = sum(Polygon(p).area for p in pieces)
        for s in (a, b):
            poly = Polygon(s["outline"])
            assert poly.is_valid and poly.exterior.is_ccw
            assert poly.area == pytest.approx(total, rel=1e-6)
    with pytest.raises(ValueError):
        exact_pair(1, 0)


def test_random_gluing_varies_the_connectivity_and_strip_keeps_the_old_pairs():
    from host.dissect.approx.construct import exact_pair_layout

    strip = {s: exact_pair_layout(5, s)[3]["glue"] for s in range(4)}
    assert len({repr(g) for g in strip.values()}) == 1  # every seed of one K glues alike
    glues = {s: exact_pair_layout(5, s, gluing="random")[3]["glue"] for s in range(4)}
    assert len({repr(g) for g in glues.values()}) == 4
    for arrangement in zip(*glues.values()):
        for glue in arrangement:
            hosts = [h for h, _ in glue]
            assert len(set(hosts)) == len(hosts)  # a free edge takes one new piece
    glue1, glue2 = strip[0]  # the strip: piece k on piece k-1's edge 2 in arrangement 1, on piece k-2's in 2
    assert glue1[1:] == [((k - 1, 2), (k, 0)) for k in range(2, 5)]
    assert glue2[1:] == [((k - 2, 2), (k, 1)) for k in range(2, 5)]
    with pytest.raises(ValueError):
        exact_pair(3, 0, gluing="tree")


def test_naturalistic_pair_gets_partitions_with_few_constraints():
    # apple ↔ snake: before the most-constrained-first rule no partition was found within the
    # node budget (a sixteenth of the pipeline's here); K = 6 should give M within K+2 .. 2K (the paper: 8–9 for 5–6 pieces)
    from pathlib import Path

    from host.dissect.approx.shapes import read_shape

    ex = Path(__file__).resolve().parents[2] / "examples" / "shapes"
    scaled, _ = equalise_areas([read_shape(ex / "apple.json"), read_shape(ex / "snake.json")])
    pts, h, _ = discretise(scaled, 96)
    edges = [edge_vectors(p) / h for p in pts]
    lo, hi = interval_limits([len(p) for p in pts], 6)
    parts = best_partitions(edges, lo, hi, 1.0, max_pairs=14, keep=1, node_limit=5000, pair_cost=0.3)
    assert parts
    assert 8 <= len(parts[0]) <= 12
    covered = [np.zeros(len(p), int) for p in pts]
    for ia, ib, _, _ in parts[0]:
        for sh, s, L in (ia, ib):
            covered[sh][(s + np.arange(L)) % len(pts[sh])] += 1
    assert all((c == 1).all() for c in covered)  # a partition: every segment exactly once


def test_the_partition_search_stops_at_its_deadline():
    # the wider polygon search's 200 000 nodes took 85 s on a parallelogram ↔ rectangle and did not watch the
    # clock, so a 60 s run took 123 s
    import time

    scaled, _ = equalise_areas([BAR, SQUARE])
    pts, h, _ = discretise(scaled, 96)
    edges = [edge_vectors(p) / h for p in pts]
    lo, hi = interval_limits([len(p) for p in pts], 3)
    kw = dict(max_pairs=8, keep=64, node_limit=200_000, pair_cost=0.3, polygon_ends_only=False)
    t0 = time.monotonic()
    unlimited = best_partitions(edges, lo, hi, 1.0, **kw)
    whole = time.monotonic() - t0
    t0 = time.monotonic()
    cut = best_partitions(edges, lo, hi, 1.0, deadline=t0 + 0.05 * whole, **kw)
    assert whole > 1.0 and time.monotonic() - t0 < 0.5 * whole
    assert unlimited and cut  # what it found by then


def _searched_partitions(K, seed, keep):
    """exact_pair(K, seed) at the search resolution: (outlines, sample arc positions, samples, h, best partitions)."""
    from host.dissect.approx.shapes import arc_positions

    a, b, _ = exact_pair(K, seed)
    scaled = equalise_areas([a, b])[0]
    pts, h, _ = discretise(scaled, 96)
    lo, hi = interval_limits([len(p) for p in pts], K)
    parts = best_partitions([edge_vectors(p) / h for p in pts], lo, hi, 1.0, max_pairs=2 * K + 2, keep=keep,
                            node_limit=20000, pair_cost=0.3)
    outlines = [s["outline"] for s in scaled]
    return outlines, [arc_positions(o, p) for o, p in zip(outlines, pts)], pts, h, parts


def test_snapped_interval_ends_meet_junctions_between_samples():
    # exact_pair(3, 4): two junctions of piece edges on one shape are not corners, so the sample grid
    # misses them and the best partition has ΣQ̄ ≈ 0.5 h; moving the interval ends off the grid
    # brings it near 0 and the returned positions reproduce the reported Q̄
    from host.dissect.approx.correspond import snap_ends
    from host.dissect.approx.shapes import points_at

    outlines, grid, pts, h, parts = _searched_partitions(3, 4, keep=1)
    part = parts[0]
    assert np.allclose(points_at(outlines[0], grid[0]), pts[0], atol=1e-9)
    pos, snapped = snap_ends(outlines, grid, part, h)
    before, after = sum(q[2] for q in part), sum(q[2] for q in snapped)
    assert before > 0.3 and after < 0.2 * before
    ee = [edge_vectors(points_at(o, u)) / h for o, u in zip(outlines, pos)]
    for (ia, ib, q, _) in snapped:
        za = np.array([complex(*ee[ia[0]][(ia[1] + j) % len(ee[ia[0]])]) for j in range(ia[2])])
        zb = np.array([complex(*ee[ib[0]][(ib[1] + j) % len(ee[ib[0]])]) for j in range(ib[2])])
        if ia[0] == ib[0]:
            zb = zb[::-1]
        q_here = math.sqrt(max((abs(za) ** 2).sum() + (abs(zb) ** 2).sum() - 2 * abs((za * zb.conj()).sum()), 0))
        assert abs(q_here - q) < 1e-6


def test_snapping_stretches_samples_off_corners_the_partner_lacks():
    # the randomly glued exact_pair(4, 0) at 92 segments: its best partition is the true one, but two wave vertices
    # next to junctions are corners (samples) on one shape only.  Holding them made the members' samples never
    # correspond: ΣQ̄ stayed 0.36 h and a true end moved 0.23 h off its corner; stretched, ΣQ̄ < 0.1 h and every end
    # lies within 0.05 h of a piece vertex.  The corners a pair maps onto corners stay put, the others move
    from host.dissect.approx.construct import exact_pair_layout
    from host.dissect.approx.dissect import snapped_partitions
    from host.dissect.approx.shapes import arc_lengths, arc_positions, points_at

    a, b, _, layout = exact_pair_layout(4, 0, gluing="random")
    scaled = equalise_areas([a, b])[0]
    outlines = [s["outline"] for s in scaled]
    _, q, part, pos, h, _ = snapped_partitions(scaled, 92, 4, None, None, 2, False, 1, math.inf, 1.0)[0]
    assert len(part) == 6 and q / h < 0.1
    vertices = [np.array([c for tri in layout["vertices"][alpha] for c in tri]) for alpha in range(2)]
    for pr in part:
        for s, start, L in pr[:2]:
            ends = points_at(outlines[s], pos[s][[start, (start + L) % len(pos[s])]])
            assert all(np.min(np.linalg.norm(vertices[s] - e, axis=1)) < 0.05 * h for e in ends)
    grid = [arc_positions(o, p) for o, p in zip(outlines, discretise(scaled, 92)[0])]
    vertex_arcs = [arc_lengths(np.asarray(o, float))[:-1] for o in outlines]
    corner = [{i for i, u in enumerate(g) if np.min(np.abs(v - u)) < 1e-9} for g, v in zip(grid, vertex_arcs)]
    common, lone = 0, 0
    for (sa, s0, L), (sb, t0, _), _, _ in part:
        for j in range(1, L):
            i, k = (s0 + j) % len(grid[sa]), (t0 + (L - j if sa == sb else j)) % len(grid[sb])
            if i in corner[sa] and k in corner[sb]:
                common += 1
                assert abs(pos[sa][i] - grid[sa][i]) < 1e-9 and abs(pos[sb][k] - grid[sb][k]) < 1e-9
            elif i in corner[sa] or k in corner[sb]:
                moved = abs(pos[sa][i] - grid[sa][i]) if i in corner[sa] else abs(pos[sb][k] - grid[sb][k])
                lone += moved > 0.1 * h
    assert common > 0 and lone > 0


def test_parity_fix_moves_the_arc_count_that_rounding_left_furthest_from_its_length():
    from host.dissect.approx.dissect import equal_parity

    # shape 1 (odd, 49) has an unshared 12.55 h arc at 13 and shape 0 a 10.47 h arc at 10: one
    # more segment on the 10.47 arc costs 0.06 h of rounding, one more on the 12.55 arc 0.1 h
    arcs = [np.array([20, 10, 18]), np.array([4, 10, 4, 4, 10, 13, 4])]
    lengths = [np.array([19.85, 10.47, 17.77]), np.array([3.97, 9.74, 3.97, 3.97, 9.74, 12.55, 3.97])]
    shared = [np.zeros(3, bool), np.array([1, 1, 1, 1, 1, 0, 1], bool)]
    counts, out = equal_parity([48, 49], arcs, lengths, shared)
    assert [list(a) for a in out] == [[20, 11, 18], [4, 10, 4, 4, 10, 13, 4]]
    assert [list(a) for a in arcs] == [[20, 10, 18], [4, 10, 4, 4, 10, 13, 4]]  # inputs untouched


def test_three_piece_pair_with_piece_corners_between_samples_gets_an_exact_partition():
    # exact_pair(3, 1): counts 48 / 49 after rounding the arcs; the old parity fix gave the 12.55 h
    # arc a 14th segment, its true partner spans 12.6 segments of the other shape, and the best
    # partition snapped to ΣQ̄ = 0.54 instead of 0
    from host.dissect.approx.correspond import snap_ends

    outlines, grid, _, h, parts = _searched_partitions(3, 1, keep=2)
    snapped = [sum(q[2] for q in snap_ends(outlines, grid, p, h)[1]) for p in parts]
    assert min(snapped) < 0.01, snapped


def _search_inputs(shapes, K, quarters=False):
    """The §5.1 search's edge vectors and interval limits, as dissect makes them (it sets `quarters` from three
    pieces up)."""
    from host.dissect.approx.dissect import aligned_segments, polygon_feature

    outlines = [s["outline"] for s in shapes]
    pts, h, _ = discretise(shapes, aligned_segments(outlines, quarters=quarters))
    edges = [edge_vectors(p) / h for p in pts]
    lo, hi = interval_limits([len(p) for p in pts], K, feature=polygon_feature(outlines, h, quarters=quarters))
    return edges, lo, hi


def _isosceles_and_4x1():
    tri = {"name": "iso", "outline": np.array([[0, 0], [4, 0], [2, 2]], float), "holes": []}
    flat = {"name": "r41", "outline": np.array([[0, 0], [4, 0], [4, 1], [0, 1]], float), "holes": []}
    return tri, flat


def test_partitions_found_from_several_origins_are_held_once():
    edges, lo, hi = _search_inputs(_isosceles_and_4x1(), 3)
    kw = dict(max_pairs=8, pair_cost=0.3, keep=32, node_limit=20000)
    held_once = best_partitions(edges, lo, hi, 1.0, **kw)
    assert len(held_once) == 32 and len({partition_key(p) for p in held_once}) == 32
    counts = [len(p) for p in held_once]
    assert counts == sorted(counts)  # every straight pair has Q̄ = 0: 0.3 h a pair decides the order
    every_find = best_partitions(edges, lo, hi, 1.0, distinct=False, **kw)
    assert len({partition_key(p) for p in every_find}) == len(every_find) < 32  # copies took places; returned once



def test_partitions_that_the_shapes_turns_map_onto_each_other_share_one_key():
    from host.dissect.approx.correspond import mirror_centre, rotation_shifts, symmetric_key
    from host.dissect.approx.dissect import interleaved

    tri = {"name": "eq", "outline": np.array([[0, 0], [2, 0], [1, math.sqrt(3)]]), "holes": []}
    right = {"name": "right", "outline": np.array([[0, 0], [4, 0], [0, 3]], float), "holes": []}
    pts, h, _ = discretise([BAR, SQUARE], 120)
    n = [len(p) for p in pts]
    turns = rotation_shifts([edge_vectors(p) / h for p in pts])
    assert turns == [[n[0] // 2], [n[1] // 4, n[1] // 2, 3 * n[1] // 4]]
    assert rotation_shifts([edge_vectors(discretise([tri], 48)[0][0]), edge_vectors(discretise([right], 48)[0][0])]) == [[16, 32], []]
    # bar ↔ square (the first two shapes): a partition and its images under the bar's half turn and the square's
    # quarter turns have one key; moving one interval end gives another
    bar_sq = turns[:2]
    p = [((0, 0, 4), (1, 3, 4), 0.0, False), ((0, 4, n[0] - 4), (1, 7, n[0] - 4), 0.0, False)]
    turned = [((0, (a[1] + n[0] // 2) % n[0], a[2]), (1, (b[1] + 3 * n[1] // 4) % n[1], b[2]), q, m) for a, b, q, m in p]
    moved = [((0, 0, 5), (1, 3, 5), 0.0, False), ((0, 5, n[0] - 5), (1, 8, n[0] - 5), 0.0, False)]
    keys = [symmetric_key(x, bar_sq, n[:2]) for x in (p, turned, moved)]
    assert keys[0] == keys[1] != keys[2] and partition_key(p) != partition_key(turned)
    assert interleaved([p, moved], [turned], key=lambda pp: symmetric_key(pp, bar_sq, n[:2])) == [p, moved]
    # mirrored, both shapes at once: an interval from i of length L goes to c - i - L
    c = mirror_centre([edge_vectors(p) / h for p in pts])
    assert None not in c and mirror_centre([edge_vectors(discretise([right], 48)[0][0])]) == [None]
    mirrored = [((0, (c[0] - a[1] - a[2]) % n[0], a[2]), (1, (c[1] - b[1] - b[2]) % n[1], b[2]), q, m) for a, b, q, m in p]
    assert symmetric_key(mirrored, bar_sq, n[:2], c) == keys[0] != symmetric_key(mirrored, bar_sq, n[:2])
    assert interleaved([p, moved], [turned]) == [p, turned, moved]  # by partition_key, the images count apart
