"""Half-edge check that a (partial) connectivity can still be a planar arrangement (§3, §6 "Connectivity").

One arrangement is modelled as polygons glued along darts: each dissection piece is a
face whose darts are its boundary intervals in the arrangement's counter-clockwise
order, with an open *gap* dart between consecutive intervals where more intervals may
still be inserted; the input shape is one more face (the outer face) whose darts are
its boundary intervals in clockwise order.  Adjacent intervals are glued to each other,
an external interval is glued to the input interval it reconstructs.

A complete, valid arrangement is a sphere (V - E + F = 2, nothing open) in which no face passes a
vertex twice (pinched_darts).  For a partial one we use that gluing never lowers the genus and
that opening a gap never raises it, so every connected component must have genus 0; a connection
that makes the genus positive (Fig. 15) can never be repaired and is rejected, and so is one
that pinches a face.

The check runs for every candidate insertion of the tree search (≈ 3 000 per second per
worker on dog ↔ bone), so it is compiled (numba) and works on flat dart arrays.
"""
import numpy as np
from numba import njit


@njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def _union(parent, a, b):
    ra, rb = _find(parent, a), _find(parent, b)
    if ra != rb:
        parent[ra] = rb


@njit(cache=True)
def _vertices(nxt, glue):
    """Union-find parents of the dart tails: gluing d~e identifies tail(d)=head(e)=tail(next e) and vice versa."""
    vpar = np.arange(len(nxt))
    for d in range(len(nxt)):
        e = glue[d]
        if e > d:
            _union(vpar, d, nxt[e])
            _union(vpar, nxt[d], e)
    return vpar


@njit(cache=True)
def _face_components(face_of, glue, n_faces):
    """The connected component (a root face) of every face, faces joined by glued darts."""
    fpar = np.arange(n_faces)
    for d in range(len(glue)):
        if glue[d] > d:
            _union(fpar, face_of[d], face_of[glue[d]])
    comp = np.full(n_faces, 0)
    for f in range(n_faces):
        comp[f] = _find(fpar, f)
    return comp


@njit(cache=True)
def _boundary_cycles(nxt, glue):
    """(cycle of every open dart, -1 for glued ones; number of cycles, -1 when a walk does not close).

    From an open dart, turn around its head vertex through glued darts to the next open one."""
    n = len(nxt)
    cyc = np.full(n, -1)
    k = 0
    for d in range(n):
        if glue[d] >= 0 or cyc[d] >= 0:
            continue
        cur = d
        while cyc[cur] < 0:
            cyc[cur] = k
            e = nxt[cur]
            guard = 0
            while glue[e] >= 0:
                e = nxt[glue[e]]
                guard += 1
                if guard > n:
                    return cyc, -1
            cur = e
        k += 1
    return cyc, k


@njit(cache=True)
def flat_darts(lens, flat, rev, outer, codes, step, n_intervals):
    """One arrangement's darts from flat arrays: pieces' interval ids concatenated (`flat`, `lens`
    per piece, `rev`: the piece's order reversed in this arrangement), the shape's intervals in
    boundary order (`outer`), per interval its connection code (-1 open, b ≥ 0 adjacent to interval
    b, -2 - i external to input interval i) and `step` darts per interval (2: a gap dart after
    each).  Returns (nxt, face_of, glue, dart of each dissection interval, dart of each input
    interval or -1): the pieces are faces 0.., the input shape the last face, its darts clockwise."""
    nb = len(flat)
    n_pieces = len(lens)
    n = step * nb + len(outer)
    nxt = np.full(n, 0)
    face_of = np.full(n, 0)
    dart_of_beta = np.full(nb, 0)
    pos = 0
    start = 0
    for k in range(n_pieces):
        size = lens[k]
        m = step * size
        for i in range(size):
            b = flat[start + size - 1 - i] if rev[k] else flat[start + i]
            dart_of_beta[b] = pos + step * i
        for j in range(m):
            nxt[pos + j] = pos + j + 1
            face_of[pos + j] = k
        nxt[pos + m - 1] = pos
        pos += m
        start += size
    first = pos
    dart_of_interval = np.full(n_intervals, -1)
    for j in range(len(outer)):
        dart_of_interval[outer[j]] = n - 1 - j
        nxt[first + j] = first + j + 1
        face_of[first + j] = n_pieces
    nxt[n - 1] = first
    glue = np.full(n, -1)
    for b in range(nb):
        c = codes[b]
        if c == -1:
            continue
        d = dart_of_beta[b]
        e = dart_of_beta[c] if c >= 0 else dart_of_interval[-c - 2]
        glue[d] = e
        glue[e] = d
    return nxt, face_of, glue, dart_of_beta, dart_of_interval


@njit(cache=True)
def genus_zero_darts(nxt, face_of, glue, n_faces, complete):
    """nxt[d]: the next dart of d's face; face_of[d]: its face; glue[d]: the dart glued to d or -1.
    complete: every dart must be glued and the result one sphere.

    True when every connected component has genus 0 (and, if complete, the whole is one sphere)."""
    n = len(nxt)
    if complete:
        for d in range(n):
            if glue[d] < 0:
                return False
    vpar = _vertices(nxt, glue)
    comp = _face_components(face_of, glue, n_faces)
    chi_b = np.zeros(n_faces, np.int64)  # per component: V - E + F + boundary cycles, 2 at genus 0 (χ = 2 - 2g - b)
    for f in range(n_faces):
        chi_b[comp[f]] += 1
    v_seen = np.zeros(n, np.bool_)
    for d in range(n):
        c = comp[face_of[d]]
        r = _find(vpar, d)
        if not v_seen[r]:
            v_seen[r] = True
            chi_b[c] += 1
        if glue[d] < 0 or d < glue[d]:
            chi_b[c] -= 1
    cyc, k = _boundary_cycles(nxt, glue)
    if k < 0:
        return False
    first = np.full(k, -1, np.int64)
    for d in range(n):
        if cyc[d] >= 0 and first[cyc[d]] < 0:
            first[cyc[d]] = d
            chi_b[comp[face_of[d]]] += 1
    roots = 0
    for f in range(n_faces):
        if comp[f] == f:
            roots += 1
            if chi_b[f] != 2:
                return False
    return not complete or roots == 1


@njit(cache=True)
def pinched_darts(nxt, face_of, glue, n_faces, step):
    """True when a face's boundary passes one vertex at two of its corners: the piece (or the input shape,
    the last face) would touch itself there, which no simple polygon does.  A sphere allows it (two pieces
    meeting at a point, the outer face passing that point twice, is one).

    Partial arrangements (step 2, a gap dart after each piece interval): gluing more darts only merges
    vertices, and every corner stays a corner, so a pinch never goes away; the one exception is a gap
    dart's tail and the next dart's, the same corner when nothing is inserted there.  The darts are laid
    out as flat_darts lays them (each face's darts consecutive, a piece's gaps at odd offsets from its first)."""
    n = len(nxt)
    vpar = _vertices(nxt, glue)
    start = np.full(n_faces, -1)
    for d in range(n):
        if start[face_of[d]] < 0:
            start[face_of[d]] = d
    owner = np.full(n, -1)  # vertex -> the dart whose tail last claimed it
    visit = np.full(n, -1)  # vertex -> face that claimed it
    for d in range(n):
        f = face_of[d]
        r = _find(vpar, d)
        if visit[r] == f:
            o = owner[r]
            gap_o = step == 2 and f < n_faces - 1 and (o - start[f]) % 2 == 1
            gap_d = step == 2 and f < n_faces - 1 and (d - start[f]) % 2 == 1
            if not ((gap_o and nxt[o] == d) or (gap_d and nxt[d] == o)):
                return True
        visit[r] = f
        owner[r] = d
    return False


def genus_zero(faces, glue, complete):
    """faces: list of lists of dart ids (each list is one face's cycle, darts 0..n-1 all used once);
    glue: dict dart -> dart (symmetric).  complete: every dart must be glued and the result a sphere.

    Returns True when every connected component has genus 0 (and, if complete, the whole is one sphere)."""
    return bool(genus_zero_darts(*dart_arrays(faces, glue), complete))


def dart_arrays(faces, glue):
    """(nxt, face_of, glue, number of faces) of faces given as lists of dart ids and glue as a dict
    dart -> dart (both directions are set from either)."""
    n = sum(len(f) for f in faces)
    nxt = np.empty(n, np.int64)
    face_of = np.empty(n, np.int64)
    for fi, f in enumerate(faces):
        for i, d in enumerate(f):
            nxt[d] = f[(i + 1) % len(f)]
            face_of[d] = fi
    g = np.full(n, -1, np.int64)
    for d, e in glue.items():
        g[d], g[e] = e, d
    return nxt, face_of, g, len(faces)


@njit(cache=True)
def boundary_labels(nxt, face_of, glue, n_faces):
    """(boundary cycle of every open dart, -1 for glued ones; connected component of every face).

    In a genus-0 partial arrangement, gluing two open darts keeps every component at genus 0
    exactly when they lie on the same boundary cycle (it splits in two) or in different
    components (they merge): two cycles of one component joined would add a handle.  So one
    labelling answers the check for every candidate connection of a slot."""
    cyc, _ = _boundary_cycles(nxt, glue)
    return cyc, _face_components(face_of, glue, n_faces)


@njit(cache=True)
def gluing_labels(lens, flat, rev, outer, codes, n_intervals):
    """boundary_labels of a partial arrangement built by flat_darts (step 2), in one compiled call:
    (boundary cycle of every dart, component of every dart's face, dart of each dissection
    interval, dart of each input interval or -1)."""
    nxt, face_of, glue, dart_of_beta, dart_of_interval = flat_darts(lens, flat, rev, outer, codes, 2, n_intervals)
    cyc, _ = _boundary_cycles(nxt, glue)
    comp = _face_components(face_of, glue, len(lens) + 1)
    return cyc, comp[face_of], dart_of_beta, dart_of_interval


def warm_up():
    """Compile (or load from numba's cache) every kernel the tree search calls, with the argument types it passes,
    before a timed search starts: compiling inside the first search took 2–3 s, so on a fresh install a polygon
    partition's 1.5 s first look (dissect.POLYGON_LOOK_SECONDS) ran out before its exact answer and the screen
    returned another partition's (the isosceles triangle ↔ parallelogram: set 19 instead of 1).  The arrangement is
    one piece with two intervals, each external to one of the shape's two intervals."""
    lens, flat, outer, codes = (np.array(v, np.int64) for v in ([2], [0, 1], [0, 1], [-2, -3]))
    rev = np.zeros(1, np.bool_)
    for step in (1, 2):
        nxt, face_of, glue, _, _ = flat_darts(lens, flat, rev, outer, codes, step, 2)
        genus_zero_darts(nxt, face_of, glue, 2, step == 1)
        pinched_darts(nxt, face_of, glue, 2, step)
    gluing_labels(lens, flat, rev, outer, codes, 2)
