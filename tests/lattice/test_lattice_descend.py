"""The descent after an exact level: joining two touching pieces of an exact solution, kept
when the union stays congruent, otherwise refined by a level that inserts nothing."""
import numpy as np

from host.dissect.lattice.figures import element_graph
from host.dissect.lattice.search import Params, descend, evaluate, joined_pairs, make_problem

BAR = np.ones((1, 5), bool)
SQUARE = np.ones((2, 2), bool)


def exact(prob, fig0, fig1):
    labels = np.array(fig0 + fig1, np.int64)
    k = int(labels.max()) + 1
    cand = evaluate(prob, labels, k, 0.0)
    assert cand.exact
    return cand


def test_lattice_joined_pairs_only_touching_and_exact_when_congruent():
    bars = make_problem("square", [element_graph("square", BAR), element_graph("square", BAR)])
    three = exact(bars, [0, 0, 1, 2, 2], [2, 2, 1, 0, 0])    # 2 touches 1, 1 touches 0; 0 and 2 do not
    joined = joined_pairs(bars, three, 0.0)
    assert len(joined) == 2
    assert all(c.pieces == 2 for c in joined)
    assert all(c.exact for c in joined)                      # a tromino and a domino either way
    mixed = make_problem("square", [element_graph("square", np.ones((1, 4), bool)), element_graph("square", SQUARE)])
    two = exact(mixed, [0, 0, 1, 1], [0, 0, 1, 1])           # the bar's halves stacked into the square
    (whole,) = joined_pairs(mixed, two, 0.0)
    assert not whole.exact and whole.matching > 0            # a bar is no square


def test_lattice_descend_joins_while_exact_and_refines_otherwise():
    params = Params()
    calls = []

    def run_level(k, parents, insert, seed_key):
        calls.append((k, insert, len(parents)))
        return []

    bars = make_problem("square", [element_graph("square", BAR), element_graph("square", BAR)])
    four = exact(bars, [0, 0, 1, 2, 3], [0, 0, 1, 2, 3])
    stats = {}
    found = descend(bars, params, [four], four, run_level, float("inf"), stats)
    # joined while exact, down to two pieces (one would need congruent figures: solve's level 0)
    assert found.exact and found.pieces == 2 and stats["joined"] == 2 and calls == []
    mixed = make_problem("square", [element_graph("square", np.ones((1, 6), bool)),
                                    element_graph("square", np.ones((2, 3), bool))])
    three = exact(mixed, [0, 0, 1, 1, 2, 2], [0, 1, 2, 0, 1, 2])  # three dominoes standing in the 2×3
    found = descend(mixed, params, [three], three, run_level, float("inf"), {})
    assert found is three                                     # nothing better: the exact 3-piece one
    assert calls == [(2, False, 2)]                           # one refining level, no cluster inserted


def test_lattice_descend_stops_at_the_lower_bound():
    calls = []

    def run_level(k, parents, insert, seed_key):
        calls.append(k)
        return []

    bars = make_problem("square", [element_graph("square", BAR), element_graph("square", BAR)])
    four = exact(bars, [0, 0, 1, 2, 3], [0, 0, 1, 2, 3])
    stats = {}
    found = descend(bars, Params(), [four], four, run_level, float("inf"), stats, floor=3)
    assert found.pieces == 3 and stats["joined"] == 1 and calls == []
    # at the floor already: nothing is tried
    assert descend(bars, Params(), [found], found, run_level, float("inf"), {}, floor=3) is found and calls == []
