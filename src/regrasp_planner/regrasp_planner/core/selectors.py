"""Next-grasp selectors behind one interface, looked up by name.

A selector ranks the current node's neighbors in the observation graph; the
first is the choice, the rest are the alternatives the executive tries after a
grasp failure. The context carries everything a selector may use: the graph,
the grasps held so far, a seeded random generator, the placement checker
("do two grippers overlap"), and lazily computed per-node view information
(reachable views and visible fractions), which the paper's selector ignores and
a view-aware selector will use.
"""
from __future__ import annotations

import dataclasses
from typing import Callable, Protocol

import numpy as np

from regrasp_common.core.transforms import angle_between

from .collision import PlacementChecker
from .graph import ObservationGraph


@dataclasses.dataclass
class HeldGrasp:
    """A grasp held earlier (or now): placement on the object and the arm."""

    pose: np.ndarray
    arm: str
    width: float
    id: int = -1          # Grasp.id; ids the planner issued must match what it issued


@dataclasses.dataclass
class SelectionContext:
    graph: ObservationGraph
    current: int                         # node index of the grasp held now
    history: list[HeldGrasp]             # every grasp held so far, oldest first (incl. current)
    rng: np.random.Generator
    placement: PlacementChecker
    node_views: Callable[[int], object] | None = None   # node index -> NodeViews (view-aware selectors)
    model_points: np.ndarray | None = None
    hull: object | None = None          # grasps.Hull of the model cloud (view-aware selectors)
    # Everything observed, before model_points was cleaned of points near the hands held so
    # far (where those hands were is observed, not a gap)
    observed_points: np.ndarray | None = None
    # (node index, points in the object frame) -> mask of the points some reachable view of
    # that node sees past the hull and the node's own hand (view-aware selectors)
    views_see: Callable[[int, np.ndarray], np.ndarray] | None = None
    # points in the object frame -> mask of the points some view already taken (the tours of
    # the grasps in history) looked at past the hull and that grasp's hand, away from the
    # hand (view-aware selectors: unseen hull surface looked at is not the object's surface)
    toured_see: Callable[[np.ndarray], np.ndarray] | None = None


class Selector(Protocol):
    name: str

    def rank(self, ctx: SelectionContext) -> list[int]:
        """Candidate node indices, best first (empty: no candidate)."""


class UnknownSelector(KeyError):
    pass


_REGISTRY: dict[str, Callable[[], Selector]] = {}


def register_selector(name: str):
    def deco(cls):
        cls.name = name
        _REGISTRY[name] = cls
        return cls
    return deco


def selector_names() -> list[str]:
    return sorted(_REGISTRY)


def make_selector(name: str) -> Selector:
    try:
        return _REGISTRY[name]()
    except KeyError:
        raise UnknownSelector(f"unknown selector '{name}' (known: {', '.join(selector_names())})") from None


@dataclasses.dataclass
class PaperSplit:
    """Algorithm 2's three sets, kept for inspection and tests."""

    no_collision: list[int]
    collide_other_hand: list[int]
    collide_same_hand: list[tuple[int, float]]   # (node, min rotation angle to colliding grasps)


def paper_split(ctx: SelectionContext, candidates: list[int]) -> PaperSplit:
    """Algorithm 2's sets (its lines 7-18): sort candidates by how they collide with previous grasps."""
    g = ctx.graph
    gnc, gcpa, gcps = [], [], []
    for c in candidates:
        n = g.nodes[c]
        same = [h for h in ctx.history if h.arm == n.arm]
        other = [h for h in ctx.history if h.arm != n.arm]
        angles = [angle_between(n.pose, h.pose) for h in same
                  if ctx.placement.grippers_collide(n.arm, n.pose, n.width, h.arm, h.pose, h.width)]
        if angles:
            gcps.append((c, min(angles)))
            continue
        if any(ctx.placement.grippers_collide(n.arm, n.pose, n.width, h.arm, h.pose, h.width) for h in other):
            gcpa.append(c)
        else:
            gnc.append(c)
    return PaperSplit(gnc, gcpa, gcps)


@register_selector("paper")
class PaperSelector:
    """Tsuda et al. 2012, Algorithm 2: the next grasp most dissimilar from previous
    grasps. (1) a random candidate colliding with no previous grasp; else (2) one
    colliding only with previous grasps of the other hand; else (3) one colliding
    with a previous grasp of the same hand, largest minimum rotation first."""

    name = "paper"

    def rank(self, ctx: SelectionContext) -> list[int]:
        """Algorithm 2 of the paper: the current node's neighbors, most dissimilar from the
        grasps held so far first (G_nc shuffled, then G_cpa shuffled, then G_cps by rotation)."""
        cands = ctx.graph.neighbors(ctx.current)
        s = paper_split(ctx, cands)
        nc = list(s.no_collision)
        ctx.rng.shuffle(nc)             # "select one randomly"
        pa = list(s.collide_other_hand)
        ctx.rng.shuffle(pa)
        ps = [c for c, _ in sorted(s.collide_same_hand, key=lambda t: -t[1])]
        return nc + pa + ps


# Selectors defined in their own modules register on import.
from . import view_aware  # noqa: E402,F401
