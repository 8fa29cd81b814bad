"""Closure pruning for the near-exact pass of the tree search (beyond the paper).

An exact dissection's pieces close: each piece's edge vectors, the targets' under the pieces' angles,
sum to zero.  Near the leaves eq. 3 fixes the angles, so a node's pieces have known closure gaps
(optimize.closure_gaps_of), and the intervals still to come must fill them.  Where every piece is made
and eq. 3's rows fix every angle, the test is exact up to tolerances: each unplaced constraint's intervals
form a chain through the pieces whose vectors follow from the angles (_chains), the chain must end
reconstructing the constraint's other member, and some choice of one chain per constraint must close every
piece (_closing_choice).  Elsewhere only lengths are used (_coverable).  The 15° pass does not use it: an
approximate answer need not close with the targets' lengths.

Tolerances, in units of h: an exact answer's objective is below search.EXACT (`exact`), so its edges differ
from the targets by Σ|e − t|² < 10·exact (λ = 0.01) and its angles err by less than exact; eq. 3's
angles at the node are off by about its bound.  CLOSURE_TOL covers the rest (snapped interval ends).
Pieces mirrored between arrangements and more than two shapes get the length test only.
"""
import functools
import itertools
import math

import numpy as np

from host.dissect.approx.optimize import closure_gaps_of, interval_chord, orientation_angles_of

CLOSURE_TOL = 1.0
MAX_CHOICES = 200_000  # chain combinations tried before the test gives up (and keeps the node)


def closure_possible(problem, node, thr, exact, eq3=None):
    """Whether the intervals still to come can close every piece of a node whose eq. 3 bound is at
    most thr, as the pieces of a dissection whose objective is below `exact` (search.EXACT) close.
    eq3: the node's orientation_angles_of(…, above=thr) when already known."""
    lb, theta, G = eq3 or orientation_angles_of(problem, node, above=thr)
    if theta is None:
        return True
    gaps, total, determined = closure_gaps_of(problem, node, theta, G)
    eps = 2.0 * (lb + exact)  # angle error of a piece angle, radians
    tol = CLOSURE_TOL + eps * total
    room = problem["S"] - len(node["betas"])
    later = problem["order"][node["depth"]:]
    counts = [_counts(problem, c, room) for c in later]
    slack = [_slack(problem, c, exact) for c in later]
    # the chains turn with the angles of the pieces they pass through, so they need every angle: where G
    # leaves some free (exact_pair(6, 1) at depth 5: three pieces' common turn, 255° off the answer's; exact_pair(3, 0)
    # at depth 2) eq. 3's θ is one of many and its chains pruned the exact answer.  Gaps that do not turn with a
    # free angle are still known, and the length test uses them
    known = determined and not np.isnan(gaps).any() and len(node["pieces"]) == problem["K"]
    if known and problem["A"] == 2 and not problem["allow_flip"]:
        # siblings mostly share their angles: the chains are kept per angles and eps rounded to 1e-4 rad
        cache = problem.setdefault("_chain_cache", {})
        if len(cache) > 20000:
            cache.clear()
        lists = []
        near = np.round(theta, 4)  # chain vectors move by 1e-4 × their length: far inside the tolerances
        for c, n, sl in zip(later, counts, slack):
            key = (c, tuple(n), round(eps, 4), tuple(near))
            if key not in cache:
                cache[key] = _chains(problem, c, near, n, round(eps, 4) + 1e-4, sl)
            lists.append(cache[key])
        return _closing_choice(gaps, tol, lists, room)
    lengths = [(_chord_length(problem, c), sl) for c, sl in zip(later, slack)]
    return _coverable(tuple(float(g) for g in np.abs(gaps)), tuple(float(t) for t in tol), lengths, counts, room, not known)


def _counts(problem, c, room):
    """The interval counts constraint c's chain may have: 1, 3, … for a pair on two shapes, 2, 4, … on
    one (up to max_chain and the node's room), a group's fixed count."""
    con = problem["constraints"][c]
    if con["n_beta"]:
        return [con["n_beta"]]
    one_shape = len({problem["intervals"][m]["shape"] for m in con["members"]}) == 1
    return list(range(2 if one_shape else 1, min(problem["max_chain"], room) + 1, 2))


def _slack(problem, c, exact):
    """How far an exact answer's net vector of one of c's intervals may lie from its targets': the
    members' net vectors differ by at most √len·Q̄ (Cauchy–Schwarz), and E from the targets by
    √(len·10·exact)."""
    con = problem["constraints"][c]
    return math.sqrt(con["len"]) * (con["q"] + math.sqrt(10 * exact))


def _chord_length(problem, c):
    """The mean net length of c's members."""
    return float(np.mean([abs(interval_chord(problem, m)[0]) for m in problem["constraints"][c]["members"]]))


@functools.lru_cache(maxsize=None)
def _sequences(K, c):
    """Every sequence of c pieces in which neighbours differ (an interval is never adjacent to one of
    its own piece's: model._placements)."""
    seqs = [s for s in itertools.product(range(K), repeat=c) if all(a != b for a, b in zip(s, s[1:]))]
    return np.array(seqs, int).reshape(len(seqs), c)


def _chains(problem, c, theta, counts, eps, slack):
    """Constraint c's possible chains for piece angles θ: (interval counts (n,), per-piece net vectors
    in arrangement 0's frame as complex numbers (n, K), per-piece slack (n, K)), those whose last
    interval reconstructs c's other member.

    The first interval reconstructs the root I (shape a): in its own arrangement its vector is I's
    net vector v; each next one is adjacent to the previous in the other arrangement (the vector
    negated there); piece k turns by θ_k from arrangement 0 into 1."""
    con = problem["constraints"][c]
    root = con["I"]
    other = [m for m in con["members"] if m != root][0]
    a = problem["intervals"][root]["shape"]
    v = interval_chord(problem, root)[0]
    w = interval_chord(problem, other)[0]
    K = len(theta)
    theta = np.asarray(theta, float)
    out = []
    for n in counts:
        seq = _sequences(K, n)
        th = theta[seq]
        rho = np.empty(seq.shape)
        rho[:, 0] = -th[:, 0] if a == 1 else 0.0
        alpha = 1 - a  # the arrangement in which interval i meets the next (or, last, reconstructs the other member)
        sigma = rho[:, 0] + (th[:, 0] if alpha == 1 else 0.0)
        for i in range(1, n):
            rho[:, i] = sigma + math.pi - (th[:, i] if alpha == 1 else 0.0)
            alpha = 1 - alpha
            sigma = rho[:, i] + (th[:, i] if alpha == 1 else 0.0)
        ok = np.abs(v * np.exp(1j * sigma) - w) <= 2 * slack + (n + 1) * eps * abs(v)
        if not ok.any():
            continue
        seq, z = seq[ok], v * np.exp(1j * rho[ok])
        rows = np.arange(len(seq))
        V = np.zeros((len(seq), K), complex)
        S = np.zeros((len(seq), K))
        for i in range(n):
            V[rows, seq[:, i]] += z[:, i]  # one entry per row: no repeated index within a call
            S[rows, seq[:, i]] += slack + (i + 1) * eps * abs(v)
        out.append((np.full(len(seq), n), V, S))
    if not out:
        return np.zeros(0, int), np.zeros((0, K), complex), np.zeros((0, K))
    return tuple(np.concatenate(x) for x in zip(*out))


def _closing_choice(gaps, tol, lists, room):
    """Whether one chain per constraint (lists: _chains' results) closes every piece (gaps: complex,
    per piece) within tolerance and the interval budget.  The last two constraints' chains are checked
    together (numpy), the others one combination at a time; past MAX_CHOICES combinations the node is
    kept."""
    if any(len(ns) == 0 for ns, _, _ in lists):
        return False
    if not lists:
        return bool(np.all(np.abs(gaps) <= tol))
    lists = sorted(lists, key=lambda l: len(l[0]))
    if math.prod(len(ns) for ns, _, _ in lists) > MAX_CHOICES:
        return True
    head, tail = lists[:-2], lists[-2:]
    tn, tV, tS = tail[-1]
    if len(tail) == 2:  # the tail's combinations as one list
        an, aV, aS = tail[0]
        tn = (an[:, None] + tn[None, :]).ravel()
        tV = (aV[:, None] + tV[None, :]).reshape(-1, len(gaps))
        tS = (aS[:, None] + tS[None, :]).reshape(-1, len(gaps))
    for pick in itertools.product(*[range(len(ns)) for ns, _, _ in head]):
        used = sum(int(head[j][0][i]) for j, i in enumerate(pick))
        res = gaps + sum(head[j][1][i] for j, i in enumerate(pick))
        sl = tol + sum(head[j][2][i] for j, i in enumerate(pick))
        if np.any(np.all(np.abs(res + tV) <= sl + tS, axis=1) & (used + tn <= room)):
            return True
    return False


def _coverable(gaps, tols, chords, counts, room, sink):
    """Lengths only: whether interval counts n_j ∈ counts[j] (Σ ≤ room) can be dealt out to the pieces
    so that each piece's gap length is reachable with the chords (length, slack) it receives — vectors
    of lengths l_1…l_n sum to any length from max(0, 2·max l − Σl) to Σl.  NaN gaps and, with
    `sink` (pieces undetermined or still to be made), leftover intervals take any."""
    order = tuple(sorted((k for k, g in enumerate(gaps) if not math.isnan(g)), key=lambda k: -gaps[k]))
    sink = sink or len(order) < len(gaps)
    most = min(room, sum(max(c) for c in counts)) if counts else 0
    if sum(gaps[k] > tols[k] for k in order) > most:
        return False  # each open piece needs an interval of its own
    takes = []  # (intervals taken of each constraint, least and largest net length)
    for take in itertools.product(*[range(max(c) + 1) for c in counts]):
        hi = sum(t * (ch + sl) for t, (ch, sl) in zip(take, chords))
        longest = max([ch - sl for t, (ch, sl) in zip(take, chords) if t], default=0.0)
        takes.append((take, max(0.0, 2 * longest - hi), hi))

    @functools.lru_cache(maxsize=None)
    def deal(i, left):
        if i == len(order):
            return sink or not any(left)
        k = order[i]
        return any(lo - tols[k] <= gaps[k] <= hi + tols[k] and all(t <= x for t, x in zip(take, left))
                   and deal(i + 1, tuple(x - t for x, t in zip(left, take))) for take, lo, hi in takes)

    return any(sum(ns) <= room and deal(0, ns) for ns in itertools.product(*counts))
