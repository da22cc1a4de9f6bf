"""The board's step as compiled code: one loop over the pairs (numba).

:func:`advance_rows` is the arithmetic of one step of ``n`` pairs in the reference order of
:mod:`conbots_cli.board.physics` (spring, move, clip and round of teacher and learner, the
learner's reward, the next target and its noisy view); :func:`step_kernel` serves
:func:`physics.step_pairs`, :func:`physics.advance_pairs` and :func:`physics.move_pair`,
:func:`board_step_kernel` the population board's whole step (:mod:`conbots_cli.board.population`),
both through :func:`advance_rows`, so the rules are written once. Beside them the observation's
encoding (:func:`encode_rows`) and the :class:`~conbots_cli.board.teacher_interface.OracleTeacher`'s
action (:func:`oracle_observed`, and :func:`oracle_rows` from positions).

Every number is what the numpy formulas give, bit for bit (``tests/board/test_board_kernels.py`` holds
the kernels to the plain formulas on random and edge inputs): float64 throughout, no fastmath;
``ndarray.round(2)`` is numpy's ``rint(x · 100.0) / 100.0`` (``PyArray_Round``), written out
because numba's own ``np.round`` takes another path; ``np.linalg.norm`` of two numbers is
``sqrt(x₀·x₀ + x₁·x₁)``; ``np.minimum(np.maximum(x, low), high)`` is two comparisons that keep
``x`` when it is NaN, as numpy propagates it; the float32 observation is numpy's
round-to-nearest cast of ``x / 60``. Inputs are C-contiguous or strided float64 arrays; the
callers in :mod:`physics` convert, check shapes and raise on bad actions (kept out of here so the
messages stay where they were).
"""

from __future__ import annotations

import numpy as np

from conbots_cli.runtime.jit import njit_cached

# the constants of conbots_cli.board.physics (imported there from here would be circular):
# tests/board/test_board_kernels.py checks they are equal
_AGENT_LOW, _AGENT_HIGH = 3.0, 57.0
_TARGET_LOW, _TARGET_HIGH = 4.0, 56.0
_ACTION_LIMIT = 2.0
_SCALE = 100.0  # 10**DECIMALS, the factor of ndarray.round(2); also the stiffness scale
_REACH_RADIUS, _REACH_BONUS, _FORCE_PENALTY, _MIN_DISTANCE = 1.5, 15.0, 50.0, 1e-12
_BOARD_SIZE = 60.0

MODE_ALONE, MODE_CONNECTED, MODE_MASK = 0, 1, 2
"""``connected`` as the kernels take it: all pairs alone, all connected, or per pair (mask)."""


@njit_cached(inline="always")
def _clip(x: float, low: float, high: float) -> float:
    if x < low:
        x = low
    if x > high:
        x = high
    return x


@njit_cached(inline="always")
def _round2(x: float) -> float:
    return np.rint(x * _SCALE) / _SCALE


@njit_cached(inline="always")
def _observe(x: float) -> np.float32:
    return np.float32(x / _BOARD_SIZE)


@njit_cached()
def advance_rows(
    teacher, learner, seen_before, teacher_action, learner_action, target, seen,
    prepare_targets, mode, mask, k_teacher, k_learner, step_scale,
    new_teacher, new_learner, force, reward, new_target, new_seen,
):  # type: ignore[no-untyped-def]
    """One step of ``n`` pairs into the output arrays (the last six).

    ``teacher``, ``learner``, ``seen_before`` ``(n, 2)``: the state the pairs acted on; actions
    ``(n, 2)`` (clipped here to [−2, 2]); ``target``, ``seen`` ``(n, 2)``: the next target and its
    view, either raw (``prepare_targets``: the next target rows and their noise offsets, clipped
    to [4, 56] and rounded here) or already so (copied). ``mode`` / ``mask`` ``(n,)``: the
    condition (:data:`MODE_ALONE` …); ``k_*`` the stiffness pair; ``step_scale`` the learner's c.
    """
    for i in range(teacher.shape[0]):
        connected = mode == MODE_CONNECTED or (mode == MODE_MASK and mask[i])
        distance_x = 0.0
        distance_y = 0.0
        for j in range(2):
            t = teacher[i, j]
            lrn = learner[i, j]
            if connected:
                diff = lrn - t
                f_t = k_teacher * diff / _SCALE
                f_l = -k_learner * diff / _SCALE
            else:
                f_t = 0.0
                f_l = 0.0
            a_t = _clip(teacher_action[i, j], -_ACTION_LIMIT, _ACTION_LIMIT)
            a_l = _clip(learner_action[i, j], -_ACTION_LIMIT, _ACTION_LIMIT)
            new_teacher[i, j] = _round2(_clip(t + f_t + a_t, _AGENT_LOW, _AGENT_HIGH))
            moved = (f_l + a_l) * step_scale
            placed = _round2(_clip(lrn + moved, _AGENT_LOW, _AGENT_HIGH))
            new_learner[i, j] = placed
            force[i, j] = f_l
            if j == 0:
                distance_x = seen_before[i, j] - placed
            else:
                distance_y = seen_before[i, j] - placed
            if prepare_targets:
                aim = _round2(_clip(target[i, j], _TARGET_LOW, _TARGET_HIGH))
                new_target[i, j] = aim
                new_seen[i, j] = _round2(_clip(aim + seen[i, j], _TARGET_LOW, _TARGET_HIGH))
            else:
                new_target[i, j] = target[i, j]
                new_seen[i, j] = seen[i, j]
        distance = np.sqrt(distance_x * distance_x + distance_y * distance_y)
        reached = distance < _REACH_RADIUS
        if distance < _MIN_DISTANCE:
            distance = _MIN_DISTANCE
        if mode != MODE_ALONE:
            # an unconnected row of a mask has F_L = +0.0: d + 50·0.0 = d, as the numpy formula
            distance = distance + _FORCE_PENALTY * np.sqrt(force[i, 0] * force[i, 0] + force[i, 1] * force[i, 1])
        reward[i] = 1.0 / distance + _REACH_BONUS * (1.0 if reached else 0.0)


@njit_cached()
def step_kernel(
    teacher, learner, seen_before, teacher_action, learner_action, target, seen,
    prepare_targets, mode, mask, k_teacher, k_learner, step_scale,
):  # type: ignore[no-untyped-def]
    """:func:`advance_rows` into new arrays: ``(teacher', learner', F_L, reward, target', seen')``."""
    n = teacher.shape[0]
    new_teacher = np.empty((n, 2))
    new_learner = np.empty((n, 2))
    force = np.empty((n, 2))
    reward = np.empty(n)
    new_target = np.empty((n, 2))
    new_seen = np.empty((n, 2))
    advance_rows(
        teacher, learner, seen_before, teacher_action, learner_action, target, seen,
        prepare_targets, mode, mask, k_teacher, k_learner, step_scale,
        new_teacher, new_learner, force, reward, new_target, new_seen,
    )
    return new_teacher, new_learner, force, reward, new_target, new_seen


@njit_cached()
def encode_rows(teacher, learner, target):  # type: ignore[no-untyped-def]
    """Observations ``(n, 6)`` float32 of positions ``(n, 2)`` each (``observation.encode_observation``)."""
    n = teacher.shape[0]
    out = np.empty((n, 6), dtype=np.float32)
    for i in range(n):
        for j in range(2):
            out[i, j] = _observe(teacher[i, j])
            out[i, 2 + j] = _observe(learner[i, j])
            out[i, 4 + j] = _observe(target[i, j])
    return out


@njit_cached()
def oracle_observed(observations):  # type: ignore[no-untyped-def]
    """The oracle's actions ``(n, 2)`` for teacher observations ``(n, 6)`` float64
    (``OracleTeacher.act``: ``clip(Ψ − Υ, −2, 2)`` of the positions ``decode_exact`` gives)."""
    n = observations.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        for j in range(2):
            aim = _round2(observations[i, 4 + j] * _BOARD_SIZE)
            here = _round2(observations[i, j] * _BOARD_SIZE)
            out[i, j] = _clip(aim - here, -_ACTION_LIMIT, _ACTION_LIMIT)
    return out


@njit_cached()
def oracle_rows(teacher, learner, target):  # type: ignore[no-untyped-def]
    """The oracle's actions ``(n, 2)`` on the teacher's float32 observation of these positions
    (``OracleTeacher.act(encode_observation(teacher, learner, target))``)."""
    observations = np.empty((teacher.shape[0], 6))
    for i in range(teacher.shape[0]):
        for j in range(2):
            observations[i, j] = np.float64(_observe(teacher[i, j]))
            observations[i, 4 + j] = np.float64(_observe(target[i, j]))
    return oracle_observed(observations)


@njit_cached()
def board_step_kernel(
    teacher, learner, target, seen_before, teacher_action, use_oracle, learner_action,
    course, episode_steps, last_row, lengths, mode, mask, k_teacher, k_learner, step_scale,
):  # type: ignore[no-untyped-def]
    """The population board's step of ``N`` pairs (:meth:`PopulationBoard.step`).

    State ``(N, 2)`` each; ``teacher_action`` ``(N, 2)`` checked and clipped, or the oracle's
    (``use_oracle``: :func:`oracle_rows`, computed here); ``learner_action`` ``(N, 2)`` float64,
    checked finite; ``course`` ``(N, R, 4)`` the prepared episodes (target, view), of which row
    ``min(episode_steps + 1, last_row)`` is next; ``episode_steps`` ``(N,)`` is advanced in place.
    Returns the new ``(teacher, learner, target, seen)``, the reward ``(N,)``, the termination
    ``(N,)`` (never), the truncation ``(N,)`` (``episode_steps >= lengths``) and whether any, the
    learners' observations ``(N, 6)`` float32 and a copy of them.
    """
    n = teacher.shape[0]
    if use_oracle:
        teacher_action = oracle_rows(teacher, learner, target)
    ahead_target = np.empty((n, 2))
    ahead_seen = np.empty((n, 2))
    for i in range(n):
        row = min(episode_steps[i] + 1, last_row[i])
        for j in range(2):
            ahead_target[i, j] = course[i, row, j]
            ahead_seen[i, j] = course[i, row, 2 + j]
    new_teacher = np.empty((n, 2))
    new_learner = np.empty((n, 2))
    force = np.empty((n, 2))
    reward = np.empty(n)
    new_target = np.empty((n, 2))
    new_seen = np.empty((n, 2))
    advance_rows(
        teacher, learner, seen_before, teacher_action, learner_action, ahead_target, ahead_seen,
        False, mode, mask, k_teacher, k_learner, step_scale,
        new_teacher, new_learner, force, reward, new_target, new_seen,
    )
    terminated = np.zeros(n, dtype=np.bool_)
    truncated = np.empty(n, dtype=np.bool_)
    ended = False
    for i in range(n):
        episode_steps[i] += 1
        truncated[i] = episode_steps[i] >= lengths[i]
        ended = ended or truncated[i]
    observations = encode_rows(new_teacher, new_learner, new_seen)
    return (
        new_teacher, new_learner, new_target, new_seen, reward, terminated, truncated, ended,
        observations, observations.copy(),
    )
