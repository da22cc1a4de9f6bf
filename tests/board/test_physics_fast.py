"""The board physics' fast helpers against the plain formulas they replace, bit for bit.

``board/physics.py`` writes ``np.clip`` as ``np.minimum(np.maximum(x, low), high)``, ``np.round``
as ``ndarray.round``, ``np.linalg.norm(axis=-1)`` as sqrt(x0² + x1²), and computes the spring,
the move and the reward with fewer numpy calls (module docstring there). Each ``_reference_*``
function below is the plain formula (the code before the rewrite); every comparison is of the
bytes, dtypes and shapes, on random values plus the cases where a rewrite could slip: the bounds
±2, 3, 57, 4, 56 and their neighbouring floats, exact .005 rounding cases, ±0.0, NaN and ±inf,
float32 and integer input.
"""

from __future__ import annotations

import numpy as np
import pytest

from conbots_cli.board import physics
from conbots_cli.board.observation import decode_exact, encode_observation
from conbots_cli.board.population import PopulationBoard
from conbots_cli.board.teacher_interface import BatchTeacher, OracleTeacher
from conbots_cli.tasks.environments import task_episodes

BOUNDS = (-2.0, 2.0, 3.0, 57.0, 4.0, 56.0)
pytestmark = pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning", "ignore:invalid value:RuntimeWarning")


def _reference_clip_round(positions, low, high):
    return np.round(np.clip(positions, low, high), physics.DECIMALS)


def _reference_clip_actions(actions):
    return np.clip(np.asarray(actions, dtype=np.float64), -physics.ACTION_LIMIT, physics.ACTION_LIMIT)


def _reference_spring(teacher, learner, stiffness, connected):
    if isinstance(connected, np.ndarray):
        f_t, f_l = _reference_spring(teacher, learner, stiffness, True)
        mask = connected.astype(bool)[:, None]
        return np.where(mask, f_t, 0.0), np.where(mask, f_l, 0.0)
    if not connected:
        zeros = np.zeros_like(np.asarray(teacher, dtype=np.float64))
        return zeros, zeros.copy()
    diff = np.asarray(learner, dtype=np.float64) - np.asarray(teacher, dtype=np.float64)
    return stiffness.teacher * diff / 100.0, -stiffness.learner * diff / 100.0


def _reference_move(teacher, learner, a_t, a_l, stiffness, connected, step_scale):
    a_t, a_l = _reference_clip_actions(a_t), _reference_clip_actions(a_l)
    f_t, f_l = _reference_spring(teacher, learner, stiffness, connected)
    new_teacher = _reference_clip_round(teacher + f_t + a_t, 3.0, 57.0)
    new_learner = _reference_clip_round(learner + (f_l + a_l) * step_scale, 3.0, 57.0)
    return new_teacher, new_learner, f_l


def _reference_reward(seen, learner, force, connected):
    distance = np.linalg.norm(np.asarray(seen) - np.asarray(learner), axis=-1)
    reached = distance < 1.5
    distance = np.maximum(distance, 1e-12)
    if isinstance(connected, np.ndarray):
        distance = distance + np.where(connected, 50.0 * np.linalg.norm(force, axis=-1), 0.0)
    elif connected:
        distance = distance + 50.0 * np.linalg.norm(force, axis=-1)
    return 1.0 / distance + 15.0 * reached


def _reference_step(state, a_t, a_l, next_targets, next_offsets, stiffness, connected, step_scale):
    teacher, learner, force = _reference_move(state.teacher, state.learner, a_t, a_l, stiffness, connected, step_scale)
    reward = _reference_reward(state.seen_target, learner, force, connected)
    target = _reference_clip_round(next_targets, 4.0, 56.0)
    seen = _reference_clip_round(np.asarray(target, dtype=np.float64) + next_offsets, 4.0, 56.0)
    return teacher, learner, target, seen, reward, force


def assert_bits(actual, expected) -> None:
    """Same dtype, shape and bytes (NaN included: np.clip and np.maximum pass the same NaN on)."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.dtype == expected.dtype
    assert actual.shape == expected.shape
    assert actual.tobytes() == expected.tobytes(), (actual, expected)


def _tricky_values(rng: np.random.Generator) -> np.ndarray:
    """float64 values ``(k, 2)``: random board and action values, the bounds and their neighbours,
    exact .005 cases, ±0, NaN and ±inf."""
    bounds = np.array(BOUNDS)
    near = np.concatenate([bounds, np.nextafter(bounds, np.inf), np.nextafter(bounds, -np.inf)])
    fives = np.arange(-400, 6100) / 100 + 0.005  # x.xx5: ties in decimal, rarely in binary
    halves = np.array([0.125, 0.375, 2.625, 3.125, 56.875, 12.345, 30.005, 29.995, 1.005, -1.005])
    special = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 1e300, -1e300, 5e-324, -5e-324])
    values = np.concatenate([
        rng.uniform(-5, 65, 4000), rng.uniform(-3, 3, 2000), np.round(rng.uniform(0, 60, 2000), 2),
        near, fives, halves, special,
    ])
    values = np.concatenate([values, rng.permutation(values)])
    return values[: values.size // 2 * 2].reshape(-1, 2)


@pytest.fixture(scope="module")
def tricky() -> np.ndarray:
    return _tricky_values(np.random.default_rng(20261215))


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int64])
def test_clip_and_round_helpers_equal_np_clip_and_np_round(tricky, dtype):
    values = tricky.astype(dtype) if dtype is not np.int64 else np.round(np.clip(np.nan_to_num(tricky), -99, 99)).astype(dtype)
    assert_bits(physics.clip_round_agents(values), _reference_clip_round(values, 3.0, 57.0))
    assert_bits(physics.clip_round_targets(values), _reference_clip_round(values, 4.0, 56.0))
    assert_bits(physics.clip_actions(values), _reference_clip_actions(values))
    assert_bits(physics.apply_noise(values, values[::-1]), _reference_clip_round(np.asarray(values, dtype=np.float64) + values[::-1], 4.0, 56.0))


def test_clip_helpers_take_lists_scalars_and_other_shapes(tricky):
    assert_bits(physics.clip_actions([[5.0, -0.3]]), _reference_clip_actions([[5.0, -0.3]]))
    assert_bits(physics.clip_actions([-0.0, 2.5]), _reference_clip_actions([-0.0, 2.5]))
    assert_bits(physics.clip_round_agents(12.345), _reference_clip_round(12.345, 3.0, 57.0))
    assert_bits(physics.clip_round_agents(np.float64(-0.0)), _reference_clip_round(np.float64(-0.0), 3.0, 57.0))
    cube = tricky[:3000].reshape(-1, 3, 2)
    assert_bits(physics.clip_round_targets(cube), _reference_clip_round(cube, 4.0, 56.0))


@pytest.mark.parametrize("types", [(np.float64, np.float64, np.float64), (np.float32, np.float32, np.float32),
                                   (np.float32, np.float64, np.float32), (np.float64, np.float64, np.float32),
                                   (np.float32, np.float32, np.float64), (np.int64, np.int64, np.int64)])
def test_reward_computes_in_the_types_numpy_did(tricky, types):
    """The reward's norms, floor and penalty in float32 where numpy computed them so (its Python
    floats cast to the float32 array), float64 elsewhere; also tiny, huge and signed-zero rows, a
    distance below float32's 1e-12, one pair ``(2,)`` (a numpy scalar) and broadcast rows."""
    values = tricky if types[0] is not np.int64 else np.round(np.clip(np.nan_to_num(tricky), -99, 99))
    seen, learner, force = values.astype(types[0]), values[::-1].astype(types[1]), (values[::3] / 20).astype(types[2])
    seen, learner = seen[: force.shape[0]], learner[: force.shape[0]]
    extreme = np.array([[3e-170, 4e-170], [1e-320, 0.0], [3e200, 4e200], [-0.0, -0.0], [-0.0, 0.0], [2e-13, 0.0], [1e-12, 0.0]])
    seen = np.concatenate([seen, extreme.astype(types[0])])
    learner = np.concatenate([learner, np.zeros((len(extreme), 2), types[1])])
    force = np.concatenate([force, extreme.astype(types[2])])
    mask = np.random.default_rng(4).uniform(size=len(seen)) < 0.5
    for connected in (True, False, mask, mask.astype(np.int8)):
        assert_bits(physics.learner_reward(seen, learner, force, connected), _reference_reward(seen, learner, force, connected))
        assert_bits(physics.learner_reward(seen[3], learner[3], force[3], True), _reference_reward(seen[3], learner[3], force[3], True))
        assert_bits(physics.learner_reward(seen[:5], learner[0], force[:1], connected is True),
                    _reference_reward(seen[:5], learner[0], force[:1], connected is True))


def _pairs(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Teacher and learner positions ``(n, 2)`` on the 0.01 grid (some rows coincide, so that
    differences are exactly 0 and forces ±0), and actions with values at and beyond ±2."""
    teacher = np.round(rng.uniform(3, 57, (n, 2)), 2)
    learner = np.round(rng.uniform(3, 57, (n, 2)), 2)
    learner[: n // 4] = teacher[: n // 4]
    learner[n // 4 : n // 3, 0] = teacher[n // 4 : n // 3, 0]
    a_t, a_l = rng.uniform(-3, 3, (n, 2)), rng.uniform(-3, 3, (n, 2))
    a_t[::7], a_l[::5] = 2.0, -2.0
    a_t[::11, 0], a_l[::13, 1] = -0.0, 0.0
    return teacher, learner, a_t, a_l


@pytest.mark.parametrize("modality", ["HH", "LL", "HL", "LH"])
@pytest.mark.parametrize("step_scale", [1.0, 0.7, 2, 1])
def test_spring_move_and_reward_equal_the_plain_formulas(modality, step_scale):
    rng = np.random.default_rng(len(modality) + int(step_scale * 10))
    n = 400
    teacher, learner, a_t, a_l = _pairs(rng, n)
    seen = np.round(rng.uniform(4, 56, (n, 2)), 2)
    seen[:20] = learner[:20]  # d = 0: the floor
    seen[20:40] = learner[20:40] + [1.5, 0.0]  # d = 1.5 exactly: not reached
    stiffness = physics.MODALITIES[modality]
    mask = rng.uniform(size=n) < 0.5
    for connected in (True, False, mask, np.ones(n, bool), np.zeros(n, bool), mask.astype(np.int8)):
        for actual, expected in zip(
            physics.spring_forces(teacher, learner, stiffness, connected),
            _reference_spring(teacher, learner, stiffness, connected),
        ):
            assert_bits(actual, expected)
        moved = physics.move_pair(teacher, learner, a_t, a_l, stiffness, connected, step_scale)
        expected_move = _reference_move(teacher, learner, a_t, a_l, stiffness, connected, step_scale)
        for actual, expected in zip(moved, expected_move):
            assert_bits(actual, expected)
        assert_bits(
            physics.learner_reward(seen, moved[1], moved[2], connected),
            _reference_reward(seen, expected_move[1], expected_move[2], connected),
        )
    # a reward with a force on rows the mask leaves unconnected: those rows ignore it
    force = rng.normal(0, 0.1, (n, 2))
    assert_bits(physics.learner_reward(seen, learner, force, mask), _reference_reward(seen, learner, force, mask))
    assert_bits(
        physics.learner_reward(seen.astype(np.float32), learner.astype(np.float32), force.astype(np.float32), True),
        _reference_reward(seen.astype(np.float32), learner.astype(np.float32), force.astype(np.float32), True),
    )


def test_move_broadcasts_as_the_plain_formula():
    stiffness = physics.MODALITIES["HL"]
    one_teacher, one_learner = np.array([[30.0, 30.0]]), np.array([[34.0, 27.0]])
    actions = np.random.default_rng(1).uniform(-3, 3, (6, 2))
    for args in [
        (one_teacher, one_learner, actions, actions[::-1]),
        (one_teacher[0], one_learner[0], actions[0], actions[1]),
        (one_teacher, one_learner, actions[0], actions[1:2]),
    ]:
        for connected in (True, False):
            moved = physics.move_pair(*args, stiffness, connected, 0.5)
            for actual, expected in zip(moved, _reference_move(*args, stiffness, connected, 0.5)):
                assert_bits(actual, expected)


def test_spring_and_reward_broadcast_as_the_plain_formulas():
    """Batches of pairs ``(T, n, 2)`` with a mask ``(n,)`` (also T = n, where a row-wise shortcut
    would pick the wrong axis), one pair ``(2,)`` against many, 0-d and empty input."""
    rng = np.random.default_rng(12)
    stiffness = physics.MODALITIES["HL"]
    for shape in ((3, 3, 2), (4, 3, 2), (3, 2), (0, 2)):
        teacher, learner = rng.uniform(3, 57, shape), rng.uniform(3, 57, shape)
        mask = rng.uniform(size=shape[-2]) < 0.5
        for connected in (mask, True, False):
            for actual, expected in zip(physics.spring_forces(teacher, learner, stiffness, connected),
                                        _reference_spring(teacher, learner, stiffness, connected)):
                assert_bits(actual, expected)
            force = learner / 50
            assert_bits(physics.learner_reward(teacher, learner, force, connected), _reference_reward(teacher, learner, force, connected))
        for actual, expected in zip(physics.spring_forces(teacher, learner[..., :1, :], stiffness, True),
                                    _reference_spring(teacher, learner[..., :1, :], stiffness, True)):
            assert_bits(actual, expected)
    for connected in (True, False):
        for actual, expected in zip(physics.spring_forces(np.float64(3.0), 4.5, stiffness, connected),
                                    _reference_spring(np.float64(3.0), 4.5, stiffness, connected)):
            assert_bits(actual, expected)
            assert type(actual) is type(expected)
    with pytest.raises(ValueError, match=r"expected \(\.\.\., 2\)"):
        physics.learner_reward(np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 3)), True)


def test_step_pairs_and_advance_pairs_equal_the_plain_step():
    rng = np.random.default_rng(8)
    n = 300
    teacher, learner, a_t, a_l = _pairs(rng, n)
    state = physics.PairState(teacher, learner, np.round(rng.uniform(4, 56, (n, 2)), 2), np.round(rng.uniform(4, 56, (n, 2)), 2), 3)
    state.seen_target[:10] = learner[:10]
    next_targets = rng.uniform(0, 60, (n, 2))
    next_targets[:5] = [[30.005, 55.995]]
    offsets = rng.normal(0, 16, (n, 2))
    mask = rng.uniform(size=n) < 0.5
    for connected, step_scale in ((mask, 1.0), (True, 0.8), (False, 1.0)):
        kwargs = {"stiffness": physics.MODALITIES["LH"], "connected": connected, "step_scale": step_scale}
        result = physics.step_pairs(state, a_t, a_l, next_targets, offsets, **kwargs)
        expected = _reference_step(state, a_t, a_l, next_targets, offsets, kwargs["stiffness"], connected, step_scale)
        got = (result.state.teacher, result.state.learner, result.state.target, result.state.seen_target, result.reward, result.learner_force)
        for actual, wanted in zip(got, expected):
            assert_bits(actual, wanted)
        assert result.state.step == 4 and result.acted_target is state.target
        target = physics.clip_round_targets(next_targets)
        prepared = physics.advance_pairs(
            state, physics.clip_actions(a_t), physics.clip_actions(a_l), target, physics.apply_noise(target, offsets), **kwargs
        )
        for name in ("teacher", "learner", "target", "seen_target"):
            assert_bits(getattr(prepared.state, name), getattr(result.state, name))
        assert_bits(prepared.reward, result.reward)
        assert_bits(prepared.learner_force, result.learner_force)


def test_reset_positions_and_exact_decoding_equal_the_plain_formulas():
    for n in (1, 5):
        for actual in physics.initial_positions(n):
            assert_bits(actual, np.tile(np.asarray(physics.BOARD_CENTRE, dtype=np.float64), (n, 1)))
    rng = np.random.default_rng(3)
    positions = [np.round(rng.uniform(3, 57, (500, 2)), 2) for _ in range(3)]
    observations = encode_observation(*positions)
    decoded = decode_exact(observations)
    board = np.round(np.asarray(observations, dtype=np.float64) * 60.0, 2)
    assert_bits(decoded.teacher, board[..., 0:2])
    assert_bits(decoded.target, board[..., 4:6])
    assert_bits(decode_exact(observations[0]).learner, board[0, 2:4])


class _BadTeacher(BatchTeacher):
    def __init__(self, value: float) -> None:
        self.value = value

    def act(self, observations):
        actions = np.zeros((observations.shape[0], 2))
        actions[-1, 1] = self.value
        return actions


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_population_still_refuses_non_finite_actions_with_the_same_messages(bad):
    source = task_episodes("fc")
    board = PopulationBoard(connected=[True, False], episode_source=source, teacher=OracleTeacher())
    board.reset([1, 2])
    actions = np.zeros((2, 2), dtype=np.float32)
    actions[1, 0] = bad
    with pytest.raises(ValueError, match=r"^learner actions hold NaN or infinite values$"):
        board.step(actions)
    bad_teacher = PopulationBoard(connected=[True, False], episode_source=source, teacher=_BadTeacher(bad))
    bad_teacher.reset([1, 2])
    with pytest.raises(ValueError, match=r"^teacher actions hold NaN or infinite values$"):
        bad_teacher.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"^learner actions of shape \(2,\): expected \(2, 2\)$"):
        board.step(np.zeros(2))
