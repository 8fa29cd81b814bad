"""The whole pipeline (§5.1 correspondence search included, nothing given) on a constructed exact pair.

`exact_pair(2, 1)` is two wavy triangles glued along different edges: a 2-piece dissection of
the two unions exists exactly.  The correspondence search has to find the boundary intervals
and their pairing on its own (corners on sample points, equal segment counts for equal arcs),
then the tree search and eq. 1 have to reproduce both arrangements."""
from host.dissect.approx.construct import exact_pair, mirror_shape
from host.dissect.approx.dissect import dissect


def test_whole_pipeline_reproduces_a_constructed_exact_pair():
    a, b, _ = exact_pair(2, seed=1)
    doc = dissect([a, b], 2, segments=64, partitions=2, time_limit=120, seed=0, workers=1)
    st = doc["stats"]
    assert len(st["iou"]) == 2
    assert all(v >= 0.97 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 1.0
    assert len(doc["pieces"]) == 2


def test_allow_flip_solves_a_mirrored_exact_pair():
    # the second shape reflected: the same two pieces form it only when both are turned over.  The
    # wavy edges are near-symmetric bumps, whose mirror image and reversal fit alike (Q̄ ties), so
    # the search has to decide the flips
    a, b, _ = exact_pair(2, seed=0)
    doc = dissect([a, mirror_shape(b)], 2, time_limit=120, seed=0, workers=1, allow_flip=True)
    st = doc["stats"]
    assert all(v >= 0.97 for v in st["iou"]), st["iou"]
    assert st["max_angle_error_deg"] < 1.0
    assert st["flipped_pieces"] == [0, 1]
    assert [[p["mirrored"] for p in arr["placements"]] for arr in doc["arrangements"]] == [[False, False], [True, True]]
