"""Will a parallel-jaw grasp hold the object? A quasi-static model of the pads' grip.

The planner scores every grasp candidate with `hold_margin`, from what it knows: the
(partial) model cloud and its convex hull, the gripper's pad geometry (`gripper.py`, the
same fingertip windows the candidates are built with) and the hand orientations the
grasp will take (the tour of views after the handover). The terms:

- **contact patches**: per fingertip, the fraction of its face the model's points cover
  within `tolerance` of where its side's pads stop along the closing stroke (the outermost
  model point in their windows: a face under a pad covers much of it, a rim or an edge
  little), and whether the object lies between the pads along the stroke -- a side whose
  fingertips touch nothing closes on air, an object reaching the open pads is not between
  them;
- **friction**: every touching fingertip is one soft-finger contact, with the pinch force
  of its side shared by patch area. Its Coulomb friction carries the weight's component
  across the closing axis; the torque of the weight about the closing axis (the contact
  line) is resisted by those contacts' friction times their distance from the pivot plus
  their torsional friction about the contact normal (torque per newton of normal force,
  m). Force and torque load the same contacts: the grasp holds while
  (f / F_max)^2 + (tau / T_max)^2 <= 1 (an elliptic limit surface, as the sim's
  elliptic friction cones are);
- **gravity**: the weight in the hand frame for every orientation given (the tour's), or,
  given none, the worst direction of all; its torque with the center of mass anywhere
  within `com_error` of the estimate (the partial hull's centroid, `com_estimate`: the
  bound grows with the hull surface no point has been seen on);
- **pose uncertainty**: `clearances` turns the kinematic error that registration has
  measured into the clearance the hands keep from each other and the fingers from the
  object.

The coefficients (sliding and torsional friction, the gripper's effort) are the sim's:
`contact_coefficients` reads them from its physics settings, the pinch force follows from
the effort and the gripper's geometry by virtual work (F = tau / |d gap / d q|).

The **hold margin** is s - 1, with s the factor by which the weight could grow before the
grasp slips in its worst orientation (s solves the limit surface at equality): > 0 holds,
with that much to spare (0.5: it would hold 1.5 times the weight); -1 when a side touches
nothing. `Hold.limits` names the term that decides it.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from regrasp_common.core.robot import GRAVITY  # m/s^2
DOWN = np.array([0.0, 0.0, -1.0])   # gravity's direction in the world frame
# A contact patch below this share of a fingertip's face is a sliver (a rim, an edge): the
# hull's contact plane is then a guess, reported as a reason.
SMALL_PATCH = 0.1


@dataclasses.dataclass(frozen=True)
class ContactCoefficients:
    """Pad-object friction (the sim's contact settings)."""

    friction: float    # sliding (Coulomb) coefficient, dimensionless
    torsion: float     # torsional friction: torque per newton of normal force about the normal (m)
    effort: float      # gripper joint effort the fingers squeeze with (N*m)


def contact_coefficients() -> ContactCoefficients:
    """The sim's pad friction (sliding, torsional) and gripper effort, read from its physics
    settings (`regrasp_sim.core.model_builder.PhysicsConfig`: condim 4 contacts, friction
    = (sliding, torsional, rolling))."""
    from regrasp_sim.core.model_builder import PhysicsConfig
    p = PhysicsConfig()
    return ContactCoefficients(float(p.friction[0]), float(p.friction[1]), float(p.gripper_effort))


def pinch_force(gripper, effort: float) -> float:
    """Least squeeze per side (N) over the closing range at joint effort `effort` (N*m), by
    virtual work: F = effort / |d gap / d q|, bounded also by the URDF's effort limit."""
    lim = gripper.robot.full_model.effortLimit
    j = gripper.robot.full_model.getJointId(gripper.joint)
    iv = gripper.robot.full_model.joints[j].idx_v
    if 0 <= iv < len(lim) and np.isfinite(lim[iv]) and lim[iv] > 0:
        effort = min(effort, float(lim[iv]))
    g, w = gripper._table_g, gripper._table_w
    closing = w > 0
    if closing.sum() < 2:
        raise ValueError(f"gripper '{gripper.arm}': no closing range with the pads apart")
    rate = np.abs(np.gradient(w[closing], g[closing]))
    return float(effort / rate.max())


@dataclasses.dataclass(frozen=True)
class GripModel:
    """What one gripper squeezes with: the pinch force per side (N) and the pads' friction."""

    pinch_force: float
    friction: float
    torsion: float

    @classmethod
    def of(cls, gripper, coefficients: ContactCoefficients | None = None) -> "GripModel":
        c = coefficients or contact_coefficients()
        return cls(pinch_force(gripper, c.effort), c.friction, c.torsion)


@dataclasses.dataclass
class Patch:
    """One fingertip's contact with the model at a planned grasp."""

    side: float               # +1: side A (on +closing axis), -1: side B
    fraction: float           # share of the fingertip's face the model covers (0..1)
    center: np.ndarray        # patch center (b, a): across the fingers, along the approach (hand frame)
    blocked: bool             # the object reaches the open pad: it is not between the pads


def pad_patches(points: np.ndarray, pose: np.ndarray, gripper, width: float, tolerance: float = 0.004,
                cell: float = 0.004) -> list[Patch]:
    """Per fingertip (gripper.fingertip_windows): the share of its face that model points cover
    on a `cell` grid within `tolerance` of where its side's pads stop -- at the outermost
    model point in that side's windows, the planned contact plane when none is farther (the
    fingertips of one side move together) -- and the patch's center. `blocked`: that point is
    no nearer than the open pad, so the pads do not close around the object."""
    pts = np.asarray(points, float).reshape(-1, 3)
    R, t = np.asarray(pose, float)[:3, :3], np.asarray(pose, float)[:3, 3]
    c = gripper.grasp_center_for_width(width)
    ca, aa = gripper.closing_axis, gripper.approach_axis
    ba = np.cross(ca, aa)
    near = np.linalg.norm(pts - (R @ c + t), axis=1) < 0.5 * gripper.max_width + 0.12
    p = (pts[near] - t) @ R - c                       # hand frame, origin at the grasp center
    y, xb, za = p @ ca, p @ ba, p @ aa + c @ aa
    half_open = 0.5 * gripper.max_width
    windows = gripper.fingertip_windows(width)
    wins = [(xb > b_lo) & (xb < b_hi) & (za > a_lo) & (za < a_hi) for _, b_lo, b_hi, a_lo, a_hi in windows]
    stop = {}
    for side in (1.0, -1.0):
        s = np.concatenate([side * y[w] for (sd, *_), w in zip(windows, wins) if sd == side] or [np.zeros(0)])
        s = s[s < half_open + tolerance]  # past the open pad: another part of the object, outside the hand
        stop[side] = max(0.5 * width, float(s.max())) if len(s) else 0.5 * width
    out = []
    for (side, b_lo, b_hi, a_lo, a_hi), win in zip(windows, wins):
        m = win & (np.abs(side * y - stop[side]) < tolerance)
        blocked = stop[side] >= half_open - tolerance
        nb, na = max(int(np.ceil((b_hi - b_lo) / cell)), 1), max(int(np.ceil((a_hi - a_lo) / cell)), 1)
        if not m.any():
            out.append(Patch(side, 0.0, np.array([0.5 * (b_lo + b_hi), 0.5 * (a_lo + a_hi)]), blocked))
            continue
        ib = np.clip(((xb[m] - b_lo) / cell).astype(int), 0, nb - 1)
        ia = np.clip(((za[m] - a_lo) / cell).astype(int), 0, na - 1)
        out.append(Patch(side, len(np.unique(ib * na + ia)) / float(nb * na),
                         np.array([float(xb[m].mean()), float(za[m].mean())]), blocked))
    return out


def com_estimate(hull, points: np.ndarray, unseen_distance: float = 0.006, floor: float = 0.005,
                 samples: int = 2000, seed: int = 0, covered=None) -> tuple[np.ndarray, float]:
    """Center of mass from the partial model, and a bound on its error (m).

    The estimate is the centroid of the solid the hull bounds (uniform density). The part of
    the hull's surface with no model point within `unseen_distance` (area A_u) is where the
    object may go on unseen: the bound lets it go on past that surface as a prism as deep as
    the unseen surface is wide (sqrt A_u), of the same density, and takes the centroid's
    shift by that missing volume V_m, V_m / (V + V_m) times its distance (the unseen samples'
    mean distance from the centroid plus half the depth). `floor` (m) is the least error kept
    for a density that is not uniform (a vessel's walls and base, a filled bottle).
    `covered`: a mask function of points, True where a hand holds or held the object -- its
    pads bound the object there, which does not go on past the hull under them."""
    from scipy.spatial import cKDTree
    c = np.asarray(hull.centroid, float)
    from regrasp_common.core.metrics import sample_surface
    s = sample_surface(hull.points, hull.faces, seed=seed, count=samples)
    d = cKDTree(np.asarray(points, float).reshape(-1, 3)).query(s)[0]
    unseen = d > unseen_distance
    if covered is not None:
        unseen &= ~np.asarray(covered(s), bool)
    if not unseen.any():
        return c, float(floor)
    a_u = float(unseen.mean() * hull.areas.sum())
    depth = math.sqrt(a_u)
    v_m = a_u * depth
    share = v_m / (hull_volume(hull) + v_m)
    dist = float(np.linalg.norm(s[unseen] - c, axis=1).mean()) + 0.5 * depth
    return c, float(max(floor, share * dist))


def hull_volume(hull) -> float:
    """Volume (m^3) of the solid the hull bounds (outward faces)."""
    ref = hull.points.mean(0)
    tri = hull.points[hull.faces] - ref
    return float(abs(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum()) / 6.0)


@dataclasses.dataclass
class Hold:
    """The hold margin of one grasp and what decides it."""

    margin: float             # s - 1: > 0 holds with that much to spare; -1 touches nothing
    limits: str               # the term that decides: "no contact", "blocked stroke", "force", "torque"
    patch: float              # least contact patch over the touching sides (0..1)
    worst_rotation: int       # index of the worst orientation given (-1: the worst of all directions)
    lever: float              # the worst lever of the weight about the contact line, error bound included (m)
    reasons: list = dataclasses.field(default_factory=list)
    # The margin with the center of mass at its estimate (no error bound): whether the grasp
    # is predicted to hold, where `margin` says how robustly (-1 with it when nothing holds).
    nominal: float = -1.0

    def why(self) -> str:
        return "; ".join(self.reasons)


def hold_margin(points: np.ndarray, pose: np.ndarray, gripper, width: float, grip: GripModel, mass: float,
                com: np.ndarray, com_error: float = 0.0, rotations: Sequence[np.ndarray] | None = None,
                tolerance: float = 0.004) -> Hold:
    """How many times over (less one) the grasp at `pose` (hand in object frame, pads `width`
    apart) holds an object of `mass` (kg) with its center of mass within `com_error` (m) of
    `com` (object frame), for every hand orientation of `rotations` (world <- hand, 3x3;
    None: the worst of all directions). See the module docstring for the model."""
    pose = np.asarray(pose, float)
    patches = pad_patches(points, pose, gripper, width, tolerance)
    ca, aa = gripper.closing_axis, gripper.approach_axis
    ba = np.cross(ca, aa)
    reasons = []
    touching = [p for p in patches if p.fraction > 0]
    sides = {s: [p for p in touching if p.side == s] for s in (1.0, -1.0)}
    least = min((sum(p.fraction for p in sides[s]) / max(1, sum(1 for p in patches if p.side == s))
                 for s in sides), default=0.0)
    if any(not v for v in sides.values()):
        empty = [("A" if s > 0 else "B") for s, v in sides.items() if not v]
        return Hold(-1.0, "no contact", 0.0, -1, math.inf,
                    [f"the pad on side {', '.join(empty)} touches nothing in the model (it would close on air)"])
    if any(p.blocked for p in patches):
        reasons.append("the object reaches the open pads: they do not close around it")
        return Hold(-1.0, "blocked stroke", least, -1, math.inf, reasons)
    # One contact per touching fingertip, its side's force shared by patch area.
    F = grip.pinch_force
    cts, normal = [], []
    for s, group in sides.items():
        total = sum(p.fraction for p in group)
        for p in group:
            cts.append(p.center)
            normal.append(F * p.fraction / total)
    cts, normal = np.array(cts), np.array(normal)
    pivot = (normal[:, None] * cts).sum(0) / normal.sum()          # (b, a) on the contact line
    f_max = grip.friction * float(normal.sum())                    # = 2 mu F
    t_max = float((normal * (grip.friction * np.linalg.norm(cts - pivot, axis=1) + grip.torsion)).sum())
    # The center of mass relative to the contact line (hand frame, across it: b, a).
    G = np.linalg.inv(pose)
    c_h = G[:3, :3] @ np.asarray(com, float) + G[:3, 3] - gripper.grasp_center_for_width(width)
    c_ba = np.array([c_h @ ba, c_h @ aa + gripper.grasp_center_for_width(width) @ aa])
    r = np.r_[c_ba - pivot]                          # lever in the (b, a) plane
    weight = max(float(mass), 1e-6) * GRAVITY
    def loads_with(error: float) -> list:
        if rotations is None or len(rotations) == 0:
            return [(weight, weight * (float(np.linalg.norm(r)) + error), 0.0)]
        out = []
        for Rw in rotations:
            g = np.asarray(Rw, float)[:3, :3].T @ DOWN               # gravity in the hand frame
            g_b, g_a, g_y = g @ ba, g @ aa, g @ ca
            across = math.hypot(g_b, g_a)                            # |g x closing axis|
            tau = abs(r[0] * g_a - r[1] * g_b) + error * across      # about the closing axis
            out.append((weight * across, weight * tau, weight * abs(g_y)))
        return out

    def weakest(loads: list) -> tuple[int, float]:
        worst, s_min = 0, math.inf
        for k, (f, tau, f_axial) in enumerate(loads):
            load = math.hypot(f / f_max, tau / max(t_max, 1e-12))
            s = 1.0 / load if load > 0 else math.inf
            if f_axial > 0:   # along the closing axis one pad pushes: it must not overcome the squeeze
                s = min(s, 2.0 * F / f_axial)
            if s < s_min:
                worst, s_min = k, s
        return worst, s_min

    loads = loads_with(com_error)
    worst, s_min = weakest(loads)
    s_nominal = weakest(loads_with(0.0))[1] if com_error > 0 else s_min
    f, tau, _ = loads[worst]
    limit = "force" if f / f_max >= tau / max(t_max, 1e-12) else "torque"
    lever = tau / weight
    if limit == "torque":
        reasons.append(f"the weight's torque about the contact line ({lever * 1000:.0f} mm lever with "
                       f"{com_error * 1000:.0f} mm of center-of-mass uncertainty) against the pads' "
                       f"{t_max * 1000:.0f} N*mm")
    else:
        reasons.append(f"the weight ({weight:.2f} N) against the pads' friction ({f_max:.2f} N)")
    if least < SMALL_PATCH:
        reasons.append(f"small contact patch ({least:.0%} of a fingertip's face)")
    return Hold(float(min(s_min, 1e6) - 1.0), limit, float(least), worst if rotations is not None and len(rotations)
                else -1, float(lever), reasons, nominal=float(min(s_nominal, 1e6) - 1.0))


@dataclasses.dataclass(frozen=True)
class Clearances:
    """Clearances (m) the plans keep, from the kinematic error registration measured."""

    hands: float      # between the two hands
    object: float     # between a moving hand and the object the other holds


def clearances(kinematic_error: float, resolution: float = 0.001) -> Clearances:
    """Each hand may be `kinematic_error` (m, the hand-in-object correction registration
    measured this session) off the model, in any direction: two hands meeting may be off by
    twice it relative to each other, a hand and the object the other one holds likewise
    (the object is placed by the holding hand's own error). `resolution` (m) covers the
    collision geometry's own error (hulls of meshes)."""
    e = max(float(kinematic_error), 0.0)
    if not np.isfinite(e):
        raise ValueError(f"kinematic error {kinematic_error} is not finite")
    return Clearances(hands=resolution + 2.0 * e, object=resolution + 2.0 * e)


def taker_holds(margin: float, measured_width: float, planned_width: float, width_tolerance: float) -> tuple[bool, str]:
    """May the giver let go? Only when the taker's grasp holds by the model (margin > 0) and its
    fingers stopped where the planned grasp puts them (within `width_tolerance`, m): fingers
    closed past the width hold nothing, fingers short of it are on something else."""
    if not margin > 0.0:
        return False, f"the taker's grasp would not hold (hold margin {margin:+.2f})"
    if measured_width < planned_width - width_tolerance:
        return False, (f"the taker's fingers closed past the grasp ({measured_width * 1000:.1f} mm < "
                       f"{planned_width * 1000:.1f} mm): nothing between them")
    if measured_width > planned_width + width_tolerance:
        return False, (f"the taker's fingers stopped short of the grasp ({measured_width * 1000:.1f} mm > "
                       f"{planned_width * 1000:.1f} mm)")
    return True, ""
