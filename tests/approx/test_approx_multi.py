"""Three or more shapes: connection constraints as groups, and a constructed exact triple.

`exact_triple(0, K)` glues wavy triangles along different edges in each arrangement: an
exact K-piece dissection of three different shapes whose groups are known, so the search,
the geometry, the placements and the document of three arrangements are checked against a
right answer, with the groups given (K = 3) and found by §5.1 for groups (K = 2, the CLI).
Mirroring one of its shapes gives a triple whose pieces are all flipped in that arrangement
only (`--allow-flip`, one mirror flag per piece and arrangement)."""
import itertools
import json

import numpy as np
import pytest
from shapely.geometry import Polygon
from shapely.ops import unary_union

from host.dissect.approx import model
from host.dissect.approx.construct import exact_triple, groups_at, mirror_shape
from host.dissect.approx.correspond import edge_vectors, form_candidates, groups_from_pairs
from host.dissect.approx.dissect import discretise, dissect, equal_parity
from host.dissect.approx.output import write_outputs
from host.errors import InputError, JobFailed

SEGMENTS = 72


def _placed(local, pl):
    q = np.asarray(local, float) * ([-1.0, 1.0] if pl["mirrored"] else [1.0, 1.0])
    a = np.radians(pl["angle_deg"])
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return Polygon(q @ R.T + pl["offset"])


def _check_document(doc, shapes):
    """Every arrangement uses every piece once, without overlaps, and its union matches its target."""
    assert len(doc["arrangements"]) == len(shapes) == len(doc["targets"])
    local = {p["id"]: p["outline"] for p in doc["pieces"]}
    for arr, shape in zip(doc["arrangements"], shapes):
        assert sorted(p["piece"] for p in arr["placements"]) == sorted(local)
        polys = [_placed(local[p["piece"]], p) for p in arr["placements"]]
        tgt = Polygon(shape["outline"])
        for a, b in itertools.combinations(polys, 2):
            assert a.intersection(b).area < 0.01 * tgt.area
        union = unary_union(polys)
        assert union.intersection(tgt).area / union.union(tgt).area >= 0.97


def _shape_files(shapes, folder):
    paths = []
    for s in shapes:
        p = folder / f"{s['name']}.json"
        p.write_text(json.dumps({"format": "kerf.shape/1", "name": s["name"],
                                 "outline": np.asarray(s["outline"]).tolist(), "holes": []}))
        paths.append(p)
    return paths


@pytest.fixture(scope="module")
def triple():
    return exact_triple(0)


def test_exact_three_piece_triple_with_known_groups(tmp_path):
    shapes, groups = exact_triple(0, K=3)
    pts, _, _ = discretise(shapes, SEGMENTS)
    doc = dissect(shapes, 3, segments=SEGMENTS, correspondences=[groups_at(pts, groups)], time_limit=120, seed=0)
    st = doc["stats"]
    assert len(st["iou"]) == 3 and all(v >= 0.97 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 1.0
    assert st["boundary_intervals"] == 9  # a path of three dissection intervals per group of five
    _check_document(doc, shapes)
    out = tmp_path / "t.json"
    write_outputs(doc, out, pieces_out=tmp_path / "t.pieces.json")
    assert len(json.loads(out.read_text())["arrangements"]) == 3
    svg = out.with_suffix(".svg").read_text()
    assert all(s["name"] in svg for s in shapes)  # one titled panel per arrangement


def test_whole_pipeline_finds_the_triple_through_the_cli(triple, run_kerf, tmp_path):
    shapes, _ = triple
    paths = _shape_files(shapes, tmp_path)
    out = tmp_path / "d.json"
    r = run_kerf("dissect", "approx", *paths, "--pieces", "2", "--segments", str(SEGMENTS), "--time-limit", "120",
                 "-o", out)
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert all(v >= 0.97 for v in doc["stats"]["iou"]), doc["stats"]["iou"]
    _check_document(doc, shapes)


def test_one_shape_is_bad_input(triple, run_kerf, tmp_path):
    shapes, _ = triple
    p = tmp_path / "one.json"
    p.write_text(json.dumps({"format": "kerf.shape/1", "name": "one",
                             "outline": np.asarray(shapes[0]["outline"]).tolist(), "holes": []}))
    r = run_kerf("dissect", "approx", p, "--pieces", "2", "-o", tmp_path / "o.json")
    assert r.returncode == 2
    assert "at least two shapes" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    with pytest.raises(InputError, match="at least two shapes"):
        dissect(shapes[:1], 2)


def _mirrored_third(shapes, groups):
    """The triple with shape 2 reflected in x (its outline turned back to counter-clockwise): the
    same pieces, every one mirrored in arrangement 2.  Members on shape 2 run the other way and
    are mirrored relative to the root (one more reversal and M_x)."""
    flip = lambda q: np.asarray(q, float) * [-1.0, 1.0]
    mgroups = [[(a, flip(q), flip(p), not r) if a == 2 else (a, p, q, r) for a, p, q, r in g] for g in groups]
    return shapes[:2] + [mirror_shape(shapes[2])], mgroups


def test_mirrored_triple_flips_pieces_in_one_arrangement_only():
    shapes, groups = _mirrored_third(*exact_triple(0, K=3))
    pts, _, _ = discretise(shapes, SEGMENTS)
    known = groups_at(pts, groups)
    for g, src in zip(known, groups):
        for m, (a, *_rest) in zip(g["members"], src):
            m["mir"] = a == 2
    with pytest.raises(JobFailed):  # without flips no set of pieces forms the mirror image
        dissect(shapes, 3, segments=SEGMENTS, correspondences=[known], time_limit=20, seed=0)
    doc = dissect(shapes, 3, segments=SEGMENTS, correspondences=[known], time_limit=120, seed=0, allow_flip=True)
    st = doc["stats"]
    assert all(v >= 0.97 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 1.0
    assert [[p["mirrored"] for p in a["placements"]] for a in doc["arrangements"]] == [[False] * 3, [False] * 3,
                                                                                       [True] * 3]
    assert st["flipped_pieces"] == [0, 1, 2]
    _check_document(doc, shapes)


def test_allow_flip_with_three_shapes_through_the_cli(triple, run_kerf, tmp_path):
    # groups found by §5.1: the triangles' edges are near-symmetric bumps, which fit their mirror
    # image and their reversal alike, so the members are marked "either" and the search decides
    shapes, _ = _mirrored_third(*triple)
    paths = _shape_files(shapes, tmp_path)
    out = tmp_path / "d.json"
    r = run_kerf("dissect", "approx", *paths, "--pieces", "2", "--segments", str(SEGMENTS), "--time-limit", "120",
                 "--allow-flip", "-o", out)
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert all(v >= 0.97 for v in doc["stats"]["iou"]), doc["stats"]["iou"]
    assert [[p["mirrored"] for p in a["placements"]] for a in doc["arrangements"]] == [[False] * 2, [False] * 2,
                                                                                       [True] * 2]
    _check_document(doc, shapes)


def _step_and_mirror():
    """Edge vectors of a unit-step polygon whose edges 0–7 are a lopsided step (up 3, over, down 1,
    over, down 1), and of its mirror image (reflected in x, run counter-clockwise again)."""
    E, N, W, S = [1, 0], [0, 1], [-1, 0], [0, -1]
    steps = [E, N, N, N, E, S, E, S] + [E] * 4 + [S] * 5 + [W] * 7 + [N] * 4
    a = np.cumsum(np.array([[0, 0]] + steps[:-1], float), axis=0)
    b = (a * [-1.0, 1.0])[::-1]
    return [edge_vectors(a), edge_vectors(b)]


def test_mirrored_members_are_found_with_allow_flip():
    # a lopsided step (up 3, over, down 1, over, down 1) on one shape and the mirror image of that
    # shape as the other: only the mirrored form (reflected, so run the other way) matches the step;
    # a symmetric step would match its reversal as well
    edges = _step_and_mirror()
    best = {k[1:]: v[0][0] for k, v in form_candidates(edges, 8, 8, 1.0, allow_flip=True)[(0, 0, 8)].items()
            if k[0] == 1}
    assert best[(True, True)] < 1e-9
    assert min(best.get(f, np.inf) for f in [(False, False), (True, False), (False, True)]) > 0.5
    assert not any(k[2] for k in form_candidates(edges, 8, 8, 1.0)[(0, 0, 8)])


def _member(shape, start, L=3, rev=False):
    return {"shape": shape, "start": start, "len": L, "rev": rev, "mir": False}


def test_group_sizes_follow_the_slot_count():
    assert model.group_beta_count(3, 3) == 1  # one interval per shape: one β external everywhere
    assert model.group_beta_count(4, 3) == 2
    assert model.group_beta_count(4, 4) == 1
    assert model.group_beta_count(2, 2) is None  # two shapes: chains of any length
    with pytest.raises(ValueError):
        model.group_beta_count(2, 3)  # a pair cannot close a tree of three-slot intervals
    edges = [np.tile([[1.0, 0.0]], (12, 1))] * 3
    with pytest.raises(ValueError, match="per shape"):  # 4 members, two β's, but odd counts on shapes 0 and 1
        model.make_problem(edges, [{"members": [_member(0, 0), _member(1, 0), _member(2, 0), _member(2, 6, rev=True)],
                                    "q": 0.0}], 2)
    pr = model.make_problem(edges, [{"members": [_member(0, 0), _member(1, 0), _member(2, 0)], "q": 0.0}], 2,
                            allow_flip=True)
    # a new piece may be mirrored in arrangement 1, 2, both or neither
    assert sorted(f for k, _, f in model._placements(pr, model.root_node(pr), None)) == [
        (False, False), (False, True), (True, False), (True, True)]


def test_expansion_fills_every_slot_of_a_group():
    edges = [np.tile([[1.0, 0.0]], (12, 1))] * 3
    one_each = {"members": [_member(0, 0), _member(1, 0), _member(2, 0)], "q": 0.0}
    pr = model.make_problem(edges, [one_each], 2)
    kids = model.children(pr, model.root_node(pr))
    assert kids and all(len(n["betas"]) == 1 for n in kids)
    assert all(n["conn"][0] == (("e", 0), ("e", 1), ("e", 2)) for n in kids)
    # two on shapes 0 and 1: two β's, adjacent in arrangement 2, each external on shapes 0 and 1
    # (shape 2's boundary has intervals of a second group, expanded after this one)
    pairwise = {"members": [_member(0, 0), _member(0, 6, rev=True), _member(1, 0), _member(1, 6, rev=True)], "q": 0.0}
    pr = model.make_problem(edges, [pairwise, {"members": [_member(0, 3), _member(1, 3), _member(2, 3)], "q": 0.0}], 2)
    assert pr["order"][0] == 0
    kids = model.children(pr, model.root_node(pr))
    assert kids
    for n in kids:
        assert len(n["betas"]) == 2 and n["conn"][0][2] == ("a", 1) and n["conn"][1][2] == ("a", 0)
        ext = sorted(c[1] for b in n["conn"] for c in b[:2])
        assert ext == [0, 1, 2, 3]  # every member reconstructed once, by a form with its flags
        for b, conns in enumerate(n["conn"]):
            for alpha in (0, 1):
                iv = pr["intervals"][conns[alpha][1]]
                assert n["form"][b][alpha][:2] == (iv["rev"], iv["mir"])


def test_segment_counts_get_one_parity():
    # every shape's count is Σ L_β minus pairs of adjacent intervals: all of one parity
    # lengths at their counts: every change costs one segment of rounding, so the longest arc that no
    # other shape's arc shares (17) takes it
    arcs = [None, np.array([10, 12, 17]), np.array([12, 10, 12])]
    lengths = [None, np.array([10.0, 12.0, 17.0]), np.array([12.0, 10.0, 12.0])]
    shared = [None, np.array([True, True, False]), np.array([True, True, True])]
    counts, arcs = equal_parity([30, 39, 34], arcs, lengths, shared)
    totals = [counts[0], int(arcs[1].sum()), int(arcs[2].sum())]
    assert len({t % 2 for t in totals}) == 1
    assert list(arcs[1]) == [10, 12, 18]
    assert equal_parity([22, 26], [None, None], [None, None], [None, None]) == ([22, 26], [None, None])


def test_pairs_mark_a_flip_tie_either():
    # two shapes: a straight interval fits its mirror image and its reversal alike (either); the
    # lopsided step fits only its mirror image (not either)
    edges = _step_and_mirror()
    t = form_candidates(edges, 8, 8, 1.0, allow_flip=True)[(0, 0, 8)][(1, True, True)][0][1]
    step_pair = ((0, 0, 8), (1, t, 8), 0.0, True)
    straight = ((0, 17, 5), (1, 3, 5), 0.0, False)  # five west edges on each shape
    groups = groups_from_pairs([step_pair, straight], edges)
    assert [g["members"][1]["either"] for g in groups] == [False, True]
    assert not any(g["members"][1]["either"] for g in groups_from_pairs([step_pair, straight]))
    forms = model.make_problem(edges, groups, 2, allow_flip=True)["intervals"][3]["forms"]
    assert forms == {(False, False), (True, True)}
