"""Trajectory scoring: discrete Fréchet distance, bounded Procrustes alignment, similarity rules.

Every evaluation episode ends here: a learner's path ``(T, 2)`` (its positions after each step, in
board units) is compared with the episode's target ``(T, 2)``. A task rule

1. optionally aligns the path onto the target (:func:`procrustes_align`),
2. measures the discrete Fréchet distance d between the aligned path and the target
   (:func:`frechet_distance`, board units),
3. maps d to a similarity in [0, 1] through d / R, where R is the target's radius (the largest
   distance of a target point from the target's centroid; :func:`target_radius`):

       similarity = exp(−(d / (κ·R))^p)        (:func:`similarity_from_distance`)

   with κ = :data:`SIMILARITY_KAPPA` and p = :data:`SIMILARITY_POWER`. The constants put a
   motionless path (d ≈ 1.02 R on FC) at similarity 0.1; ``docs/scoring.md`` gives the measured
   calibration table that justifies them.

Two rules ship with the core:

* :func:`score_absolute` (follow-the-cursor): no alignment (translation at most, off by default),
  because FC is about tracking the cursor *where it is*.
* :func:`score_shape` (script letters): bounded scale (:data:`SHAPE_SCALE_BOUNDS`) and rotation
  (:data:`SHAPE_ROTATION_BOUNDS`) plus translation, which calibrates size and slant of handwriting
  but cannot blow a motionless or tiny path up to the letter's size.

Both return :class:`conbots_cli.tasks.Score` with the raw (aligned) distance beside the
similarity and the fitted transform in ``details``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from conbots_cli.runtime.jit import njit_cached
from conbots_cli.tasks.hookspecs import Score

FloatArray = NDArray[np.float64]

SIMILARITY_POWER: float = 2.0
"""Exponent p of the similarity mapping exp(−(d/(κR))^p). p = 2 keeps the curve flat near a perfect
path (a few steps of lag cost little) and steep between half the target's radius and its full
radius, where the calibration table's rows lie (see ``docs/scoring.md``)."""

MOTIONLESS_DISTANCE_RATIO: float = 1.02
"""d_F / R of a path that never leaves the board's centre, measured on FC (reference table)."""

MOTIONLESS_SIMILARITY: float = 0.1
"""The similarity a motionless path is meant to get: near the bottom, not piled on 0."""

SIMILARITY_KAPPA: float = MOTIONLESS_DISTANCE_RATIO / math.log(1.0 / MOTIONLESS_SIMILARITY) ** (
    1.0 / SIMILARITY_POWER
)
"""Scale κ of the mapping, in units of the target radius R: exp(−(1.02/κ)^p) = 0.1, κ ≈ 0.672."""

MIN_TARGET_RADIUS: float = 1.0
"""Floor on R in board units, so a target that (nearly) stands still still has a usable scale."""

SHAPE_SCALE_BOUNDS: tuple[float, float] = (0.5, 2.0)
"""WESL: the path may be shrunk or enlarged by at most a factor of two to match the letter."""

SHAPE_ROTATION_BOUNDS: tuple[float, float] = (-math.pi / 6.0, math.pi / 6.0)
"""WESL: the path may be turned by at most ±30° (radians) to match the letter's slant."""


# --------------------------------------------------------------------------------------------
# Fréchet distance
# --------------------------------------------------------------------------------------------


@njit_cached()
def _frechet_kernel(p: FloatArray, q: FloatArray) -> float:  # pragma: no cover - compiled
    """Discrete Fréchet distance of contiguous float64 curves ``p`` (n, d) and ``q`` (m, d).

    Eiter & Mannila's coupling recursion, evaluated row by row:
    c[i, j] = max(‖p_i − q_j‖, min(c[i−1, j], c[i−1, j−1], c[i, j−1])). Only two rows of length m
    are kept (O(m) memory, O(n·m) time). The recursion runs on squared distances (max and min
    commute with the square root), so one square root is taken at the end.
    """
    n, dims = p.shape
    m = q.shape[0]
    prev = np.empty(m)
    cur = np.empty(m)
    left = 0.0  # c[i, j − 1], kept in a register: the row's dependency chain is min → max
    for j in range(m):
        sq = 0.0
        for k in range(dims):
            diff = p[0, k] - q[j, k]
            sq += diff * diff
        left = max(left, sq)
        prev[j] = left
    for i in range(1, n):
        sq = 0.0
        for k in range(dims):
            diff = p[i, k] - q[0, k]
            sq += diff * diff
        left = max(prev[0], sq)
        cur[0] = left
        for j in range(1, m):
            sq = 0.0
            for k in range(dims):
                diff = p[i, k] - q[j, k]
                sq += diff * diff
            best = min(min(prev[j - 1], prev[j]), left)
            left = max(best, sq)
            cur[j] = left
        prev, cur = cur, prev
    return math.sqrt(prev[m - 1])


def _as_curve(curve: ArrayLike, name: str, dims: int | None = None) -> FloatArray:
    """``curve`` as a C-contiguous float64 array (n, d) with n ≥ 1 and finite values."""
    array = np.ascontiguousarray(curve, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] < 1 or array.shape[1] < 1:
        raise ValueError(f"{name}: expected an array of shape (n, d) with n >= 1, got {array.shape}")
    if dims is not None and array.shape[1] != dims:
        raise ValueError(f"{name}: expected {dims} columns, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name}: holds NaN or infinite values")
    return array


def frechet_distance(p: ArrayLike, q: ArrayLike) -> float:
    """Discrete Fréchet distance between polygonal curves ``p`` (n, d) and ``q`` (m, d).

    The smallest, over all monotone couplings of the two point sequences, of the largest Euclidean
    distance between coupled points (Eiter & Mannila 1994), in the curves' units (board units
    here). Compiled with numba; O(n·m) time, O(min(n, m)) memory, no recursion. Symmetric; 0 for
    identical curves. Raises ``ValueError`` for empty, mismatched or non-finite input.

    Hand-written because the libraries at hand either recurse (stack-bound, slow) or build the
    full n × m matrix in Python (``similaritymeasures.frechet_dist``, a few hundred times slower;
    see ``benchmarks/bench_frechet.py``).
    """
    a = _as_curve(p, "p")
    b = _as_curve(q, "q", dims=a.shape[1])
    return _frechet_checked(a, b)


def _frechet_checked(a: FloatArray, b: FloatArray) -> float:
    """:func:`frechet_distance` of already validated C-contiguous float64 curves."""
    if b.shape[0] > a.shape[0]:  # the distance is symmetric: keep the shorter curve on the columns
        a, b = b, a
    return float(_frechet_kernel(a, b))


# --------------------------------------------------------------------------------------------
# Procrustes alignment
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Alignment:
    """A similarity transform fitted by :func:`procrustes_align`.

    ``aligned = scale · path @ R(angle).T + translation`` with R(θ) the counter-clockwise rotation.

    Attributes:
        aligned: The transformed path ``(T, 2)``, board units.
        scale: The fitted scale factor (dimensionless, ≥ 0).
        angle: The fitted rotation, radians, counter-clockwise, in (−π, π].
        translation: ``(2,)`` board units, applied after scaling and rotating.
    """

    aligned: FloatArray
    scale: float
    angle: float
    translation: FloatArray

    def apply(self, points: ArrayLike) -> FloatArray:
        """Apply the fitted transform to other points ``(k, 2)``."""
        pts = np.asarray(points, dtype=np.float64)
        return self.scale * pts @ _rotation(self.angle).T + self.translation


def _rotation(angle: float) -> FloatArray:
    """The 2 × 2 counter-clockwise rotation matrix by ``angle`` radians."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _check_bounds(bounds: tuple[float, float] | None, name: str, low: float, high: float) -> None:
    if bounds is None:
        return
    lo, hi = (float(v) for v in bounds)
    if not (math.isfinite(lo) and math.isfinite(hi) and low <= lo <= hi <= high):
        raise ValueError(f"{name} {bounds!r}: expected (low, high) with {low:g} <= low <= high <= {high:g}")


def _best_angle(theta_star: float, bounds: tuple[float, float] | None) -> float:
    """The angle in ``bounds`` that maximises cos(θ − θ*): θ* itself if inside, else the nearer
    end on the circle. (The least-squares objective in θ is C·cos(θ − θ*) + const.)"""
    if bounds is None:
        return theta_star
    lo, hi = float(bounds[0]), float(bounds[1])
    if lo <= theta_star <= hi:
        return theta_star
    return lo if math.cos(lo - theta_star) > math.cos(hi - theta_star) else hi


def procrustes_align(
    path: ArrayLike,
    target: ArrayLike,
    *,
    scale: bool = True,
    rotation: bool = True,
    scale_bounds: tuple[float, float] | None = None,
    rotation_bounds: tuple[float, float] | None = None,
) -> Alignment:
    """Least-squares similarity transform of ``path`` onto ``target`` (both ``(T, 2)``, same T).

    Minimises Σ_t ‖target_t − (s·R(θ)·path_t + b)‖² over the scale s (if ``scale``), the rotation θ
    (if ``rotation``; reflections are excluded) and the translation b (always). The unbounded
    optimum is Umeyama's (1991): the rotation from the SVD of the 2 × 2 cross-covariance (Kabsch,
    with the sign fix that rules out a reflection), s = tr(ΣD)/σ²_path, b from the centroids.

    Bounds: ``rotation_bounds`` (radians, within [−π, π]) and ``scale_bounds`` (≥ 0) constrain the
    fit. In 2-D the objective is C·cos(θ − θ*) in the angle for any s > 0 and a parabola in s, so
    clipping θ* to the nearer bound (on the circle), then clipping s, then recomputing the best
    translation for the clipped (s, θ) gives the exact constrained least-squares optimum. A path
    that does not move (zero spread) keeps s = 1 and θ = 0 (clipped into the bounds) and is only
    translated onto the target's centroid. Without rotation a fitted s < 0 (the path runs the
    other way) is clipped to 0 or to the lower bound. ``scale=False, rotation=False`` is the
    best translation only.

    Why not ``scipy.spatial.procrustes``: it standardises *both* curves to unit size ("full
    Procrustes") — exactly the free scaling that blows a motionless or corner-stuck path up to the
    target's size (``docs/scoring.md``) — and returns only a disparity, not the transform, so it
    cannot be bounded. The SVD is numpy's.

    Returns:
        :class:`Alignment` with the aligned path ``(T, 2)``, s, θ (radians) and b ``(2,)``.

    Kept in one piece (≈ 70 lines): the closed-form fit and its bounds are one derivation, easier to check together.
    """
    x = _as_curve(path, "path", dims=2)
    y = _as_curve(target, "target", dims=2)
    if x.shape != y.shape:
        raise ValueError(f"path {x.shape} and target {y.shape}: Procrustes needs the same shape")
    _check_bounds(scale_bounds, "scale_bounds", 0.0, math.inf)
    _check_bounds(rotation_bounds, "rotation_bounds", -math.pi, math.pi)

    mu_x = x.mean(axis=0)
    mu_y = y.mean(axis=0)
    xc = x - mu_x
    yc = y - mu_y
    spread = float(np.einsum("ij,ij->", xc, xc))
    degenerate = spread <= 1e-12 * max(1.0, float(np.einsum("ij,ij->", yc, yc)))

    angle = 0.0
    if rotation and not degenerate:
        # Kabsch: cross-covariance H = Yc^T Xc = U S V^T; R = U diag(1, det(U V^T)) V^T.
        u, _, vt = np.linalg.svd(yc.T @ xc)
        sign = 1.0 if np.linalg.det(u) * np.linalg.det(vt) >= 0 else -1.0
        rot = (u * np.array([1.0, sign])) @ vt
        angle = math.atan2(rot[1, 0], rot[0, 0])
    if rotation:
        angle = _best_angle(angle, rotation_bounds)
    elif rotation_bounds is not None:
        angle = _best_angle(0.0, rotation_bounds)

    rot = _rotation(angle)
    rotated = xc @ rot.T
    factor = 1.0
    if scale and not degenerate:
        factor = max(float(np.einsum("ij,ij->", rotated, yc)) / spread, 0.0)
    if scale_bounds is not None:
        factor = min(max(factor, float(scale_bounds[0])), float(scale_bounds[1]))

    translation = mu_y - factor * (mu_x @ rot.T)
    aligned = factor * rotated + mu_y
    return Alignment(aligned=aligned, scale=factor, angle=angle, translation=translation)


# --------------------------------------------------------------------------------------------
# Similarity
# --------------------------------------------------------------------------------------------


def target_radius(target: ArrayLike) -> float:
    """R: the largest distance (board units) of a target point ``(T, 2)`` from the target's
    centroid, floored at :data:`MIN_TARGET_RADIUS`."""
    y = np.asarray(target, dtype=np.float64)
    centred = y - y.mean(axis=0)
    radius = float(np.sqrt(np.einsum("ij,ij->i", centred, centred).max()))
    return max(radius, MIN_TARGET_RADIUS)


def similarity_from_distance(
    distance: float | ArrayLike,
    radius: float,
    *,
    kappa: float = SIMILARITY_KAPPA,
    power: float = SIMILARITY_POWER,
) -> float | FloatArray:
    """Map a Fréchet distance d (board units; scalar or array) to a similarity in [0, 1].

    similarity = exp(−(d / (κ·R))^p): 1 at d = 0, strictly decreasing, 0.1 for a motionless FC
    path (d ≈ 1.02 R) with the default κ ≈ 0.672 and p = 2. Returns a float for a scalar input.
    """
    if not (radius > 0 and kappa > 0 and power > 0):
        raise ValueError(f"radius {radius}, kappa {kappa}, power {power}: expected positive values")
    d = np.asarray(distance, dtype=np.float64)
    if (d < 0).any() or not np.isfinite(d).all():
        raise ValueError(f"distance {distance!r}: expected finite values >= 0")
    sim = np.exp(-np.power(d / (kappa * radius), power))
    return float(sim) if sim.ndim == 0 else sim


def _score(path: FloatArray, target: FloatArray, alignment: Alignment | None) -> Score:
    radius = target_radius(target)
    aligned = path if alignment is None else alignment.aligned
    distance = _frechet_checked(np.ascontiguousarray(aligned), target)
    details: dict[str, float] = {"radius": radius, "distance_ratio": distance / radius}
    if alignment is not None:
        details.update(
            scale=alignment.scale,
            angle=alignment.angle,
            translation_x=float(alignment.translation[0]),
            translation_y=float(alignment.translation[1]),
        )
    similarity = similarity_from_distance(distance, radius)
    return Score(similarity=float(similarity), distance=distance, details=details)


def _check_pair(path: ArrayLike, target: ArrayLike) -> tuple[FloatArray, FloatArray]:
    x = _as_curve(path, "path", dims=2)
    y = _as_curve(target, "target", dims=2)
    if x.shape != y.shape:
        raise ValueError(f"path {x.shape} and target {y.shape}: expected the same shape (T, 2)")
    return x, y


def score_absolute(path: ArrayLike, target: ArrayLike, *, translate: bool = False) -> Score:
    """FC rule: score ``path`` ``(T, 2)`` against ``target`` ``(T, 2)`` where they are.

    The discrete Fréchet distance of the raw path to the target (or, with ``translate``, of the
    path shifted by the best least-squares translation), mapped by
    :func:`similarity_from_distance` with R = :func:`target_radius`. ``details``: ``radius``
    (board units), ``distance_ratio`` (d/R), and with ``translate`` the fitted transform.
    """
    x, y = _check_pair(path, target)
    alignment = procrustes_align(x, y, scale=False, rotation=False) if translate else None
    return _score(x, y, alignment)


def score_shape(
    path: ArrayLike,
    target: ArrayLike,
    *,
    scale_bounds: tuple[float, float] = SHAPE_SCALE_BOUNDS,
    rotation_bounds: tuple[float, float] = SHAPE_ROTATION_BOUNDS,
) -> Score:
    """WESL rule: score the *shape* of ``path`` ``(T, 2)`` against the letter ``target`` ``(T, 2)``.

    The path is first aligned by :func:`procrustes_align` with a bounded scale (default ×½ to ×2)
    and rotation (default ±30°) plus a free translation, which calibrates size and slant of the
    writing; then scored like :func:`score_absolute`. The bounds are what keep degenerate paths at
    the bottom: a motionless path can only be moved onto the letter's centroid (d = R, similarity
    ≈ 0.11), and a tiny scribble can be enlarged at most twice. ``details``: ``scale``, ``angle``
    (radians), ``translation_x``/``_y``, ``radius``, ``distance_ratio``.
    """
    x, y = _check_pair(path, target)
    alignment = procrustes_align(
        x, y, scale=True, rotation=True, scale_bounds=scale_bounds, rotation_bounds=rotation_bounds
    )
    return _score(x, y, alignment)
