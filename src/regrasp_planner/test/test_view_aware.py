"""The view-aware selector: unseen surface on the hull, ranking by what the views would
show, the paper's order among equals, and its update-ratio prediction."""
import sys
from pathlib import Path

import numpy as np
import pytest

from regrasp_planner.core.grasps import Hull
from regrasp_planner.core.graph import Node
from regrasp_planner.core.selectors import HeldGrasp, SelectionContext, make_selector
from regrasp_planner.core.view_aware import hull_surface_samples, unseen_targets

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


def test_planner_predicts_the_hidden_face(planner, box_held):
    samples, held = box_held
    top = samples[:, 2] > samples[:, 2].max() - 1e-3
    res = planner.plan_next_grasp(samples[~top], held, [held], "view_aware", 0, planner.rest_configuration())
    assert res.success, res.message
    assert res.predicted_update_ratio > 0.05   # a face of the box is worth a re-grasp
