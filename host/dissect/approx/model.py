"""The connectivity representation (§3) of A-arrangement dissections and the tree-search expansion (§5.2).

Plain data:
- a *problem* dict: shapes' edge vectors, input intervals, constraints (corresponding groups);
- a *node* dict: pieces (cyclic tuples of dissection boundary-interval ids, in the piece's own
  counter-clockwise order = arrangement 0's), `flips` per piece (a tuple: mirrored in arrangement
  α ≥ 1 relative to arrangement 0, one flag per α; `mirrored`),
  `betas` (constraint, piece) per dissection boundary interval, `conn[b][α]` its connection in
  arrangement α (("e", input interval) external, or ("a", b') adjacent), `glue[α][b]` the same
  connection as an int for the half-edge checks (conn_code), `form[b][α]` its geometry function in
  arrangement α, and `depth` (constraints placed).

A *form* (rev, mir, coef) is the geometry function G_{α,β} = N(R(coef·θ) M_x^mir E_c) of §4,
where N is -Rev when rev is set, θ are the pieces' rotation angles and E_c is the constraint's
edge-vector sequence; it records the chain of rotations and reversals that the paper writes
R(±θ_k1 … ±θ_kW, E_i) or -Rev(R(…, E_i)).  Pieces are drawn in arrangement 0's frame; piece k
turns by θ[(α-1)·K + k] into arrangement α ≥ 1 (two shapes: θ_k is the paper's rotation from
arrangement 1 to 2).  A piece flipped in arrangement α (`--allow-flip`) maps its arrangement-0
edges there as -Rev(R(θ_αk) M_x e): mirroring reverses its boundary's direction.  With three or
more shapes a piece has one flag per arrangement α ≥ 1, so it may be mirrored in some and not others.

More than two shapes (beyond the paper).  A connection constraint is a *group* of
corresponding input intervals (one member is its root, whose edges are E_c; every other
member m is N_m(R(θ̂) M_x^mir_m E_c) with its own rev/mir flags).  Every dissection
boundary interval has one connection per arrangement, so a group's intervals β and its
members form a graph in which each β has degree A and each member degree 1.  The expansion
builds this graph as a tree: a cycle would tie the pieces' rotations by an equation
(Σ±θ = 0 around it) that the forms cannot express, so cyclic groups are not generated.
A tree has (A-2)·#β = #members - 2, and counting the slots of one arrangement gives
#β ≡ #members on shape α (mod 2): with two shapes any chain length (the paper's chains),
with three a group of one interval per shape (one β), or four intervals two on each of
two shapes (two β), and so on; `group_beta_count` checks this.
"""
import itertools

import numpy as np

from host.dissect.approx.topology import flat_darts, genus_zero_darts, gluing_labels, pinched_darts


def identity_form(n_theta):
    return (False, False, (0,) * n_theta)


def toggle_rev(f):
    return (not f[0], f[1], f[2])


def theta_index(K, k, alpha):
    """Column of piece k's rotation into arrangement alpha ≥ 1."""
    return (alpha - 1) * K + k


def to_frame(f, k, flip, alpha, K):
    """The form in arrangement 0 (the pieces' frame) of an interval of piece k whose form in alpha is f."""
    if alpha == 0:
        return f
    return _through_piece(f, k, flip, alpha, K, -1)


def from_frame(f, k, flip, alpha, K):
    """The form in arrangement alpha of an interval of piece k whose arrangement-0 form is f."""
    if alpha == 0:
        return f
    return _through_piece(f, k, flip, alpha, K, 1)


def _through_piece(f, k, flip, alpha, K, sign):
    rev, mir, coef = f
    i = theta_index(K, k, alpha)
    if flip:  # the flipped transform is an involution: θ_k - φ, mirror and reversal toggled
        c = [-x for x in coef]
        c[i] += 1
        return (not rev, not mir, tuple(c))
    c = list(coef)
    c[i] += sign
    return (rev, mir, tuple(c))


def group_beta_count(n_members, A):
    """Dissection intervals of a tree-shaped group of n_members on A shapes; None when there is no
    fixed count (two shapes: a chain of any length) and ValueError when no tree fits."""
    if A == 2:
        if n_members != 2:
            raise ValueError(f"with two shapes a connection constraint pairs 2 intervals, not {n_members}")
        return None
    if n_members < 3 or (n_members - 2) % (A - 2):
        raise ValueError(f"no tree of intervals connects {n_members} members on {A} shapes")
    return (n_members - 2) // (A - 2)


MAX_CHAIN = 4  # intervals of one connection constraint (make_problem's default)


def make_problem(edges, groups, K, allow_flip=False, interval_limit_factor=4, max_chain=MAX_CHAIN):
    """edges: list of A (n_a, 2) arrays; groups: correspond.py groups
    {"members": [{"shape", "start", "len", "rev", "mir"}, …], "q": Q̄} (the first member is the root;
    a member marked "either" may also be reconstructed with both flags toggled, i.e. mirrored the
    other way: correspond.groups_from_pairs).

    S = interval_limit_factor × M is the paper's boundary-interval limit.  `max_chain` caps
    the intervals of one connection constraint (the paper's Fig. 8 shows four): without it
    one node's children grow exponentially with S, and longer chains only add thin
    zig-zag pieces; None lifts the cap to S.  With three or more shapes a group's size fixes
    its number of intervals (group_beta_count) and the cap does not apply."""
    A = len(edges)
    intervals, constraints = [], []
    for c, g in enumerate(groups):
        members = g["members"]
        counts = [sum(1 for m in members if m["shape"] == a) for a in range(A)]
        n_beta = group_beta_count(len(members), A)
        if n_beta is not None and any((n_beta - n) % 2 for n in counts):
            raise ValueError(f"group {c}: {counts} intervals per shape cannot be joined by {n_beta} pieces' intervals")
        if len({m["len"] for m in members}) != 1:
            raise ValueError(f"group {c}: members of different lengths")
        ids = []
        for m in members:
            ids.append(len(intervals))
            forms = {(bool(m["rev"]), bool(m["mir"]))}
            if m.get("either"):
                forms.add((not m["rev"], not m["mir"]))
            intervals.append({"shape": m["shape"], "start": m["start"], "len": m["len"], "constraint": c,
                              "rev": bool(m["rev"]), "mir": bool(m["mir"]), "either": bool(m.get("either")),
                              "forms": frozenset(forms)})
        constraints.append({"members": ids, "I": ids[0], "len": members[0]["len"], "q": float(g["q"]),
                            "n_beta": n_beta})
    outer = []
    for a in range(A):
        ids = [i for i, iv in enumerate(intervals) if iv["shape"] == a]
        outer.append(sorted(ids, key=lambda i: intervals[i]["start"]))
    M = len(constraints)
    order = constraint_order(intervals, constraints, outer)
    return {"edges": edges, "intervals": intervals, "constraints": constraints, "outer": outer, "K": K,
            "A": A, "n_theta": K * (A - 1), "M": M, "order": order, "allow_flip": allow_flip,
            "S": interval_limit_factor * M, "max_chain": max_chain or interval_limit_factor * M}


def constraint_order(intervals, constraints, outer):
    """Constraints in the order their first interval appears along shape 0's boundary, longest
    first as the starting point, so consecutive constraints share pieces early (tighter bounds)."""
    seq = [i for ids in outer for i in ids]
    longest = max(range(len(seq)), key=lambda p: intervals[seq[p]]["len"])
    seq = seq[longest:] + seq[:longest] if longest < len(outer[0]) else seq
    order = []
    for i in seq:
        c = intervals[i]["constraint"]
        if c not in order:
            order.append(c)
    return order


def mirrored(node, k, alpha):
    """Whether piece k is mirrored in arrangement alpha (relative to arrangement 0)."""
    return alpha >= 1 and node["flips"][k][alpha - 1]


def _mirror_flags(node, alpha):
    """`mirrored` for every piece (the half-edge checks' hot path)."""
    return [f[alpha - 1] for f in node["flips"]] if alpha >= 1 else [False] * len(node["flips"])


def root_node(problem):
    return {"pieces": (), "flips": (), "betas": (), "conn": (), "glue": ((),) * problem["A"], "form": (), "depth": 0}


def conn_code(c):
    """A connection as topology.flat_darts reads it: -1 open, b ≥ 0 adjacent to interval b, -2 - i external to input interval i."""
    if c is None:
        return -1
    return c[1] if c[0] == "a" else -2 - c[1]


def _flat_node(problem, node, alpha):
    """The node's arrangement alpha as topology.flat_darts's leading arguments."""
    outer = problem.get("_outer_arrays")
    if outer is None:
        outer = problem["_outer_arrays"] = [np.asarray(o, np.int64) for o in problem["outer"]]
    pieces = node["pieces"]
    nb = len(node["betas"])
    lens = np.fromiter(map(len, pieces), np.int64, len(pieces))
    flat = np.fromiter(itertools.chain.from_iterable(pieces), np.int64, nb)
    rev = np.array(_mirror_flags(node, alpha), np.bool_).reshape(len(pieces))
    return lens, flat, rev, outer[alpha], np.array(node["glue"][alpha], np.int64).reshape(nb)


def _arrangement_darts(problem, node, alpha, complete):
    """Arrangement alpha as flat dart arrays for the half-edge check: (next dart in its face,
    face of each dart, glued dart or -1, number of faces)."""
    nxt, face_of, glue, _, _ = flat_darts(*_flat_node(problem, node, alpha), 1 if complete else 2,
                                          len(problem["intervals"]))
    return nxt, face_of, glue, len(node["pieces"]) + 1


def pinch_free(problem, node, complete=False):
    """No arrangement has a piece or the input shape touching itself at a vertex (topology.pinched_darts).

    Beyond the paper's half-edge check, which allows it: on apple ↔ snake's M = 7 partition 26 455 of the
    26 884 complete solutions screened in 40 s were pinched, and every exact answer of the constructed
    pairs is pinch-free, as a dissection of simple polygons must be."""
    return not any(pinched_darts(*_arrangement_darts(problem, node, a, complete), 1 if complete else 2)
                   for a in range(problem["A"]))


def connectable(problem, node):
    """Whether every arrangement's pieces can still end up joined along intervals (with two shapes; more are
    not judged).  An arrangement whose pieces fall into groups that meet only at points pinches the outer face
    (pinch_free), and each adjacency still to come joins at most two groups: the constraints after this node
    give arrangement α at most ⌈(n-1)/2⌉ adjacencies each (⌊(n-1)/2⌋ on their root's shape) for chains of n ≤
    max_chain intervals, odd for a pair across the shapes and even for one on a shape, and all of them
    together no more than the intervals left minus one per constraint."""
    if problem["A"] != 2:
        return True
    room = _join_room(problem, node["depth"])
    need = [_piece_groups(node, alpha, problem["K"]) - 1 for alpha in range(2)]
    return (need[0] <= room[0] and need[1] <= room[1]
            and sum(need) <= problem["S"] - len(node["betas"]) - (problem["M"] - node["depth"]))


def _join_room(problem, depth):
    """Per arrangement, the most adjacencies the constraints after `depth` can add (connectable); kept in the
    problem per depth, as every child of the tree search asks."""
    cache = problem.setdefault("_join_room", {})
    if depth not in cache:
        ivs, cons, cap = problem["intervals"], problem["constraints"], problem["max_chain"]
        room = [0, 0]
        for c in problem["order"][depth:]:
            members = cons[c]["members"]
            a = ivs[members[0]]["shape"]
            _, other, own = constraint_capacity(ivs[members[1]]["shape"] == a, cap)
            room[1 - a] += other
            room[a] += own
        cache[depth] = room
    return cache[depth]


def constraint_capacity(same, cap):
    """(intervals, adjacencies in the other shape's arrangement, adjacencies in its own shape's) at most for one
    connection constraint of two shapes whose chain has at most `cap` intervals: an odd count for a pair across the
    shapes (whose root's shape is its own), an even one for a pair on one shape (connectable)."""
    n = cap if (cap % 2 == 0) == same else cap - 1
    adj = max(0, n - 1)
    return n, (adj + 1) // 2, adj // 2


def partition_can_make(pairs, K, cap, min_pairs=0, interval_limit_factor=4):
    """Whether a two-shape partition (correspond.py pairs) of at least `min_pairs` pairs leaves room for K pieces,
    with chains of at most `cap` intervals: two intervals a piece (complete_ok) and K − 1 adjacencies in each
    arrangement (connectable).

    Why: the §5.1 search ranks by ΣQ̄ and pair count alone, and on shapes alike (an ellipse ↔ an egg, K = 4) its
    best partitions were two long pairs, at most six intervals: every tree was empty."""
    betas, room = 0, [0, 0]
    for (sa, _, _), (sb, _, _), *_ in pairs:
        n, other, own = constraint_capacity(sa == sb, cap)
        betas += n
        room[1 - sa] += other
        room[sa] += own
    M = len(pairs)
    return M >= min_pairs and betas >= 2 * K and min(room) >= K - 1 and 2 * (K - 1) <= (interval_limit_factor - 1) * M


def _piece_groups(node, alpha, K):
    """How many groups the K pieces (those still to come alone) form in arrangement alpha, joined by adjacencies."""
    parent = list(range(K))

    def find(i):
        while parent[i] != i:
            i = parent[i]
        return i
    groups = K
    for (_, k), conn in zip(node["betas"], node["conn"]):
        c = conn[alpha]
        if c is not None and c[0] == "a":
            x, y = find(k), find(node["betas"][c[1]][1])
            if x != y:
                parent[x] = y
                groups -= 1
    return groups


def is_complete(problem, node):
    return node["depth"] == problem["M"]


def complete_ok(problem, node):
    """A leaf is a dissection when all K pieces exist, each with ≥ 2 intervals, and every arrangement is a sphere
    in which no piece and no input shape touches itself (pinch_free)."""
    if len(node["pieces"]) != problem["K"] or any(len(p) < 2 for p in node["pieces"]):
        return False
    for a in range(problem["A"]):
        darts = _arrangement_darts(problem, node, a, True)  # built once for both checks
        if not genus_zero_darts(*darts, True) or pinched_darts(*darts, 1):
            return False
    return True


def _insert(problem, node, k, gap, flip_new, c, conn, form_known, known_arr):
    """A copy of node with a new interval of constraint c inserted into piece k after position gap;
    its form is form_known in arrangement known_arr, and follows in the others through piece k
    (flip_new: a new piece's flags per arrangement α ≥ 1)."""
    pieces = list(node["pieces"])
    flips = list(node["flips"])
    b = len(node["betas"])
    if k == len(pieces):
        pieces.append((b,))
        flips.append(flip_new)
    else:
        p = list(pieces[k])
        p.insert(gap + 1, b)
        pieces[k] = tuple(p)
    K = problem["K"]
    fl = (False,) + tuple(flips[k])  # per arrangement, arrangement 0 the pieces' own frame
    f0 = to_frame(form_known, k, fl[known_arr], known_arr, K)
    forms = tuple(form_known if a == known_arr else from_frame(f0, k, fl[a], a, K) for a in range(problem["A"]))
    new = dict(node)
    new["pieces"] = tuple(pieces)
    new["flips"] = tuple(flips)
    new["betas"] = node["betas"] + ((c, k),)
    new["conn"] = node["conn"] + (conn,)
    new["glue"] = tuple(g + (conn_code(conn[a]),) for a, g in enumerate(node["glue"]))
    new["form"] = node["form"] + (forms,)
    return new, b


def _set_conn(node, b, alpha, value):
    conn = list(node["conn"])
    cb = list(conn[b])
    cb[alpha] = value
    conn[b] = tuple(cb)
    node["conn"] = tuple(conn)
    glue = list(node["glue"])
    row = list(glue[alpha])
    row[b] = conn_code(value)
    glue[alpha] = tuple(row)
    node["glue"] = tuple(glue)


def _placements(problem, node, forbid_piece):
    """(piece, gap, flips) choices for a new interval: every gap of every piece (flips None), and a
    new piece, with every combination of mirror flags per arrangement α ≥ 1 when flips are allowed."""
    out = []
    for k, p in enumerate(node["pieces"]):
        if k == forbid_piece:
            continue
        for g in range(len(p)):
            out.append((k, g, None))
    if len(node["pieces"]) < problem["K"]:
        n = problem["A"] - 1
        for flips in itertools.product((False, True), repeat=n) if problem["allow_flip"] else [(False,) * n]:
            out.append((len(node["pieces"]), 0, flips))
    return out


def _later_need(problem, depth):
    """Dissection intervals the constraints after `depth` need at least."""
    return sum(problem["constraints"][c]["n_beta"] or 1 for c in problem["order"][depth + 1:])


class _Gluing:
    """Which connections of arrangement alpha keep a genus-0 partial node at genus 0
    (topology.gluing_labels, boundary_labels' rule), from one labelling of its open darts."""

    def __init__(self, problem, node, alpha):
        # one compiled call from the node's flat connection codes (`glue`): built in Python, the
        # arrangement was a third of the tree search's time (exact_pair(5, 0): 518 000 builds at 47 µs)
        cyc, comp, beta, interval = gluing_labels(*_flat_node(problem, node, alpha), len(problem["intervals"]))
        self.cyc, self.comp, self.beta, self.interval = cyc.tolist(), comp.tolist(), beta.tolist(), interval.tolist()
        self.pieces = node["pieces"]
        self.reversed = _mirror_flags(node, alpha)

    def ok(self, x, y):
        return self.cyc[x] == self.cyc[y] or self.comp[x] != self.comp[y]

    def gap(self, k, g):
        """The gap dart where an interval inserted into piece k after position g goes."""
        p = self.pieces[k]
        return self.beta[p[(g + 1) % len(p)] if self.reversed[k] else p[g]] + 1

    def insert_ok(self, k, g, dart):
        """An interval inserted into piece k after position g (a new piece when k is past the last)
        may be glued to `dart`."""
        return k >= len(self.pieces) or self.ok(self.gap(k, g), dart)


def children(problem, node):
    """All children of node: every topologically valid way to insert the dissection boundary
    intervals of the next connection constraint (§5.2, Fig. 14a); valid also means no pinch
    (pinch_free) and pieces that can still be joined in every arrangement (connectable).

    The first interval reconstructs the group's root (external in its arrangement); then the
    open slots (interval, arrangement) are filled one at a time, oldest first: external to a
    member of that shape not yet reconstructed whose rev/mir flags the interval's form has, or
    adjacent to a new interval (which brings its own open slots).  Two shapes: a chain that
    alternates arrangements and ends external to Ĩ, as in the paper."""
    c = problem["order"][node["depth"]]
    con = problem["constraints"][c]
    ivs = problem["intervals"]
    root = con["I"]
    a = ivs[root]["shape"]
    A = problem["A"]
    budget = problem["S"] - len(node["betas"])
    room = budget - _later_need(problem, node["depth"])
    cap = con["n_beta"] or min(room, problem["max_chain"])
    out = []

    def close(cur, b, alpha, value):
        nxt = dict(cur)
        _set_conn(nxt, b, alpha, value)
        return nxt

    def grow(cur, slots, todo, n_beta):
        if not slots:
            if not todo:
                cur["depth"] = node["depth"] + 1
                if connectable(problem, cur) and pinch_free(problem, cur):
                    out.append(cur)
            return
        if len(todo) - len(slots) != (A - 2) * (cap - n_beta):
            return  # with A ≥ 3 the group's interval count is fixed: these slots cannot all be closed
        (b, alpha), rest = slots[0], slots[1:]
        f = cur["form"][b][alpha]
        glu = _Gluing(problem, cur, alpha)
        db = glu.beta[b]
        for m in todo:
            iv = ivs[m]
            if iv["shape"] == alpha and f[:2] in iv["forms"] and glu.ok(db, glu.interval[m]):
                grow(close(cur, b, alpha, ("e", m)), rest, [x for x in todo if x != m], n_beta)
        if n_beta >= cap:
            return
        if n_beta + 1 == cap and any(all(ivs[m]["shape"] != x for m in todo) for x in range(A) if x != alpha):
            # the last interval the cap allows would open a slot that no member left can close (with two shapes:
            # every chain of the wrong parity); those states were half the children's work
            return
        for k, g, flip in _placements(problem, cur, cur["betas"][b][1]):
            if not glu.insert_ok(k, g, db):
                continue
            conn = [None] * A
            conn[alpha] = ("a", b)
            nxt, nb = _insert(problem, cur, k, g, flip, c, tuple(conn), toggle_rev(f), alpha)
            _set_conn(nxt, b, alpha, ("a", nb))
            grow(nxt, rest + [(nb, x) for x in range(A) if x != alpha], todo, n_beta + 1)

    if room < (con["n_beta"] or 1):
        return out
    glu = _Gluing(problem, node, a)
    for k, g, flip in _placements(problem, node, None):
        if not glu.insert_ok(k, g, glu.interval[root]):
            continue
        conn = [None] * A
        conn[a] = ("e", root)
        first, b0 = _insert(problem, node, k, g, flip, c, tuple(conn), identity_form(problem["n_theta"]), a)
        grow(first, [(b0, x) for x in range(A) if x != a], [m for m in con["members"] if m != root], 1)
    return out
