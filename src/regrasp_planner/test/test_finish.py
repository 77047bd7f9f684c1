"""The finish rule (core/finish.py): what ends a session, and why it says so."""
import pytest

from regrasp_planner.core import finish


def test_the_paper_selector_keeps_algorithm_3_and_the_others_use_the_prediction():
    assert finish.rule_for("paper") == "update_ratio"
    assert finish.rule_for("view_aware") == "prediction"
    assert finish.rule_for("paper", "prediction") == "prediction"
    with pytest.raises(ValueError, match="unknown finish rule 'often'"):
        finish.rule_for("paper", "often")


def test_algorithm_3():
    assert finish.measured(0.05, 0.1, 1).finished
    assert not finish.measured(0.1, 0.1, 1).finished
    assert not finish.measured(0.0, 0.1, 0).finished          # the first grasp: u = 1 by definition
    assert finish.measured(0.05, 0.1, 2).reason == "update ratio 0.0500 < r = 0.1"


def test_a_low_update_ratio_is_not_done_while_a_reachable_grasp_would_add_r():
    d = finish.predicted(0.063, 0.1, 2, [0.15, 0.04])
    assert not d.finished and d.best_predicted == 0.15
    assert "0.1500 >= r" in d.reason and "not what the next would" in d.reason


def test_done_when_no_reachable_grasp_would_add_r_whatever_the_update_ratio():
    d = finish.predicted(0.3, 0.1, 2, [0.03, 0.01])
    assert d.finished and d.best_predicted == 0.03
    assert d.reason == "no reachable grasp would add >= r = 0.1: the best predicts 0.0300 (update ratio 0.3000)"
    assert not finish.predicted(0.3, 0.1, 0, [0.0]).finished     # never at the first grasp


def test_without_a_prediction_for_every_candidate_the_update_ratio_decides():
    assert finish.predicted(0.05, 0.1, 1, [0.01, -1.0]).finished
    assert not finish.predicted(0.2, 0.1, 1, [0.01, -1.0]).finished
    assert finish.predicted(0.05, 0.1, 1, []).finished


def test_a_regrasp_that_cannot_happen_ends_by_the_update_ratio():
    d = finish.without_regrasp(0.06, 0.1, 3, "no grasp candidate")
    assert d.finished and d.reason == "update ratio 0.0600 < r = 0.1 and no grasp candidate"
    d = finish.without_regrasp(0.2, 0.1, 3, "no grasp candidate")
    assert not d.finished and d.reason == "no grasp candidate"


def test_without_a_regrasp_a_model_with_less_than_r_unseen_is_finished():
    d = finish.without_regrasp(0.3, 0.1, 1, "no grasp candidate", unseen=0.02)
    assert d.finished and "less than r = 0.1 of the surface is left unseen (predicted 0.0200" in d.reason
    assert not finish.without_regrasp(0.3, 0.1, 1, "no grasp candidate", unseen=0.15).finished
    assert not finish.without_regrasp(0.3, 0.1, 1, "no grasp candidate", unseen=-1.0).finished
    assert not finish.without_regrasp(0.3, 0.1, 0, "no grasp candidate", unseen=0.02).finished   # first grasp
