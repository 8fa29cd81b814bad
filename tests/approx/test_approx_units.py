"""Unit checks of the approximate-dissection building blocks on plain data."""
import math
import os

import numpy as np
import pytest
from shapely.geometry import Polygon

from host.dissect.approx.correspond import candidate_pairs, edge_vectors, incompatibility_tables
from host.dissect.approx.shapes import equalise_areas, resample
from host.dissect.approx.topology import boundary_labels, dart_arrays, genus_zero, genus_zero_darts, pinched_darts


def test_two_triangles_glued_form_a_sphere():
    # faces: piece A (darts 0,1,2), piece B (3,4,5), outer face (6,7,8,9)
    faces = [[0, 1, 2], [3, 4, 5], [6, 7, 8, 9]]
    glue = {2: 3, 3: 2, 0: 9, 9: 0, 1: 8, 8: 1, 4: 7, 7: 4, 5: 6, 6: 5}
    assert genus_zero(faces, glue, complete=True)


def test_twisted_gluing_is_rejected():
    # A square piece glued to the outer face in the wrong cyclic order makes a torus-like surface
    faces = [[0, 1, 2, 3], [4, 5, 6, 7]]
    good = {0: 7, 1: 6, 2: 5, 3: 4}
    good.update({v: k for k, v in list(good.items())})
    assert genus_zero(faces, good, complete=True)
    bad = {0: 6, 1: 7, 2: 4, 3: 5}  # consecutive darts glued to non-consecutive ones
    bad.update({v: k for k, v in list(bad.items())})
    assert not genus_zero(faces, bad, complete=True)
    # a partial gluing that already has genus > 0 is rejected too
    part = {0: 6, 6: 0, 2: 4, 4: 2, 1: 7, 7: 1}
    assert not genus_zero(faces, part, complete=False)
    assert genus_zero(faces, {0: 7, 7: 0}, complete=False)


def _random_partial(rng):
    """Random faces and a random symmetric gluing of some of their darts, as dart arrays."""
    sizes = rng.integers(1, 6, size=rng.integers(1, 5))
    nxt, face_of = [], []
    for f, k in enumerate(sizes):
        first = len(nxt)
        nxt.extend(list(range(first + 1, first + k)) + [first])
        face_of.extend([f] * k)
    glue = np.full(len(nxt), -1)
    darts = rng.permutation(len(nxt))
    for i in range(rng.integers(0, len(nxt) // 2 + 1)):
        glue[darts[2 * i]], glue[darts[2 * i + 1]] = darts[2 * i + 1], darts[2 * i]
    return np.array(nxt), np.array(face_of), glue, len(sizes)


def test_one_labelling_decides_every_gluing_as_the_genus_check_does():
    # the tree search glues by boundary_labels' rule (same cycle or different components); it must
    # agree with the full genus computation on every open pair of every genus-0 partial state
    rng = np.random.default_rng(7)
    checked = accepted = 0
    for _ in range(400):
        nxt, face_of, glue, nf = _random_partial(rng)
        if not genus_zero_darts(nxt, face_of, glue, nf, False):
            continue
        cyc, comp = boundary_labels(nxt, face_of, glue, nf)
        open_darts = np.flatnonzero(glue < 0)
        for i, x in enumerate(open_darts):
            for y in open_darts[i + 1:]:
                g = glue.copy()
                g[x], g[y] = y, x
                rule = cyc[x] == cyc[y] or comp[face_of[x]] != comp[face_of[y]]
                assert rule == genus_zero_darts(nxt, face_of, g, nf, False)
                checked += 1
                accepted += int(rule)
    assert checked > 1000 and 0 < accepted < checked


def test_incompatibility_is_rotation_invariant_and_zero_for_congruent_intervals():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(24, 2)).cumsum(0)
    pts -= pts.mean(0)
    poly = np.array(Polygon(pts).convex_hull.exterior.coords[:-1])
    a = resample(poly, 40)
    th = 0.7
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    b = a @ R.T + [5, -2]
    ea, eb = edge_vectors(a), edge_vectors(b)
    tab = incompatibility_tables([ea, eb], [6])[6]
    Q, _, _ = tab[(0, 1)]
    assert np.allclose(np.diag(Q), 0, atol=1e-6)
    assert Q[0, 20] > 0.1  # a different part of the boundary does not fit
    # same-shape pairs use -Rev(R x): on a square two straight intervals fit, one across a corner does not
    sq = resample(np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float), 40)
    same, _, _ = incompatibility_tables([edge_vectors(sq)], [6])[6][(0, 0)]
    assert same[0, 20] == pytest.approx(0, abs=1e-6)
    assert same[0, 8] > 0.5


def test_candidate_pairs_respect_cutoff_and_do_not_overlap():
    sq = resample(np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float), 40)
    e = edge_vectors(sq)
    cands = candidate_pairs([e, e], 3, 5, 1.0, cutoff=0.2)
    assert cands
    for (sa, s, L), lst in cands.items():
        for q, (sb, t), _, _ in lst:
            assert q / math.sqrt(2 * L) <= 0.2 + 1e-12
            if sa == sb:
                assert not ({(s + j) % 40 for j in range(L)} & {(t + j) % 40 for j in range(L)})


def test_equal_area_scaling_only_when_areas_differ():
    a = {"name": "a", "outline": np.array([[0, 0], [4, 0], [4, 1], [0, 1]], float), "holes": []}
    b = {"name": "b", "outline": np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float), "holes": []}
    same, scaled = equalise_areas([a, b])
    assert not scaled and np.array_equal(same[0]["outline"], a["outline"])
    c = {"name": "c", "outline": b["outline"] * 2, "holes": []}
    out, scaled = equalise_areas([a, c])
    assert scaled
    areas = [Polygon(s["outline"]).area for s in out]
    assert areas == pytest.approx([10.0, 10.0])
    # each scaled about its own centroid
    assert np.allclose(Polygon(out[1]["outline"]).centroid.coords[0], Polygon(c["outline"]).centroid.coords[0])


def test_highs_diagnostics_do_not_reach_stdout(capfd):
    # HiGHS writes some MIP diagnostics to fd 1 itself; the eq. 3 MIP runs with fd 1 on /dev/null
    from host.dissect.approx.optimize import _stdout_silenced

    with _stdout_silenced():
        os.write(1, b"HighsMipSolverData::transformNewIntegerFeasibleSolution tmpSolver.run();\n")
    os.write(1, b"after\n")
    assert capfd.readouterr().out == "after\n"


def _formula_mip(mids, spreads, G):
    """Eq. 3 written here from its formula: min t, |mid_c - g_c·θ + 2πn_c| ≤ 2t - spread_c/2 (HiGHS)."""
    from scipy.optimize import Bounds, LinearConstraint, milp

    m, K = G.shape
    wrap = np.abs(G).sum(1) / 2 + 2
    A = np.zeros((2 * m, K + m + 1))
    A[:m, :K], A[:m, K:K + m], A[:m, -1] = -G, 2 * math.pi * np.eye(m), -2.0
    A[m:, :K], A[m:, K:K + m], A[m:, -1] = G, -2 * math.pi * np.eye(m), -2.0
    hi = np.concatenate([-mids - spreads / 2, mids - spreads / 2])
    return milp(np.r_[np.zeros(K + m), 1.0], constraints=LinearConstraint(A, -np.inf, hi),
                integrality=np.r_[np.zeros(K), np.ones(m), 0],
                bounds=Bounds(np.r_[np.full(K, -math.pi), -wrap, 0], np.r_[np.full(K, math.pi), wrap, math.pi]))


def _random_rows(rng, m_lo, m_extra):
    """Rotation rows G (entries -1, 0, 1; none all zero) over 2–5 piece angles, m_lo to K + m_extra - 1 rows."""
    K = int(rng.integers(2, 6))
    G = rng.integers(-1, 2, size=(int(rng.integers(m_lo, K + m_extra)), K)).astype(float)
    G[~G.any(axis=1), 0] = 1.0
    return G


def _eq3_error(mids, spreads, G, theta):
    """The eq. 3 objective attained by piece angles theta."""
    gap = np.remainder(mids - G @ theta + math.pi, 2 * math.pi) - math.pi
    return np.max(spreads / 4 + np.abs(gap) / 2)


def _assert_mip_optimum(mids, spreads, G, bound, theta, attain_tol):
    """bound is the formula MIP's optimum and theta attains it (within attain_tol)."""
    res = _formula_mip(mids, spreads, G)
    assert res.status == 0
    assert bound == pytest.approx(res.x[-1], abs=1e-6)
    assert _eq3_error(mids, spreads, G, theta) <= bound + attain_tol


def test_eq3_closed_form_matches_a_mip_and_its_angles_attain_it():
    # the closed form of the eq. 3 MIP (no cycle / one cycle in the rotation rows) against
    # a MIP written here from the formula: min t, |mid_c - g_c·θ + 2πn_c| ≤ 2t - spread_c/2
    from host.dissect.approx.optimize import _cycle_bound

    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(300):
        G = _random_rows(rng, 1, 2)
        m = len(G)
        mids, spreads = rng.uniform(0, 2 * math.pi, m), rng.uniform(0, 0.3, m)
        closed = _cycle_bound(mids, spreads, G)
        if closed is None:
            continue
        bound, theta = closed
        _assert_mip_optimum(mids, spreads, G, bound, theta, 1e-9)
        checked += 1
    assert checked > 150


def test_eq3_lattice_bound_matches_a_mip_and_its_angles_attain_it():
    # two or more cycles: the closed form per lattice point (zonotope facets) against the MIP
    # written here from the formula, and the angles recovered for its wraps attain the bound
    from host.dissect.approx.optimize import _angles_for_wraps, _integer_left_null_basis, _lattice_bound

    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(400):
        G = _random_rows(rng, 3, 5)
        m = len(G)
        if rng.random() < 0.3:
            G[rng.integers(m)] *= 2  # a chain through one piece twice: wrap lattice not all of Z^q
        if len(_integer_left_null_basis(G)) < 2:
            continue
        mids, spreads = rng.uniform(0, 2 * math.pi, m), rng.uniform(0, 0.3, m)
        got = _lattice_bound(mids, spreads, G)
        if got is None:
            continue
        bound, n = got
        assert np.all(n == np.round(n))
        _assert_mip_optimum(mids, spreads, G, bound, _angles_for_wraps(mids, spreads, G, n, bound), 1e-6)
        checked += 1
    assert checked > 100  # cases with one to three cycles and a small lattice box


def test_eq3_cycle_lower_bound_never_exceeds_the_mip():
    # with two or more cycles the MIP runs only where _cycles_lower_bound (each cycle alone) is
    # under the pruning threshold: it must be a true lower bound, and tight enough to prune
    from host.dissect.approx.optimize import _cycle_bound, _cycles_lower_bound, _integer_left_null_basis

    rng = np.random.default_rng(5)
    checked = tight = 0
    for _ in range(400):
        G = _random_rows(rng, 3, 5)
        m = len(G)
        Y = _integer_left_null_basis(G)
        assert all(np.all(y @ G == 0) and np.any(y != 0) for y in Y)
        assert len(Y) == m - np.linalg.matrix_rank(G)
        if len(Y) < 2:
            continue
        mids, spreads = rng.uniform(0, 2 * math.pi, m), rng.uniform(0, 0.3, m)
        assert _cycle_bound(mids, spreads, G) is None
        res = _formula_mip(mids, spreads, G)
        assert res.status == 0
        low = _cycles_lower_bound(mids, spreads, G)
        assert low <= res.x[-1] + 1e-7
        tight += low >= 0.8 * res.x[-1]
        checked += 1
    assert checked > 100
    assert tight > 0.5 * checked


def test_arrangement_report_survives_a_piece_that_geos_cannot_buffer():
    # a 3 × 2 ↔ square leaf's start geometry: buffer(0) of its second piece is an invalid MultiPolygon
    # and the union raised GEOSException, which ended the whole search (bench, 2026-12-18)
    import json

    from shapely.ops import unary_union

    from host.dissect.approx.assemble import arrangement_report, cleaned_polygon

    with open(os.path.join(os.path.dirname(__file__), "data", "geos_invalid_buffer.json")) as f:
        doc = json.load(f)
    raw = [Polygon(p) for p in doc["pieces"]]
    cleaned = [cleaned_polygon(p) for p in raw]
    assert all(c.is_valid for c in cleaned)
    assert unary_union(cleaned).area > 0
    pieces = [{"local": np.array(p)} for p in doc["pieces"]]
    placements = [[{"piece": k, "angle_deg": 0.0, "offset": [0.0, 0.0], "mirrored": False} for k in range(len(pieces))]]
    simple, rep = arrangement_report(pieces, placements, [doc["target"]])
    assert not simple  # the pieces overlap themselves: a leaf to reject, not a crash
    assert 0.0 < rep[0]["iou"] < 0.5 and rep[0]["overlap_fraction"] > 0.0


def test_two_pieces_meeting_at_a_point_are_a_sphere_but_pinched():
    # pieces A (darts 0, 1) and B (2, 3), each glued along its whole boundary to two consecutive darts of
    # the outer face (4-7): the outer face passes the point where A and B meet twice
    faces = [[0, 1], [2, 3], [4, 5, 6, 7]]
    glue = {0: 5, 1: 4, 2: 7, 3: 6}
    assert genus_zero(faces, glue, complete=True)
    assert pinched_darts(*dart_arrays(faces, glue), 1)
    # glued to each other along one edge instead, they are two triangles: no pinch
    faces = [[0, 1, 2], [3, 4, 5], [6, 7, 8, 9]]
    glue = {2: 3, 0: 9, 1: 8, 4: 7, 5: 6}
    assert not pinched_darts(*dart_arrays(faces, glue), 1)


def test_pinches_of_a_partial_arrangement_are_found_before_it_is_complete():
    # partial pieces (step 2: interval, gap, interval, gap).  One piece whose two intervals are glued to the
    # outer face's two darts closes up into a lens when its gaps stay empty: no pinch
    assert not pinched_darts(*dart_arrays([[0, 1, 2, 3], [4, 5]], {0: 5, 2: 4}), 2)
    # two such pieces on a four-dart outer face meet at a point only while their gaps stay empty: not yet
    assert not pinched_darts(*dart_arrays([[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 10, 11]],
                                           {0: 9, 2: 8, 4: 11, 6: 10}), 2)
    # a piece of three intervals whose first and last close it on a two-dart outer face: the middle one (still
    # open) leaves and comes back to the same point, whatever goes into the gaps
    assert pinched_darts(*dart_arrays([[0, 1, 2, 3, 4, 5], [6, 7]], {0: 7, 4: 6}), 2)


def test_warm_up_compiles_what_the_search_calls(tmp_path, repo_root):
    # in a fresh process with an empty numba cache: after topology.warm_up a whole search compiles nothing more (its
    # kernels' argument types are the warm-up's), so no compiling falls on a search's clock
    import subprocess
    import sys
    code = """
import sys
sys.path.insert(0, sys.argv[1])
from host.dissect.approx import topology
from host.dissect.approx.construct import exact_pair
from host.dissect.approx.dissect import dissect
kernels = [topology.flat_darts, topology.genus_zero_darts, topology.pinched_darts, topology.gluing_labels]
assert not any(k.signatures for k in kernels)
topology.warm_up()
warm = [list(k.signatures) for k in kernels]
assert all(warm), warm
a, b, _ = exact_pair(2, seed=1)
doc = dissect([a, b], 2, segments=64, partitions=2, time_limit=60, seed=0, workers=1)
assert min(doc["stats"]["iou"]) >= 0.97, doc["stats"]["iou"]
assert [list(k.signatures) for k in kernels] == warm, ([list(k.signatures) for k in kernels], warm)
"""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code, str(repo_root)], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]


def test_a_piece_with_a_part_of_no_width_is_not_simple():
    # a T ↔ square at K = 3 had been written as its 2-piece answer plus a sliver (two intervals out and back, area
    # 1e-14) and a square with a spike, at IoU 1.000: shapely calls both valid
    from host.dissect.approx.assemble import arrangement_report

    square = [(5, 5), (-5, 5), (-5, -5), (5, -5)]
    spike = [(-5, 5), (-5, -5), (5, -5), (5, -15), (5 + 1e-13, -5), (5, 5)]
    sliver = [(0, -4.65), (1e-15, 0), (0, 5.35), (-1e-15, 0)]
    assert Polygon(spike).is_valid and Polygon(sliver).is_valid
    arr = [[{"piece": 0, "angle_deg": 0.0, "offset": [0.0, 0.0], "mirrored": False}]]
    assert arrangement_report([{"local": square}], arr, [square])[0]
    assert not arrangement_report([{"local": spike}], arr, [square])[0]
    assert not arrangement_report([{"local": sliver}], arr, [square])[0]
