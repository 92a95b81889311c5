"""A particle filter on the base's range sensor, over a map of the static world.

The map is the layout's boxes (what a robot would have from a floor plan); the
measurements are MuJoCo ray casts (:meth:`Robot.range_scan`). ``start_global`` spreads
particles over the free floor with unknown heading; each scan taken while the base
turns re-weights and resamples them, with a likelihood that starts wide and narrows so
the cloud can gather on the right pose; at the end the best hypotheses are checked
against the whole sweep (:meth:`ParticleFilter.settle`). After convergence the filter
tracks with fewer particles; a run of poorly matching scans marks it lost.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

import numpy as np

from evobt.sims.mujoco.scene import ROOM_X, ROOM_Y, Box

MAX_RANGE_M = 8.0
SCAN_ANGLES = np.radians(np.linspace(-110.0, 110.0, 15))
GLOBAL_PARTICLES = 5000
TRACK_PARTICLES = 300
SIGMA_TRACK_M = 0.15
MATCH_TOLERANCE_M = 0.3
CONVERGED_MATCH = 0.75
AMBIGUITY_MARGIN = 0.1
HYPOTHESES = 300
ARCHIVED_PER_SCAN = 30
LOST_MATCH = 0.45
TRACK_TEMPER = 3.0
GLOBAL_TEMPER = 6.0
"""How much a scan's log-likelihood is divided by: a scan's rays are not independent, so the
plain product is overconfident. A global sweep tempers twice as much as tracking: with
5000 particles spread thin, the first wide scans otherwise leave no weight near the true
pose at a table whose surroundings look alike (cube 0's, 70 of 100 synthetic sweeps
converged there, 96 of 100 tempered so)."""


def _inverse_directions(poses: np.ndarray, angles: np.ndarray, flat: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """1 / cos and 1 / sin of every ray's world heading, in single precision (never infinite)."""
    heading = (poses[:, 2:3] + angles[None, :]).astype(np.float32)
    if flat:
        heading = heading.ravel()
    cos, sin = np.cos(heading), np.sin(heading)
    cos[np.abs(cos) < 1e-9] = 1e-9
    sin[np.abs(sin) < 1e-9] = 1e-9
    return 1.0 / cos, 1.0 / sin


def _load_compiled() -> ModuleType | None:
    """The compiled ray casting, unless it is missing or was built from other source (stale)."""
    try:
        from evobt.sims.mujoco import _raycast
    except ImportError:
        return None
    source = Path(__file__).with_name("_raycast.c")
    if source.exists() and hashlib.sha256(source.read_bytes()).hexdigest() != _raycast.SOURCE_SHA256:
        return None
    return _raycast


_compiled = _load_compiled()


def wrap(angle: np.ndarray | float) -> np.ndarray | float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class RangeMap:
    """Ray casting against axis-aligned boxes, vectorised over poses and rays."""

    def __init__(self, boxes: Sequence[Box]) -> None:
        self.low = np.array([[b.x - b.half_x, b.y - b.half_y] for b in boxes])
        self.high = np.array([[b.x + b.half_x, b.y + b.half_y] for b in boxes])
        self._low32 = self.low.astype(np.float32)
        self._high32 = self.high.astype(np.float32)
        self._corners = tuple(
            np.ascontiguousarray(corner) for corner in (*self._low32.T, *self._high32.T)
        )

    def expected(self, poses: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """Ranges (poses x rays) from each pose (x, y, yaw) along each robot-frame angle.

        Slab test of every ray against every box, in single precision for speed; a pose
        inside a box reads 0. The compiled loops give the ranges of :meth:`numpy_ranges`
        bit for bit; without them, that is used.
        """
        if _compiled is None:
            return self.numpy_ranges(poses, angles)
        inv_x, inv_y = _inverse_directions(poses, angles)
        out = np.empty(len(poses) * len(angles))
        _compiled.ranges(
            inv_x, inv_y, poses[:, 0].astype(np.float32), poses[:, 1].astype(np.float32),
            *self._corners, MAX_RANGE_M, out,
        )
        return out.reshape(len(poses), len(angles))

    def numpy_ranges(self, poses: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """The definition of :meth:`expected`, in numpy: every box in the innermost loop."""
        inv_x, inv_y = (inverse[:, :, None] for inverse in _inverse_directions(poses, angles, flat=False))
        px = poses[:, 0, None, None].astype(np.float32)
        py = poses[:, 1, None, None].astype(np.float32)
        tx1, tx2 = (self._low32[:, 0] - px) * inv_x, (self._high32[:, 0] - px) * inv_x
        ty1, ty2 = (self._low32[:, 1] - py) * inv_y, (self._high32[:, 1] - py) * inv_y
        near = np.maximum(np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2)), 0.0)
        far = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
        distance = np.where(far >= near, near, np.float32(np.inf))
        return np.minimum(distance.min(axis=2), MAX_RANGE_M).astype(np.float64)

    def free(self, points: np.ndarray, margin: float) -> np.ndarray:
        inside = (points[:, None, :] > self.low[None] - margin) & (points[:, None, :] < self.high[None] + margin)
        in_box = inside.all(axis=2).any(axis=1)
        in_room = (
            (points[:, 0] > ROOM_X[0] + margin)
            & (points[:, 0] < ROOM_X[1] - margin)
            & (points[:, 1] > ROOM_Y[0] + margin)
            & (points[:, 1] < ROOM_Y[1] - margin)
        )
        return in_room & ~in_box


class ParticleFilter:
    """Pose belief (x, y, yaw) as weighted particles."""

    def __init__(self, range_map: RangeMap, rng: np.random.Generator, initial: tuple[float, float, float]) -> None:
        self.map = range_map
        self.rng = rng
        self.particles = np.tile(np.array(initial, dtype=np.float64), (TRACK_PARTICLES, 1))
        self.particles[:, :2] += rng.normal(0.0, 0.05, (TRACK_PARTICLES, 2))
        self.weights = np.full(TRACK_PARTICLES, 1.0 / TRACK_PARTICLES)
        self.converged = False
        self.match = 0.0
        self.poor_scans = 0
        self.turned = 0.0
        """Heading change by odometry since the filter started (to relate a sweep's scans)."""
        self.archive: list[tuple[float, np.ndarray]] | None = None
        """During a sweep, the best particles of each scan: hypotheses that resampling may
        have dropped before a later scan could tell look-alike places apart."""

    # ----- belief -----

    def estimate(self) -> tuple[float, float, float]:
        w = self.weights
        x = float(w @ self.particles[:, 0])
        y = float(w @ self.particles[:, 1])
        yaw = math.atan2(float(w @ np.sin(self.particles[:, 2])), float(w @ np.cos(self.particles[:, 2])))
        return x, y, yaw

    # ----- updates -----

    def start_global(self) -> None:
        """Forget the pose: particles anywhere on the free floor, any heading."""
        points = np.empty((0, 2))
        while len(points) < GLOBAL_PARTICLES:
            candidates = np.column_stack(
                (self.rng.uniform(*ROOM_X, GLOBAL_PARTICLES), self.rng.uniform(*ROOM_Y, GLOBAL_PARTICLES))
            )
            points = np.vstack((points, candidates[self.map.free(candidates, 0.25)]))
        yaw = self.rng.uniform(-math.pi, math.pi, GLOBAL_PARTICLES)
        self.particles = np.column_stack((points[:GLOBAL_PARTICLES], yaw))
        self.weights = np.full(GLOBAL_PARTICLES, 1.0 / GLOBAL_PARTICLES)
        self.converged = False
        self.poor_scans = 0
        self.archive = []

    def predict(self, forward: float, turn: float) -> None:
        """Odometry step: ``forward`` metres along the heading, then ``turn`` radians."""
        n = len(self.particles)
        noisy_forward = forward + self.rng.normal(0.0, 0.02 * abs(forward) + 1e-4, n)
        noisy_turn = turn + self.rng.normal(0.0, 0.02 * abs(turn) + 0.005 * abs(forward) + 1e-4, n)
        yaw = self.particles[:, 2]
        self.particles[:, 0] += noisy_forward * np.cos(yaw)
        self.particles[:, 1] += noisy_forward * np.sin(yaw)
        self.particles[:, 2] = wrap(yaw + noisy_turn)
        self.turned += turn

    def predict_side(self, left: float) -> None:
        """Odometry step of a base that moves sideways (a holonomic one): ``left`` metres
        across the heading, with the forward step's noise."""
        n = len(self.particles)
        noisy_left = left + self.rng.normal(0.0, 0.02 * abs(left) + 1e-4, n)
        yaw = self.particles[:, 2]
        self.particles[:, 0] -= noisy_left * np.sin(yaw)
        self.particles[:, 1] += noisy_left * np.cos(yaw)

    def correct(self, ranges: np.ndarray, sigma: float = SIGMA_TRACK_M) -> None:
        """Weigh particles by how well the scan fits, then resample with a little jitter."""
        expected = self.map.expected(self.particles, SCAN_ANGLES)
        error = (expected - ranges[None, :]) / sigma
        likelihood = 0.85 * np.exp(-0.5 * error**2) + 0.15 * math.sqrt(2 * math.pi) * sigma / MAX_RANGE_M
        temper = GLOBAL_TEMPER if self.archive is not None else TRACK_TEMPER
        log_w = np.log(self.weights + 1e-300) + np.log(likelihood).sum(axis=1) / temper
        log_w -= log_w.max()
        w = np.exp(log_w)
        self.weights = w / w.sum()
        if self.archive is not None:
            best = np.argsort(self.weights)[-ARCHIVED_PER_SCAN:]
            self.archive.append((self.turned, self.particles[best].copy()))
        self._score_match(ranges)
        if 1.0 / float(self.weights @ self.weights) < 0.5 * len(self.weights):
            self._resample(len(self.weights), sigma * 0.2)

    def _score_match(self, ranges: np.ndarray) -> None:
        expected = self.map.expected(np.array([self.estimate()]), SCAN_ANGLES)[0]
        self.match = float(np.mean(np.abs(expected - ranges) < MATCH_TOLERANCE_M))
        self.poor_scans = self.poor_scans + 1 if self.match < LOST_MATCH else 0

    def _resample(self, count: int, jitter: float) -> None:
        positions = (self.rng.random() + np.arange(count)) / count
        index = np.minimum(np.searchsorted(np.cumsum(self.weights), positions), len(self.weights) - 1)
        self.particles = self.particles[index].copy()
        self.particles[:, :2] += self.rng.normal(0.0, jitter, (count, 2))
        self.particles[:, 2] = wrap(self.particles[:, 2] + self.rng.normal(0.0, jitter * 0.3, count))
        self.weights = np.full(count, 1.0 / count)

    def settle(self, sweep: Sequence[tuple[float, np.ndarray]]) -> bool:
        """After a localisation sweep, check the cloud's hypotheses against every scan of it.

        ``sweep`` holds (heading turned so far, by odometry; ranges) per scan. A hypothesis
        for the final pose implies where each earlier scan looked; the best one must fit
        most rays of the whole turn, and no distant hypothesis may fit nearly as well
        (a look-alike place). Then the cloud is re-seeded around the best hypothesis.
        """
        turned_now = self.turned
        count = min(HYPOTHESES, len(self.weights))
        picks = np.unique(self.rng.choice(len(self.weights), count, p=self.weights))
        earlier = [past + np.array([0.0, 0.0, turned_now - turned]) for turned, past in self.archive or []]
        hypotheses = np.vstack([self.particles[picks], *earlier])
        self.archive = None
        offsets = np.array([turned - turned_now for turned, _ in sweep])
        ranges = np.array([scan for _, scan in sweep])
        poses = np.repeat(hypotheses, len(sweep), axis=0)
        poses[:, 2] += np.tile(offsets, len(hypotheses))
        expected = self.map.expected(poses, SCAN_ANGLES).reshape(len(hypotheses), len(sweep), -1)
        fit = (np.abs(expected - ranges[None]) < MATCH_TOLERANCE_M).mean(axis=(1, 2))
        best = int(np.argmax(fit))
        distant = np.hypot(*(hypotheses[:, :2] - hypotheses[best, :2]).T) > 1.0
        rival = float(fit[distant].max()) if distant.any() else 0.0
        self.match = float(fit[best])
        self.converged = self.match >= CONVERGED_MATCH and rival < self.match - AMBIGUITY_MARGIN
        centre = hypotheses[best]
        self.particles = np.tile(centre, (TRACK_PARTICLES, 1))
        self.particles[:, :2] += self.rng.normal(0.0, 0.03, (TRACK_PARTICLES, 2))
        self.particles[:, 2] = wrap(self.particles[:, 2] + self.rng.normal(0.0, 0.01, TRACK_PARTICLES))
        self.weights = np.full(TRACK_PARTICLES, 1.0 / TRACK_PARTICLES)
        self.poor_scans = 0
        return self.converged

    def shift(self, dx: float, dy: float) -> None:
        """Move the whole belief, as a burst of wrong odometry would."""
        self.particles[:, 0] += dx
        self.particles[:, 1] += dy

    def lose(self) -> None:
        self.converged = False

    def is_lost(self) -> bool:
        return self.poor_scans >= 2
