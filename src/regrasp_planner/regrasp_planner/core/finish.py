"""When a modeling session is finished: one rule, for the executive and the Table I tool.

The rule: a session is finished when no reachable grasp is predicted to add at least r of
new surface, the prediction being the selector's for its best candidate (the share of the
model's hull surface that no point covers, no view already taken looked at, and that
candidate's reachable views would see). Without a prediction (the paper's selector,
Algorithm 2) the last grasp's measured update ratio u stands in for it, which is the
paper's Algorithm 3 (u < r) exactly. A measured u < r also ends the session when the
re-grasp the prediction asks for cannot happen (no candidate, every handover failed, the
re-grasp limit), because u is the paper's measured signal and nothing better is left.

Why not u alone: u measures what the last grasp added, not what the next one would. A
grasp whose views mostly repeat earlier ones brings u < r while surface none of them
reached is still unseen (a brick with studs ended at coverage 0.90 with u = 0.063 < 0.1).
"""
from __future__ import annotations

import dataclasses
from typing import Sequence

#: "prediction": the rule above; "update_ratio": the paper's Algorithm 3 (u < r) only.
RULES = ("prediction", "update_ratio")


def rule_for(selector: str, rule: str = "auto") -> str:
    """The finish rule a session uses: `rule` unless "auto"; "auto" is the paper's
    Algorithm 3 for the paper's selector (what Table I compares) and the prediction for
    every other selector."""
    if rule == "auto":
        return "update_ratio" if selector == "paper" else "prediction"
    if rule not in RULES:
        raise ValueError(f"unknown finish rule '{rule}' (known: auto, {', '.join(RULES)})")
    return rule


@dataclasses.dataclass
class FinishDecision:
    finished: bool
    reason: str
    best_predicted: float = -1.0   # the best candidate's predicted share of new surface (-1: none)


def measured(u: float, r: float, regrasps: int) -> FinishDecision:
    """Algorithm 3: finished when u < r after at least one re-grasp (the first grasp has no
    earlier model: u = 1 by definition)."""
    if regrasps > 0 and u < r:
        return FinishDecision(True, f"update ratio {u:.4f} < r = {r:g}")
    why = "the first grasp" if regrasps == 0 else f"update ratio {u:.4f} >= r = {r:g}"
    return FinishDecision(False, why)


def predicted(u: float, r: float, regrasps: int, predictions: Sequence[float]) -> FinishDecision:
    """The finish rule once the next grasp is planned: `predictions` are the ranked plans'
    predicted shares of new surface (-1: the selector made none for that plan)."""
    if regrasps == 0:
        return FinishDecision(False, "the first grasp: what its hand hides is unknown")
    preds = [float(p) for p in predictions]
    if not preds or min(preds) < 0.0:
        d = measured(u, r, regrasps)
        return dataclasses.replace(d, reason=d.reason + " (no prediction for every candidate)")
    best = max(preds)
    if best < r:
        return FinishDecision(True, f"no reachable grasp would add >= r = {r:g}: the best predicts {best:.4f} "
                                    f"(update ratio {u:.4f})", best)
    why = f"the best reachable grasp predicts {best:.4f} >= r = {r:g} of new surface"
    if u < r:
        why += f" (the update ratio {u:.4f} < r says what the last grasp added, not what the next would)"
    return FinishDecision(False, why, best)


def without_regrasp(u: float, r: float, regrasps: int, why: str, unseen: float = -1.0) -> FinishDecision:
    """The re-grasp cannot happen (`why`): finished when the measured u < r, or when less
    than r of the surface is left unseen at all (`unseen`, the selector's estimate from the
    last planning call, with or without a plan; views taken since it only lower what is
    left; -1: none), after at least one re-grasp; else not."""
    d = measured(u, r, regrasps)
    if d.finished:
        return FinishDecision(True, f"{d.reason} and {why}")
    if regrasps > 0 and 0.0 <= unseen < r:
        return FinishDecision(True, f"less than r = {r:g} of the surface is left unseen (predicted {unseen:.4f} "
                                    f"by the last planning call) and {why}")
    return FinishDecision(False, why)
