"""§5.1: candidate boundary intervals, shape incompatibility Q̄ and the partition into corresponding pairs.

Boundaries are uniform segments; an interval is (shape, start, length) in segments.  Two
intervals can correspond only with the same number of segments (they share one edge
vector sequence E of their connection constraint).  Q̄(I, Ĩ) = min_θ ||I - Q(Ĩ)||, with
Q(x) = R(θ)x on different shapes and Q(x) = -Rev(R(θ)x) on the same shape; with
`allow_flip` the mirrored forms (a piece flipped between arrangements adds one mirror
M_x and one reversal) are tried too and the better one is kept with its `mirror` flag.
The minimum over θ is closed-form with complex numbers:
min_θ Σ|a - e^{iθ}b|² = Σ|a|² + Σ|b|² - 2|Σ a·conj(b)|.
"""
import heapq
import itertools
import math
import time

import numpy as np
from scipy.optimize import minimize

from host.dissect.approx.shapes import arc_lengths, corner_indices, grid_edges, points_at, polygon_edge_lengths


def edge_vectors(points):
    return np.roll(points, -1, axis=0) - points


def _window_sum(x, L):
    """x cyclic, returns s[i] = sum x[i..i+L-1]."""
    n = len(x)
    ext = np.tile(x, L // n + 2)
    c = np.concatenate([[0], np.cumsum(ext)])
    return c[L:L + n] - c[:n]


def _cross_sums(a, b, L, reverse):
    """C[s, t] = Σ_j a[s+j] conj(bb[t, j]) where bb is b's window at t, reversed (last first) if `reverse`."""
    na, nb = len(a), len(b)
    s = np.arange(na)[:, None]
    t = np.arange(nb)[None, :]
    C = np.zeros((na, nb), complex)
    for j in range(L):
        bj = (t + (L - 1 - j)) % nb if reverse else (t + j) % nb
        C += a[(s + j) % na] * np.conj(b[bj])
    return C


def _q_bar(norms, cross):
    """min_θ Σ|a - e^{iθ}b|² = Σ|a|² + Σ|b|² - 2|Σ a·conj(b)|, square-rooted: `norms` the first two sums."""
    return np.sqrt(np.maximum(norms - 2 * np.abs(cross), 0))


def incompatibility_tables(edges, lengths, allow_flip=False):
    """Q̄ for every pair of candidate intervals of equal length.

    edges: list of (n_a, 2) edge-vector arrays per shape.  lengths: iterable of interval lengths.
    Returns {L: {(sa, sb): (Q, mirror, theta)}}: (n_a, n_b) arrays of Q̄, the mirror choice and the best θ."""
    z = [e[:, 0] + 1j * e[:, 1] for e in edges]
    tables = {}
    for L in lengths:
        per = {}
        sq = [_window_sum(np.abs(zz) ** 2, L) for zz in z]
        for sa in range(len(z)):
            for sb in range(sa, len(z)):
                same = sa == sb
                # non-mirrored: different shapes R(θ)b; same shape -Rev(R(θ)b) (the minus drops out of |.|)
                C = _cross_sums(z[sa], z[sb], L, reverse=same)
                base = sq[sa][:, None] + sq[sb][None, :]
                Q = _q_bar(base, C)
                mirror = np.zeros_like(Q, bool)
                theta = np.angle(C)
                if allow_flip:
                    # mirrored: M_x b = -conj(b); the flip also toggles the reversal
                    Cm = _cross_sums(z[sa], -np.conj(z[sb]), L, reverse=not same)
                    Qm = _q_bar(base, Cm)
                    mirror = Qm < Q - 1e-12
                    Q = np.where(mirror, Qm, Q)
                    theta = np.where(mirror, np.angle(Cm), theta)
                per[(sa, sb)] = (Q, mirror, theta)
        tables[L] = per
    return tables


def boundary_features(edges):
    """Per shape, a boolean array over sample points: True where the boundary has a corner
    (shapes.corner_indices on the resampled boundary; sample i is where edge i starts)."""
    out = []
    for e in edges:
        f = np.zeros(len(e), bool)
        f[corner_indices(np.cumsum(e, axis=0) - e[0])] = True
        out.append(np.roll(f, 1))  # cumsum point i is the end of edge i, i.e. sample i+1
    return out


def polygon_ends(edges, tol=0.1, halvings=1):
    """Where an interval of a straight-edged polygon may end: per shape a boolean array over sample
    points, True at corners and at whole-segment distances from a corner along its edges that equal an
    edge, an edge halved up to `halvings` times (a half; with 2 a quarter too) or the difference of two
    edges (of any shape; with edges off the segment grid, shapes.grid_edges, the grid edges' counts),
    and at the middle of every edge off that grid; None unless every shape is a straight-edged polygon
    (shapes.straight_edged).

    Why: on polygons every pairing of straight intervals has Q̄ = 0, so the §5.1 search meets
    combinatorially many ties and its node limit runs out before the true partition (the right
    triangle 8, 6, 10 ↔ 4 × 6: not among 362 partitions of a 200 000-node search); an exact dissection
    of polygons cuts their edges at such lengths (that pair: every cut at a half edge).  A quarter is a
    half of a half: a second cut into a piece that a first cut made half an edge long (the equilateral
    triangle ↔ 2 × √3/2 in three pieces: the top corner's halves, turned about the sides' middles, meet
    the rectangle's top a quarter of the way along), so it needs three pieces (dissect.py, halvings), and edges
    whose lengths are in ratio (shapes.grid_edges): on construct.py's straight triangles (K = 3) quarters of their
    edges within `tol` of a sample put an end at every sample, and the first screen's §5.1 searches took 7.7
    instead of 4.7 s."""
    polys = [np.cumsum(e, axis=0) - e[0] for e in edges]
    runs = polygon_edge_lengths(polys)
    if runs is None:
        return None
    corners = [np.sort((corner_indices(p) + 1) % len(p)) for p in polys]  # cumsum point i is sample i+1
    arcs = [[(cs[(i + 1) % len(cs)] - c) % len(p) or len(p) for i, c in enumerate(cs)] for cs, p in zip(corners, polys)]
    lengths = [[float(np.linalg.norm(e[(c + np.arange(r)) % len(e)], axis=1).sum()) for c, r in zip(cs, rs)]
               for e, cs, rs in zip(edges, corners, arcs)]
    grid = grid_edges(np.concatenate(lengths))
    off = np.zeros(sum(len(r) for r in arcs), bool) if grid is None else ~grid
    if off.any():
        # edges off the grid have even counts (dissect.even_off_grid), which moved the segment length: the grid
        # edges' lengths are whole in their counts, no longer in units of it
        runs = np.concatenate(arcs).astype(float)[~off]
        tol = 0.0
    if grid is None:
        halvings = 1  # no lengths in ratio (construct.py's straight triangles): a quarter is whole only by chance
    d = np.concatenate([runs] + [runs / 2 ** j for j in range(1, halvings + 1)] + [np.abs(runs[:, None] - runs[None, :]).ravel()])
    marks = np.unique(np.round(d[(np.abs(d - np.round(d)) <= tol + 1e-9) & (d >= 0.5)]).astype(int))
    out, k = [], 0
    for p, cs, rs in zip(polys, corners, arcs):
        n = len(p)
        f = np.zeros(n, bool)
        f[cs] = True
        for c, run in zip(cs, rs):
            for m in marks[marks < run]:
                f[(c + m) % n] = True
                f[(c + run - m) % n] = True
            if off[k] and run % 2 == 0:
                f[(c + run // 2) % n] = True  # the middle of an edge off the grid (dissect.even_off_grid)
            k += 1
        out.append(f)
    return out


def loose_ends(features, sa, s, sb, t, L, reversed_):
    """How many of a pair's two end correspondences have a feature on neither side.

    I's start corresponds to Ĩ's start, or to Ĩ's end when Q reverses (same shape xor mirror).
    On a straight or circular arc Q̄ does not change when an interval end slides along it, so
    Q̄ cannot say where such an end lies; the only points the shapes themselves single out are
    their corners.  An end anchored at a corner on at least one of its two shapes is fixed by the
    geometry; an end anchored on neither is one arbitrary pick out of a run of equal ones."""
    na, nb = len(features[sa]), len(features[sb])
    a0, a1 = features[sa][s % na], features[sa][(s + L) % na]
    b0, b1 = features[sb][t % nb], features[sb][(t + L) % nb]
    if reversed_:
        b0, b1 = b1, b0
    return int(not (a0 or b0)) + int(not (a1 or b1))


def partition_key(partition):
    """A partition's pairs as a set of unordered interval pairs: equal for the same partition however found."""
    return frozenset(frozenset((q[0], q[1])) for q in partition)


def _turned(a, b, tol):
    """Whether the complex sequence a is b times one unit w (the same edges, turned by w's angle)."""
    w = a[0] / b[0]
    return abs(abs(w) - 1.0) <= tol and float(np.abs(a - w * b).max()) <= tol * float(np.abs(b).max())


def rotation_shifts(edges, tol=1e-6):
    """Per shape, the sample shifts k (0 < k < n) that map its boundary onto itself turned: edge i + k is
    edge i rotated by one angle for every i (a rectangle: half its samples; a square or an equilateral
    triangle: each quarter or third)."""
    zs = [e[:, 0] + 1j * e[:, 1] for e in edges]
    return [[k for k in range(1, len(z)) if _turned(np.roll(z, -k), z, tol)] for z in zs]


def mirror_centre(edges, tol=1e-6):
    """Per shape, a c such that a reflection maps sample i to sample c - i (mod n), or None: then edge i, mirrored,
    is edge c - i - 1 reversed."""
    out = []
    for e in edges:
        z = e[:, 0] + 1j * e[:, 1]
        n = len(z)
        out.append(next((c for c in range(n) if _turned(-z[(c - 1 - np.arange(n)) % n], np.conj(z), tol)), None))
    return out


def symmetric_key(partition, shifts, n, mirrors=None):
    """partition_key of the partition's first image, in a fixed order, under the turns of every shape onto
    itself (`rotation_shifts`, `n` samples per shape) and, when every shape has a mirror line (`mirror_centre`),
    under mirroring all shapes at once: equal for partitions that the shapes' symmetries map onto each other,
    whose dissections are the same pieces, turned (or all mirrored) in an arrangement.

    Why: the §5.1 search ranks each such image separately; the equilateral triangle ↔ 2 × √3/2 (K = 3) has the
    true partition at 68th, 78th and 80th of the hinge ranking's 512 (dissect.HINGE_CREDIT), behind 70 partitions
    of one lower cost that are the turns of a few."""
    flips = [False] + ([True] if mirrors is not None and all(c is not None for c in mirrors) else [])

    def image(flip, turn):
        return tuple(sorted(tuple(sorted((a, (((mirrors[a] - i - L) if flip else i) + turn[a]) % n[a], L)
                                         for a, i, L in (q[0], q[1])))
                            for q in partition))

    images = (image(flip, turn) for flip in flips for turn in itertools.product(*[[0] + list(k) for k in shifts]))
    return frozenset(frozenset(pair) for pair in min(images))


def is_hinge(sa, s, sb, t, L, n, corners):
    """Whether a pair (not mirrored) is two adjacent intervals of one shape that meet at no corner
    (`corners`: shape sa's boundary_features): the piece turns half a turn about the middle of the
    edge they make, the move classic polygon dissections are made of (Frederickson's hinged
    dissections).  Two intervals meeting at a corner (a turn about the corner) do not count: with
    them the isosceles triangle ↔ 4 × 1's true partition ranked 142nd (dissect.HINGE_CREDIT), without
    them 11th."""
    if sa != sb:
        return False
    if t == (s + L) % n:
        return not corners[t]
    return s == (t + L) % n and not corners[s]


def _overlaps(sa, s, L, sb, t, Lb, n):
    if sa != sb:
        return False
    a = set((s + j) % n for j in range(L))
    return any((t + j) % n in a for j in range(Lb))


def candidate_pairs(edges, lmin, lmax, h, allow_flip=False, cutoff=0.6, suppress=2, max_angle=math.radians(15),
                    end_cost=0.025, polygon_ends_only=True, hinge_credit=0.0, halvings=1):
    """All candidate correspondences with normalised incompatibility ≤ cutoff.

    The normalisation divides Q̄ by the RMS length of the two intervals' edge vectors
    (h·sqrt(2L)): a relative mismatch, so one cutoff serves every interval length.
    Returns {(shape, start, L): [(Q̄, (shape2, start2), mirror, bias), ...]} sorted by
    Q̄ + h·bias, where bias = end_cost·loose - hinge_credit·hinge (units of h): `loose` the
    pair's ends anchored at no corner (`loose_ends`), so that among partners of (nearly) equal Q̄
    the ones whose ends sit at corners come first and survive the near-duplicate suppression;
    `hinge` whether the pair is a hinge (`is_hinge`)."""
    n = [len(e) for e in edges]
    features = boundary_features(edges)
    ends = polygon_ends(edges, halvings=halvings) if polygon_ends_only else None
    tables = incompatibility_tables(edges, range(lmin, lmax + 1), allow_flip)
    cands = {}
    z = [e[:, 0] + 1j * e[:, 1] for e in edges]
    for L, per in tables.items():
        for (sa, sb), (Q, mirror, _) in per.items():
            rel = Q / (h * np.sqrt(2 * L))
            idx = np.argwhere(rel <= cutoff)
            if ends is not None and len(idx):
                fa, fb = ends[sa], ends[sb]
                idx = idx[fa[idx[:, 0]] & fa[(idx[:, 0] + L) % n[sa]] & fb[idx[:, 1]] & fb[(idx[:, 1] + L) % n[sb]]]
            if len(idx) == 0:
                continue
            # the angle test of pruning applied to the pair alone: I and Q(Ĩ) share E, so each edge's
            # angular error is at least half their angle difference; a pair whose bound exceeds the
            # pruning threshold can never be part of a solution that passes it
            S, Tt = idx[:, 0], idx[:, 1]
            j = np.arange(L)
            a = z[sa][(S[:, None] + j) % n[sa]]
            # b exactly as in the cross sums that gave θ (the same-shape minus sign is not in them)
            if sa == sb:
                b = z[sb][(Tt[:, None] + L - 1 - j) % n[sb]]
            else:
                b = z[sb][(Tt[:, None] + j) % n[sb]]
            mir = mirror[S, Tt]
            b = np.where(mir[:, None], -np.conj(b[:, ::-1]), b)
            ok = pair_angle_bound(a, b) <= max_angle
            for s, t in idx[ok]:
                s, t = int(s), int(t)
                if sa == sb and (s == t or _overlaps(sa, s, L, sb, t, L, n[sa])):
                    continue
                q, m = float(Q[s, t]), bool(mirror[s, t])
                bias = end_cost * loose_ends(features, sa, s, sb, t, L, (sa == sb) != m)
                if hinge_credit and not m and is_hinge(sa, s, sb, t, L, n[sa], features[sa]):
                    bias -= hinge_credit
                cands.setdefault((sa, s, L), []).append((q, (sb, t), m, bias))
                if sa != sb or s != t:
                    cands.setdefault((sb, t, L), []).append((q, (sa, s), m, bias))
    for key in cands:
        cands[key] = sorted(cands[key], key=lambda c: (c[0] + h * c[3], c[1], c[2]))[:64]
    # de-duplicate the same-shape pairs added twice, and keep only the best of partners that are
    # the same interval slid by a segment or two (near-duplicates would crowd out real alternatives)
    for key, v in cands.items():
        seen, out = set(), []
        for item in v:
            sb, t = item[1]
            if item[1] in seen:
                continue
            if any(sb == ob and min((t - ot) % n[sb], (ot - t) % n[sb]) <= suppress for _, (ob, ot), _, _ in out):
                continue
            seen.add(item[1])
            out.append(item)
        cands[key] = out
    return cands


def _segment_lower_bounds(cands, n, pair_cost, h):
    """Per segment, a lower bound of the share of the partition cost any pair covering it pays."""
    lb = [np.full(k, np.inf) for k in n]
    for (sa, s, L), lst in cands.items():
        if not lst:
            continue
        # a pair's cost shared by its 2L segments
        share = min(q + (pair_cost + bias) * h for q, _, _, bias in lst) / (2 * L)
        for j in range(L):
            p = (s + j) % n[sa]
            lb[sa][p] = min(lb[sa][p], share)
    return lb


def best_partitions(edges, lmin, lmax, h, max_pairs, allow_flip=False, cutoff=0.6, keep=8,
                    node_limit=60000, usable=None, pair_cost=0.05, max_partners=6, end_cost=0.025,
                    max_angle=math.radians(15), polygon_ends_only=True, hinge_credit=0.0, distinct=True, deadline=None,
                    halvings=1):
    """Partitions of all shape boundaries into corresponding pairs minimising ΣQ̄ (eq. 2).

    Enumerative branch and bound: start on shape 0 at an origin (each of the lmax segments
    before segment 0 in turn), then always extend the start of a free run (a free segment
    after a covered one) that has the fewest choices left, try its intervals and their
    partners best first,
    skip pairs above `cutoff` (poor similarity), and bound by the per-segment lower bound.
    `pair_cost` (in units of h) is added per pair: it trades ΣQ̄ against the number of
    connection constraints (a smaller search tree), and alone decides the many ties of straight
    or circular boundaries, where every pairing has Q̄ = 0; `end_cost` per pair end anchored at
    no corner (`loose_ends`) breaks the remaining ties towards partitions whose interval ends
    the shapes' corners determine; `hinge_credit` is taken off each hinge pair's cost (`is_hinge`);
    `halvings` as polygon_ends'.
    `usable(pairs)`, when given, decides which complete partitions count (model.partition_can_make).
    The search stops at `deadline` (time.monotonic()) if it is given and passed first.
    Each origin finds the best partitions again: with `distinct` each is held once among the
    `keep` best, else every find takes a place (so a partition found from `keep` origins keeps out
    all that cost more; the result then has fewer than `keep`).
    Returns up to `keep` partitions, best first: each a list of pairs
    ((sa, s, L), (sb, t, L), Q̄, mirror)."""
    n = [len(e) for e in edges]
    cands = candidate_pairs(edges, lmin, lmax, h, allow_flip, cutoff, end_cost=end_cost, max_angle=max_angle,
                            polygon_ends_only=polygon_ends_only, hinge_credit=hinge_credit, halvings=halvings)
    seg_lb = _segment_lower_bounds(cands, n, pair_cost, h)
    if any(np.isinf(x).any() for x in seg_lb):
        return []
    # coverage per shape as bytes (C-speed find and slice writes) with numpy views of the same memory (masks)
    covered = [bytearray(k) for k in n]
    cov = [np.frombuffer(c, np.bool_) for c in covered]
    best = []  # max-heap by negated cost
    held = set()  # the partitions in best
    state = {"nodes": 0, "limit": node_limit}
    pairs = []

    def bound(cost):
        rem = sum(float(lb[~cv].sum()) for lb, cv in zip(seg_lb, cov))
        return cost + rem

    def worst():
        return -best[0][0] if len(best) >= keep else np.inf

    def gaps_ok(sa):
        """Every free run of shape sa (cyclic) is long enough for an interval."""
        cv = covered[sa]
        start = cv.find(1)
        if start < 0 or cv.find(0) < 0:
            return True
        return min(map(len, filter(None, (cv[start:] + cv[:start]).split(b"\x01"))), default=lmin) >= lmin

    def free_run(sa, s, cap):
        """Free segments from s on shape sa, counted up to cap."""
        c, k = covered[sa], n[sa]
        e = s + cap
        if e <= k:
            j = c.find(1, s, e)
            return cap if j < 0 else j - s
        j = c.find(1, s)
        if j >= 0:
            return j - s
        j = c.find(1, 0, e - k)
        return cap if j < 0 else k - s + j

    def free(sa, s, L):
        return free_run(sa, s, L) == L

    def mark(sa, s, L, v):
        c, k = covered[sa], n[sa]
        fill = b"\x01" if v else b"\x00"
        e = s + L
        if L >= k:
            c[:] = fill * k
        elif e <= k:
            c[s:e] = fill * L
        else:
            c[s:] = fill * (k - s)
            c[:e - k] = fill * (e - k)

    def run_starts(origin0):
        """Where the next interval may start: shape 0's origin before anything is placed on it,
        else every free segment that follows a covered one (the start of a free run), on every
        shape with something placed; (sa, None) for a shape with nothing placed yet.  None when
        all is covered."""
        out, untouched = [], []
        for sa in range(len(n)):
            if covered[sa].find(0) < 0:
                continue
            if covered[sa].find(1) < 0:
                if sa == 0:
                    out.append((0, origin0))
                else:
                    untouched.append((sa, None))
                continue
            cv = cov[sa]
            if cv[-1] and not cv[0]:
                out.append((sa, 0))
            out.extend((sa, int(p) + 1) for p in np.flatnonzero(cv[:-1] & ~cv[1:]))
        if not out and not untouched:
            return None
        return out or untouched[:1]

    def choices_at(sa, s, cost):
        """All (length, partner) choices for an interval starting at s that fit the free run and
        whose partner is free, cheapest per covered segment first."""
        out = []
        w = worst()
        for L in range(lmin, free_run(sa, s, lmax) + 1):
            for q, (sb, t), mirror, bias in cands.get((sa, s, L), [])[:max_partners]:
                paid = q + (pair_cost + bias) * h
                if cost + paid < w and free(sb, t, L):
                    out.append((paid / (2 * L), L, q, sb, t, mirror, paid))
        out.sort()
        return out

    def rec(cost, origin0):
        state["nodes"] += 1
        if state["nodes"] % 256 == 0 and deadline is not None and time.monotonic() > deadline:
            state["limit"] = state["share"] = 0
        if state["nodes"] > state["limit"]:
            return
        starts = run_starts(origin0)
        if starts is None:
            key = partition_key(pairs) if usable is None or usable(pairs) else None
            if key is not None and not (distinct and key in held):
                # held once, the same partition does not crowd others out of `keep` (isosceles triangle ↔ 4 × 1,
                # 200 000 nodes: 512 held, 183 of them different)
                held.add(key)
                heapq.heappush(best, (-cost, len(best), list(pairs), key))
                if len(best) > keep:
                    held.discard(heapq.heappop(best)[3])
            return
        if len(pairs) >= max_pairs:
            return
        if starts[0][1] is None:
            # an unanchored shape: the interval covering its segment 0 starts within lmax before it
            sa = starts[0][0]
            options = [(sa, s, choices_at(sa, s, cost)) for s in ((-o) % n[sa] for o in range(lmax))]
        else:
            # the free run start with the fewest choices (exact cover's most-constrained-first rule):
            # a run that nothing can fill ends the branch at once instead of after the rest is tiled
            sa, s, ch = min(((sa, s, choices_at(sa, s, cost)) for sa, s in starts), key=lambda o: len(o[2]))
            options = [(sa, s, ch)]
        for sa, s, choices in options:
            for _, L, q, sb, t, mirror, paid in choices:
                c2 = cost + paid
                if c2 >= worst():
                    continue
                mark(sa, s, L, True)
                if free(sb, t, L):
                    mark(sb, t, L, True)
                    if gaps_ok(sa) and gaps_ok(sb) and bound(c2) < worst():
                        pairs.append(((sa, s, L), (sb, t, L), q, mirror))
                        rec(c2, origin0)
                        pairs.pop()
                    mark(sb, t, L, False)
                mark(sa, s, L, False)
                if state["nodes"] > state["limit"]:
                    break
    # each origin gets its share of the node budget, so a poor first origin cannot starve the others
    state["share"] = max(1, node_limit // lmax)
    for o in range(0, -lmax, -1):
        origin0 = o % n[0]
        state["nodes"] = 0
        state["limit"] = state["share"]
        rec(0.0, origin0)
    seen, out = set(), []
    for _, _, p, key in sorted(best, key=lambda e: (-e[0], e[1])):
        if key not in seen:
            seen.add(key)
            out.append(p)
    return out



FLIP_TIE = 0.05  # units of h: a pair whose other mirror choice fits this close may take either


def groups_from_pairs(partition, edges=None):
    """Two-shape partitions ((sa, s, L), (sb, t, L), Q̄, mirror) as model.py's groups: the second
    interval is -Rev(R(θ)·) of the first on the same shape, R(θ)· on the other (one more
    reversal and a mirror when `mirror`).

    With `edges` (per-shape edge vectors of the partition's samples; given with --allow-flip) a
    pair whose other mirror choice has a Q̄ within FLIP_TIE of its own marks its second member
    `either`: an interval whose turning is symmetric about its middle (an arc, a bump) matches
    its mirror image exactly as well as its reversal, so Q̄ cannot say whether a piece flips
    there (a mirrored exact pair's arcs tied at 0.068 h both ways and the tie-break chose wrong);
    the tree search then lets the member be reconstructed in either form."""
    out = []
    for ia, ib, q, mirror in partition:
        same = ia[0] == ib[0]
        either = False
        if edges is not None:
            ea, eb = (edges[x][[(st + j) % len(edges[x]) for j in range(L)]] for x, st, L in (ia, ib))
            q_own, q_other = (_pair_q(*_pair_z(ea, eb, same, m)) for m in (mirror, not mirror))
            either = abs(q_other - q_own) <= FLIP_TIE
        out.append({"members": [{"shape": ia[0], "start": ia[1], "len": ia[2], "rev": False, "mir": False},
                                {"shape": ib[0], "start": ib[1], "len": ib[2], "rev": same != bool(mirror),
                                 "mir": bool(mirror), "either": either}],
                    "q": float(q)})
    return out


def form_candidates(edges, lmin, lmax, h, cutoff=0.6, per_form=4, suppress=2, allow_flip=False):
    """Candidate members for groups of three or more shapes: for every interval X = (shape, start, L)
    and every (shape', rev, mir), the best intervals Y with min_θ ||X - N(R(θ) M_x^mir Y)|| (N = -Rev
    when rev; mir only with `allow_flip`: a member external to a piece mirrored relative to the
    root's) normalised as in candidate_pairs at most `cutoff`, best first, near-duplicates (the same
    interval slid by ≤ `suppress` segments) dropped.  Unlike two shapes, a member on another
    shape can be reversed (it is external to a dissection interval adjacent to the root's) and
    one on the same shape need not be (two adjacencies away from the root's).  The flags are their
    own inverse (M_x R(θ) = R(-θ) M_x), so Y = N(R(θ') M_x^mir X) with the same flags.
    Returns {(sa, s, L): {(sb, rev, mir): [(Q̄, t), …]}}."""
    z = [e[:, 0] + 1j * e[:, 1] for e in edges]
    n = [len(e) for e in edges]
    out = {}
    for L in range(lmin, lmax + 1):
        sq = [_window_sum(np.abs(zz) ** 2, L) for zz in z]
        for sa in range(len(z)):
            for sb in range(len(z)):
                for rev, mir in itertools.product((False, True), (False, True) if allow_flip else (False,)):
                    C = _cross_sums(z[sa], -np.conj(z[sb]) if mir else z[sb], L, reverse=rev)
                    Q = np.sqrt(np.maximum(sq[sa][:, None] + sq[sb][None, :] - 2 * np.abs(C), 0))
                    rel = Q / (h * np.sqrt(2 * L))
                    for s_ in range(n[sa]):
                        picked = []
                        for t in np.argsort(Q[s_]):
                            t = int(t)
                            if rel[s_, t] > cutoff or len(picked) >= per_form:
                                break
                            if sa == sb and (s_ == t or _overlaps(sa, s_, L, sb, t, L, n[sa])):
                                continue
                            if any(min((t - u) % n[sb], (u - t) % n[sb]) <= suppress for _, u in picked):
                                continue
                            picked.append((float(Q[s_, t]), t))
                        if picked:
                            out.setdefault((sa, s_, L), {})[(sb, rev, mir)] = picked
    return out


def group_templates(A, max_beta=3):
    """The members of tree-shaped groups (model.py) whose dissection intervals form a path
    β_1 … β_n, n ≤ max_beta: β_i is adjacent to β_i+1 in arrangement x_i (x_i ≠ x_i+1, one
    connection per arrangement) and external in all others, reversed when i is even.  Each
    template is a sorted tuple of (shape, reversed) per member; paths cover every group of up
    to three β's (a tree with four or more could branch, and is not generated)."""
    out = set()
    for n_beta in range(1, max_beta + 1):
        for xs in itertools.product(range(A), repeat=n_beta - 1):
            if any(a == b for a, b in zip(xs, xs[1:])):
                continue
            members = []
            for i in range(n_beta):
                used = {xs[j] for j in (i - 1, i) if 0 <= j < len(xs)}
                members += [(a, i % 2 == 1) for a in range(A) if a not in used]
            out.add(tuple(sorted(members)))
    return sorted(out, key=lambda t: (len(t), t))


def group_options(cands, root, templates):
    """Groups with root interval `root` = (sa, s, L), cheapest first, as (cost, members): each
    template with the root in each of its members on shape sa, the others' reversal relative
    to the root's, each filled from the root's best candidates of that (shape, reversal) — and,
    where form_candidates offers mirrored ones, of (shape, the other reversal, mirrored): a flip
    reverses a piece's boundary.  Members are (shape, start, L, rev, mir, either)."""
    sa, s, L = root
    cand = cands.get(root, {})
    out, seen = [], set()
    for tpl in templates:
        roles = {r for a, r in tpl if a == sa}
        for root_rev in roles:
            rest = list(tpl)
            rest.remove((sa, root_rev))
            per_member = []
            for a, r in rest:
                r = r != root_rev
                plain = cand.get((a, r, False), [])
                q_mirror = {t: q for q, t in cand.get((a, not r, True), [])}
                # a member that fits about as well either way (groups_from_pairs' FLIP_TIE) may take either form
                opts = [(q, (a, t, L, r, False, t in q_mirror and abs(q_mirror[t] - q) <= FLIP_TIE)) for q, t in plain]
                tied = {m[1] for _, m in opts if m[5]}
                opts += [(q, (a, t, L, not r, True, False)) for t, q in q_mirror.items() if t not in tied]
                per_member.append(opts)
            for combo in itertools.product(*per_member):
                ms = [(sa, s, L, False, False, False)] + [m for _, m in combo]
                key = frozenset(m[:4] for m in ms)
                if len(key) < len(ms) or key in seen:
                    continue
                seen.add(key)
                out.append((sum(q for q, _ in combo), ms))
    out.sort(key=lambda o: o[0])
    return out


def best_group_partitions(edges, lmin, lmax, h, max_groups, keep=4, cutoff=0.6, node_limit=20000,
                          group_cost=0.05, max_options=12, pool=400, allow_flip=False):
    """Partitions of all boundaries of three or more shapes into corresponding groups minimising
    Σ cost, a group's cost being Σ Q̄ of each member against its root (eq. 2 for groups).

    A branch and bound like best_partitions': extend the most constrained gap (next_start), try
    the intervals there as roots of their cheapest `max_options` groups (of the best `pool`)
    whose members are all free.  `group_cost` (units of h, per member but the root) breaks the
    ties of straight boundaries towards fewer groups, and as much per mirrored member
    (`allow_flip`) towards no flips.  Returns up to `keep`
    partitions, best first, each a list of groups {"members": [{"shape", "start", "len", "rev",
    "mir", "either"}], "q": cost}."""
    A = len(edges)
    n = [len(e) for e in edges]
    cands = form_candidates(edges, lmin, lmax, h, cutoff, allow_flip=allow_flip)
    templates = group_templates(A)
    covered = [0] * A  # bit masks of covered segments per shape
    best, chosen = [], []
    state = {"nodes": 0, "limit": node_limit, "found": 0}

    def worst():
        return -best[0][0] if len(best) >= keep else np.inf

    def mask(a, t, L):
        m = ((1 << L) - 1) << t
        return (m | (m >> n[a])) & ((1 << n[a]) - 1)

    def gaps(a):
        """(start, length) of the uncovered runs of a shape that has covered segments."""
        cv = covered[a]
        k = n[a]
        first = (cv & -cv).bit_length() - 1
        out, run = [], 0
        for i in range(1, k + 1):
            p = (first + i) % k
            if (cv >> p) & 1:
                if run:
                    out.append(((p - run) % k, run))
                run = 0
            else:
                run += 1
        return out

    def gaps_ok(a):
        return not covered[a] or all(g >= lmin for _, g in gaps(a))

    def next_start(origin0):
        """The next interval's start and its gap length: the smallest gap of any shape (the most
        constrained: a gap shorter than 2·lmin takes exactly one interval), shape 0's origin at
        first, a shape with nothing covered last (start None: any offset)."""
        if not any(covered):
            return 0, origin0, n[0]
        runs = [(g, a, st) for a in range(A) if covered[a] for st, g in gaps(a)]
        if runs:
            g, a, st = min(runs)
            return a, st, g
        for a in range(A):
            if not covered[a]:
                return a, None, n[a]
        return None, None, 0

    cache = {}

    def options(a, s, L):
        """The root's cheapest groups whose members do not overlap, with their masks per shape."""
        if (a, s, L) not in cache:
            opts = []
            for q, ms in group_options(cands, (a, s, L), templates)[:pool]:
                masks = [0] * A
                ok = True
                for x, t, L_, *_ in ms:
                    m = mask(x, t, L_)
                    ok = ok and not masks[x] & m
                    masks[x] |= m
                if ok:
                    # a mirrored member costs as much as one more member: smooth intervals with a
                    # symmetric turning (arcs, bumps) match their mirror image and their reversal
                    # alike, and a flip nobody needs makes a piece one-sided for nothing
                    flips = sum(1 for m in ms if m[4])
                    opts.append((q + group_cost * h * (len(ms) - 1 + flips), ms, masks))
            cache[(a, s, L)] = opts
        return cache[(a, s, L)]

    def rec(cost, origin0):
        state["nodes"] += 1
        if state["nodes"] > state["limit"]:
            return
        a, p, gap = next_start(origin0)
        if a is None:
            state["found"] += 1
            heapq.heappush(best, (-cost, state["found"], list(chosen)))
            if len(best) > keep:
                heapq.heappop(best)
            return
        if len(chosen) >= max_groups:
            return
        starts = [(-o) % n[a] for o in range(lmax)] if p is None else [p]
        for s in starts:
            opts = []
            for L in range(lmin, min(lmax, gap) + 1):
                if L != gap and gap - L < lmin:
                    continue  # the rest of the gap could take no interval
                if not covered[a] & mask(a, s, L):
                    # the cheapest groups that still fit: a fixed cut of the pool would leave the
                    # last gaps with no group whose members all land on free segments
                    fit = (o for o in options(a, s, L) if not any(covered[x] & o[2][x] for x in range(A)))
                    opts += itertools.islice(fit, max_options)
            opts.sort(key=lambda o: o[0] / (len(o[1]) * o[1][0][2]))  # cheapest per covered segment first
            for q, ms, masks in opts:
                if cost + q >= worst() or any(covered[x] & masks[x] for x in range(A)):
                    continue
                for x in range(A):
                    covered[x] |= masks[x]
                if all(gaps_ok(x) for x in range(A) if masks[x]):
                    chosen.append((q, ms))
                    rec(cost + q, origin0)
                    chosen.pop()
                for x in range(A):
                    covered[x] &= ~masks[x]
                if state["nodes"] > state["limit"]:
                    return

    share = max(1, node_limit // lmax)
    for o in range(0, -lmax, -1):
        state["nodes"], state["limit"] = 0, share
        rec(0.0, o % n[0])
    seen, res = set(), []
    for c, _, part in sorted(((-c, i, p) for c, i, p in best), key=lambda r: (r[0], r[1])):
        key = frozenset(frozenset(ms) for _, ms in part)
        if key in seen:
            continue
        seen.add(key)
        res.append([{"members": [{"shape": x, "start": t, "len": L, "rev": r, "mir": mi, "either": ei}
                                 for x, t, L, r, mi, ei in ms],
                     "q": q} for q, ms in part])
    return res


def _pair_z(ea, eb, same, mirror):
    """The pair's edge sequences as complex numbers, the second aligned with the first so that
    a ≈ e^{iθ}·b: reversed for a pair on one shape, mirrored (-conj, reversed) for a flipped piece."""
    za = ea[:, 0] + 1j * ea[:, 1]
    zb = eb[:, 0] + 1j * eb[:, 1]
    if same:
        zb = zb[::-1]
    if mirror:
        zb = -np.conj(zb[::-1])
    return za, zb


def _pair_q(za, zb):
    """Q̄ of two aligned equal-length edge sequences."""
    return float(_q_bar(np.sum(np.abs(za) ** 2) + np.sum(np.abs(zb) ** 2), np.sum(za * np.conj(zb))))


def pair_angle_bound(za, zb):
    """The pruning test's bound for the pair alone: I and Q(Ĩ) share their dissection edges, so the
    max angular error is at least half of min_θ max_j |d_j| = (max d - min d) / 2, d_j the edge-angle
    differences.  Rows of 2-D arrays are pairs of their own."""
    d = np.angle(za * np.conj(zb))
    d = np.angle(np.exp(1j * (d - np.angle(np.sum(np.exp(1j * d), axis=-1, keepdims=True)))))  # centred: no wrap at ±π
    return (d.max(axis=-1) - d.min(axis=-1)) / 4


CAP_WEIGHT = 100.0  # ΣQ̄ (units of h) per radian of a pair's angle bound above snap_ends' cap


def snap_ends(outlines, positions, partition, h, reach=0.6, steps=13, sweeps=4):
    """Interval ends of a two-shape partition moved off the sample grid to where ΣQ̄ is least.

    The grid puts interval ends at samples; an exact dissection's junctions where the outline does
    not turn (no corner to put a sample on) fall anywhere inside a segment, and a true pair whose
    ends miss them by up to h/2 mismatches as much as a wrong pairing (exact_pair K = 3 seeds 2, 4:
    ΣQ̄ 0.48–0.50 h on the best partitions).  Coordinate descent first: each end in turn tries
    `steps` positions within ±reach·h of its sample, keeping the one that lowers the Q̄ of the
    pairs its two intervals belong to; then Powell's method on all ends together, within the same
    bounds.  Both penalise (CAP_WEIGHT) a pair's angle bound above the largest of the partition's
    pairs on the grid.  The samples inside an interval then stretch with its
    moved ends (samples on outline vertices that its pair maps onto vertices — their common corners —
    stay), so every interval keeps its segment count and indices.
    positions: per shape the arc position of every sample.  Returns (positions, partition with
    the pairs' Q̄ recomputed)."""
    n = [len(p) for p in positions]
    cum = [arc_lengths(np.asarray(o, float)) for o in outlines]
    per = [float(c[-1]) for c in cum]
    pos = [np.asarray(p, float) for p in positions]
    # samples on outline vertices (corners) never move
    on_vertex = [np.array([np.min(np.abs(c[:-1] - u)) < 1e-9 * c[-1] for u in np.mod(p, c[-1])]) for c, p in zip(cum, pos)]
    ends = [{iv[1]: float(pos[s][iv[1]]) for pr in partition for iv in pr[:2] if iv[0] == s}
            for s in range(len(outlines))]
    grid = [dict(e) for e in ends]  # an end stays within reach·h of its sample: ends never cross
    # Inside an interval only the samples on outline vertices that the pair maps onto samples on vertices stay.
    # Why not all on vertices: a wavy piece edge's vertex can be a corner (a sample) on one shape and not on the
    # other, whose corner test sees a junction next to it; held, it kept the two members' samples from ever
    # corresponding, and snap_ends moved a true end off its corner by 0.23 h to trade that off (the randomly glued
    # exact_pair(4, 0): ΣQ̄ 0.36 h on the true partition, its connectivity 2.7° at the search resolution and 16.4°
    # refined; stretched instead, ΣQ̄ 0.03 h, ends within 0.02 h of the true ones, 0.55°)
    stays = {}
    for pr in partition:
        (sa, s0, L), (sb, t0, _) = pr[:2]
        back = (sa == sb) != pr[3]  # the second member runs backwards along the first (_pair_z)
        j = np.arange(1, L)
        both = on_vertex[sa][(s0 + j) % n[sa]] & on_vertex[sb][(t0 + (L - j if back else j)) % n[sb]]
        stays[(sa, s0)], stays[(sb, t0)] = both, both[::-1] if back else both

    def span(s, start, L):
        """The interval's L+1 sample positions (unwrapped) with its ends where `ends` has them: the
        samples between stretch with the ends, those in `stays` (the pair's common corners) stay."""
        j = (start + L) % n[s]
        a0, a, b0, b = grid[s][start], ends[s][start], grid[s][j], ends[s][j]
        shift = per[s] if b0 <= a0 else 0.0
        b0, b = b0 + shift, b + shift
        idx = (start + np.arange(1, L)) % n[s]
        u = pos[s][idx]
        u = np.where(u < a0, u + per[s], u)
        fixed = u[stays[(s, start)]]
        return np.interp(np.concatenate([[a0], u, [b0]]), np.concatenate([[a0], fixed, [b0]]),
                         np.concatenate([[a], fixed, [b]]))

    def edges_of(iv):
        return np.diff(points_at(outlines[iv[0]], span(*iv), cum[iv[0]]), axis=0) / h

    def z_of(pr):
        return _pair_z(edges_of(pr[0]), edges_of(pr[1]), pr[0][0] == pr[1][0], pr[3])

    def q_of(pr):
        return _pair_q(*z_of(pr))

    # a moved end must not lift a pair's angle bound above the partition's largest on the grid: that
    # bound is a floor under the max angular error of every dissection the partition allows, and ΣQ̄
    # alone traded it up (apple ↔ snake: 15.0° → 15.4–16.1°, over the pruning threshold)
    cap = max(float(pair_angle_bound(*z_of(pr))) for pr in partition)

    def cost(pr):
        za, zb = z_of(pr)
        return _pair_q(za, zb) + CAP_WEIGHT * max(0.0, float(pair_angle_bound(za, zb)) - cap)

    touching = {}
    for k, pr in enumerate(partition):
        for iv in pr[:2]:
            s, start, L = iv
            touching.setdefault((s, start), set()).add(k)
            touching.setdefault((s, (start + L) % n[s]), set()).add(k)
    qs = [cost(pr) for pr in partition]
    for _ in range(sweeps):
        moved = False
        for (s, i), ks in sorted(touching.items()):
            base = ends[s][i]
            best, best_u = sum(qs[k] for k in ks), base
            for u in grid[s][i] + np.linspace(-reach, reach, steps) * h:
                ends[s][i] = u
                v = sum(cost(partition[k]) for k in ks)
                if v < best - 1e-12:
                    best, best_u = v, u
            ends[s][i] = best_u
            moved |= best_u != base
            for k in ks:
                qs[k] = cost(partition[k])
        if not moved:
            break
    # then all ends at once (Powell, within the same bounds): one end at a time stops where two
    # ends of a pair would have to move together (exact_pair(3, 2): 0.10 h left, ends 0.16 h off)
    keys = sorted(touching)
    x0 = np.array([ends[s][i] for s, i in keys])
    # a pair's cost depends on its four ends alone, and Powell's line searches mostly move one end: the costs are
    # kept by their ends' values (dog ↔ bone at 96 segments: 40 s of the §5.1 search's 141 s in Powell before)
    own = [[(iv[0], iv[1]) for iv in pr[:2]] + [(iv[0], (iv[1] + iv[2]) % n[iv[0]]) for iv in pr[:2]] for pr in partition]
    known = {}

    def total(x):
        for (s, i), u in zip(keys, x):
            ends[s][i] = u
        out = 0.0
        for k, pr in enumerate(partition):
            key = (k, *(ends[s][i] for s, i in own[k]))
            if key not in known:
                known[key] = cost(pr)
            out += known[key]
        return out

    f0 = total(x0)
    res = minimize(total, x0, method="Powell", bounds=[(grid[s][i] - reach * h, grid[s][i] + reach * h) for s, i in keys],
                   options={"xtol": 1e-3 * h, "ftol": 1e-7, "maxfev": 1500})
    total(res.x if res.fun < f0 else x0)
    qs = [q_of(pr) for pr in partition]
    out = [p.copy() for p in pos]
    for pr in partition:
        for s, start, L in pr[:2]:
            out[s][(start + np.arange(L)) % n[s]] = np.mod(span(s, start, L)[:L], per[s])
    return out, [(pr[0], pr[1], qs[k], pr[3]) for k, pr in enumerate(partition)]
