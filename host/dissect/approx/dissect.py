"""The approximate-dissection pipeline: shapes -> correspondences -> tree search -> geometry -> document.

`dissect(shapes, K, ...)` takes checked shape dicts (see shapes.py) and returns the
kerf.approx-dissection/1 document plus the pictures' panels.  Each two-shape partition moves its
interval ends off the sample grid (correspond.snap_ends) and gets its own samples: a shape's
samples are arc positions along its outline, one set per partition.  Straight-edged polygons are
searched differently (beyond the paper, whose inputs are drawings): a resolution that puts their
corners and half edges on samples (aligned_segments), interval ends only where polygon cuts fall
(correspond.polygon_ends: with three pieces or more at quarter edges too) and on the grid, and many
partitions screened by the near-exact pass for an exact answer before the paper's pass
(POLYGON_PARTITIONS; each first for POLYGON_LOOK_SECONDS).  Search runs at a low
boundary resolution; the best connectivity is then re-optimised at `refine_factor` × that
resolution (Fig. 13's low/high resolution geometry), warm-started from the low one.
"""
import functools
import itertools
import math
import multiprocessing as mp
import time

import numpy as np
from shapely.geometry import Point, Polygon

from host.dissect.approx import model, topology
from host.dissect.approx.assemble import arrangement_report, min_width_ok, place, tiles
from host.dissect.approx.correspond import (best_group_partitions, best_partitions, edge_vectors, groups_from_pairs,
                                            mirror_centre, partition_key, rotation_shifts, snap_ends,
                                            symmetric_key)
from host.dissect.approx.optimize import angles_of, build_terms, initial_x, solve_geometry, _layout
from host.dissect.approx.search import DEG15, EXACT, NEAR_SHARE, tree_search
from host.dissect.approx.shapes import (CORNER_TURN_DEG, arc_lengths, arc_positions, corner_indices, equalise_areas,
                                         grid_edges, perimeter, points_at, polygon_edge_lengths, resample_at_corners, segment_counts,
                                         shape_doc, subdivide_positions)
from host.errors import InputError, JobFailed
from host.pieces import ZERO_WIDTH

FORMAT = "kerf.approx-dissection/1"


def discretise(shapes, segments):
    """Boundaries as segments of about equal length with the shapes' corners on sample points.

    Returns (points per shape, mean segment length h, segments per corner-to-corner arc per shape
    (None for a shape without corners))."""
    counts = segment_counts(shapes, segments)
    h0 = sum(perimeter(s["outline"]) for s in shapes) / sum(counts)
    arcs, lengths, shared = shared_arc_counts([s["outline"] for s in shapes], counts, h0)
    if polygon_edge_lengths([s["outline"] for s in shapes]) is not None:
        arcs, shared = even_off_grid(arcs, lengths, shared)
    counts, arcs = equal_parity(counts, arcs, lengths, shared)
    res = [resample_at_corners(s["outline"], n, counts=a) for s, n, a in zip(shapes, counts, arcs)]
    pts = [p for p, _ in res]
    counts = [len(p) for p in pts]
    per = sum(float(np.linalg.norm(edge_vectors(p), axis=1).sum()) for p in pts)
    h = per / sum(counts)
    return pts, h, [c for _, c in res]


def shared_arc_counts(outlines, counts, h, tol=0.35):
    """Segments per corner-to-corner arc, equal for arcs of (nearly) equal length on any shape.

    An exact dissection maps a piece edge onto arcs of both shapes; corresponding intervals
    need the same number of segments, and rounding each arc on its own can give 13 on one
    shape and 12 on the other, so that the true pair is not even a candidate.  Arc lengths
    within `tol`·h of their neighbours in sorted order share one count.  Returns (counts, arc
    lengths in units of h, whether each arc's group holds an arc of another shape), each None
    for a shape without corners (uniform resampling)."""
    per_shape = []
    for pts, n in zip(outlines, counts):
        pts = np.asarray(pts, float)
        c = corner_indices(pts, CORNER_TURN_DEG, max_corners=max(1, n // 3))
        if len(c) == 0:
            per_shape.append(None)
            continue
        cum = arc_lengths(pts)
        per_shape.append(np.array([(cum[c[(i + 1) % len(c)]] - cum[c[i]]) % cum[-1] or cum[-1] for i in range(len(c))]))
    flat = sorted((L, a, i) for a, ls in enumerate(per_shape) if ls is not None for i, L in enumerate(ls))
    out = [None if ls is None else np.zeros(len(ls), int) for ls in per_shape]
    shared = [None if ls is None else np.zeros(len(ls), bool) for ls in per_shape]
    group = []
    for item in flat + [(np.inf, -1, -1)]:
        if group and item[0] - group[-1][0] > tol * h:
            k = max(1, int(round(np.mean([g[0] for g in group]) / h)))
            across = len({a for _, a, _ in group}) > 1
            for _, a, i in group:
                out[a][i] = k
                shared[a][i] = across
            group = []
        group.append(item)
    return out, [None if ls is None else ls / h for ls in per_shape], shared


def even_off_grid(arcs, lengths, shared):
    """Polygon arc counts with an even count for every edge off the segment grid (shapes.grid_edges), so
    that its middle is a sample; those arcs are marked shared, so that equal_parity moves another.

    Why: such an edge is cut only at its middle by an exact dissection (a piece turned half a turn
    about it), and an odd count gives the halves unequal counts.  The triangle (0,0), (4,0), (2,2) ↔ the
    parallelogram (0,0), (4,0), (5,1), (1,1) (K = 2): at 87 segments the 4-unit edges, off the grid of the
    √2 ones, had 17 and no dissection was found in 60 s; at 16, exact in 1.6 s.  Given the true
    correspondences the triangle ↔ 4 × 1 (K = 3) solved to 0.940/0.965 IoU with 17-segment legs and
    exactly with 16.  An odd count goes to the even one nearer its arcs' mean length, one decision per
    count, so arcs of one count (shared_arc_counts gives equal arcs one) keep one.  `lengths` in segments."""
    flat = [(a, l) for a, l in zip(arcs, lengths) if a is not None]
    if not flat:
        return arcs, shared
    a_all = np.concatenate([a for a, _ in flat])
    l_all = np.concatenate([l for _, l in flat])
    grid = grid_edges(l_all)
    if grid is None or grid.all():
        return arcs, shared
    odd = ~grid & (a_all % 2 == 1)
    new = {int(c): max(2, int(c) + (1 if l_all[odd & (a_all == c)].mean() > c else -1)) for c in np.unique(a_all[odd])}
    out, keep, k = [], [], 0
    for a, sh in zip(arcs, shared):
        if a is None:
            out.append(a)
            keep.append(sh)
            continue
        off = ~grid[k:k + len(a)]
        out.append(np.array([new.get(int(c), int(c)) if o else int(c) for c, o in zip(a, off)], dtype=a.dtype))
        keep.append(sh | off)
        k += len(a)
    return out, keep


def equal_parity(counts, arcs, lengths, shared):
    """Segment counts (and arc counts) with one parity on every shape.

    In arrangement α every dissection interval β is external (one member on shape α) or
    adjacent to another (the two pair up), so shape α's segments number Σ_β L_β minus an even
    count: all shapes' counts have the parity of Σ_β L_β, and boundaries whose counts differ
    in parity have no partition into corresponding intervals at all (most often with three
    shapes, whose groups cannot absorb an odd difference).  Each shape of the other parity gets
    one segment more or less on one arc: the arc and sign that move its count least away from
    its length (`lengths`, in units of h), among the arcs whose count no other shape shares
    (`shared`: the arcs an exact dissection maps onto each other keep equal counts); the parity
    kept is the one that costs less in total (ties: the majority's).  Why not always +1 on the
    longest arc: on a constructed 3-piece pair that turned a 12.55 h arc from 13 segments into
    14, while its partner (inside a longer arc of the other shape) spans 12.6, so the true pair
    was no candidate and the §5.1 search missed the exact partition.  `lengths` and `shared` are
    shared_arc_counts' (None for a shape without corners)."""
    totals = [int(sum(a)) if a is not None else n for n, a in zip(counts, arcs)]

    def fix(i):
        """(cost, arc index or None, step) of the cheapest parity change of shape i."""
        if arcs[i] is None:
            return (1.0, None, 1)
        a, ls = arcs[i], lengths[i]
        own = [j for j in range(len(a)) if not shared[i][j]] or list(range(len(a)))
        best = None
        for j in own:
            for step in (1, -1):
                if a[j] + step < 1:
                    continue
                cost = abs(a[j] + step - ls[j]) - abs(a[j] - ls[j])
                key = (round(cost, 9), -a[j], -step)
                if best is None or key < best[0]:
                    best = (key, j, step)
        return (best[0][0], best[1], best[2])

    fixes = [fix(i) for i in range(len(totals))]
    cost = {p: sum(f[0] for t, f in zip(totals, fixes) if t % 2 != p) for p in (0, 1)}
    odd = sum(t % 2 for t in totals)
    majority = 1 if odd * 2 > len(totals) else 0
    parity = majority if cost[majority] <= cost[1 - majority] + 1e-9 else 1 - majority
    counts, arcs = list(counts), [None if a is None else a.copy() for a in arcs]
    for i, t in enumerate(totals):
        if t % 2 == parity:
            continue
        _, j, step = fixes[i]
        if j is None:
            counts[i] += step
        else:
            arcs[i][j] += step
    return counts, arcs


# partitions each ranking of the wider §5.1 search keeps for straight-edged polygons, all screened by the near-exact
# pass: on polygons every pairing of straight intervals has Q̄ = 0, and the right triangle 8, 6, 10 ↔ 4 × 6's true
# partition ranked 260th of 401 among the ties (by pair counts; by hinges it is first)
POLYGON_PARTITIONS = 512
POLYGON_SCREEN = 8  # × partitions: each ranking's partitions in the first screen (a 20 000-node §5.1 search)
# the wider §5.1 search (200 000 nodes, both rankings) takes 4–10 s on the bench's polygons and stops at the end of
# the near-exact share: it starts only with at least this much of that share left (before it watched the clock, 3 × 2
# ↔ square with a 60 s limit started it late and the run took 78.5 s).  At 25 s (when the search took about 20 s) the
# equilateral triangle ↔ 2 × √3/2 (K = 3, 60 s limit, 2 workers) had 22 s left after its first screen and no wider
# search, and no dissection; at 10 s, exact in 40 s (the wider search's 21st partition)
POLYGON_WIDER_SECONDS = 10.0
# Shapes that are not polygons: where every partition's tree was searched to its end (its search ended before
# ENDED_SHARE of its share of the time) without a dissection, and at least this much time is left, the §5.1 search
# runs again for partitions of one pair more than any searched that leave room for K pieces
# (model.partition_can_make), and so on up to 2K + 2 pairs.  Why: the ranking favours few pairs, and on shapes alike
# (an ellipse ↔ an egg) its partitions were all of two pairs, whose trees ended at once (K = 3: 10 nodes in 0.1 s;
# K = 4: none), leaving the rest of the time unused.  That first search keeps no such test: with it, constructed
# pairs' searches took up to 1.3× as long (its bound tightens later) for the same partitions
CURVE_WIDER_SECONDS = 5.0
ENDED_SHARE = 0.8
# nodes of each of those §5.1 searches: on the ellipse ↔ egg (K = 4) at least 4 and 5 pairs, the same partitions at
# 4 pairs as with CURVE_PARTITION_NODES and at 5 ΣQ̄ + 0.3 M 1.958–1.996 against 1.946–1.958, in 7.9–8.6 s against
# 21.8–26.2 s (one process)
CURVE_WIDER_NODES = 20_000
# each polygon partition's first look in the screen, seconds; the ones that use it up are screened again after all
# had theirs.  The true partitions of the bench's polygons and of the triangle ↔ rectangle pairs outside it end
# their near-exact pass within 0.3–1.1 s, while a wrong partition's tree may take up to the share's limit:
# the equilateral triangle ↔ 2 × √3/2 (120 s) screened 53 partitions in 83.6 s of both processes, 56.1 s of it
# within the first 1.5 s of each
POLYGON_LOOK_SECONDS = 1.5
# partners tried per interval in the wider search: every straight pairing has Q̄ = 0, so partners tie and the true
# one may sit far down the list (the right trapezoid (0,0), (4,0), (2,2), (0,2) ↔ 3 × 2: 16th of 24 from one side,
# 14th from the other; at 16 the true partition was not among 1 774 partitions of 2 000 000 nodes, at 24 it ranks 4th)
POLYGON_PARTNERS = 24
# intervals per connection constraint in the polygon search with two pieces (model.MAX_CHAIN = 4
# elsewhere): a staircase of n steps glues each step to the next in a chain of 2n + 2 (16 × 9 ↔ 12 × 12, two
# steps: at 4 an approximation of 0.891 IoU in 60 s, at 6 exact in 4.7 s).  Not with more pieces: the straight
# exact_pair(4, 0) took 3.9 s at 4 and was not found in 60 s at 6
POLYGON_MAX_CHAIN = 6
# taken off a hinge pair's 0.3 h (correspond.is_hinge) in the second ranking of the polygon search: with every
# straight pairing at Q̄ = 0, pair counts alone ranked the isosceles triangle ↔ 4 × 1's true partition (four hinges
# among six pairs) behind every partition of four and five pairs (1 781st of 3 060 in 1 000 000 nodes; not among
# the wider search's 512); at 0.15 h it ranks 11th of those 512 (counting turns about corners as hinges too: 198th,
# 184th, 142nd at 0.05, 0.1, 0.15 h), at 0.2 partitions of seven and eight pairs crowd it out again.  Alone it lost
# the staircases (no hinges: 16 × 9 ↔ 12 × 12 none in 60 s), hence two rankings screened in turn (interleaved).
# The first screen's hinge ranking tries POLYGON_PARTNERS partners too (with 6 the triangle's partition is not
# among its 32; with 12 or 24 it is 11th or 12th)
HINGE_CREDIT = 0.15
# aligned_segments' last resort needs this share of the edges and half edges whole: fewer is chance (straight
# triangles of random lengths: 2–4 of 20; 3 × 2 ↔ square 8 of 16), and the count would move for nothing; the right
# trapezoid of aligned_segments has 10 of 16
MOSTLY_WHOLE = 0.6
SEGMENTS = 96  # boundary segments of the search, all shapes together, unless aligned_segments finds a better count
# nodes of the §5.1 search for shapes that are not polygons (each of its lmax origins gets an equal share).  At
# 20 000 (833 an origin) exact_pair(6, 0)'s true partition (eight pairs, ΣQ̄ 0.40 h) was not reached: every origin
# ended with a nine-pair copy that splits one of its intervals (the four best were those, 0.3 h dearer); at 80 000
# it comes first (2.8 s instead of 1.2 s).  The best partitions of exact_pair(K, seed), K = 2–6, seeds 0–3 (K = 3
# also 4), are the same at 20 000, 80 000 and 320 000 otherwise; the naturalistic pairs' first three too, their
# search 4.8 s instead of 1.2 s
CURVE_PARTITION_NODES = 80_000
# Segment totals the §5.1 search for outlines that are not polygons also tries, in turn, when the best partition at
# SEGMENTS is not exact (snapped ΣQ̄ above EXACT_PARTITION), until one is (beyond the paper).  Why: a piece's edge of
# 8.2 segments can cover 8 samples on one shape and 9 on the other, where a corner too flat to find (a 2.9° turn
# between two edges) put no sample at its end, and pairs need equal counts: exact_pair(4, 6)'s true six pairs were no
# partition at 96 (the best: seven pairs at ΣQ̄ 1.54 h after snapping, none in 120 s), at 92 they come first (0.001 h,
# exact in 3.6 s).  Of 28 constructed pairs (K = 3–6) checked at 96, four had no exact best partition (K = 3 seed 11,
# K = 4 seeds 6 and 12, K = 5 seed 5); each has one at one of these totals
ALT_SEGMENTS = (92, 100, 104, 88)
EXACT_PARTITION = 0.05  # snapped ΣQ̄ (units of h) under which a partition counts as exact
# what another total's best partition must gain (snapped ΣQ̄ + 0.3 a pair, units of h) to be searched: the same
# correspondences at another resolution differ by a few hundredths (exact_pair(3, 0) with its second shape warped 4 %:
# 1.772–1.790 h at the five totals), and searching each copy took 32.2 s instead of 9.1 s for 0.02 IoU
ALT_GAIN = 0.1
# the other totals are searched only where SEGMENTS' best partition is this close to exact (snapped Q̄ a pair, units
# of h): the four constructed pairs they rescue had 0.07–0.15 there (exact_pair(3, 11) 1.07 h over 7 pairs), and
# exact_pair(3, 0) and (3, 2) warped 4 % 0.06 and 0.10 (still searched); shapes with no corners 0.27–0.39 (dog ↔
# bone 2.72 h over 10 pairs, apple ↔ snake 3.15 over 8, ellipse ↔ egg 0.65 over 2), where no other total had gained
# ALT_GAIN, and the four searches had taken 75 s of the two cores (dog ↔ bone, K = 6: 18–28 s each) before any tree
ALT_NEAR = 0.2
# of the time limit, kept from the search for the high-resolution refinement (§7), between REFINE_SECONDS' bounds and
# at most half the limit: the limit bounds the whole run.  Before, the refinement ran after the search's whole limit
# (ellipse ↔ egg, K = 4, 120 s: 129.4 s; exact_pair(3, 0) warped 4 %, 15 s: 16.9 s); it now stops at the limit, and a
# solution whose refinement did not end is written at the search's resolution (refine_factor 1).  At 0.06 that K = 4
# run ended at 120.0 s with its refinement cut (7.2 s were not enough), at 0.1 in 117.3 s refined
REFINE_SHARE = 0.1
REFINE_SECONDS = (3.0, 30.0)


def quartered(runs):
    """The edge lengths whose quarters a three-piece cut meets: those of the length most edges have (one
    length, held by more edges than any other), or none.

    Why: a triangle ↔ rectangle cut at half height turns the top's halves down about the legs' middles; the
    rectangle's edges as long as the base then meet cuts a quarter of the way along (the triangle
    (0,0), (2,0), (1,4) ↔ 2 × 2: at 91 segments its 2-unit edges are 10 and the quarters fell between samples;
    the base and the square's four sides are the 2s)."""
    runs = np.asarray(runs, float)
    if len(runs) == 0:
        return runs
    ratio = np.round(runs / runs.max(), 6)
    values, counts = np.unique(ratio, return_counts=True)
    if np.sum(counts == counts.max()) > 1:
        return np.zeros(0)
    return runs[ratio == values[np.argmax(counts)]]


def aligned_segments(outlines, segments=SEGMENTS, spread=1 / 3, tol=0.05, quarters=False):
    """The search's segment total: for straight-edged polygons (shapes.straight_edged) the total
    nearest `segments`, within a factor 1 ± spread, at which every edge and half edge is a whole
    number of segments (within `tol` of one), else the nearest at which every edge is, else the
    nearest at which the most edges and half edges are, if that is at least MOSTLY_WHOLE of them, else
    `segments`.  Only the grid edges count (shapes.grid_edges): the others get even counts
    (even_off_grid).

    Why: an exact dissection of polygons cuts their edges at sums, differences and halves of edge
    lengths, and corresponding intervals need equal segment counts.  9 × 4 ↔ 6 × 6 (the one-step
    staircase) at 96 segments has h = 0.52: its 2-unit steps are 3.84 segments and no partition
    holds the true pairs; at 100 (h = 0.5) it is found.  One slanted edge of irrational length makes
    no total align them all (a right trapezoid (0,0), (6,0), (4,3), (0,3) ↔ 10 × 1.5: at 96 no dissection
    in 60 s; at 79, where all but the slanted edge and the 0.75 halves are whole, exact in 6.9 s); its own
    count need not be whole, only equal to its partner's (discretise).  Not quarters too (correspond.polygon_ends
    marks them where they are whole): wanting every grid edge's quarters whole moved the isosceles triangle
    (0,0), (3,0), (1.5,2) ↔ 3 × 1 (K = 3) from 64 to 128 segments for the legs' quarters, where no cut falls.
    With `quarters` (three pieces or more) the first choice also has the quarters of the edges of the commonest
    length whole (`quartered`).  Outlines with curves keep `segments`."""
    runs = polygon_edge_lengths(outlines)
    if runs is None:
        return segments
    grid = grid_edges(runs)
    if grid is not None:
        runs = runs[grid]  # the others get even counts (even_off_grid): their middles are samples
    total = sum(perimeter(o) for o in outlines)
    near = sorted(range(int(segments * (1 - spread)), int(segments * (1 + spread)) + 1), key=lambda n: (abs(n - segments), n))
    lengths = np.r_[runs, runs / 2]
    whole = {}
    for part in ([np.r_[lengths, quartered(runs) / 4]] if quarters else []) + [lengths, runs]:
        for n in near:
            k = part * n / total
            ok = (np.abs(k - np.round(k)) <= tol) & (np.round(k) >= 1)
            if ok.all():
                return n
            whole.setdefault(n, int(ok.sum()))
    best = max(near, key=lambda n: whole[n])  # `near` is in order of preference: the first of the most
    return best if whole[best] >= MOSTLY_WHOLE * len(lengths) else segments


def interval_limits(counts, K, lmin=None, lmax=None, feature=None):
    """Default min/max interval lengths (segments): about K+2 constraints, intervals ½× to 4× the mean;
    for straight-edged polygons the minimum is at most `feature` (polygon_feature).

    Why 4×: naturalistic outlines pair a few long arcs (the bone's shaft, the snake's body) with
    many short ones.  At 2.5× the longest interval of dog ↔ bone (K = 6) was 15 segments and
    the best partitions had M = 10–12 constraints; at 4× (24) they have M = 9–11 (apple ↔
    snake: 12–14 → 8–9), the paper's 8–9, and the M = 9 search reaches complete solutions within
    100 s where the M = 11 one reached none.  The exact pairs' best partitions are unchanged
    (K = 2, 3 seeds 0–9, K = 4 seeds 0–5).  Why `feature`: a polygon's cuts meet its edges at
    differences of edge lengths, often shorter than ½× the mean (9 × 4 ↔ 6 × 6: 2-unit steps, 4
    segments, where ½× the mean is 6); any shorter minimum lets short-interval partitions crowd
    out the true one (40 × 10 ↔ 20 × 20 at ¼× the mean, 3 segments: none in 120 s; at 4 or 6
    found in 12 s)."""
    avg = sum(counts) / (2.0 * (K + 2))
    lo = max(2, int(math.floor(avg * 0.5)))
    if feature is not None:
        lo = max(2, min(lo, int(math.floor(feature + 1e-6))))
    lo = lmin or lo
    hi = lmax or max(lo + 1, int(math.ceil(avg * 4.0)))
    return lo, max(lo, min(hi, min(counts) - lo))


def polygon_feature(outlines, h, quarters=False):
    """For straight-edged polygons (shapes.straight_edged), the shortest edge or positive difference
    of two edges' lengths of at least one segment, in segments of length h; None for other outlines.
    Differences are taken between grid edges only (shapes.grid_edges), and an edge off the grid counts
    with its half, where it is cut (even_off_grid): the difference of incommensurable lengths is no cut.
    The right trapezoid (0,0), (4,0), (2,2), (0,2) ↔ 3 × 2 (K = 2): 3 − 2√2 made the minimum interval 2
    segments and the true partition was not among 276; with 6 (one unit) it is found.  With `quarters`, the
    quarters of the edges of the commonest length (`quartered`) count too."""
    runs = polygon_edge_lengths(outlines)
    if runs is None:
        return None
    runs = runs / h
    grid = grid_edges(runs)
    off = np.zeros(0)
    if grid is not None:
        runs, off = runs[grid], runs[~grid] / 2
    diffs = np.abs(runs[:, None] - runs[None, :]).ravel()
    # rounded: aligned_segments made them whole where it could, and h is the mean over edges evened off the grid
    fourths = np.round(quartered(runs) / 4) if quarters else np.zeros(0)
    return float(min(runs.min(), off.min(initial=np.inf), diffs[diffs >= 1.0].min(initial=np.inf),
                     fourths.min(initial=np.inf)))


def edge_weights(weights_doc, shapes, pts_hi):
    """Per-edge salient weights (§7) from painted regions: the largest weight of a region holding the edge's middle."""
    out = []
    for alpha, p in enumerate(pts_hi):
        mids = 0.5 * (p + np.roll(p, -1, axis=0))
        w = np.ones(len(p))
        for reg in weights_doc.get("regions", []):
            if int(reg.get("target", 0)) != alpha:
                continue
            xf = shapes[alpha].get("transform", (np.zeros(2), 1.0, np.zeros(2)))
            if "polygon" in reg:
                geom = Polygon([xf[2] + (np.array(q, float) - xf[0]) * xf[1] for q in reg["polygon"]])
            else:
                cx, cy, r = reg["circle"]
                geom = Point(xf[2] + (np.array([cx, cy], float) - xf[0]) * xf[1]).buffer(r * xf[1])
            inside = np.array([geom.contains(Point(m)) for m in mids])
            w[inside] = np.maximum(w[inside], float(reg.get("weight", 1.0)))
        out.append(w)
    return out


def _high_res_x(T_lo, x_lo, T_hi, r):
    """Warm start at r× resolution: each low-resolution edge vector split into r equal ones."""
    iA_lo = _layout(T_lo)[1]
    E_lo = x_lo[:iA_lo].reshape(-1, 2)
    E_hi = np.repeat(E_lo / r, r, axis=0)
    ang = x_lo[iA_lo:iA_lo + T_lo["n_ang"]]
    x = initial_x(T_hi, angles=ang, E=E_hi)
    return x


def dissect(shapes, K, seed=0, workers=1, time_limit=540.0, allow_flip=False, weights=None,
            segments=None, refine_factor=2, min_width=0.0, prune=True, partitions=4, lmin=None, lmax=None,
            node_limit=2_000_000, log=None, correspondences=None):
    """correspondences: optional fixed partitions in search-resolution segments instead of the §5.1
    search — for constructed cases whose answer is known.  Two shapes: lists of pairs
    ((shape, start, len), (shape, start, len), Q̄, mirror); more: lists of correspond.py groups.

    Three or more shapes go through the same pipeline with one arrangement per shape (the
    issue's item beyond the paper; model.py describes the groups that replace pairs)."""
    topology.warm_up()  # not on the search's clock
    t0 = time.monotonic()
    if K < 2:
        raise InputError(None, "--pieces", f"K must be at least 2, got {K}")
    if not time_limit > 0:
        raise InputError(None, "--time-limit", f"must be a positive number of seconds, got {time_limit:g}")
    end = t0 + time_limit
    refine_seconds = min(max(REFINE_SHARE * time_limit, REFINE_SECONDS[0]), REFINE_SECONDS[1], time_limit / 2)
    deadline = end - refine_seconds  # the search's
    if len(shapes) < 2:
        raise InputError(None, "SHAPE", f"at least two shapes are needed, got {len(shapes)}")
    scaled, was_scaled = equalise_areas(shapes)
    outlines = [s["outline"] for s in scaled]
    # a half edge's cut needs two pieces, a quarter's three (correspond.polygon_ends)
    halvings = 2 if K >= 3 else 1
    alternatives = () if segments or polygon_edge_lengths(outlines) is not None else ALT_SEGMENTS
    segments = segments or aligned_segments(outlines, quarters=halvings == 2)
    pts_lo, h, _ = discretise(scaled, segments)
    counts = [len(p) for p in pts_lo]
    edges_lo = [edge_vectors(p) / h for p in pts_lo]
    lo, hi = interval_limits(counts, K, lmin, lmax, feature=polygon_feature(outlines, h, quarters=halvings == 2))
    grid = [arc_positions(o, p) for o, p in zip(outlines, pts_lo)]
    # partitions the shapes' symmetries map onto each other are screened once
    turns, mirrors = rotation_shifts(edges_lo), mirror_centre(edges_lo)

    def room_for(cap, min_pairs=0):
        """The §5.1 searches' test of a partition: room for K pieces (model.partition_can_make) in at least
        `min_pairs` pairs."""
        return functools.partial(model.partition_can_make, K=K, cap=cap, min_pairs=min_pairs)

    def ranked_polygon_partitions(keep, node_limit, plain_partners, until, skip=()):
        """The polygon partitions of the two rankings, by pair counts and by hinges (HINGE_CREDIT, with
        POLYGON_PARTNERS partners), taken in turn (interleaved), one of each set of images under the shapes'
        symmetries (correspond.symmetric_key)."""
        jobs = [dict(edges=edges_lo, lmin=lo, lmax=hi, h=1.0, max_pairs=2 * K + 2, allow_flip=allow_flip, pair_cost=0.3,
                     keep=keep, node_limit=node_limit, max_partners=partners, hinge_credit=credit, deadline=until,
                     halvings=halvings, usable=room_for(POLYGON_MAX_CHAIN if K == 2 else model.MAX_CHAIN))
                for credit, partners in ((0.0, plain_partners), (HINGE_CREDIT, POLYGON_PARTNERS))]
        return interleaved(*_rankings(jobs, workers), skip=skip,
                           key=lambda pp: symmetric_key(pp, turns, counts, mirrors))

    pair_parts = None  # two shapes: partitions as pairs, made groups once their samples are known
    hs, seg_counts = [], []  # per partition when the partitions come from several discretisations
    polygon_search = False
    if correspondences is not None:
        if len(shapes) > 2:
            parts = correspondences
        else:
            pair_parts = correspondences
        positions = [grid] * len(correspondences)
    elif len(shapes) == 2:
        # at most 2K+2 connection constraints (the paper's results use M = 8–9 for 5–6 pieces, as
        # the best partitions of the shipped naturalistic pairs do with interval_limits').  Each
        # constraint costs 0.3 h on top of its Q̄ (a typical good pair's Q̄ on a naturalistic pair):
        # ΣQ̄ alone favours many short intervals, and every constraint deepens the tree search.
        # Interval ends then move off the sample grid (snap_ends) and the partitions are ranked again.
        # Straight-edged polygons (polygon_search) keep their ends on the grid (aligned_segments put the
        # corners there) and keep more partitions, all screened by the near-exact pass (below)
        polygon_search = prune and polygon_edge_lengths(outlines) is not None
        pairs = []
        if polygon_search:
            pairs = ranked_polygon_partitions(POLYGON_SCREEN * partitions, 20000, 6, deadline)
            polygon_search = bool(pairs)  # none with its ends where polygon cuts fall (correspond.polygon_ends)
        if polygon_search:
            pair_parts, positions = pairs, [grid] * len(pairs)
        else:
            # side by side on the workers, the first total's search with the others' (it alone decides whether they
            # are needed, and meanwhile the second core was idle: ellipse ↔ egg, K = 4, 38.6 → 23.7 s before any
            # tree): where no total has an exact partition each search runs to its node budget (exact_pair(3, 2)
            # warped 4 %: 0.4–5.7 s each); taken in order, SEGMENTS and then ALT_SEGMENTS', up to the first exact one,
            # and only where SEGMENTS' best is near exact (ALT_NEAR)
            totals = _side_by_side(snapped_partitions, [(scaled, n, K, lmin, lmax, halvings, allow_flip, partitions,
                                                         deadline, h) for n in (segments, *alternatives)], workers)
            ranked = next(totals)
            near = not ranked or ranked[0][1] <= ALT_NEAR * len(ranked[0][2])
            while near and not (ranked and ranked[0][1] < EXACT_PARTITION):
                more = next(totals, None)
                if more is None:
                    break
                if more and (not ranked or more[0][0] < ranked[0][0] - ALT_GAIN):
                    ranked = sorted(more + ranked, key=lambda r: r[0])[:partitions]
            totals.close()  # the searches still running are stopped
            pair_parts, positions, hs, seg_counts = ([r[i] for r in ranked] for i in range(2, 6))
    else:
        parts = best_group_partitions(edges_lo, lo, hi, 1.0, max_groups=2 * K + 2, keep=partitions,
                                      allow_flip=allow_flip)
        positions = [grid] * len(parts)
    points = [[points_at(o, u) for o, u in zip(outlines, pos)] for pos in positions]
    if len(hs) != len(points):  # one discretisation for every partition
        hs, seg_counts = [h] * len(points), [counts] * len(points)

    def groups(pp, pts, h_pp):
        return groups_from_pairs(pp, [edge_vectors(p) / h_pp for p in pts] if allow_flip else None)

    if pair_parts is not None:
        parts = [groups(pp, pts, h_pp) for pp, pts, h_pp in zip(pair_parts, points, hs)]
    if log:
        log(f"§5.1: {len(parts)} sets of correspondences after {time.monotonic() - t0:.1f} s")
    if not parts:
        raise JobFailed("the shapes are too unlike: no partition of the boundaries into corresponding intervals "
                        "passes the similarity threshold (or --interval-min/--interval-max are too tight)")
    ctx = {"prune": prune, "h": h, "outlines": outlines, "keep": 4,
           "node_limit": node_limit, "leaf_limit": 2000, "frontier_limit": 20000}
    found, all_stats = [], []

    def problem_of(pi):
        return model.make_problem([edge_vectors(p) / hs[pi] for p in points[pi]], parts[pi], K, allow_flip=allow_flip,
                                  max_chain=POLYGON_MAX_CHAIN if polygon_search and K == 2 else model.MAX_CHAIN)

    def search(pi, until, passes=("near", "paper"), keep_stats=True):
        """tree_search on partition pi until `until`; True when it found an exact dissection."""
        now = time.monotonic()
        if until >= deadline and not found:
            # the last share, with nothing to refine yet: the refinement's time too (what it finds is written at
            # the search's resolution where the limit leaves no time to refine)
            until = end
        problem = problem_of(pi)
        sols, st = tree_search(problem, dict(ctx, deadline=until, points_low=points[pi], h=hs[pi]), workers=workers,
                               seed=seed, passes=passes)
        st["M"], st["_seconds"] = problem["M"], time.monotonic() - now
        return searched(pi, problem, sols, st, passes, keep_stats)

    def searched(pi, problem, sols, st, passes, keep_stats):
        """Records partition pi's search (stats with its M and _seconds, log, solutions); True when it found
        an exact dissection."""
        st["partition"] = pi
        st["seconds"] = round(st.pop("_seconds"), 2)
        if keep_stats:
            # a polygon partition screened again replaces its first look
            all_stats[:] = [s for s in all_stats if s.get("partition") != pi]
            all_stats.append(st)
        if log:
            log(f"correspondences {pi} ({'+'.join(passes)}): M={st['M']} stats={st} best="
                f"{math.degrees(sols[0]['err']) if sols else None}")
        for sol in sols:
            found.append((sol["obj"], sol["err"], pi, problem, sol))
        return any(sol["obj"] < EXACT for sol in sols)

    exact = False
    if polygon_search:
        # the near-exact pass screens every partition in rank order (two rankings in turn: by pair counts and by
        # hinges, HINGE_CREDIT) for NEAR_SHARE of the time, each for at most POLYGON_LOOK_SECONDS and 1/8 of what
        # is left (a wrong partition's tree is mostly exhausted in under 0.5 s); when the first POLYGON_SCREEN ×
        # partitions of each hold no exact answer, a wider §5.1 search adds up to POLYGON_PARTITIONS more of each;
        # then the partitions that used their look up are screened again without it.  The paper's pass then runs
        # on the first `partitions`.
        near_end = t0 + NEAR_SHARE * time_limit
        screened = {"partition": "screened (near-exact pass)", "count": 0, "seconds": 0.0}

        def screen(order, look=None):
            """Screens the partitions `order` (indices) in turn; (exact found, the partitions whose search ran to a time
            limit of `look` seconds, not to its end)."""
            # one partition per worker process (each searched by one process): the trees of wrong partitions are
            # too small to share out, and two workers on one tree screened fewer partitions than one
            # (isosceles triangle ↔ 4 × 1, 90 s: 98 against 108)
            global _SCREENING
            # the workers inherit the partitions through fork and build each problem themselves, so the parent does
            # not build and pickle every partition's problem (up to POLYGON_PARTITIONS) before the first hit
            _SCREENING = (problem_of, ctx, points, near_end, seed, look)
            jobs = [(pi, len(order) - j) for j, pi in enumerate(order)]  # (partition, partitions left)
            pool = mp.get_context("fork").Pool(workers) if workers > 1 and len(jobs) > 1 else None
            unfinished = []
            try:
                for pi, res in (pool.imap(_screen_one, jobs) if pool else map(_screen_one, jobs)):
                    if res is None:
                        return False, unfinished  # the near-exact share ended before this partition started
                    sols, st = res
                    screened["count"] += 1
                    screened["seconds"] = round(screened["seconds"] + st["_seconds"], 2)
                    if st.pop("_cut"):
                        unfinished.append(pi)
                    # the worker's problem holds its caches: the solutions' problem is built again here
                    if searched(pi, problem_of(pi) if sols else None, sols, st, ("near",), pi < partitions):
                        return True, unfinished
                return False, unfinished
            finally:
                _SCREENING = None
                if pool is not None:
                    pool.terminate()
                    pool.join()

        exact, later = screen(range(len(parts)), POLYGON_LOOK_SECONDS)
        if not exact and near_end - time.monotonic() >= POLYGON_WIDER_SECONDS:
            more = ranked_polygon_partitions(POLYGON_PARTITIONS, 200_000, POLYGON_PARTNERS, near_end, skip=pair_parts)
            first = len(parts)
            pair_parts.extend(more)
            positions.extend([grid] * len(more))
            points.extend([points[0]] * len(more))  # every polygon partition has its ends on the grid
            parts.extend(groups(pp, points[0], h) for pp in more)
            hs.extend([h] * len(more))
            seg_counts.extend([counts] * len(more))
            exact, unfinished = screen(range(first, len(parts)), POLYGON_LOOK_SECONDS)
            later += unfinished
        if not exact and later:
            exact, _ = screen(later)
        all_stats.append(screened)
        for pi in range(0 if exact else min(partitions, len(parts))):
            now = time.monotonic()
            if now > deadline:
                break
            if search(pi, now + (deadline - now) / (min(partitions, len(parts)) - pi), ("paper",)):
                break
    else:
        def curve_round(order):
            """Searches the partitions `order` (indices) in turn, each with an equal share of the time left, up to an
            exact dissection (no other set of correspondences can do better); True when every tree was searched to
            its end (none stopped by its share) without one."""
            ended = True
            for j, pi in enumerate(order):
                now = time.monotonic()
                if now > deadline:
                    return False
                until = now + (deadline - now) / (len(order) - j)
                if search(pi, until):
                    return False
                ended = ended and time.monotonic() < now + ENDED_SHARE * (until - now)
            return ended

        ended = curve_round(range(len(parts)))
        # Beyond the paper: where the trees of every partition were searched to their ends with no dissection and
        # time is left, partitions of more pairs than any searched yet, one more at a time (CURVE_WIDER_SECONDS)
        m = max((st["M"] for st in all_stats), default=0)
        # (a solution eq. 1 left above the paper's 15° does not count: ellipse ↔ egg, K = 3, found one at 170°)
        while (ended and all(f[1] > DEG15 for f in found) and pair_parts is not None and correspondences is None
               and m < 2 * K + 2 and deadline - time.monotonic() >= CURVE_WIDER_SECONDS):
            m += 1
            more = snapped_partitions(scaled, segments, K, lmin, lmax, halvings, allow_flip, partitions, deadline, h,
                                      room_for(model.MAX_CHAIN, m), CURVE_WIDER_NODES)
            first = len(parts)
            for _, _, pp, pos, h_pp, cnt in more:
                pair_parts.append(pp)
                positions.append(pos)
                points.append([points_at(o, u) for o, u in zip(outlines, pos)])
                hs.append(h_pp)
                seg_counts.append(cnt)
                parts.append(groups(pp, points[-1], h_pp))
            ended = curve_round(range(first, len(parts)))
    if not found:
        raise JobFailed(f"no {K}-piece dissection found within the limits (time limit {time_limit:g} s){_what_was_met(all_stats)}")
    found.sort(key=lambda f: (f[0], f[1], f[2]))
    # eq. 1 can end a leaf far above the bound that let it in (ellipse ↔ egg, K = 3: 170.1°): above the paper's 15°
    # a solution is no answer, refined or not
    under = [f for f in found if f[1] <= DEG15]
    if not under:
        best = math.degrees(min(f[1] for f in found))
        raise JobFailed(f"no {K}-piece dissection found within the limits (time limit {time_limit:g} s): eq. 1 left "
                        f"each of the {len(found)} found above {math.degrees(DEG15):g}° (the best {best:.1f}°)")
    r = refine_factor
    result = fallback = None
    for obj_lo, err_lo, pi, problem, sol in under:
        # the high resolution splits each search segment into r (Fig. 13's low/high resolution)
        pts_hi = [points_at(o, subdivide_positions(u, perimeter(o), r)) for o, u in zip(outlines, positions[pi])]
        edges_hi = [edge_vectors(p) / hs[pi] * r for p in pts_hi]  # normalised to the high-resolution segment length
        w_hi = edge_weights(weights, scaled, pts_hi) if weights else None
        node = sol["node"]
        T_lo = build_terms(problem, node, partial=False)
        T_hi = build_terms(problem, node, edges=edges_hi, scale=r, partial=False, weights=w_hi)
        x_hi = _high_res_x(T_lo, sol["x"], T_hi, r)
        x_hi[: _layout(T_hi)[1]] *= r  # in high-resolution units each edge is r× longer than E_lo / r · r
        refined = False
        if end - time.monotonic() > 0:
            obj, err, x = solve_geometry(T_hi, x_hi, mode="max", max_eval=300, tol=1e-7, max_time=end - time.monotonic())
            refined = time.monotonic() < end  # else nlopt stopped at the limit, not at a solution
        if refined and weights:
            obj, _, x = solve_geometry(T_hi, x, mode="lsq", max_eval=300, tol=1e-8, max_time=end - time.monotonic())
            refined = time.monotonic() < end
            err = float(np.max(np.abs(angles_of(T_hi, x))))
        tiles_hi = False
        if refined:
            pieces, arr = place(problem, node, T_hi, x, pts_hi, hs[pi] / r)
            simple, rep = arrangement_report(pieces, arr, outlines)
            cand = (err, obj, problem, node, pieces, arr, rep, pi, r)
            tiles_hi = tiles(simple, rep)
        if tiles_hi and min_width_ok(pieces, min_width):
            result = cand
            break
        # the refinement can make a piece cross itself that was simple at the search's resolution (ellipse ↔ egg,
        # K = 3, 96 segments: the one dissection found came out so, and was written out as it was), or not end
        # within the time limit: that geometry then
        pieces_lo, arr_lo = place(problem, node, T_lo, sol["x"], points[pi], hs[pi])
        simple_lo, rep_lo = arrangement_report(pieces_lo, arr_lo, outlines)
        tiles_lo = tiles(simple_lo, rep_lo)
        cand_lo = (err_lo, obj_lo, problem, node, pieces_lo, arr_lo, rep_lo, pi, 1)
        if tiles_lo and min_width_ok(pieces_lo, min_width):
            result = cand_lo
            break
        if fallback is None and (tiles_hi or tiles_lo):
            fallback = cand if tiles_hi else cand_lo  # a tiling with a piece too thin
    result = result or fallback
    if result is None:
        raise JobFailed(f"no {K}-piece dissection found within the limits (time limit {time_limit:g} s): each of the "
                        f"{len(under)} found had a piece that crosses itself or pieces that overlap at full resolution")
    err, obj, problem, node, pieces, arr, rep, pi, r = result
    doc = {
        "format": FORMAT,
        "targets": [shape_doc(s) for s in scaled],
        "pieces": [{"id": k, "outline": _piece_outline([[float(a), float(b)] for a, b in p["local"]])} for k, p in enumerate(pieces)],
        "arrangements": [{"target": a, "placements": [
            {"piece": q["piece"], "angle_deg": float(q["angle_deg"]), "offset": [float(q["offset"][0]), float(q["offset"][1])],
             "mirrored": bool(q["mirrored"])} for q in pl]} for a, pl in enumerate(arr)],
        "stats": {"seconds": round(time.monotonic() - t0, 2), "seed": seed, "workers": workers,
                  "max_angle_error_deg": math.degrees(err), "objective": obj, "iou": [q["iou"] for q in rep],
                  "overlap_fraction": [q["overlap_fraction"] for q in rep], "scaled_to_equal_area": was_scaled,
                  "connection_constraints": problem["M"], "boundary_intervals": len(node["betas"]),
                  "segments": seg_counts[pi], "refine_factor": r, "correspondence_set": pi,
                  "min_width_ok": min_width_ok(pieces, min_width), "min_width_mm": min_width,
                  "flipped_pieces": [k for k, f in enumerate(node["flips"]) if any(f)],
                  "search": all_stats},
    }
    return doc


def _what_was_met(all_stats):
    """The failure message's account of the search (its stats summed over the partitions): what became of the
    complete solutions it met, so that a user can tell a search cut short from shapes whose connectivities do not
    make pieces (the shipped naturalistic pairs: every complete solution under the threshold has a piece that winds
    wrongly)."""
    tot = {k: sum(st.get(k, 0) for st in all_stats)
           for k in ("nodes", "rejected_shape", "rejected_start", "leaves", "rejected_overlap")}
    if not tot["nodes"]:
        return ""
    n = sum(1 for st in all_stats if "M" in st)  # not the polygon screen's summary
    out = f": {tot['nodes']} search nodes over {n} set{'s' if n != 1 else ''} of correspondences"
    if not (tot["rejected_shape"] or tot["rejected_start"] or tot["leaves"]):
        return out + "; no complete solution under the pruning threshold"
    return (out + f"; complete solutions under the pruning threshold: {tot['rejected_shape']} with a piece that cannot"
            f" be a simple polygon, {tot['rejected_start']} too far from the shapes to start eq. 1 from,"
            f" {tot['leaves']} solved by eq. 1 ({tot['rejected_overlap']} of them with overlapping pieces)")


def snapped_partitions(scaled, segments, K, lmin, lmax, halvings, allow_flip, keep, deadline, h_unit, usable=None,
                       node_limit=CURVE_PARTITION_NODES):
    """The §5.1 partitions at `segments` for outlines that are not polygons, interval ends moved off the sample grid
    (snap_ends) and ranked again: [(cost, snapped ΣQ̄, pairs, arc positions, h, samples per shape)], best first;
    cost = ΣQ̄ + 0.3 per pair, ΣQ̄ in units of h_unit (h differs between segment totals).

    Not distinct: a constructed pair's best partition is found from every origin and then searched alone, with all
    the time (distinct, exact_pair(5, 1)'s M = 7 partition would share it with three of M = 8 that split one of its
    pairs); the naturalistic pairs' four are the same either way.  `usable` as best_partitions'.
    None at all once `deadline` has passed (its setting-up alone takes a second or two)."""
    if time.monotonic() > deadline:
        return []
    outlines = [s["outline"] for s in scaled]
    pts, h, _ = discretise(scaled, segments)
    counts = [len(p) for p in pts]
    lo, hi = interval_limits(counts, K, lmin, lmax, feature=polygon_feature(outlines, h, quarters=halvings == 2))
    pairs = best_partitions([edge_vectors(p) / h for p in pts], lo, hi, 1.0, max_pairs=2 * K + 2, allow_flip=allow_flip,
                            keep=keep, node_limit=node_limit, pair_cost=0.3, polygon_ends_only=False,
                            distinct=False, deadline=deadline, usable=usable)
    grid = [arc_positions(o, p) for o, p in zip(outlines, pts)]
    out = []
    for pp in pairs:
        pos, snapped = snap_ends(outlines, grid, pp, h)
        q = sum(x[2] for x in snapped) * h / h_unit
        out.append((q + 0.3 * len(pp), q, snapped, pos, h, counts))
    return sorted(out, key=lambda r: r[0])


def interleaved(*rankings, skip=(), key=partition_key):
    """The partitions of several rankings taken in turn (first of each, then second of each, …), each once
    (by `key`: with correspond.symmetric_key, once per set of images under the shapes' symmetries), none that
    is in `skip`."""
    seen = {key(pp) for pp in skip}
    out = []
    for pp in itertools.chain.from_iterable(itertools.zip_longest(*rankings)):
        key_pp = pp is not None and key(pp)
        if key_pp and key_pp not in seen:
            seen.add(key_pp)
            out.append(pp)
    return out


def _ranking(job):
    return best_partitions(**job)


def _rankings(jobs, workers):
    """best_partitions for each job (its keyword arguments), the jobs run side by side on up to `workers`
    processes: the two polygon rankings are independent, and with short intervals they take most of a minute
    (isosceles (0,0), (3,0), (1.5,2) ↔ 3 × 1, minimum interval 2 segments: 49.4 s side by side to their 200 000
    nodes; one after the other the near-exact share ended them after 31.6 and 32.9 s)."""
    return list(_side_by_side(_ranking, [(job,) for job in jobs], workers))


def _side_by_side(fn, jobs, workers):
    """fn(*job) for each job in turn, computed on up to `workers` forked processes side by side (a generator:
    closing it early stops the jobs still running)."""
    if workers < 2 or len(jobs) < 2:
        yield from (fn(*job) for job in jobs)
        return
    with mp.get_context("fork").Pool(min(workers, len(jobs))) as pool:
        yield from pool.imap(_star, [(fn, job) for job in jobs])


def _star(fn_job):
    fn, job = fn_job
    return fn(*job)


_SCREENING = None  # (problem_of, ctx, points, near_end, seed, look) of the screen under way: _screen_one's data


def _screen_one(job):
    """The near-exact pass on one polygon partition, in one process: (pi, (solutions, stats) or None when
    the near-exact share ended before it started).  Its share of the time left is as if the `left` partitions
    still to screen were searched one after the other, at most 8 partitions' shares (a wrong partition's tree
    is mostly exhausted in under 0.5 s), and at most `look` seconds when that is given; stats["_cut"] tells
    whether the search used its share up (it is then screened again, when every partition has had its look)."""
    pi, left = job
    problem_of, ctx, points, near_end, seed, look = _SCREENING
    now = time.monotonic()
    if now > near_end:
        return pi, None
    problem = problem_of(pi)
    share = (near_end - now) / min(8, left)
    if look is not None:
        share = min(share, look)
    sols, st = tree_search(problem, dict(ctx, deadline=now + share, points_low=points[pi]), workers=1, seed=seed,
                           passes=("near",))
    st["_seconds"] = time.monotonic() - now
    # a search that ends by itself returns long before its deadline; one stopped by it ends after at least the
    # 85 % its expansion may use (search.DRAIN_SHARE)
    st["_cut"] = not sols and st["_seconds"] >= 0.8 * share
    st["M"] = problem["M"]
    return pi, (sols, st)


def _piece_outline(pts):
    """A piece's outline counter-clockwise, without the vertices that lie on a straight edge.

    The outlines are sampled at the search's segments (a 10 × 10 piece of a polygon pair had 32
    vertices, one each 1.25 mm), which the pieces file and the G-code would carry as that many
    collinear moves.  Vertices off their neighbours' chord by less than ZERO_WIDTH of the piece's size
    are dropped (floating-point noise, not shape); curved outlines keep every vertex."""
    if len(pts) < 3:
        return pts
    poly = Polygon(pts)
    x0, y0, x1, y1 = poly.bounds
    lean = poly.simplify(ZERO_WIDTH * max(x1 - x0, y1 - y0, 1e-12))
    if lean.geom_type == "Polygon" and lean.is_valid and len(lean.exterior.coords) >= 4:
        poly = lean
    ring = poly.exterior
    pts = [[float(a), float(b)] for a, b in ring.coords[:-1]]
    return pts if ring.is_ccw else pts[::-1]
