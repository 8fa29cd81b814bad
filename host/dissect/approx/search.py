"""§5.2 and §6: the tree search over connectivities with orientation and full-geometry pruning.

Schedule (§6.3): all nodes at depth M/2 are generated (topology check only), pruned with
the orientation MIP (eq. 3) and the full-geometry NLP (eq. 4–5); the survivors are dealt
round-robin to `workers` processes that expand them depth first; at depth 3M/4 a node is
pruned again, but only after it was verified to expand to at least one complete,
topologically valid solution.  Leaves are evaluated with eq. 1 (MIP warm start, then the
NLP).  While the depth-M/2 level is generated, the levels above it are filtered with the
orientation MIP alone (its bound only grows with depth, so this removes exactly nodes
whose descendants the M/2 test would remove) — the schedule's frontier, reached sooner.
The depth-M/2 tests run in the worker processes (each on its round-robin share) and may
take half the time left; nodes they did not reach are expanded after the tested ones.  When
the M/2 level is too large to generate (frontier_limit), the frontier is the last complete
level above it and each worker runs the M/2 tests when its expansion reaches depth M/2.
The surviving frontier is expanded best bound first; an exact answer
(objective under EXACT) ends every worker's search.  Complete solutions are screened (eq. 3, the shape test) as the
expansion meets them and wait in one queue per worker, best eq. 3 bound first, for eq. 1
(LeafQueue), and eq. 1 runs only on leaves whose starting geometry already covers the targets
(START_IOU); a worker with leaves queued stops expanding at 85 % of its time to solve the best of them.  At 3M/4
(and at M/2 when the frontier was cut above it) a worker stops running the full-geometry test
where it has stopped pruning, and samples it from then on (NlpPolicy).  The threshold is
min(15°, 1.5·τ_min), τ_min the best max angular error so far (kept per worker, so the result
depends only on the seed and the worker count unless the time limit cuts the search short).
Before that schedule a near-exact pass runs it with the threshold capped at NEAR_EXACT (1°),
children tested and ordered by eq. 3 (ordered_children), no eq. 4–5 tests (NEAR_NLP) and nodes near
the leaves whose pieces can no longer close pruned (closure.py, CLOSURE_LEVELS), for at most
NEAR_SHARE of the time, and with two workers or more one of them probing every frontier node's
children with small depth-first budgets (PROBE_NODES); the paper's pass follows only when it finds
nothing (beyond the paper: see NEAR_EXACT).
"""
import heapq
import math
import multiprocessing as mp
import time
import traceback

import numpy as np

from host.dissect.approx import model
from host.dissect.approx.assemble import arrangement_report, place, tiles
from host.dissect.approx.closure import closure_possible
from host.dissect.approx.optimize import (build_terms, implausible_pieces, initial_x, interval_chord, orientation_angles_of,
                                          orientation_bound, orientation_bound_of, solve_geometry)

DEG15 = math.radians(15.0)
# objective (eq. 1, ≥ 0; max angle in radians plus λ·Σ squared edge errors in units of h) at which a
# dissection counts as exact and the search stops.  Not 0: interval ends snapped off the sample grid
# leave a residue — exact_pair(3, 1)'s exact connectivity solves to 0.007° and went on searching
# its partition and the next one until the time limit (65 s + 79 s)
EXACT = 1e-3
# SLSQP evaluations for the eq. 4–5 pruning test.  A budget too small prunes wrongly (the test
# stops above the bound): from eq. 3's edge directions (initial_x), 60 evaluations left 2 of 10
# dog ↔ bone nodes at 23.4° whose optimum is 12.8°, 200 none, in the same time (0.6–3 s: the
# tests stop at the threshold or converge first)
PRUNE_EVALS = 200
DRAIN_SHARE = 0.15  # of a worker's time, kept for solving queued leaves after the expansion
# The smallest node count at which some worker of the running tree_search recorded an exact
# dissection (a shared value, inherited by the forked workers).  Every worker stops once its own
# count passes it, and solutions recorded after it are dropped, so the result is the one every
# run gets (each worker's order is fixed) while the other workers stop soon after the first exact
# find: on exact_pair(3, 1) one worker found the exact connectivity at its node 65 and the other
# went on for 60 s.
_EXACT_AT = None
NEVER = 1 << 62
# frontier bounds closer than this are one class (solver noise: exact_pair(4, 0)'s M/2 bounds are all
# 0.0164° ± 1e-6), ordered by simplicity inside it
BOUND_CLASS = math.radians(0.1)
# eq. 1 runs on a screened leaf only when its starting geometry (eq. 3's directions, the targets'
# edge lengths: initial_x, pieces not yet closed) already covers every target with at least this
# IoU.  Why: eq. 1 costs ~1.5 s a leaf, and in the expansion of exact_pair(4, 1) it was half the
# time, on 112 leaves that all ended overlapping; their starting IoUs were 0.15–0.67, those of the
# exact leaves of exact_pair(3, 0–3) 0.99–0.998
START_IOU = 0.75


# The first pass of tree_search looks for a near-exact dissection: threshold at most NEAR_EXACT, children
# below the frontier tested with eq. 3 and taken best bound first (ordered_children), for at most
# NEAR_SHARE of the time; only when it finds nothing does the paper's schedule (15°) run.  Why: an
# exact pair's true connectivity keeps eq. 3 bounds near 0 at every depth, and at 1° eq. 3 prunes most
# of the tree: exact_pair(5, 0) was found in 340 s this way and not in 254 s of search at 15°,
# exact_pair(4, 0–3) in 35–40 s against 80–113 s.  A naturalistic pair costs nothing: the four partitions
# of dog ↔ bone and of apple ↔ snake are pruned at depth 1 in 0.2 s in all.  Why not the ordering at
# 15° too: there it prunes little and took exact_pair(4, 1) from 89 s to 108 s.
NEAR_EXACT = math.radians(1.0)
NEAR_SHARE = 0.75
# The near-exact pass prunes with eq. 3 alone (NlpOff): at 1° its per-child tests cut most of the tree, while
# the eq. 4–5 tests at M/2 cost 0.32 s a node.  On a warped exact pair (best answer 2.4°, no exact one) they
# were 19.7 s of the pass's 19.7 s, all 113 nodes pruned; without them the pass ends in 2.1 s, exact_pair(4, 0)
# and (4, 1) are found in 22.3 and 22.6 s instead of 38.5 and 39.9 s, exact_pair(5, 0) in 308 s instead of 340 s
NEAR_NLP = False
# The near-exact pass also prunes by closure (beyond the paper; closure.py) from CLOSURE_LEVELS above the
# leaves down: an exact dissection's pieces close with the targets' edge vectors and eq. 3's angles, so a
# node's closure gaps must be what the intervals still to come can fill.  On exact_pair(5, 1)'s tree at 1° (one
# process, 60 s) it pruned 99.4 % of the nodes two levels above the leaves, whose children had been 46 of the
# 60 s, and 9 % three levels above (most of those lack a piece or an angle and get the length test only);
# exact_pair(5, 0) is found in 57 s instead of 196 s.  Two and four levels: 69 and 63 s against three's 63 s
# (measured before the eq. 3 solve was shared with the closure test, _eq3_and_closure)
CLOSURE_LEVELS = 3
# With two workers or more the near-exact pass gives one of them to probes (beyond the paper): it takes the
# children of each frontier node of its round-robin share, then of the rest, and walks each child depth first
# for at most PROBE_NODES nodes, then again with PROBE_GROWTH times the budget, while the other workers walk
# their shares and then the prober's (_shares).  Why: where the frontier order is wrong the plain walk spends its
# time in the subtrees before the right one.  exact_pair(5, 1)'s exact leaf lies under the 14th of 397 frontier
# nodes, whose 125 children tie at an eq. 3 bound of 0, the true one 92nd; walking, two workers found nothing
# in 900 s; with the prober 135.7 s (exact_pair(5, 3): 137.1 s, before none in 300 s).
PROBE_NODES = 8
PROBE_GROWTH = 8


def threshold(tau_min, cap=DEG15):
    return min(cap, 1.5 * tau_min)


def bound_class(b):
    return math.floor(b / BOUND_CLASS) if math.isfinite(b) else NEVER


def simplicity(node):
    """Sort key: fewer dissection boundary intervals, then fewer on the largest piece.

    Why: where the bounds cannot tell nodes apart the simplest connectivity is the likeliest
    start of a dissection; on exact_pair(4, 0–3) the true depth-M/2 node moved from a random
    place among 10 707 tied frontier nodes to within the first 92 of 11 865."""
    return len(node["betas"]), max((len(p) for p in node["pieces"]), default=0)


def l_max_bound(problem):
    """L_max of eq. 5: the longest interval's arc length (normalised units) with 25 % slack.

    The exact L_max = max_i ||Σ_j e_ij|| depends on the variables and is not smooth; every
    optimised E stays close to its intervals, whose chord is at most their arc length, so a
    fixed bound of 1.25 × the longest arc keeps (5) a relaxation while staying smooth.  Kept in the
    problem: it was 7 % of the eq. 4–5 tests' time."""
    if "_l_max" not in problem:
        arcs = (interval_chord(problem, i)[1] for i in range(len(problem["intervals"])))
        problem["_l_max"] = 1.25 * max(arcs, default=0.0)
    return problem["_l_max"]


class NlpOff:
    """The NlpPolicy of a pass that prunes with eq. 3 alone (the near-exact pass: NEAR_NLP)."""

    def want(self, depth):
        return False

    def tested(self, depth, pruned):
        pass


class NlpPolicy:
    """Whether to run the full-geometry test on the next node that passed eq. 3, per test depth.

    Pruning only saves time (a skipped test never loses a solution), and an eq. 4–5 test costs
    0.5–3.5 s, as much as expanding a small subtree.  Its worth depends on the pair of shapes: at M/2
    it pruned 55 of 56 dog ↔ bone nodes that passed eq. 3 on partitions with a 12.8° pair and 0 of
    107 on partitions whose pairs are all below 12°, 0 of 129 on exact_pair(3, 2); at 3M/4 on the
    K = 3 exact pairs 0 of 150–1 000.  So every node is tested until `warm` tests were made at that
    depth; after that, while fewer than `min_rate` of them pruned, only every `gap`-th node is, the
    gap doubling (from `sample` up to `max_gap`) after each sampled test that did not prune and
    falling back to `sample` after one that did.  Used at 3M/4 and where the M/2 tests run during
    the expansion, not for the frontier's M/2 tests (_bound_share).  Counts, not times, decide: the
    result depends only on seed and workers."""

    def __init__(self, warm=3, min_rate=0.1, sample=4, max_gap=64):
        self.warm, self.min_rate, self.sample, self.max_gap = warm, min_rate, sample, max_gap
        self.counts = {}

    def want(self, depth):
        c = self.counts.setdefault(depth, [0, 0, 0, self.sample])  # tested, pruned, since last test, gap
        c[2] += 1
        if c[0] < self.warm or c[1] >= self.min_rate * c[0] or c[2] >= c[3]:
            c[2] = 0
            return True
        return False

    def tested(self, depth, pruned):
        c = self.counts[depth]
        if c[0] >= self.warm and c[1] < self.min_rate * c[0]:
            c[3] = self.sample if pruned else min(self.max_gap, 2 * c[3])
        c[0] += 1
        c[1] += int(pruned)


def prune_test(problem, node, thr, stats, policy=None, deadline=math.inf):
    """The node's bound (eq. 4–5 objective) when it survives both pruning tests (bounds below thr), else None.

    With a `policy` that declines the full-geometry test, the eq. 3 bound is returned instead.  The full-geometry
    test stops at `deadline` (it took up to 3 s on dog ↔ bone nodes and ran that far past the time limit); a node it
    could not decide by then is not pruned: inf, as _bound_share's untested nodes."""
    T = build_terms(problem, node, partial=True)
    stats["mip"] += 1
    lb, angles, thE = orientation_bound(T, above=thr)
    if lb > thr:
        stats["pruned_mip"] += 1
        return None
    if policy is not None and not policy.want(node["depth"]):
        stats["nlp_skipped"] += 1
        return lb
    stats["nlp"] += 1
    x0 = initial_x(T, angles=angles, directions=thE)
    obj, err, _ = solve_geometry(T, x0, mode="max", S_left=problem["S"] - len(node["betas"]),
                               L_max=l_max_bound(problem), max_eval=PRUNE_EVALS, tol=1e-5, stop_below=thr,
                               max_time=max(deadline - time.monotonic(), 1e-3))
    if time.monotonic() >= deadline:
        return math.inf
    pruned = err > thr + 1e-6
    if policy is not None:
        policy.tested(node["depth"], pruned)
    if pruned:
        stats["pruned_nlp"] += 1
        return None
    return obj


def leaf_bound(problem, node, above=None):
    """(eq. 3 bound, terms, piece angles, edge directions) of a complete solution (see
    orientation_bound for `above`)."""
    T = build_terms(problem, node, partial=False)
    lb, angles, thE = orientation_bound(T, above=above)
    return lb, T, angles, thE


def screen_leaf(problem, node, thr, stats, ctx):
    """leaf_bound's result for a complete solution worth eq. 1, or None: its eq. 3 bound is above
    thr (with pruning), a piece does not close (ctx["closure"]: closure_possible) or a piece cannot be
    a simple counter-clockwise polygon (implausible_pieces)."""
    if not ctx["prune"]:
        stats["mip"] += 1
    elif (_eq3_and_closure if ctx.get("closure") else _eq3_bound)(problem, node, thr, stats) is None:
        return None
    bound = leaf_bound(problem, node, above=thr if ctx["prune"] else None)
    lb, T, angles, thE = bound
    if thE is None or implausible_pieces(T, angles, thE, 2 * thr):
        # thE is None when the MIP stopped at its time limit without a solution: no directions to
        # judge the pieces by, and its bound (HiGHS's dual bound, 0 here) would put the leaf first;
        # the three such dog ↔ bone leaves solved to 94–153° with 50–70 % overlap
        stats["rejected_shape"] += 1
        return None
    return bound


def evaluate_leaf(problem, node, stats, ctx, bound):
    """Eq. 1 for a screened complete solution (`bound`: its leaf_bound); None when the result is not a tiling."""
    lb, T, angles, thE = bound
    x0 = initial_x(T, angles=angles, directions=thE)
    _, start = arrangement_report(*place(problem, node, T, x0, ctx["points_low"], ctx["h"]), ctx["outlines"])
    if min(r["iou"] for r in start) < START_IOU:
        stats["rejected_start"] += 1
        return None
    stats["leaves"] += 1
    # a solve begun just before the deadline ends at it
    obj, err, x = solve_geometry(T, x0, mode="max", max_eval=120, tol=1e-5,
                                 max_time=ctx.get("deadline", math.inf) - time.monotonic())
    pieces, arr = place(problem, node, T, x, ctx["points_low"], ctx["h"])
    simple, rep = arrangement_report(pieces, arr, ctx["outlines"])
    if not tiles(simple, rep):
        stats["rejected_overlap"] += 1
        return None
    return {"err": err, "obj": obj, "node": node, "x": x, "iou_low": [r["iou"] for r in rep]}


class LeafQueue:
    """Screened leaves waiting for eq. 1, best eq. 3 bound first, across the worker's whole share.

    Screening (eq. 3 and the shape test, ~10 ms) is cheap next to eq. 1 (~2 s), and the lowest
    bounds hold the near-exact connectivities: on exact_pair(3, 0)'s ΣQ̄ = 0 partition 699 of
    5 072 leaves pass eq. 3 at 15° and 8 the shape test, the exact one among them.  Solving each
    subtree's leaves as the depth-first order meets them spends the time on the first subtrees'
    poor leaves; so leaves are queued, and one is solved per `ratio` screened (counts, not
    times: the result depends only on seed and workers).  `size` caps the queue (worst dropped)."""

    def __init__(self, ratio=40, size=5000):
        self.ratio, self.size = ratio, size
        self.heap, self.seq, self.screened, self.solved = [], 0, 0, 0

    def push(self, bound, node):
        self.screened += 1
        if bound is None:
            return
        heapq.heappush(self.heap, (bound[0], self.seq, node, bound))
        self.seq += 1
        if len(self.heap) > self.size:
            self.heap.remove(max(self.heap, key=lambda e: (e[0], e[1])))
            heapq.heapify(self.heap)

    def due(self, final=False):
        return bool(self.heap) and (final or self.solved * self.ratio < self.screened)

    def pop(self):
        self.solved += 1
        lb, _, node, bound = heapq.heappop(self.heap)
        return lb, node, bound


def ordered_children(problem, node, thr, stats, prune, closure=False):
    """The children of a node, in expansion order: simplest first; with `prune`, those whose eq. 3
    bound exceeds thr are left out and the rest go best bound class first, then simplest; with
    `closure` too, those within CLOSURE_LEVELS of the leaves that cannot close (closure.py).

    A test per child is sound (the bound only grows with depth, so a child above thr has no leaf that
    passes the leaf screen) and cheap (orientation_bound_of, ~0.35 ms, where a node's children cost
    ~5 ms).  Children at depth M are leaves, which the leaf screen bounds: they are only ordered."""
    kids = model.children(problem, node)
    if not prune or node["depth"] + 1 >= problem["M"]:
        return sorted(kids, key=simplicity)
    scored = []
    for i, ch in enumerate(kids):
        if closure and ch["depth"] >= problem["M"] - CLOSURE_LEVELS:
            lb = _eq3_and_closure(problem, ch, thr, stats)
        else:
            lb = _eq3_bound(problem, ch, thr, stats)
        if lb is None:
            continue
        scored.append((bound_class(lb), simplicity(ch), i, ch))
    scored.sort(key=lambda e: e[:3])
    return [e[3] for e in scored]


def _leaves_under(problem, node, limit, deadline, thr, stats, order, closure=False):
    """Complete, valid solutions under node (topology only; with `order`, ordered_children's eq. 3
    test at thr too, and its closure test with `closure`), up to `limit`."""
    out, stack = [], [node]
    while stack and len(out) < limit and time.monotonic() < deadline:
        n = stack.pop()
        if model.is_complete(problem, n):
            if model.complete_ok(problem, n):
                out.append(n)
            continue
        stack.extend(reversed(ordered_children(problem, n, thr, stats, order, closure) if order else model.children(problem, n)))
    return out


def _new_stats():
    return {"nodes": 0, "mip": 0, "nlp": 0, "pruned_mip": 0, "pruned_nlp": 0, "leaves": 0,
            "nlp_skipped": 0, "rejected_overlap": 0, "rejected_shape": 0, "rejected_start": 0, "frontier": 0,
            "pruned_closure": 0}


def expand(problem, nodes, ctx):
    """One worker: depth-first expansion of its share of the frontier. Returns (solutions, stats)."""
    stats = _new_stats()
    sols = []
    tau = [math.inf]
    deadline = ctx["deadline"]
    # the expansion stops early enough to solve the best queued leaves: at the deadline the queue
    # held dog ↔ bone leaves with eq. 3 bounds of 12.7–14.9° that were never solved
    t0 = time.monotonic()
    expand_until = deadline - DRAIN_SHARE * max(0.0, deadline - t0) if math.isfinite(deadline) else deadline
    M = problem["M"]
    d2 = ctx["d2"]
    policy = NlpPolicy() if ctx["nlp"] else NlpOff()
    queue = LeafQueue()
    cap = ctx["cap"]
    order = ctx["order_children"]

    def thr():
        return threshold(tau[0], cap)

    def record(sol):
        if sol is None:
            return
        sol["at"] = stats["nodes"]
        if sol["obj"] < EXACT and _EXACT_AT is not None:
            with _EXACT_AT.get_lock():
                _EXACT_AT.value = min(_EXACT_AT.value, stats["nodes"])
        sols.append(sol)
        sols.sort(key=lambda s: (s["obj"], s["err"]))
        del sols[ctx["keep"]:]
        tau[0] = min(tau[0], sol["err"])

    def exact_found():
        return (sols and sols[0]["obj"] < EXACT) or (_EXACT_AT is not None and _EXACT_AT.value < stats["nodes"])

    def drain(final=False):
        while queue.due(final):
            if time.monotonic() > deadline or exact_found():
                return
            lb, leaf, bound = queue.pop()
            if ctx["prune"] and lb > thr():
                stats["pruned_mip"] += 1  # τ_min tightened the threshold since it was screened
                continue
            record(evaluate_leaf(problem, leaf, stats, ctx, bound))

    def push(leaf):
        if seen is not None:
            key = _leaf_key(leaf)
            if key in seen:
                return  # met in an earlier round of probes
            seen.add(key)
        queue.push(screen_leaf(problem, leaf, thr(), stats, ctx), leaf)

    def expand_end():
        # with no leaf waiting for eq. 1 the drain's share is the expansion's too (the naturalistic pairs' queues
        # stay empty: every complete solution fails the shape test, and 15 % of each share went unused)
        return expand_until if queue.heap else deadline

    def stopped():
        return time.monotonic() > expand_end() or stats["nodes"] > ctx["node_limit"] or exact_found()

    def dfs(n, budget=None):
        if stopped():
            return  # out of time or nodes, or an exact dissection here or in another worker
        if budget is not None:
            if budget[0] <= 0:
                return
            budget[0] -= 1
        stats["nodes"] += 1
        if n["depth"] == M:
            if model.complete_ok(problem, n):
                push(n)
                drain()
            return
        if ctx["prune"] and n["depth"] == d2 and d2 > ctx["d1"]:
            leaves = _leaves_under(problem, n, ctx["leaf_limit"], expand_end(), thr(), stats, order, ctx["closure"])
            if not leaves:
                return
            if prune_test(problem, n, thr(), stats, policy, deadline) is None:
                return
            for leaf in leaves:
                if time.monotonic() > expand_end():
                    return
                push(leaf)
            drain()
            return
        if ctx["prune"] and n["depth"] == ctx["d1"] > ctx["front_depth"]:
            # the frontier stopped above M/2 (too many nodes): the M/2 tests happen here instead
            if prune_test(problem, n, thr(), stats, policy, deadline) is None:
                return
        elif ctx["prune"] and ctx["front_depth"] < n["depth"] < ctx["d1"]:
            # between a cut frontier and M/2, eq. 3 alone, as frontier() filters those levels: its bound
            # only grows with depth, and it costs ~10 ms where a node's children cost ~70 ms
            if _eq3_bound(problem, n, thr(), stats) is None:
                return
        # simplest children first (fewest new intervals, then fewest on the largest piece): long chains
        # of intervals on one piece make the zig-zag pieces the shape test rejects (dog ↔ bone, 540 s:
        # 1 512 complete solutions screened, 13 under 15°, instead of 335 and 2)
        for ch in ordered_children(problem, n, thr(), stats, order and n["depth"] >= ctx["d1"], ctx["closure"]):
            dfs(ch, budget)

    seen = set() if ctx.get("probe") else None
    if seen is None:
        for n in nodes:
            dfs(n)
    else:
        # rounds of probes: every child of every frontier node in turn gets a depth-first budget
        # of `b` nodes, b growing PROBE_GROWTH-fold a round (the frontier nodes themselves carry no
        # test: frontier() and the M/2 tests have judged them)
        b = PROBE_NODES
        while not stopped() and b <= ctx["node_limit"]:
            for n in nodes:
                if stopped():
                    break
                if n["depth"] >= d2:
                    if b == PROBE_NODES:
                        dfs(n)  # at or below 3M/4: walked whole in the first round
                    continue
                stats["nodes"] += 1
                for ch in ordered_children(problem, n, thr(), stats, order and n["depth"] >= ctx["d1"], ctx["closure"]):
                    dfs(ch, [b])
            b *= PROBE_GROWTH
    drain(final=True)
    return sols, stats


def _leaf_key(n):
    return n["pieces"], n["flips"], n["betas"], n["conn"]


def _expand_star(args):
    try:
        return expand(*args)
    except Exception:
        # nlopt's exceptions carry SWIG objects that cannot be pickled back to the parent,
        # which would hide the worker's error behind a pickling error
        raise RuntimeError("approx search worker failed:\n" + traceback.format_exc()) from None


def _eq3_and_closure(problem, node, thr, stats):
    """_eq3_bound, then closure_possible (counted in stats as pruned_closure), from one eq. 3 solve:
    the closure test needs its angles."""
    stats["mip"] += 1
    eq3 = orientation_angles_of(problem, node, above=thr)
    if eq3[0] > thr:
        stats["pruned_mip"] += 1
        return None
    if not closure_possible(problem, node, thr, EXACT, eq3):
        stats["pruned_closure"] += 1
        return None
    return eq3[0]


def _eq3_bound(problem, node, thr, stats):
    """The node's eq. 3 bound (orientation_bound_of), counted in stats; None when it is above thr (pruned)."""
    stats["mip"] += 1
    lb = orientation_bound_of(problem, node, above=thr)
    if lb > thr:
        stats["pruned_mip"] += 1
        return None
    return lb


def frontier(problem, depth, deadline, limit, prune=False, stats=None, cap=DEG15):
    """Every node at `depth` (breadth by depth, topology checks).

    With `prune`, the levels above `depth` are filtered by the orientation MIP at `cap`: its
    bound only grows with depth (a child adds terms to the max), so a node removed here has
    no descendant that would survive the pruning at depth M/2 — the same frontier, reached
    without generating the children of hopeless nodes."""
    level = [model.root_node(problem)]
    for d in range(depth):
        nxt = []
        for n in level:
            nxt.extend(model.children(problem, n))
            if time.monotonic() > deadline or len(nxt) > limit:
                return level  # out of time or room: the last complete level (the workers go deeper)
        if prune and d + 1 < depth:
            kept = []
            for i, n in enumerate(nxt):
                if time.monotonic() > deadline:
                    return kept + nxt[i:]
                if _eq3_bound(problem, n, cap, stats) is not None:
                    kept.append(n)
            nxt = kept
        level = nxt
        if not level:
            break
    return level


def tree_search(problem, ctx, workers=1, seed=0, passes=("near", "paper")):
    """The whole schedule for one set of correspondences: with pruning, first the near-exact pass
    (NEAR_EXACT), then, if it found nothing, the paper's; `passes` may name one of them alone (the
    near pass then gets the whole time).  Returns (best solutions, stats)."""
    if not ctx["prune"]:
        return _schedule(problem, dict(ctx, cap=DEG15, order_children=False, nlp=True, closure=False), workers, seed)
    stats = {}
    if "near" in passes:
        t0 = time.monotonic()
        near = ctx["deadline"] if "paper" not in passes else min(ctx["deadline"],
                                                                 t0 + NEAR_SHARE * max(0.0, ctx["deadline"] - t0))
        sols, stats = _schedule(problem, dict(ctx, deadline=near, cap=NEAR_EXACT, order_children=True, nlp=NEAR_NLP,
                                              closure=True), workers, seed)
        stats["near_exact_seconds"] = round(time.monotonic() - t0, 2)
        stats["near_exact_found"] = bool(sols)
        if sols or "paper" not in passes:
            return sols, stats
    sols, rest = _schedule(problem, dict(ctx, cap=DEG15, order_children=False, nlp=True, closure=False), workers, seed)
    _add_stats(stats, rest)  # both passes' work
    return sols, stats


def _schedule(problem, ctx, workers, seed):
    """One pass of the schedule at threshold cap (ctx["cap"]) until ctx["deadline"]."""
    M = problem["M"]
    d1 = max(1, M // 2)
    d2 = max(d1, (3 * M) // 4)
    ctx = dict(ctx, d1=d1, d2=d2)
    # generating the depth-M/2 level may use at most 40 % of the time left
    t_now = time.monotonic()
    stats = _new_stats()
    front = frontier(problem, d1, t_now + 0.4 * max(0.0, ctx["deadline"] - t_now), ctx["frontier_limit"],
                     prune=ctx["prune"], stats=stats, cap=ctx["cap"])
    stats["frontier"] = len(front)
    ctx["front_depth"] = front[0]["depth"] if front else d1
    rng = np.random.default_rng(seed)
    tie = rng.permutation(len(front))
    global _EXACT_AT
    _EXACT_AT = mp.get_context("fork").Value("q", NEVER)
    pool = mp.get_context("fork").Pool(workers) if workers > 1 and len(front) > 1 else None
    try:
        if ctx["prune"] and ctx["front_depth"] == d1:
            # the M/2 tests (at 15°: no solution yet) may use half the time left, the rest is for
            # expanding the survivors.  A frontier cut above M/2 was filtered by eq. 3 already and
            # meets the M/2 tests in the workers' expansion.
            t_now = time.monotonic()
            test_deadline = t_now + 0.5 * max(0.0, ctx["deadline"] - t_now)
            bounds = _parallel(pool, _bound_share, [(problem, front[w::workers], test_deadline, ctx["cap"], ctx["nlp"])
                                                    for w in range(workers)])
            kept = []
            for w, (bs, st) in enumerate(bounds):
                _add_stats(stats, st)
                kept.extend((b, tie[w + workers * i], front[w + workers * i]) for i, b in enumerate(bs) if b is not None)
            # best bound first: good solutions early make τ_min prune more; untested nodes (bound inf)
            # last; within a bound class the simplest connectivity first (simplicity), then the seeded tie
            front = [n for _, _, n in sorted(kept, key=lambda k: (bound_class(k[0]), simplicity(k[2]), k[1]))]
        else:
            front = [front[i] for i in sorted(range(len(front)), key=lambda i: (simplicity(front[i]), tie[i]))]
        stats["frontier_kept"] = len(front)
        probing = pool is not None and ctx["order_children"]  # the near-exact pass on two processes or more
        # where the frontier is cut above M/2 (frontier_limit) the walkers walk the whole frontier in order, not their
        # shares first.  Why: each node of such a frontier has hundreds of children, and the prober's first round over
        # its share does not end: the randomly glued exact_pair(5, 2)'s answer lies under the 2nd of 94 frontier nodes
        # (the prober's share), 55 s of walking away; with the shares it was found in 286.4 s (471.8 s of 540 in another
        # run), walking them all in 46.8 s.  Not where the frontier is at M/2: there the shares found exact_pair(5, 1)
        # glued at random after 1 115 nodes, walking all after 2 396 (9.0 and 13.1 s)
        shares = _shares(front, workers, probing, walk_all=ctx["front_depth"] < d1)
        results = _parallel(pool, _expand_star, [(problem, share, dict(ctx, probe=probing and w == workers - 1))
                                                 for w, share in enumerate(shares)])
    finally:
        if pool is not None:
            pool.close()
            pool.join()
        stop, _EXACT_AT = _EXACT_AT.value, None
    sols = []
    for s, st in results:
        sols.extend(x for x in s if x["at"] <= stop)
        _add_stats(stats, st)
    sols.sort(key=lambda s: (s["obj"], s["err"]))
    return sols[:ctx["keep"]], stats


def _shares(front, workers, probing=False, walk_all=False):
    """Each worker's frontier nodes, in its order: round-robin shares; with `probing` the last worker is the
    prober (PROBE_NODES), which probes its own share first and then the rest of the frontier, while the walkers
    walk their shares and then the prober's, split among them (so the plain walk still covers every node); with
    `walk_all` too the walkers walk the whole frontier in order instead, dealt round-robin among them (with two
    workers the one walker walks it all: the walk of one process)."""
    shares = [front[w::workers] for w in range(workers)]
    if not probing or workers < 2:
        return shares
    own = shares[-1]
    rest = [n for i, n in enumerate(front) if i % workers != workers - 1]
    if walk_all:
        return [front[w::workers - 1] for w in range(workers - 1)] + [own + rest]
    return [shares[w] + own[w::workers - 1] for w in range(workers - 1)] + [own + rest]


def _parallel(pool, fn, jobs):
    return pool.map(fn, jobs) if pool is not None else [fn(j) for j in jobs]


def _add_stats(total, part):
    for k, v in part.items():
        total[k] = total.get(k, 0) + v


def _bound_share(args):
    """One worker's share of the depth-M/2 pruning tests (eq. 3, then eq. 4–5 unless the pass has them
    off, at the pass's cap): (bounds, stats).

    A bound is None for a pruned node and inf for one left untested at the deadline (it is
    still expanded, after the tested ones, and tested at depth 3M/4).  Every node is tested (no
    NlpPolicy): the bounds order the frontier, and with the policy's eq. 3 bounds for the skipped
    nodes exact_pair(3, 4) lost its exact answer (0.883/0.848 instead of 0.999/0.999 in 200 s).  The tests run in the
    workers, not in the parent, so that every core prunes the frontier."""
    problem, nodes, deadline, cap, nlp = args
    stats = _new_stats()
    out = [prune_test(problem, n, cap, stats, None if nlp else NlpOff(), deadline) if time.monotonic() <= deadline
           else math.inf for n in nodes]
    return out, stats
