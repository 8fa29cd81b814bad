"""The lower bound on the piece count (host/dissect/lattice/bounds.py).

Its witnesses are checked by brute force with the independent checker's own cells and
isometry groups; its validity on random figure pairs built from a known k-piece cut."""
import sys
from pathlib import Path

import numpy as np
import pytest

from host.dissect.lattice.bounds import lower_bound
from host.dissect.lattice.figures import element_graph, load_figures

sys.path.insert(0, str(Path(__file__).parent))
from lattice_checker import GROUP_2D, GROUP_3D, _apply, filled_cells, neighbours  # noqa: E402

REF = Path("/work/shared/reference/lattice")


def components(lattice, cells):
    left, out = set(cells), []
    while left:
        seen = {left.pop()}
        todo = list(seen)
        while todo:
            for o in neighbours(lattice, todo.pop(), left):
                left.discard(o)
                seen.add(o)
                todo.append(o)
        out.append(seen)
    return out


def can_share_a_piece(lattice, u, v, comps_x, others):
    """Brute force: u and v lie in one component of their figure and every other figure has a
    component holding two cells at an isometric image of their offset."""
    if not any(u in c and v in c for c in comps_x):
        return False
    d = tuple(b - a for a, b in zip(u, v))
    group = GROUP_3D if lattice == "cubic" else GROUP_2D
    images = {_apply(m, d) for m in group}
    return all(any(tuple(p + e for p, e in zip(q, img)) in c for c in comps for q in c for img in images)
               for comps in others)


@pytest.mark.parametrize("case,bound", [("squares-3-4.txt squares-5.txt", 4),
                                        ("cubes-3-4-5.txt cube-6.txt", 8),
                                        ("staircase-9x4.txt staircase-6x6.txt", 2)])
def test_lower_bound_witnesses_need_one_piece_each(case, bound):
    paths = [REF / f for f in case.split()]
    lattice, figs = load_figures(paths)
    size, (x, witnesses) = lower_bound(lattice, figs)
    assert size == bound == len(witnesses)
    cells = [filled_cells(p, lattice) for p in paths]
    comps = [components(lattice, c) for c in cells]
    wit = [tuple(int(i) for i in figs[x]["index"][w]) for w in witnesses]
    assert all(w in cells[x] for w in wit)
    others = [c for y, c in enumerate(comps) if y != x]
    for i, u in enumerate(wit):
        for v in wit[i + 1:]:
            assert not can_share_a_piece(lattice, u, v, comps[x], others), (u, v)


def random_cut(rng, n_cells, k):
    """A random polyomino of n_cells grown from one cell, cut into k connected pieces by a
    multi-source flood fill: {cell: piece}."""
    shape = {(0, 0)}
    while len(shape) < n_cells:
        r, c = sorted(shape)[rng.integers(len(shape))]
        dr, dc = [(1, 0), (-1, 0), (0, 1), (0, -1)][rng.integers(4)]
        shape.add((r + dr, c + dc))
    cells = sorted(shape)
    label = {cells[i]: p for p, i in enumerate(rng.choice(len(cells), k, replace=False))}
    while len(label) < len(cells):
        free = [(c, label[o]) for c in cells if c not in label
                for o in neighbours("square", c, shape) if o in label]
        c, p = free[rng.integers(len(free))]
        label.setdefault(c, p)
    return label


def occupancy(cells):
    cells = list(cells)
    lo = np.min(cells, axis=0)
    hi = np.max(cells, axis=0)
    occ = np.zeros(tuple(hi - lo + 1), bool)
    occ[tuple((np.array(cells) - lo).T)] = True
    return occ


@pytest.mark.parametrize("seed", range(12))
def test_lower_bound_never_exceeds_a_known_cut(seed):
    """Figure B is figure A's k pieces, each turned or mirrored at random and set side by side, so a
    k-piece dissection exists and the bound may not pass k."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 6))
    label = random_cut(rng, int(rng.integers(12, 40)), k)
    placed, x0 = set(), 0
    for p in range(k):
        m = GROUP_2D[rng.integers(8)]
        piece = [_apply(m, c) for c, q in label.items() if q == p]
        lo = np.min(piece, axis=0)
        piece = [(a - lo[0], b - lo[1] + x0) for a, b in piece]
        placed.update(piece)
        x0 = max(b for _, b in piece) + 1  # touching: B is often one component
    figs = [element_graph("square", occupancy(label)), element_graph("square", occupancy(placed))]
    size, _ = lower_bound("square", figs)
    assert 1 <= size <= k
