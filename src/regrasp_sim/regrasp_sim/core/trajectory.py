"""Joint trajectory following (what a JointTrajectoryController does on the real robot).

Waypoints are interpolated with cubic Hermite splines (given velocities, or
PCHIP-like slopes when the trajectory has none, so the path never overshoots a
waypoint).  The trajectory starts from the current position: if the first point
is later than t = 0, the current position is prepended.
"""
from __future__ import annotations

import dataclasses
import enum
from typing import Sequence

import numpy as np


class TrajectoryStatus(enum.IntEnum):
    # Same values as ExecuteTrajectory.action's error codes.
    RUNNING = 1
    SUCCESSFUL = 0
    INVALID_GOAL = -1
    INVALID_JOINTS = -2
    TIMEOUT = -3
    COLLISION = -4
    PREEMPTED = -5


class TrajectoryError(ValueError):
    def __init__(self, status: TrajectoryStatus, message: str):
        super().__init__(message)
        self.status = status


def _pchip_slopes(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    h = np.diff(t)[:, None]
    delta = np.diff(q, axis=0) / h
    m = np.zeros_like(q)
    for k in range(1, len(t) - 1):
        a, b = delta[k - 1], delta[k]
        w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            hm = (w1 + w2) / (w1 / a + w2 / b)
        m[k] = np.where(a * b > 0, hm, 0.0)
    return m  # zero velocity at both ends


@dataclasses.dataclass
class Spline:
    times: np.ndarray       # (P,)
    positions: np.ndarray   # (P, J)
    velocities: np.ndarray  # (P, J)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        T = self.times
        if t <= T[0]:
            return self.positions[0].copy(), np.zeros(self.positions.shape[1])
        if t >= T[-1]:
            return self.positions[-1].copy(), np.zeros(self.positions.shape[1])
        k = int(np.searchsorted(T, t, side="right") - 1)
        h = T[k + 1] - T[k]
        s = (t - T[k]) / h
        p0, p1 = self.positions[k], self.positions[k + 1]
        m0, m1 = self.velocities[k] * h, self.velocities[k + 1] * h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        q = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
        dh00, dh10, dh01, dh11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        qd = (dh00 * p0 + dh10 * m0 + dh01 * p1 + dh11 * m1) / h
        return q, qd


def make_spline(names: Sequence[str], times: Sequence[float], positions: Sequence[Sequence[float]],
                velocities: Sequence[Sequence[float]] | None, start: np.ndarray,
                allowed: Sequence[str], lower: np.ndarray, upper: np.ndarray) -> Spline:
    """Validate a trajectory (raises TrajectoryError naming the problem) and build its spline.

    lower/upper/start are indexed like `names`."""
    names = list(names)
    if not names:
        raise TrajectoryError(TrajectoryStatus.INVALID_JOINTS, "trajectory has no joint names")
    unknown = [n for n in names if n not in allowed]
    if unknown:
        raise TrajectoryError(TrajectoryStatus.INVALID_JOINTS,
                              f"unknown or non-trajectory joint(s) {unknown}; allowed: arm and head joints "
                              f"(grippers use the gripper service)")
    if len(set(names)) != len(names):
        raise TrajectoryError(TrajectoryStatus.INVALID_JOINTS, f"duplicate joint names in {names}")
    if len(times) == 0:
        raise TrajectoryError(TrajectoryStatus.INVALID_GOAL, "trajectory has no points")
    t = np.asarray(times, float)
    try:
        q = np.asarray(positions, float)
    except ValueError:
        raise TrajectoryError(TrajectoryStatus.INVALID_GOAL, "trajectory points have ragged position arrays") from None
    if q.ndim != 2 or q.shape != (len(t), len(names)):
        raise TrajectoryError(TrajectoryStatus.INVALID_GOAL,
                              f"every point needs {len(names)} positions (one per joint name)")
    if not np.all(np.isfinite(t)) or not np.all(np.isfinite(q)):
        bad = sorted({names[j] for j in np.nonzero(~np.isfinite(q))[1]})
        raise TrajectoryError(TrajectoryStatus.INVALID_GOAL,
                              f"trajectory contains NaN/inf values (times or joints {bad})")
    if np.any(t < 0) or np.any(np.diff(t) <= 0):
        raise TrajectoryError(TrajectoryStatus.INVALID_GOAL,
                              "time_from_start must be >= 0 and strictly increasing")
    tol = 1e-6
    for j, n in enumerate(names):
        lo, hi = q[:, j].min(), q[:, j].max()
        if lo < lower[j] - tol or hi > upper[j] + tol:
            raise TrajectoryError(TrajectoryStatus.INVALID_GOAL,
                                  f"joint '{n}' target outside its limits [{lower[j]:.3f}, {upper[j]:.3f}] rad")
    v = None
    if velocities is not None and len(velocities) and any(len(x) for x in velocities):
        try:
            v = np.asarray(velocities, float)
        except ValueError:
            v = None
        if v is None or v.shape != q.shape or not np.all(np.isfinite(v)):
            raise TrajectoryError(TrajectoryStatus.INVALID_GOAL,
                                  "velocities must be empty or finite with one value per joint and point")
    if t[0] > 1e-9:
        t = np.concatenate([[0.0], t])
        q = np.vstack([start, q])
        if v is not None:
            v = np.vstack([np.zeros(len(names)), v])
    elif len(t) == 1:  # a single point at t = 0: go there as fast as sensible
        t = np.array([0.0, 0.5])
        q = np.vstack([start, q])
        v = None
    if v is None:
        v = _pchip_slopes(t, q) if len(t) > 2 else np.zeros_like(q)
    return Spline(t, q, v)


@dataclasses.dataclass
class TrajectoryFollower:
    """State of one trajectory execution, advanced by the world's physics steps."""

    names: list[str]
    spline: Spline
    start_time: float
    timeout: float
    abort_on_collision: bool
    goal_tolerance: float = 0.02
    status: TrajectoryStatus = TrajectoryStatus.RUNNING
    message: str = ""
    tracking_error: float = 0.0
    max_tracking_error: float = 0.0
    end_time: float = 0.0
    # Filled by the world: indices into its joint list, actuator ids, velocity feed-forward gains.
    index: np.ndarray | None = None
    act: np.ndarray | None = None
    kv_over_kp: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return float(self.spline.times[-1])

    def progress(self, now: float) -> float:
        return float(np.clip((now - self.start_time) / max(self.duration, 1e-9), 0.0, 1.0))

    def finish(self, status: TrajectoryStatus, now: float, message: str = "") -> None:
        self.status, self.message, self.end_time = status, message, now
