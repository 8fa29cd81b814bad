"""Hierarchical clustering search for exact lattice dissections (Zhou & Wang 2012, §2).

Pipeline: ``solve(problem, params)`` runs levels ℓ = 1, 2, …; level ℓ produces the N_b best
(ℓ+1)-piece candidates from N random tries, each try being a seeding (level 1: random
seeds grown by flood fill; level ℓ > 1: a candidate of level ℓ-1 with one cluster inserted
by splitting the worst pair (75 %) or by growing mismatched pixels (25 %)) followed by R
iterations of back-and-forth refinement.  It stops at the first level with an exact
solution, finishes that level's tries, then descends (`descend`: join two touching pieces
of the level's candidates, refine, while that gives an exact solution with one piece
fewer, down to the lower bound of bounds.py), and returns the exact solution with the
fewest pieces, then the smallest area variance (3D: interlock-free solutions first).

A candidate holds one packed label array (all figures concatenated, see refine.pack;
``split_labels`` gives one array per figure) with consistent piece ids: piece i is
label i in every figure, as `evaluate` relabels figures f ≥ 1 after the matching.

Choices where the paper is silent or unclear (the paper is the specification):
- More than two figures: figure 0 is the hub.  The matching score is the sum over
  figures f ≥ 1 of E_M(figure 0, figure f); one refinement iteration runs, for every
  f ≥ 1 in random order, a forward refinement 0 → f then a backward refinement f → 0.
  With two figures this is exactly the paper's iteration.
- "Exact" (the level's stop test E = 0) means matching score 0 with every piece
  connected and non-empty; the area term only ranks candidates and exact solutions.
- The split-piece penalty is 2n per disconnected or empty piece (n = elements per
  figure), more than any matching score, so a connected candidate always ranks first.
- Refinement keeps the best state seen over its R iterations, stops early when exact,
  and stops when `patience` iterations brought no improvement (convergence).
- Splitting the worst pair uses the level-1 method on the parent clusters with
  `split_tries` random restarts (not N: the parents are small and this runs inside
  every one of the level's tries).
- Growing from mismatched pixels: in each figure a random mismatched element is the
  seed and the flood fill covers the connected mismatched elements of its cluster.
- Random label switching moves the elements of the refined figure whose simulated
  backward paste lands on an element that receives more than one pasted element.
- After the first exact solution, found at try t, a worker runs min(extra_after_exact,
  max(5, t)) more tries of that level (a count, not a time, so that results depend only
  on seed and workers), to pick the exact solution with the smallest area variance.
- Parallel: the N tries of a level are dealt to the workers; worker w seeds its
  generator from (seed, level, w); results are merged in (score, worker, try) order.
  The same seed and worker count give the same result unless --time-limit cuts a level.
- The N_b candidates a level keeps (per worker and merged) are chosen for diversity, not
  only by score: a candidate clustering some figure within n/10 elements of a better kept
  one is deferred and only fills places left (see `select`).  The paper keeps the N_b
  best; with few refinement basins those were N_b near-copies of one local minimum.
- 3D: the interlock detector runs on every exact candidate; an interlocked one is kept
  but ranks after every free exact one, and is reported as interlocked when returned.
- Descent (not in the paper, whose levels only add clusters): after the first exact level
  with k pieces, every pair of touching pieces of the level's N_b kept candidates (exact
  first) is joined; when a union is congruent in every figure that is an exact
  (k-1)-piece solution at once, otherwise the N_b best joined candidates (chosen as in
  `select`) are the parents of a level of N tries that refine a random parent and insert
  nothing.  Repeated while it yields an exact solution (a free one, if the current one is
  free) and time is left.  Why: a joined exact solution is often closer to a (k-1)-piece
  dissection than the best candidates of level k-1 were (cubes-3-4-5 ↔ cube-6: joined
  9-piece solutions gave 8-piece candidates with 2 mismatched voxels, the 8-piece
  level's best had 2–4).
"""
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
import multiprocessing

import numpy as np

from host.dissect.lattice import kernels as K
from host.dissect.lattice import refine as R
from host.dissect.lattice.bounds import lower_bound
from host.dissect.lattice.figures import lattice_geometry
from host.dissect.lattice.interlock import interlocked


@dataclass
class Params:
    max_pieces: int = 16
    seed: int = 1
    workers: int = 0               # 0: all cores
    time_limit: float = 600.0
    area_weight: float = 1.0
    iterations: int = 100          # R
    restarts: int = 400            # N
    keep: int = 0                  # N_b; 0: 30 (2D, the paper's), 60 (cubic lattice)
    patience: int = 25
    split_tries: int = 4
    split_share: float = 0.75
    extra_after_exact: int = 40
    descend: bool = True           # after an exact solution: try to join two of its pieces (see `descend`)

    def kept_count(self, lattice):
        """N_b.  Why 60 in 3D: on cubes-3-4-5 ↔ cube-6 (seeds 1 and 2, 2 workers) N_b = 60
        found 8 pieces where 30 found 9 (an empirical choice, not the paper's)."""
        return self.keep if self.keep > 0 else (60 if lattice == "cubic" else 30)

    def worker_count(self):
        return self.workers if self.workers > 0 else (os.cpu_count() or 1)


@dataclass(order=True)
class Candidate:
    score: float
    matching: int = field(compare=False)
    split: int = field(compare=False)
    area_var: float = field(compare=False)
    labels: list = field(compare=False, repr=False)
    exact: bool = field(default=False, compare=False)
    interlocked: bool = field(default=False, compare=False)
    origin: tuple = field(default=(0, 0), compare=False)
    pieces: int = field(default=0, compare=False)


def make_problem(lattice, figures):
    """The plain data every kernel call needs (picklable, shared with the workers)."""
    prob = {"lattice": lattice, "figures": figures, **lattice_geometry(lattice), "counter": np.zeros(1, np.int64)}
    prob["packed"] = R.pack(prob)
    return prob


def level_lambda(params, k):
    """λ = ½·0.8^(ℓ-1) (scaled by --area-weight), ℓ = k - 1."""
    return params.area_weight * 0.5 * 0.8 ** (k - 2)


def split_labels(prob, labels):
    """Per-figure views of a packed labels array."""
    eoff = prob["packed"]["eoff"]
    return [labels[eoff[f]:eoff[f + 1]] for f in range(len(eoff) - 1)]


def candidate(prob, labels, k, result):
    score, em, split, var = result
    return Candidate(score=float(score), matching=int(em), split=int(split), area_var=float(var),
                     labels=labels, exact=(em == 0 and split == 0), pieces=k)


def evaluate(prob, labels, k, lam):
    """Objective of packed labels (relabels them canonically in place)."""
    m, d = len(prob["figures"]), prob["dim"]
    return candidate(prob, labels, k, R.evaluate(*_fig_args(prob), labels, k, lam, np.zeros((m, k, k), np.int64),
                                                 np.zeros((m, k, k, d), np.int64)))


def _fig_args(prob):
    P = prob["packed"]
    return (P["coords"], P["nbrs"], P["eoff"], P["grid"], P["goff"], P["origin"], P["dims"],
            prob["perms"], prob["signs"], prob["step"], prob["counter"])


def _match_args(prob):
    P = prob["packed"]
    return (P["coords"], P["eoff"], P["grid"], P["goff"], P["origin"], P["dims"],
            prob["perms"], prob["signs"], prob["step"], prob["counter"])


def refine(prob, labels, k, lam, params, state):
    best, *result = R.refine(*_fig_args(prob), labels, k, lam, params.iterations, params.patience, state)
    return candidate(prob, best, k, result)


def level1_try(prob, k, lam, params, state):
    shapes = np.full(prob["packed"]["eoff"][-1], K.UNASSIGNED, np.int64)
    best, *result = R.level1_try(*_fig_args(prob), shapes, k, lam, params.iterations, params.patience, state)
    return candidate(prob, best, k, result)


def worst_piece(prob, labels, k):
    """Piece id with the largest summed distance to its counterparts (labels canonical)."""
    total = np.zeros(k, np.int64)
    for f in range(1, len(prob["figures"])):
        _, dist, *_ = R.match_figures(*_match_args(prob), labels, 0, f, k)
        total += np.diag(dist)
    return int(np.argmax(total))


def split_worst(prob, cand, k, params, state):
    """Heuristic 1: split the worst-matched piece by a level-1 solve of its parent clusters."""
    worst = worst_piece(prob, cand.labels, k)
    out = R.split_pair(*_fig_args(prob), cand.labels, worst, k, level_lambda(params, 2), params.iterations,
                       params.patience, params.split_tries, state)
    return out if len(out) else None


def grow_mismatch(prob, cand, k, state):
    """Heuristic 2: a new cluster grown from mismatched pixels in every figure."""
    labels = cand.labels.copy()
    per_fig = split_labels(prob, labels)
    figs = prob["figures"]
    marks = [np.zeros(f["n"], bool) for f in figs]
    for f in range(1, len(figs)):
        for src, dst in ((0, f), (f, 0)):
            match, _, bt, btr, _ = R.match_figures(*_match_args(prob), labels, src, dst, k)
            A, B = figs[src], figs[dst]
            marks[src] |= K.mismatched(A["coords"], per_fig[src], B["coords"], per_fig[dst], B["grid"], B["origin"],
                                       B["dims"], match, bt, btr, prob["perms"], prob["signs"])
    worst = None
    for f, fig in enumerate(figs):
        lf = per_fig[f]
        cand_idx = np.nonzero(marks[f] & (lf >= 0))[0]
        if len(cand_idx) == 0:
            # no mismatched pixel in this figure: a one-element seed in the worst piece
            if worst is None:
                worst = worst_piece(prob, labels, k)
            cand_idx = np.nonzero(lf == worst)[0]
            if len(cand_idx) == 0:
                cand_idx = np.nonzero(lf >= 0)[0]
            lf[int(cand_idx[K.rand_below(state, len(cand_idx))])] = k
            continue
        seed = int(cand_idx[K.rand_below(state, len(cand_idx))])
        K.flood_region(lf, marks[f], fig["neighbours"], seed, k)
    return labels


# ---------------------------------------------------------------- one worker's share of a level

_PROBLEM = None


def _init_worker(prob):
    global _PROBLEM
    _PROBLEM = prob


def explore(prob, k, parents, tries, seed_words, params, deadline, insert=True):
    """Run `tries` random tries of the level with k pieces; returns (best N_b candidates, tries run, D evaluations).

    insert=False (a descent level, see `descend`): the parents already have k pieces and a
    try is a refinement of a random parent, with no cluster inserted."""
    state = np.array([np.uint64(seed_words) | np.uint64(1)], np.uint64)
    lam = level_lambda(params, k)
    keep = params.kept_count(prob["lattice"])
    prob["counter"][0] = 0
    kept, seen = [], set()
    exact_at = None
    done = 0
    for t in range(tries):
        if time.time() > deadline or (exact_at is not None and t - exact_at > min(params.extra_after_exact,
                                                                                  max(5, exact_at))):
            break
        done += 1
        if not insert:
            cand = refine(prob, parents[K.rand_below(state, len(parents))].labels.copy(), k, lam, params, state)
        elif k == 2 or not parents:
            cand = level1_try(prob, k, lam, params, state)
        else:
            parent = parents[K.rand_below(state, len(parents))]
            use_split = K.rand_below(state, 1000) < int(params.split_share * 1000)
            labels = split_worst(prob, parent, k - 1, params, state) if use_split else None
            if labels is None:
                labels = grow_mismatch(prob, parent, k - 1, state)
            cand = refine(prob, labels, k, lam, params, state)
        if cand.exact and prob["lattice"] == "cubic":
            cand.interlocked = is_interlocked(prob, cand)
        if cand.exact and exact_at is None:
            exact_at = t
        key = cand.labels.astype(np.int16).tobytes()
        if key in seen:
            continue
        seen.add(key)
        cand.origin = (0, t)
        kept.append(cand)
        if len(kept) > 4 * keep:
            kept = select(kept, keep, prob["packed"]["eoff"])
    return (select(kept, max(keep, len([c for c in kept if c.exact])), prob["packed"]["eoff"]), done,
            int(prob["counter"][0]))


def is_interlocked(prob, cand):
    return any(interlocked(fig, lf, cand.pieces) for fig, lf in zip(prob["figures"], split_labels(prob, cand.labels)))


def _explore_task(args):
    k, parents, tries, seed_words, params, deadline, w, insert = args
    cands, done, evals = explore(_PROBLEM, k, parents, tries, seed_words, params, deadline, insert)
    for c in cands:
        c.origin = (w, c.origin[1])
    return cands, done, evals


def select(cands, n, eoff=None):
    """The n best candidates: exact ones first, then by score; ties by origin (deterministic).

    With `eoff` (the packed figure offsets) the non-exact ones are picked for diversity:
    in score order, a candidate whose clustering of some figure is within
    `partition_distance` ≤ n_f/10 of an already picked candidate's is deferred, and the
    deferred ones fill the places left.  Why: refinement from different seeds converges
    to few basins, and the best N_b of a level were often N_b variants of one basin (3D
    cubes-3-4-5 ↔ cube-6: all 60 two-piece candidates kept the 5-cube whole, a basin
    whose completions need 8 pieces), so the next level had nothing else to split."""
    ranked = sorted(cands, key=lambda c: (not c.exact, c.score, c.origin))
    if eoff is None or len(ranked) <= n:
        return ranked[:n]
    chosen, deferred = [], []
    for c in ranked:
        if len(chosen) == n:
            break
        if c.exact or not any(near_duplicate(c, o, eoff) for o in chosen if not o.exact):
            chosen.append(c)
        else:
            deferred.append(c)
    chosen += deferred[:n - len(chosen)]
    return sorted(chosen, key=lambda c: (not c.exact, c.score, c.origin))


def partition_distance(a, b, ka, kb):
    """Elements to relabel to turn clustering a into b (best one-to-one correspondence of ids)."""
    from scipy.optimize import linear_sum_assignment

    keep = (a >= 0) & (b >= 0)
    overlap = np.bincount(a[keep] * kb + b[keep], minlength=ka * kb).reshape(ka, kb)
    rows, cols = linear_sum_assignment(-overlap)
    return int(keep.sum() - overlap[rows, cols].sum())


def near_duplicate(c, o, eoff):
    """Whether c and o cluster some figure almost alike (the same basin of the refinement)."""
    for f in range(len(eoff) - 1):
        a, b = c.labels[eoff[f]:eoff[f + 1]], o.labels[eoff[f]:eoff[f + 1]]
        if partition_distance(a, b, c.pieces, o.pieces) * 10 <= eoff[f + 1] - eoff[f]:
            return True
    return False


def best_exact(cands):
    """The exact solution to return: interlock-free first, then smallest area variance."""
    exact = [c for c in cands if c.exact]
    if not exact:
        return None
    return min(exact, key=lambda c: (c.interlocked, c.pieces, c.area_var, c.score, c.origin))


def worker_seed(seed, k, w):
    return int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(k), int(w)]).generate_state(1, np.uint64)[0])


def warm_up(prob):
    """Compile (or load from numba's cache) every kernel before workers fork."""
    state = np.array([np.uint64(12345)], np.uint64)
    params = Params(iterations=1, split_tries=1)
    cand = level1_try(prob, 2, 0.0, params, state)
    split_worst(prob, cand, 2, params, state)
    grow_mismatch(prob, cand, 2, state)
    if prob["lattice"] == "cubic":
        for fig, lf in zip(prob["figures"], split_labels(prob, cand.labels)):
            interlocked(fig, lf, 2)


def solve(prob, params, progress=None):
    """Run the levels; returns (candidate, stats).  candidate.exact tells whether it is a dissection."""
    t0 = time.time()
    deadline = t0 + params.time_limit
    workers = params.worker_count()
    warm_up(prob)
    stats = {"levels": 0, "tries": 0, "d_evaluations": 0, "workers": workers, "seed": params.seed}
    parents = []
    # level 0: the figures may already be congruent (one piece)
    whole = evaluate(prob, np.zeros(prob["packed"]["eoff"][-1], np.int64), 1, 0.0)
    stats["lower_bound"] = max(1 if whole.exact else 2, lower_bound(prob["lattice"], prob["figures"])[0])
    if prob["lattice"] == "cubic" and whole.exact:
        whole.interlocked = False
    if whole.exact:
        return whole, _finish(stats, t0, 1)
    best_overall = whole
    pool = None
    if workers > 1:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork"),
                                   initializer=_init_worker, initargs=(prob,))

    def run_level(k, parents, insert, seed_key):
        shares = [params.restarts // workers + (1 if w < params.restarts % workers else 0) for w in range(workers)]
        jobs = [(k, parents, shares[w], worker_seed(params.seed, seed_key, w), params, deadline, w, insert)
                for w in range(workers)]
        if pool is None:
            _init_worker(prob)
            results = [_explore_task(jobs[0])]
        else:
            results = list(pool.map(_explore_task, jobs))
        merged = [c for cands, _, _ in results for c in cands]
        stats["tries"] += sum(r[1] for r in results)
        stats["d_evaluations"] += sum(r[2] for r in results)
        if progress:
            progress(k, merged)
        return merged

    try:
        for k in range(2, params.max_pieces + 1):
            if time.time() > deadline:
                break
            stats["levels"] = k - 1
            merged = run_level(k, parents, True, k)
            found = best_exact(merged)
            if found is not None:
                if params.descend:
                    found = descend(prob, params, merged, found, run_level, deadline, stats, stats["lower_bound"])
                return found, _finish(stats, t0, found.pieces)
            parents = select(merged, params.kept_count(prob["lattice"]), prob["packed"]["eoff"])
            if parents and (best_overall is None or closeness(parents[0]) <= closeness(best_overall)):
                best_overall = parents[0]
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return best_overall, _finish(stats, t0, None)


def joined_pairs(prob, cand, lam):
    """Every candidate with one piece fewer made by joining two pieces of cand that touch in
    figure 0 (the union, connected there, keeps the smaller id; higher ids move down)."""
    nb = prob["figures"][0]["neighbours"]
    k = cand.pieces
    l0 = split_labels(prob, cand.labels)[0]
    ok = nb >= 0
    a, b = np.repeat(l0, nb.shape[1])[ok.ravel()], l0[nb[ok]]
    touch = (a >= 0) & (b >= 0) & (a != b)
    out = []
    for pair in np.unique(np.minimum(a[touch], b[touch]) * k + np.maximum(a[touch], b[touch])).tolist():
        i, j = divmod(pair, k)
        trial = cand.labels.copy()
        trial[trial == j] = i
        trial[trial > j] -= 1
        out.append(evaluate(prob, trial, k - 1, lam))
    return out


def descend(prob, params, level, found, run_level, deadline, stats, floor=2):
    """After the first exact level: look for an exact solution with one piece fewer by joining
    two touching pieces of the level's kept candidates (`joined_pairs`, exact ones first)
    and refining the best joined ones (a level that inserts nothing, `explore` with
    insert=False); repeated while it succeeds and time is left.  Returns the best exact.

    Why: the levels only ever add a cluster, and a k-piece solution often has two pieces
    whose union is nearly (sometimes exactly) congruent in both figures: a (k-1)-piece
    candidate as close to exact as the best of level k-1, but in another basin."""
    keep = params.kept_count(prob["lattice"])
    eoff = prob["packed"]["eoff"]
    # one piece is possible only for congruent figures, which solve tests before level 1; `floor`
    # is the lower bound of bounds.py: no dissection has fewer pieces
    while found.pieces > max(2, floor) and time.time() < deadline:
        k = found.pieces - 1
        lam = level_lambda(params, k)
        sources = select([c for c in level if c.pieces == k + 1], keep, eoff)
        joined = [c for src in sources for c in joined_pairs(prob, src, lam)]
        for c in joined:
            if c.exact and prob["lattice"] == "cubic":
                c.interlocked = is_interlocked(prob, c)
        better = best_exact(joined)
        if better is None or (better.interlocked and not found.interlocked):
            level = run_level(k, select(joined, keep, eoff), False, 1000 + k)
            better = best_exact(level)
        else:
            level = joined
        if better is None or (better.interlocked and not found.interlocked):
            break
        found = better
        stats["joined"] = stats.get("joined", 0) + 1
    return found


def closeness(cand):
    """How near a non-exact candidate is to a dissection (for the best one reported on failure)."""
    return (cand.split > 0, cand.matching)


def _finish(stats, t0, k):
    stats["seconds"] = round(time.time() - t0, 3)
    stats["pieces"] = k
    return stats
