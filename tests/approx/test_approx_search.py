"""The tree search on the bar ↔ square pair: eq. 3's bound and the determinism over worker counts.

The nodes are every node of the search tree under the pair's true correspondences (13
leaves), so the checks run on partial and complete solutions alike."""
import math

import numpy as np
import pytest

from host.dissect.approx import closure, model
from host.dissect.approx.correspond import best_partitions, edge_vectors, groups_from_pairs
from host.dissect.approx.dissect import discretise
from host.dissect.approx.optimize import build_terms, initial_x, orientation_bound, solve_geometry
from host.dissect.approx.search import EXACT, NEAR_EXACT, tree_search

BAR = {"name": "bar", "outline": np.array([[0, 0], [40, 0], [40, 10], [0, 10]], float), "holes": []}
SQUARE = {"name": "square", "outline": np.array([[0, 0], [20, 0], [20, 20], [0, 20]], float), "holes": []}
TRUE = [((0, 18, 6), (1, 14, 6), 0.0, False), ((0, 8, 6), (1, 6, 6), 0.0, False),
        ((0, 14, 4), (0, 4, 4), 0.0, False), ((1, 4, 2), (1, 12, 2), 0.0, False)]


@pytest.fixture(scope="module")
def tree():
    pts, h, _ = discretise([BAR, SQUARE], 36)
    problem = model.make_problem([edge_vectors(p) / h for p in pts], groups_from_pairs(TRUE), 2)
    nodes, stack = [], [model.root_node(problem)]
    while stack:
        n = stack.pop()
        if n["depth"]:
            nodes.append(n)
        if not model.is_complete(problem, n):
            stack.extend(model.children(problem, n))
    return problem, nodes


def _eq3_residuals(T, theta, theta_E):
    """|φ_i - ψ_i| (wrapped) of eq. 3 for the terms of placed constraints."""
    K = len(theta)
    on = ~np.isnan(theta_E[T["row"]]) & ~np.any(T["C"][:, K:] != 0, axis=1)
    th = theta_E[T["row"][on]]
    psi = (math.pi * (T["sign"][on] < 0) + np.where(T["mir"][on], math.pi - th, th) + T["C"][on, :K] @ theta)
    phi = np.arctan2(T["target"][on, 1], T["target"][on, 0])
    return np.abs(np.remainder(phi - psi + math.pi, 2 * math.pi) - math.pi)


def test_orientation_bound_is_attained_and_below_every_geometry(tree):
    problem, nodes = tree
    for n in nodes:
        T = build_terms(problem, n, partial=True)
        lb, theta, theta_E = orientation_bound(T)
        # the returned angles attain the bound in eq. 3's own residuals
        assert np.max(_eq3_residuals(T, theta, theta_E)) == pytest.approx(lb, abs=1e-6)
        # any geometry is a feasible point of eq. 3 (θE = its edge directions), so its max angle is ≥ the bound
        _, err, _ = solve_geometry(T, initial_x(T, angles=theta), mode="max", S_left=problem["S"] - len(n["betas"]),
                                   L_max=10.0, max_eval=40)
        assert lb <= err + 1e-6


def _sample_nodes(problem, limit, seed=0):
    """Up to `limit` nodes of the problem's tree: depth first, each node's children in random order
    and a random half of them, so the walk reaches the leaves and moves on between subtrees."""
    rng = np.random.default_rng(seed)
    out, stack = [], [model.root_node(problem)]
    while stack and len(out) < limit:
        n = stack.pop()
        out.append(n)
        if not model.is_complete(problem, n):
            kids = model.children(problem, n)
            stack.extend(kids[i] for i in rng.permutation(len(kids))[: max(1, len(kids) // 2)])
    return out


def test_the_fast_bound_is_eq3s_bound(tree):
    # orientation_bound_of (per-member tables) against orientation_bound on the terms: the same value
    # wherever the latter is exact, the same decision at every threshold; on the bar ↔ square tree and
    # on 400 nodes of a 4-piece pair's tree, whose deeper nodes have cycles (lattice and MIP paths)
    from host.dissect.approx.construct import exact_pair
    from host.dissect.approx.optimize import orientation_bound_of

    problem, nodes = tree
    sa, sb, _ = exact_pair(4, 0)
    pts, h, _ = discretise([sa, sb], 96)
    edges = [edge_vectors(p) / h for p in pts]
    pairs = best_partitions(edges, 3, 30, 1.0, max_pairs=10, keep=1, node_limit=20000, pair_cost=0.3)[0]
    big = model.make_problem(edges, groups_from_pairs(pairs), 4)
    cases = [(problem, n) for n in nodes] + [(big, n) for n in _sample_nodes(big, 400)]
    assert max(n["depth"] for p, n in cases if p is big) == big["M"]
    differ = 0
    for p, n in cases:
        T = build_terms(p, n, partial=not model.is_complete(p, n))
        for above in (None, math.radians(15), math.radians(1)):
            slow = orientation_bound(T, above=above)[0]
            fast = orientation_bound_of(p, n, above=above)
            thr = math.inf if above is None else above
            assert (slow > thr) == (fast > thr)
            if slow <= thr:
                assert fast == pytest.approx(slow, abs=1e-9)
        differ += orientation_bound(T)[0] > 1e-6
    assert differ >= 50  # the sample is not all zero bounds


def test_two_workers_give_the_one_worker_answer(tree):
    problem, _ = tree
    pts, h, _ = discretise([BAR, SQUARE], 36)
    ctx = {"prune": True, "points_low": pts, "h": h, "outlines": [BAR["outline"], SQUARE["outline"]], "keep": 4,
           "node_limit": 100000, "leaf_limit": 2000, "frontier_limit": 20000, "deadline": math.inf}
    one, _ = tree_search(problem, ctx, workers=1, seed=3)
    two, _ = tree_search(problem, ctx, workers=2, seed=3)
    assert one and one[0]["obj"] < 1e-6
    assert [round(s["obj"], 9) for s in one[:1]] == [round(s["obj"], 9) for s in two[:1]]
    # an exact find stops the other worker; what is returned was recorded by the first exact find's
    # node count, so a second run returns the same solutions
    again, _ = tree_search(problem, ctx, workers=2, seed=3)
    first = min(s["at"] for s in two if s["obj"] < 1e-3)
    assert all(s["at"] <= first for s in two)
    assert [(s["at"], s["node"]["betas"]) for s in two] == [(s["at"], s["node"]["betas"]) for s in again]


def test_the_near_exact_pass_finds_exact_answers_and_yields_to_the_paper_schedule(tree, monkeypatch):
    # bar ↔ square has an exact answer: the first pass (eq. 3 ≤ NEAR_EXACT) finds it alone.  With the
    # first pass's threshold below every bound it finds nothing and the paper's 15° pass finds the answer
    from host.dissect.approx import search

    problem, _ = tree
    pts, h, _ = discretise([BAR, SQUARE], 36)
    ctx = {"prune": True, "points_low": pts, "h": h, "outlines": [BAR["outline"], SQUARE["outline"]], "keep": 4,
           "node_limit": 100000, "leaf_limit": 2000, "frontier_limit": 20000, "deadline": math.inf}
    sols, stats = tree_search(problem, ctx, workers=1, seed=3)
    assert stats["near_exact_found"] and sols[0]["obj"] < 1e-6
    monkeypatch.setattr(search, "NEAR_EXACT", -1.0)
    again, st = tree_search(problem, ctx, workers=1, seed=3)
    assert not st["near_exact_found"] and again[0]["obj"] < 1e-6
    assert st["frontier"] >= 1 and st["near_exact_seconds"] >= 0


def test_glue_codes_mirror_the_connections(tree):
    # the half-edge checks read the flat codes, the geometry reads conn: they must never disagree
    problem, nodes = tree
    for n in nodes:
        assert n["glue"] == tuple(tuple(model.conn_code(c[a]) for c in n["conn"]) for a in range(problem["A"]))


def test_a_search_whose_time_is_already_up_returns_nothing(tree):
    # a partition's share can end before the first level is built (many partitions, a short limit):
    # the frontier is then the root alone, and both passes must end with no solution, not an error
    problem, _ = tree
    pts, h, _ = discretise([BAR, SQUARE], 36)
    for prune in (True, False):
        ctx = {"prune": prune, "points_low": pts, "h": h, "outlines": [BAR["outline"], SQUARE["outline"]], "keep": 4,
               "node_limit": 100000, "leaf_limit": 2000, "frontier_limit": 20000, "deadline": 0.0}
        sols, stats = tree_search(problem, ctx, workers=1, seed=0)
        assert sols == [] and stats["leaves"] == 0


def test_implausible_pieces_are_never_a_tiling(tree):
    # every complete leaf of the bar ↔ square tree below eq. 3's threshold: a leaf judged implausible
    # before eq. 1 must not solve to a tiling within the threshold, and the exact answer must pass
    from host.dissect.approx.assemble import arrangement_report, place
    from host.dissect.approx.optimize import implausible_pieces

    problem, nodes = tree
    pts, h, _ = discretise([BAR, SQUARE], 36)
    flagged, exact = 0, 0
    for n in nodes:
        if not (model.is_complete(problem, n) and model.complete_ok(problem, n)):
            continue
        T = build_terms(problem, n, partial=False)
        lb, theta, theta_E = orientation_bound(T)
        if lb > math.radians(15):
            continue  # pruned by eq. 3 before the test applies
        bad = implausible_pieces(T, theta, theta_E, 2 * math.radians(15))
        obj, err, x = solve_geometry(T, initial_x(T, angles=theta), mode="max", max_eval=120, tol=1e-5)
        pieces, arr = place(problem, n, T, x, pts, h)
        simple, rep = arrangement_report(pieces, arr, [BAR["outline"], SQUARE["outline"]])
        tiling = simple and all(r["overlap_fraction"] <= 0.02 for r in rep) and err <= math.radians(15)
        if bad:
            flagged += 1
            assert not tiling
        if tiling and err < 1e-6:
            exact += 1
            assert not bad
    assert flagged >= 1 and exact >= 1


def test_leaf_queue_serves_the_lowest_bound_first_and_paces_eq1(tree):
    # every complete leaf of the bar ↔ square tree through the worker's queue: leaves come out best
    # eq. 3 bound first, the exact answer among those tied at the lowest bound, and eq. 1 is due
    # once per `ratio` screened leaves
    from host.dissect.approx.search import LeafQueue, evaluate_leaf, screen_leaf

    problem, nodes = tree
    pts, h, _ = discretise([BAR, SQUARE], 36)
    ctx = {"prune": True, "points_low": pts, "h": h, "outlines": [BAR["outline"], SQUARE["outline"]]}
    stats = {"mip": 0, "pruned_mip": 0, "rejected_shape": 0, "leaves": 0, "rejected_overlap": 0, "rejected_start": 0}
    leaves = [n for n in nodes if model.is_complete(problem, n) and model.complete_ok(problem, n)]
    queue = LeafQueue(ratio=4)
    due = []
    for n in leaves:
        queue.push(screen_leaf(problem, n, math.radians(15), stats, ctx), n)
        due.append(queue.due())
    assert queue.screened == len(leaves) >= 13
    assert stats["pruned_mip"] + stats["rejected_shape"] + len(queue.heap) == len(leaves)
    assert due[-1]  # nothing solved yet: due as soon as anything waits
    bounds, best = [], []
    while queue.due(final=True):
        lb, n, bound = queue.pop()
        bounds.append(lb)
        if lb <= bounds[0] + 1e-9:
            best.append(evaluate_leaf(problem, n, stats, ctx, bound))
        if queue.solved * 4 >= queue.screened:
            assert not queue.due()
    assert bounds == sorted(bounds) and len(bounds) >= 1
    assert any(r is not None and r["obj"] < 1e-6 for r in best)


def test_nlp_policy_samples_a_test_that_stopped_pruning():
    from host.dissect.approx.search import NlpPolicy

    quiet = NlpPolicy(warm=2, min_rate=0.5, sample=3)
    asked = []
    for i in range(16):
        run = quiet.want(5)
        asked.append(run)
        if run:
            quiet.tested(5, pruned=i == 10)
    # two warm-up tests, then the third node, then the sixth (the gap doubles after a test that did
    # not prune); the one at i = 10 pruned, so the gap is back to three
    assert [i for i, r in enumerate(asked) if r] == [0, 1, 4, 10, 13]
    busy = NlpPolicy(warm=2, min_rate=0.5, sample=3)
    for _ in range(8):
        assert busy.want(7)
        busy.tested(7, pruned=True)
    assert quiet.want(6)  # each depth keeps its own counts


def test_eq1_is_skipped_only_for_leaves_that_do_not_tile(tree, monkeypatch):
    # every screened leaf of the bar ↔ square tree: a leaf whose starting geometry covers a target
    # with IoU under START_IOU is not solved, and solving it anyway gives no tiling near exact; the
    # exact answer is still solved
    from host.dissect.approx import search
    from host.dissect.approx.search import evaluate_leaf, screen_leaf

    problem, nodes = tree
    pts, h, _ = discretise([BAR, SQUARE], 36)
    ctx = {"prune": True, "points_low": pts, "h": h, "outlines": [BAR["outline"], SQUARE["outline"]]}
    leaves = [n for n in nodes if model.is_complete(problem, n) and model.complete_ok(problem, n)]
    skipped, exact = 0, []
    for n in leaves:
        stats = {"mip": 0, "pruned_mip": 0, "rejected_shape": 0, "leaves": 0, "rejected_overlap": 0, "rejected_start": 0}
        bound = screen_leaf(problem, n, math.radians(15), stats, ctx)
        if bound is None:
            continue
        r = evaluate_leaf(problem, n, stats, ctx, bound)
        if stats["rejected_start"]:
            assert r is None and stats["leaves"] == 0
            skipped += 1
            with monkeypatch.context() as m:
                m.setattr(search, "START_IOU", 0.0)
                forced = evaluate_leaf(problem, n, stats, ctx, bound)
            assert forced is None or min(forced["iou_low"]) < 0.9
        elif r is not None and r["obj"] < 1e-6:
            exact.append(r)
    assert skipped >= 1 and exact


@pytest.fixture(scope="module")
def walked():
    pts, h, _ = discretise([BAR, SQUARE], 36)
    problem = model.make_problem([edge_vectors(p) / h for p in pts], groups_from_pairs(TRUE), 2)
    parent, leaves, stack = {}, [], [(model.root_node(problem), None)]
    while stack:
        n, up = stack.pop()
        parent[id(n)] = up
        if model.is_complete(problem, n):
            if model.complete_ok(problem, n):
                leaves.append(n)
            continue
        stack.extend((ch, n) for ch in model.children(problem, n))
    return problem, parent, leaves


def _objective(problem, leaf):
    T = build_terms(problem, leaf, partial=False)
    _, theta, thE = orientation_bound(T)
    obj, _, _ = solve_geometry(T, initial_x(T, angles=theta, directions=thE), mode="max", max_eval=200, tol=1e-9)
    return obj


def test_closure_keeps_exact_dissections_and_their_ancestors_and_prunes_open_pieces(walked):
    problem, parent, leaves = walked
    exact = [leaf for leaf in leaves if _objective(problem, leaf) < EXACT]
    assert exact, "the pair has exact dissections under its true correspondences"
    for leaf in exact:
        n = leaf
        while n is not None and n["depth"]:
            assert closure.closure_possible(problem, n, NEAR_EXACT, EXACT), f"pruned an exact answer at depth {n['depth']}"
            n = parent[id(n)]
    rejected = [leaf for leaf in leaves if not closure.closure_possible(problem, leaf, NEAR_EXACT, EXACT)]
    assert rejected, "some complete solutions' pieces do not close"
    assert not any(any(r is e for e in exact) for r in rejected)


def test_closing_choice_needs_one_chain_that_closes_every_piece():
    gaps = np.array([3 + 0j, -3 + 0j])
    tol = np.full(2, 0.1)
    closes = (np.array([1]), np.array([[-3 + 0j, 3 + 0j]]), np.zeros((1, 2)))
    half = (np.array([1]), np.array([[-3 + 0j, 0j]]), np.zeros((1, 2)))
    assert closure._closing_choice(gaps, tol, [closes], room=4)
    assert not closure._closing_choice(gaps, tol, [half], room=4)
    assert not closure._closing_choice(gaps, tol, [closes], room=0)  # no room for its interval
    assert not closure._closing_choice(gaps, tol, [], room=4)  # a complete solution: its pieces must be closed
    assert closure._closing_choice(np.zeros(2, complex), tol, [], room=4)
    # two constraints: only the pair of chains that together close both pieces will do
    a = (np.array([1, 1]), np.array([[-3 + 0j, 0j], [0j, 0j]]), np.zeros((2, 2)))
    b = (np.array([1, 1]), np.array([[0j, 1j], [0j, 3 + 0j]]), np.zeros((2, 2)))
    assert closure._closing_choice(gaps, tol, [a, b], room=4)
    assert not closure._closing_choice(gaps, tol, [a, b], room=1)


def test_coverable_by_lengths():
    chords, tols = [(5.0, 0.0)], (0.1, 0.1)
    assert closure._coverable((5.0, 0.0), tols, chords, [[1, 3]], room=4, sink=False)
    assert not closure._coverable((5.0, 5.0), tols, chords, [[1]], room=4, sink=False)  # two open pieces, one interval
    assert closure._coverable((5.0, 5.0), tols, chords, [[1, 3]], room=4, sink=False)  # 5 = one chord, 5 ≤ two chords
    assert not closure._coverable((5.0, 5.0), tols, chords, [[1, 3]], room=2, sink=False)
    assert not closure._coverable((11.0, 0.0), tols, chords, [[1]], room=4, sink=False)  # longer than the chord
    assert closure._coverable((float("nan"), 0.0), tols, chords, [[1]], room=4, sink=False)  # undetermined takes it
    assert not closure._coverable((3.0, 0.0), tols, [], [], room=4, sink=False)  # complete: must be closed
    assert math.isclose(closure._chord_length({"constraints": [{"members": [0, 1]}],
                                               "intervals": [{"shape": 0, "start": 0, "len": 2},
                                                             {"shape": 1, "start": 0, "len": 2}],
                                               "edges": [np.array([[1.0, 0], [1, 0]]), np.array([[0, 1.0], [0, 1]])]}, 0), 2.0)


def _near_pass_ctx(problem, front):
    pts, h, _ = discretise([BAR, SQUARE], 36)
    M = problem["M"]
    d1 = max(1, M // 2)
    return {"prune": True, "points_low": pts, "h": h, "outlines": [BAR["outline"], SQUARE["outline"]], "keep": 4,
            "node_limit": 10_000, "leaf_limit": 2000, "frontier_limit": 20000, "deadline": math.inf,
            "cap": NEAR_EXACT, "order_children": True, "nlp": False, "closure": True, "d1": d1,
            "d2": max(d1, (3 * M) // 4), "front_depth": front[0]["depth"]}


def test_probes_meet_the_walks_leaves_each_once_over_their_rounds(tree, monkeypatch):
    # with no solution to stop them, the rounds of probes (budgets 8, 64, … nodes a child) end by meeting every
    # leaf the plain walk meets, each screened once however many rounds reach it
    from host.dissect.approx import search

    problem, _ = tree
    front = search.frontier(problem, max(1, problem["M"] // 2), math.inf, 20000)
    ctx = _near_pass_ctx(problem, front)
    met = []
    screen = search.screen_leaf
    monkeypatch.setattr(search, "screen_leaf", lambda p, n, *a: met.append(search._leaf_key(n)) or screen(p, n, *a))
    monkeypatch.setattr(search, "evaluate_leaf", lambda *a: None)
    _, walk = search.expand(problem, front, ctx)
    walked = list(met)
    met.clear()
    _, probes = search.expand(problem, front, dict(ctx, probe=True))
    assert walked and len(set(walked)) == len(walked)
    assert len(set(met)) == len(met) and set(met) == set(walked)
    assert probes["nodes"] > walk["nodes"]  # the later rounds went over the first ones' nodes again


def test_the_prober_takes_its_share_first_and_the_walkers_cover_the_frontier():
    from host.dissect.approx.search import _shares

    front = list(range(11))
    assert _shares(front, 2) == [[0, 2, 4, 6, 8, 10], [1, 3, 5, 7, 9]]
    walker, prober = _shares(front, 2, probing=True)
    assert walker == [0, 2, 4, 6, 8, 10, 1, 3, 5, 7, 9] and prober == [1, 3, 5, 7, 9, 0, 2, 4, 6, 8, 10]
    *walkers, prober = _shares(front, 3, probing=True)
    assert prober[:3] == [2, 5, 8] and sorted(prober) == front
    assert sorted(n for w in walkers for n in w) == front  # the plain walk still reaches every frontier node
    assert _shares(front, 1, probing=True) == [front]


def test_on_a_cut_frontier_the_walkers_walk_it_in_order():
    from host.dissect.approx.search import _shares

    front = list(range(11))
    walker, prober = _shares(front, 2, probing=True, walk_all=True)
    assert walker == front  # the walk of one process
    assert prober == [1, 3, 5, 7, 9, 0, 2, 4, 6, 8, 10]
    *walkers, prober = _shares(front, 3, probing=True, walk_all=True)
    assert walkers == [[0, 2, 4, 6, 8, 10], [1, 3, 5, 7, 9]]
    assert prober[:4] == [2, 5, 8, 0] and sorted(prober) == front
    assert _shares(front, 2, walk_all=True) == [[0, 2, 4, 6, 8, 10], [1, 3, 5, 7, 9]]  # no prober: shares


def _first_search(monkeypatch, shapes, K):
    """The problem and context of the pipeline's first tree search (its best partition), captured before it runs."""
    from host.dissect.approx import dissect as pipeline

    class Built(Exception):
        pass

    def capture(problem, ctx, **kw):
        raise Built(problem, ctx)

    monkeypatch.setattr(pipeline, "tree_search", capture)
    with pytest.raises(Built) as built:
        pipeline.dissect(shapes, K, workers=1, time_limit=60)
    return built.value.args


def test_closure_keeps_the_exact_answer_while_eq3_leaves_angles_free(monkeypatch):
    # exact_pair(3, 0) through the pipeline's §5.1 search: at depth 2 its true node has all three pieces but eq. 3's
    # rows fix only some of their angles; the chains once took eq. 3's arbitrary θ there and pruned the answer
    from host.dissect.approx import search
    from host.dissect.approx.construct import exact_pair
    from host.dissect.approx.optimize import closure_gaps_of, orientation_angles_of

    a, b, _ = exact_pair(3, 0)
    problem, _ = _first_search(monkeypatch, [a, b], 3)
    stats, exact, free = search._new_stats(), [], 0
    stack = [(model.root_node(problem), ())]
    while stack:  # the 1° tree, eq. 3 pruning only
        n, up = stack.pop()
        if model.is_complete(problem, n):
            if model.complete_ok(problem, n) and search.leaf_bound(problem, n)[0] < 1e-6:
                if _objective(problem, n) < EXACT:
                    exact.append(up)
            continue
        stack.extend((ch, up + (ch,)) for ch in search.ordered_children(problem, n, NEAR_EXACT, stats, True))
    assert exact
    for path in exact:
        for n in path[:-1]:
            lb, theta, G = orientation_angles_of(problem, n, above=NEAR_EXACT)
            if theta is not None and len(n["pieces"]) == problem["K"] and not closure_gaps_of(problem, n, theta, G)[2]:
                free += 1
            assert closure.closure_possible(problem, n, NEAR_EXACT, EXACT), f"pruned the exact answer at depth {n['depth']}"
    assert free  # the case: every piece made, an angle still free


def _true_connections(problem, points, h, layout):
    """exact_pair_layout's answer as connections: (piece, edge) → per arrangement ("e", input interval) or
    ("a", (piece, edge)), each boundary edge matched to the interval of its shape that runs between its ends
    (within 1 % of a segment: the §5.1 search snaps interval ends)."""
    out = {}
    for alpha, (glue, corners) in enumerate(zip(layout["glue"], layout["vertices"])):
        partner = {x: y for pair in glue for x, y in (pair, pair[::-1])}
        pts = np.asarray(points[alpha], float)
        for k, v in enumerate(corners):
            for e in range(3):
                if (k, e) in partner:
                    out.setdefault((k, e), [None, None])[alpha] = ("a", partner[(k, e)])
                    continue
                ends = [(i, np.linalg.norm(pts[iv["start"]] - v[e]) + np.linalg.norm(pts[(iv["start"] + iv["len"]) % len(pts)]
                                                                                      - v[(e + 1) % 3]))
                        for i, iv in enumerate(problem["intervals"]) if iv["shape"] == alpha]
                i, d = min(ends, key=lambda x: x[1])
                assert d < 0.01 * h, f"edge {(k, e)} of arrangement {alpha} is no interval of the partition"
                out.setdefault((k, e), [None, None])[alpha] = ("e", i)
    return out


def _true_constraints(problem, truth):
    """The connection constraint of each of the answer's edges: the one of the input intervals its chain of
    adjacencies ends at."""
    constraint = {}
    for edge in truth:
        todo, seen = [edge], set()
        while todo:
            x = todo.pop()
            if x not in seen:
                seen.add(x)
                todo.extend(c[1] for c in truth[x] if c[0] == "a")
        constraint[edge] = {problem["intervals"][c[1]]["constraint"] for x in seen for c in truth[x] if c[0] == "e"}.pop()
    return constraint


def _follows(problem, node, truth, constraint):
    """Whether the node's intervals map onto the answer's edges: constraint (_true_constraints), piece,
    counter-clockwise order and every connection made so far the answer's (a backtracking match, pieces
    numbered in the order made)."""
    mapping, piece_map = {}, {}

    def ordered(p):
        edges = [mapping[b][1] for b in node["pieces"][p]]
        return sum(edges[(i + 1) % len(edges)] <= edges[i] for i in range(len(edges))) <= 1 or len(edges) == 1

    def match(b):
        if b == len(node["betas"]):
            return all(ordered(p) for p in range(len(node["pieces"])))
        c, p = node["betas"][b]
        for edge in truth:
            k = edge[0]
            if constraint[edge] != c or edge in mapping.values() or piece_map.get(p, k) != k \
                    or (p not in piece_map and k in piece_map.values()):
                continue
            if any(cn is not None and (cn[0] != truth[edge][a][0] or (cn[0] == "e" and cn[1] != truth[edge][a][1])
                                       or (cn[0] == "a" and cn[1] < b and mapping[cn[1]] != truth[edge][a][1]))
                   for a, cn in enumerate(node["conn"][b])):
                continue
            new = p not in piece_map
            piece_map[p], mapping[b] = k, edge
            if match(b + 1):
                return True
            del mapping[b]
            if new:
                del piece_map[p]
        return False
    return match(0)


@pytest.mark.parametrize("K, seed", [(5, 1), (6, 0)])
def test_the_exact_answer_is_generated_and_passes_every_test_on_its_way(monkeypatch, K, seed):
    # the answer of exact_pair(K, seed), followed down the tree of its true partition (the pipeline's first):
    # at each depth exactly one child is it, the near-exact pass's per-child tests (eq. 3 at 1°, closure) keep
    # it, and the leaf is valid, screened and exact.  exact_pair(6, 0) is not found in 540 s: this says it is
    # the size of the tree, not a test, that keeps it out (docs/performance.md, twenty-fifth session)
    from host.dissect.approx import search
    from host.dissect.approx.construct import exact_pair_layout

    a, b, _, layout = exact_pair_layout(K, seed)
    problem, ctx = _first_search(monkeypatch, [a, b], K)
    truth = _true_connections(problem, ctx["points_low"], ctx["h"], layout)
    constraint = _true_constraints(problem, truth)
    stats, node = search._new_stats(), model.root_node(problem)
    while not model.is_complete(problem, node):
        on_path = [ch for ch in model.children(problem, node) if _follows(problem, ch, truth, constraint)]
        assert len(on_path) == 1, f"{len(on_path)} children at depth {node['depth'] + 1} follow the answer"
        kept = search.ordered_children(problem, node, NEAR_EXACT, stats, True, closure=True)
        assert any(search._leaf_key(ch) == search._leaf_key(on_path[0]) for ch in kept), \
            f"the near-exact tests prune the answer at depth {node['depth'] + 1}"
        node = on_path[0]
    assert model.complete_ok(problem, node) and [len(p) for p in node["pieces"]] == [3] * K
    ctx = dict(ctx, prune=True, closure=True)
    bound = search.screen_leaf(problem, node, NEAR_EXACT, stats, ctx)
    assert bound is not None
    assert search.evaluate_leaf(problem, node, stats, ctx, bound)["obj"] < EXACT


def test_pinched_and_unjoinable_nodes_are_not_generated_and_have_no_valid_leaf(monkeypatch):
    # exact_pair(4, 0)'s tree with the two checks off: some children pinch an arrangement or can no longer
    # join their pieces; no complete, valid solution lies below any of them (each pinch stays, each group
    # needs an adjacency), and with the checks on none is generated
    from host.dissect.approx.construct import exact_pair

    sa, sb, _ = exact_pair(4, 0)
    pts, h, _ = discretise([sa, sb], 96)
    edges = [edge_vectors(p) / h for p in pts]
    pairs = best_partitions(edges, 3, 30, 1.0, max_pairs=10, keep=1, node_limit=20000, pair_cost=0.3)[0]
    big = model.make_problem(edges, groups_from_pairs(pairs), 4)
    checked = [n for n in _sample_nodes(big, 300) if n["depth"] < big["M"]]
    assert all(model.pinch_free(big, n) and model.connectable(big, n) for n in checked)
    pinch_free, connectable = model.pinch_free, model.connectable
    monkeypatch.setattr(model, "pinch_free", lambda p, n, complete=False: not complete or pinch_free(p, n, True))
    monkeypatch.setattr(model, "connectable", lambda p, n: True)
    bad = [n for n in _sample_nodes(big, 3000, seed=1)
           if n["depth"] < big["M"] and not (pinch_free(big, n) and connectable(big, n))]
    assert len(bad) >= 20
    leaves = 0
    for n in sorted(bad, key=lambda n: -n["depth"])[:30]:
        stack, seen = [n], 0
        while stack and seen < 1000:
            m = stack.pop()
            seen += 1
            if model.is_complete(big, m):
                assert not model.complete_ok(big, m)
                leaves += 1
                continue
            stack.extend(model.children(big, m))
    assert leaves >= 10


def test_the_full_geometry_test_stops_at_the_deadline(tree):
    # a node the NLP of eq. 4–5 could not decide by the deadline is kept (inf, as untested), not pruned; with time
    # it is decided (a bound, or None)
    import time

    from host.dissect.approx.search import _new_stats, prune_test

    problem, nodes = tree
    partial = [n for n in nodes if 0 < n["depth"] < problem["M"]]
    stats = _new_stats()
    decided = [prune_test(problem, n, math.radians(15), stats) for n in partial]
    assert stats["nlp"] == len(partial) and all(b is None or math.isfinite(b) for b in decided)
    late = [prune_test(problem, n, math.radians(15), _new_stats(), deadline=time.monotonic()) for n in partial]
    reached = [b for b, d in zip(late, decided) if d is not None or b is not None]  # not pruned by eq. 3 alone
    assert len(reached) > len(partial) // 2 and all(b == math.inf for b in reached), late
