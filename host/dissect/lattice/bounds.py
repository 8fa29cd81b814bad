"""A lower bound on the number of pieces of any exact dissection of the figures.

Two elements u, v of figure X can lie in one piece only if they lie in one component of X
and some component C of every other figure holds two elements whose offset is the image of
v - u under a lattice isometry (the piece, moved into C, carries the pair with it).  Elements
that cannot share a piece are in *conflict*, and the elements of a clique of the conflict
graph need one piece each.  The test uses offsets only (it ignores which translations the
lattice allows, a relaxation), so every conflict is a true one and the bound is valid.

cubes-3-4-5 ↔ cube-6 is the example (JHI's argument, in N. Elkies' note on 3³+4³+5³ = 6³):
two corners of the 6-cube are 5 apart along some axis (a span of 6 voxels), an offset that
no smaller cube holds, so the 8 corners need 8 pieces, and the 6 that cases.csv quotes for Zhou & Wang's
Fig. 1 cannot be reached with the three cubes apart.  The candidates for a clique are the
elements extreme along a few directions (they hold the corners) and one element per
component; the clique is an exact maximum over those candidates (networkx).  Every piece
lies in one component of each figure, so the largest component count is a bound too.
"""
import itertools

import networkx as nx
import numpy as np

from host.dissect.lattice.figures import lattice_geometry
from host.dissect.lattice.output import piece_components


def components(fig):
    """Component id of every element of a figure (edge-adjacent elements joined)."""
    return piece_components(fig["neighbours"], np.zeros(fig["n"], np.int64))


def offsets_held(fig, comp, geo):
    """Every offset, up to a lattice isometry, between two elements of one component of fig
    (`comp`: components(fig)): (a boolean array over the offset box, the box's half width per axis)."""
    coords = fig["coords"] - fig["coords"].min(axis=0)
    half = int(coords.max()) if len(coords) else 0
    held = np.zeros((2 * half + 1,) * geo["dim"], bool)
    for c in np.unique(comp):
        pts = coords[comp == c]
        pts = pts - pts.min(axis=0)
        occ = np.zeros(tuple(pts.max(axis=0) + 1), bool)
        occ[tuple(pts.T)] = True
        diffs = _autocorrelation_support(occ) - (np.array(occ.shape) - 1)
        for perm, sign in zip(geo["perms"], geo["signs"]):
            moved = sign * diffs[:, perm]
            held[tuple((moved + half).T)] = True
    return held, half


def _autocorrelation_support(occ):
    """Indices (into the full correlation box) of the offsets between two set cells of occ."""
    size = tuple(2 * n - 1 for n in occ.shape)
    axes = tuple(range(occ.ndim))
    f = np.fft.rfftn(occ.astype(float), size, axes)
    corr = np.fft.irfftn(f * np.conj(f), size, axes)  # corr[d] = #{p : p and p + d set}, d modulo size
    return (np.argwhere(corr > 0.5) + np.array(occ.shape) - 1) % np.array(size)


def candidates(fig, first, max_coef=2, max_components=64):
    """Elements extreme along the directions with integer components |c| ≤ max_coef, plus the
    first element of every component (`first`) when there are at most `max_components` (more
    make the clique search deep; the component count is a bound of its own, see lower_bound)."""
    d = fig["coords"].shape[1]
    picks = set(first) if len(first) <= max_components else set()
    for direction in itertools.product(range(-max_coef, max_coef + 1), repeat=d):
        if any(direction):
            picks.add(int(np.argmax(fig["coords"] @ np.array(direction))))
    return sorted(picks)


def lower_bound(lattice, figures):
    """(fewest pieces any exact dissection of the figures has by the conflict argument,
    (figure, element indices) of the clique that proves it)."""
    geo = lattice_geometry(lattice)
    comps = [components(f) for f in figures]
    held = [offsets_held(f, comp, geo) for f, comp in zip(figures, comps)]
    best = (1, (0, []))
    for x, (fig, comp) in enumerate(zip(figures, comps)):
        first = [int(np.flatnonzero(comp == c)[0]) for c in np.unique(comp)]
        if len(first) > best[0]:  # every piece lies in one component
            best = (len(first), (x, first))
        cand = candidates(fig, first)
        pts = fig["coords"][cand]
        diff = pts[:, None, :] - pts[None, :, :]
        conflict = comp[cand][:, None] != comp[cand][None, :]
        for y, (h, half) in enumerate(held):
            if y == x:
                continue
            inside = np.all(np.abs(diff) <= half, axis=-1)
            ok = np.zeros(conflict.shape, bool)
            ok[inside] = h[tuple((diff[inside] + half).T)]
            conflict |= ~ok
        np.fill_diagonal(conflict, False)
        graph = nx.Graph()
        graph.add_nodes_from(range(len(cand)))
        graph.add_edges_from(zip(*np.nonzero(np.triu(conflict))))
        clique, size = nx.max_weight_clique(graph, weight=None)
        if size > best[0]:
            best = (int(size), (x, sorted(cand[i] for i in clique)))
    return best
