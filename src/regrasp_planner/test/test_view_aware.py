"""The view-aware selector: unseen surface on the hull, ranking by what the views would
show, the paper's order among equals, and its update-ratio prediction."""
import sys
from pathlib import Path

import numpy as np
import pytest

from regrasp_planner.core.grasps import Hull
from regrasp_planner.core.graph import Node
from regrasp_planner.core.selectors import HeldGrasp, SelectionContext, make_selector
from regrasp_planner.core.view_aware import hull_surface_samples, unseen_fraction, unseen_targets
from regrasp_planner.core.visibility import OcclusionScene

sys.path.insert(0, str(Path(__file__).parent))
from selector_fixtures import FAR, W, graph_with, pose  # noqa: E402


def cube_samples(half=0.05, spacing=0.003, skip_top=False):
    g = np.linspace(-half, half, int(round(2 * half / spacing)) + 1)
    a, b = np.meshgrid(g, g)
    a, b = a.ravel(), b.ravel()
    faces = []
    for axis in range(3):
        for sign in (-1, 1):
            if skip_top and axis == 2 and sign == 1:
                continue
            p = np.zeros((len(a), 3))
            p[:, axis] = sign * half
            others = [k for k in range(3) if k != axis]
            p[:, others[0]], p[:, others[1]] = a, b
            faces.append(p)
    return np.unique(np.round(np.vstack(faces), 6), axis=0)


def test_unseen_targets_are_the_face_nobody_saw():
    full = cube_samples()
    hull = Hull.of(full)
    assert len(unseen_targets(hull.points, hull.faces, full)) == 0
    open_top = cube_samples(skip_top=True)
    t = unseen_targets(hull.points, hull.faces, open_top, spacing=0.004, gap=0.006)
    assert len(t) > 200
    assert np.allclose(t[:, 2], 0.05, atol=1e-6)            # only on the unseen face ...
    assert np.all(np.abs(t[:, :2]) < 0.05 - 0.006 + 5e-4)    # ... away from the seen edges 
    # one sample per ~spacing^2 of area: 6 faces of 0.1 m at 4 mm spacing
    assert abs(len(hull_surface_samples(hull.points, hull.faces, 0.004)) - 6 * 0.01 / 0.004 ** 2) < 10


def fake_ctx(planner, graph, history, seed, sees):
    full = cube_samples()
    observed = cube_samples(skip_top=True)
    return SelectionContext(graph, 0, history, np.random.default_rng(seed), planner.placement,
                            model_points=observed, observed_points=observed, hull=Hull.of(full),
                            views_see=lambda i, targets: sees(i, targets))


def test_the_candidate_whose_views_show_the_gap_comes_first(planner):
    cur = Node(0, 0, "left", pose([0, 0, 0]), W)
    cands = [Node(1, 1, "right", FAR[0], W), Node(2, 2, "right", FAR[1], W), Node(3, 3, "right", FAR[2], W)]
    g = graph_with(cur, cands)
    hist = [HeldGrasp(cur.pose, "left", W)]

    def sees(i, targets):   # node 2 looks at the open top; the others see half of it
        return np.ones(len(targets), bool) if i == 2 else np.arange(len(targets)) % 2 == 0

    paper_firsts = set()
    for seed in range(8):
        sel = make_selector("view_aware")
        r = sel.rank(fake_ctx(planner, g, hist, seed, sees))
        assert r[0] == 2 and sorted(r) == [1, 2, 3]
        assert sel.last_gains[2] == sel.last_targets > 0
        assert 0.1 < sel.predicted_update_ratio < 0.25            # one face of six
        paper_firsts.add(make_selector("paper").rank(fake_ctx(planner, g, hist, seed, sees))[0])
        # the two equal candidates keep the paper's relative order
        paper = make_selector("paper").rank(fake_ctx(planner, g, hist, seed, sees))
        assert [c for c in r if c != 2] == [c for c in paper if c != 2]
    assert len(paper_firsts) > 1          # the paper's choice is random; this one is not


def test_without_view_information_it_is_the_paper_selector(planner):
    cur = Node(0, 0, "left", pose([0, 0, 0]), W)
    cands = [Node(k + 1, k + 1, "right", FAR[k], W) for k in range(3)]
    g = graph_with(cur, cands)
    hist = [HeldGrasp(cur.pose, "left", W)]
    for seed in range(4):
        c = SelectionContext(g, 0, hist, np.random.default_rng(seed), planner.placement)
        sel = make_selector("view_aware")
        assert sel.rank(c) == make_selector("paper").rank(
            SelectionContext(g, 0, hist, np.random.default_rng(seed), planner.placement))
        assert sel.predicted_update_ratio == -1.0


@pytest.fixture(scope="module")
def box_held(planner):
    from regrasp_sim.core.objects import load_object
    samples = load_object("box").sample_surface(0.004, 0)
    node = planner.builder.nodes_from(planner.candidates(samples, 0))[0]
    return samples, HeldGrasp(node.pose, node.arm, node.width)


def test_planner_predicts_nothing_new_on_a_complete_model(planner, box_held):
    samples, held = box_held
    q = planner.rest_configuration()
    res = planner.plan_next_grasp(samples, held, [held], "view_aware", 0, q)
    assert res.success, res.message
    assert 0.0 <= res.predicted_update_ratio < 0.02
    assert planner.plan_next_grasp(samples, held, [held], "paper", 0, q).predicted_update_ratio == -1.0


def box_faces(size, spacing=0.003, skip=(), inset=0.0):
    """Points on the faces of an axis-aligned box centered at 0 (size: full extents, m),
    without the faces in `skip` ((axis, sign) pairs); `inset` shrinks the box."""
    half = np.asarray(size, float) / 2 - inset
    out = []
    for axis in range(3):
        u, v = [k for k in range(3) if k != axis]
        gu = np.linspace(-half[u], half[u], int(round(2 * half[u] / spacing)) + 1)
        gv = np.linspace(-half[v], half[v], int(round(2 * half[v] / spacing)) + 1)
        a, b = (x.ravel() for x in np.meshgrid(gu, gv))
        for sign in (-1, 1):
            if (axis, sign) in skip:
                continue
            p = np.zeros((len(a), 3))
            p[:, axis], p[:, u], p[:, v] = sign * half[axis], a, b
            out.append(p)
    return np.unique(np.round(np.vstack(out), 6), axis=0)


SIZE = (0.08, 0.06, 0.12)


def area_share(size, axis, gap=0.0):
    """Share of the box's surface taken by one face normal to `axis`, less a band `gap`
    wide along its edges (the band counts as seen: the seen faces' points are that near)."""
    x, y, z = size
    total = 2 * (x * y + y * z + x * z)
    u, v = [size[k] for k in range(3) if k != axis]
    return (u - 2 * gap) * (v - 2 * gap) / total


def test_a_box_seen_all_round_predicts_nothing_unseen():
    seen = box_faces(SIZE)
    hull = Hull.of(seen)
    assert unseen_fraction(hull.points, hull.faces, seen) < 0.005


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_box_seen_on_five_faces_predicts_the_sixth(axis):
    full = box_faces(SIZE)
    seen = box_faces(SIZE, skip=[(axis, 1)])
    hull = Hull.of(full)          # the five faces span the same hull
    f = unseen_fraction(hull.points, hull.faces, seen, spacing=0.003, gap=0.006)
    # one face of six, less the 6 mm band along the seen faces' edges
    assert f == pytest.approx(area_share(SIZE, axis, 0.006), abs=0.012)
    assert f > 0.6 * area_share(SIZE, axis)


def open_box(size=SIZE, wall=0.004):
    """A box open at +z with walls `wall` thick, seen everywhere, inside and out: its hull
    has a lid the object does not have."""
    outer = box_faces(size, skip=[(2, 1)])
    inner = box_faces(size, skip=[(2, 1)], inset=wall)
    inner = inner[inner[:, 2] < size[2] / 2 - 1e-6]
    return np.vstack([outer, inner + [0, 0, wall]])


def test_hull_surface_a_view_looked_at_and_saw_nothing_is_not_unseen():
    """A cup's opening: the hull's lid has no points however long one looks. Once a view
    looked straight at it (ray cast past the hull), it is not surface still to see; seen
    only from the side, it still is."""
    seen = open_box()
    hull = Hull.of(seen)
    scene = OcclusionScene([(hull.points, hull.faces)])
    lid = area_share(SIZE, 2, 0.004 + 0.006)    # the opening, less the band near the walls' tops
    assert unseen_fraction(hull.points, hull.faces, seen) > 0.8 * lid       # hull alone: the lid looks unseen

    def looked_from(*cameras):
        return lambda pts: np.any([scene.visible(np.asarray(c, float), pts) for c in cameras], axis=0)

    assert unseen_fraction(hull.points, hull.faces, seen, looked_at=looked_from([0.0, 0.1, 0.6])) < 0.005
    side = unseen_fraction(hull.points, hull.faces, seen, looked_at=looked_from([0.6, 0, 0], [0, -0.6, 0]))
    assert side > 0.8 * lid


def test_the_selector_predicts_what_no_view_taken_looked_at(planner):
    # Five faces seen; the views taken looked at half of the sixth: the other half is the
    # unseen fraction, and the candidate that sees all of it predicts that much.
    cur = Node(0, 0, "left", pose([0, 0, 0]), W)
    cands = [Node(1, 1, "right", FAR[0], W), Node(2, 2, "right", FAR[1], W)]
    g = graph_with(cur, cands)
    hist = [HeldGrasp(cur.pose, "left", W)]
    full, seen = box_faces(SIZE), box_faces(SIZE, skip=[(2, 1)])

    def ctx(toured):
        return SelectionContext(g, 0, hist, np.random.default_rng(0), planner.placement, model_points=seen,
                                observed_points=seen, hull=Hull.of(full),
                                views_see=lambda i, t: np.full(len(t), i == 2), toured_see=toured)

    sel = make_selector("view_aware")
    assert sel.rank(ctx(None))[0] == 2
    whole = sel.predicted_unseen_fraction
    assert whole == pytest.approx(area_share(SIZE, 2, 0.006), abs=0.012)
    assert sel.predicted_update_ratio == pytest.approx(whole)     # node 2 sees all of it
    sel.rank(ctx(lambda t: t[:, 0] < 0))
    assert sel.predicted_unseen_fraction == pytest.approx(whole / 2, abs=0.01)
    assert sel.predicted_for(2) == pytest.approx(sel.predicted_unseen_fraction)
    assert sel.predicted_for(1) == 0.0
    sel.rank(ctx(lambda t: np.ones(len(t), bool)))
    assert sel.predicted_unseen_fraction == 0.0 and sel.predicted_update_ratio == 0.0


@pytest.fixture(scope="module")
def synthetic_box_held(planner):
    import trimesh
    pts, _ = trimesh.sample.sample_surface_even(trimesh.creation.box(extents=SIZE), 6000, seed=0)
    pts = np.asarray(pts)
    node = planner.builder.nodes_from(planner.candidates(pts, 0))[0]
    return pts, HeldGrasp(node.pose, node.arm, node.width)


def test_planner_predicts_a_face_its_tour_did_not_look_at(planner, synthetic_box_held):
    """With real views: the face of the box the held grasp's views looked at least is
    hidden; the prediction finds it (worth a re-grasp), and the unseen fraction is about
    its share of the surface. A face the views looked straight at, with no point on it,
    is not the object's surface (as a cup's opening): nothing to predict there."""
    pts, held = synthetic_box_held
    q = planner.rest_configuration()
    planner.plan_views(held, q, pts)            # the tour of the held grasp
    hull = Hull.of(pts)
    normals = [(a, s) for a in range(3) for s in (-1, 1)]
    grid = box_faces(SIZE, spacing=0.01)
    on = [np.isclose(s * grid[:, a], SIZE[a] / 2) for a, s in normals]
    looked = planner._toured_see([held], q, pts, hull, grid)
    share_looked = np.array([looked[m].mean() for m in on])
    hidden, watched = normals[int(np.argmin(share_looked))], normals[int(np.argmax(share_looked))]
    assert share_looked.min() < 0.3 and share_looked.max() > 0.9, share_looked
    # A planner that was not asked for that tour's views (restarted) plans them again.
    toured, planner._toured = planner._toured, {}
    try:
        again = planner._toured_see([held], q, pts, hull, grid)
    finally:
        planner._toured = toured
    assert np.mean(again == looked) > 0.9

    def without(face):
        a, s = face
        return pts[~(s * pts[:, a] > SIZE[a] / 2 - 1e-3)]

    res = planner.plan_next_grasp(without(hidden), held, [held], "view_aware", 0, q)
    assert res.success, res.message
    share = area_share(SIZE, hidden[0])
    assert 0.4 * share < res.predicted_unseen_fraction <= share + 0.01
    assert res.predicted_update_ratio > 0.05
    assert all(p.predicted_unseen_fraction == res.predicted_unseen_fraction for p in res.plans)
    res = planner.plan_next_grasp(without(watched), held, [held], "view_aware", 0, q)
    assert res.success, res.message
    assert res.predicted_unseen_fraction < 0.3 * area_share(SIZE, watched[0])
