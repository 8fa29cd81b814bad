"""Rigid pieces (one whole component of a disconnected figure) and the dead-end test: the
rigid pieces of a figure that cannot be placed together in another figure."""
import numpy as np

from host.dissect.lattice.figures import element_graph
from host.dissect.lattice.search import dead_end, make_problem, placements, rigid_components, whole_pieces


def two_squares_and_five():
    """A 3×3 and a 4×4 square side by side (3² + 4² = 5²) and a 5×5 square."""
    occ = np.zeros((4, 8), bool)
    occ[1:4, 0:3] = True
    occ[0:4, 4:8] = True
    return make_problem("square", [element_graph("square", occ), element_graph("square", np.ones((5, 5), bool))])


def labels_by(prob, fig0, fig1):
    return np.concatenate([np.asarray(fig0, np.int64), np.asarray(fig1, np.int64)])


def test_lattice_placements_count_positions_and_symmetry():
    prob = two_squares_and_five()
    small = prob["components"][0][np.argmin(prob["figures"][0]["coords"][:, 1])]
    # a 3×3 square fits a 5×5 one at 3·3 positions, all 8 isometries giving the same cells
    assert len(placements(prob, 0, small, 1)) == 9
    assert len(placements(prob, 0, 1 - small, 1)) == 4


def test_lattice_both_squares_whole_is_a_dead_end():
    prob = two_squares_and_five()
    comp = prob["components"][0]
    n1 = prob["figures"][1]["n"]
    # pieces 0 and 1 = the two whole squares, piece 2 anything in the 5×5 square
    both = labels_by(prob, comp, [0] * 9 + [1] * 14 + [2] * 2)
    assert whole_pieces(prob, both, 3) == [0, 1]
    assert rigid_components(prob, both, 3)[1] == {}
    assert dead_end(prob, both, 3)
    # the 4×4 square cut in two: only the 3×3 is rigid, and it fits in the 5×5
    cut = both.copy()
    big = np.nonzero(comp == comp[np.argmax(prob["figures"][0]["coords"][:, 1])])[0]
    cut[big[:4]] = 2
    assert whole_pieces(prob, cut, 3) == [int(comp[np.argmin(prob["figures"][0]["coords"][:, 1])])]
    assert not dead_end(prob, cut, 3)
