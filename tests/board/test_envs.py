"""Tests of the gymnasium environments (``conbots_cli.board.envs``).

The environments take an episode source; :mod:`conbots_cli.tasks.environments` builds them on a
task of the plugin registry. These tests install a tiny FC-like plugin of their own (task ``"testfc"``) so they never depend on the real FC plugin being installed.
"""

from __future__ import annotations

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import conbots_cli
from conbots_cli.board import envs
from conbots_cli.board import physics
from conbots_cli.tasks import fc_cursor
from conbots_cli.tasks.environments import learner_env, task_episodes, teacher_env
from conbots_cli.tasks import registry as task_registry
from conbots_cli.tasks import PluginError

import fc_test_plugin

TASK = fc_test_plugin.TASK


@pytest.fixture(autouse=True)
def test_registry(monkeypatch):
    fc_test_plugin.install(monkeypatch)


def _fc_target(step: int, alpha: float = 3.0) -> tuple[float, float]:
    """The reference page's FC formula, written out independently of fc_cursor.fc_target."""
    phi = step / 30 + alpha
    x = 3 * math.sin(1.8 * phi) + 3.4 * math.sin(1.8 * phi) + 2.5 * math.sin(1.82 * phi) + 4.3 * math.sin(2.34 * phi) + 30
    y = 3 * math.sin(1.1 * phi) + 3.2 * math.sin(3.6 * phi) + 3.8 * math.sin(2.5 * phi) + 4.8 * math.sin(1.48 * phi) + 30
    return round(min(max(x, 4), 56), 2), round(min(max(y, 4), 56), 2)


# ---------------------------------------------------------------------------------------------
# gymnasium conformance


@pytest.mark.parametrize("env_class", [learner_env, teacher_env])
@pytest.mark.parametrize("noise", ["none", "normal", "uniform-redraw"])
def test_check_env_passes(env_class, noise):
    env = env_class(task=TASK, noise=noise)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    # the only acceptable warnings: the paper's [-2, 2] action box, and no render modes to test
    allowed = ("symmetric and normalized space", "alternative render modes")
    unexpected = [str(w.message) for w in caught if not any(phrase in str(w.message) for phrase in allowed)]
    assert unexpected == []
    assert env.observation_space == gymnasium.spaces.Box(0, 1, (6,), np.float32)
    assert env.action_space == gymnasium.spaces.Box(-2, 2, (2,), np.float32)


def test_registered_ids_make_the_environments():
    learner = gymnasium.make(conbots_cli.LEARNER_ENV_ID, task=TASK, modality="HH")
    teacher = gymnasium.make(conbots_cli.TEACHER_ENV_ID, task=TASK)
    assert isinstance(learner.unwrapped, envs.LearnerEnv)
    assert isinstance(teacher.unwrapped, envs.TeacherEnv)
    assert learner.unwrapped.stiffness == physics.Stiffness(1.8, 1.8)
    observation, _ = learner.reset(seed=0)
    assert observation.shape == (6,) and observation.dtype == np.float32


# ---------------------------------------------------------------------------------------------
# determinism and the documented reset order


def _rollout(env, seed, steps=40):
    action_rng = np.random.default_rng(123)
    observation, info = env.reset(seed=seed)
    observations, rewards, seen = [observation], [], [info["seen_target"]]
    for _ in range(steps):
        observation, reward, _, _, info = env.step(action_rng.uniform(-2, 2, 2).astype(np.float32))
        observations.append(observation)
        rewards.append(reward)
        seen.append(info["seen_target"])
    return np.array(observations), np.array(rewards), np.array(seen)


@pytest.mark.parametrize("env_class", [learner_env, teacher_env])
def test_same_seed_same_rollout_other_seed_differs(env_class):
    first = _rollout(env_class(task=TASK, offset="random"), seed=7)
    second = _rollout(env_class(task=TASK, offset="random"), seed=7)
    other = _rollout(env_class(task=TASK, offset="random"), seed=8)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[2], other[2])  # the noisy views differ


def test_reset_follows_draw_episode_with_a_fresh_generator():
    env = learner_env(task=TASK, offset="random", noise="uniform")
    _, info = env.reset(seed=11)
    episode, offsets = envs.draw_episode(np.random.default_rng(11), task_episodes(TASK, "random"), "uniform", None)
    np.testing.assert_array_equal(env.episode, episode)
    np.testing.assert_array_equal(env.offsets, offsets)
    # draw_episode itself follows the documented order: episode seed first, then the offsets
    rng = np.random.default_rng(11)
    seed = int(rng.integers(2**31 - 1))
    expected_episode = task_registry.get_task(TASK).episodes("train", 1, seed, {"offset": "random"})[0]
    expected_offsets = physics.noise_offsets("uniform", 4.0, rng, expected_episode.shape[0])
    np.testing.assert_array_equal(episode, expected_episode)
    np.testing.assert_array_equal(offsets, expected_offsets)
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), 4.0)
    np.testing.assert_array_equal(info["seen_target"], np.round(np.clip(episode[0] + offsets[0], 4, 56), 2))
    # at step t the target is row t, seen through offsets[t]
    for t in range(1, 4):
        _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        np.testing.assert_array_equal(info["target"], episode[t])
        np.testing.assert_array_equal(info["seen_target"], np.round(np.clip(episode[t] + offsets[t], 4, 56), 2))


def test_info_keys_on_reset_and_step():
    common = {"teacher", "learner", "target", "seen_target", "learner_force", "step"}
    learner, teacher = learner_env(task=TASK), teacher_env(task=TASK)
    for env, extra in ((learner, "teacher_action"), (teacher, "learner_action")):
        _, info = env.reset(seed=0)
        assert set(info) == common | {extra}
        assert info["step"] == 0
        np.testing.assert_array_equal(info["learner_force"], np.zeros(2))
        _, _, _, _, info = env.step(np.ones(2, dtype=np.float32))
        assert set(info) == common | {extra}
        assert info["step"] == 1
        for key in common - {"step"} | {extra}:
            assert info[key].shape == (2,) and info[key].dtype == np.float64


# ---------------------------------------------------------------------------------------------
# hand-computed steps


def test_first_two_steps_by_hand_lh_oracle_no_noise():
    """Connected LH (k_T = 0.6, k_L = 1.8), oracle teacher, noise none, learner action (0.5, −1.5)."""
    env = learner_env(task=TASK, modality="LH", noise="none")
    target = np.array([[31.0, 30.0], [34.0, 28.0], [40.0, 40.0]])
    observation, info = env.reset(seed=0, options={"target": target})
    np.testing.assert_allclose(observation, np.array([30, 30, 30, 30, 31, 30]) / 60, rtol=1e-6)

    action = np.array([0.5, -1.5], dtype=np.float32)
    observation, reward, terminated, truncated, info = env.step(action)
    # Step 1: Υ = Λ = (30, 30) so both spring forces are zero; the oracle moves by (31, 30) − (30, 30).
    np.testing.assert_allclose(info["teacher_action"], [1.0, 0.0])
    np.testing.assert_allclose(info["teacher"], [31.0, 30.0])
    np.testing.assert_allclose(info["learner"], [30.5, 28.5])
    np.testing.assert_allclose(info["learner_force"], [0.0, 0.0])
    # reward against Ψ̃ = (31, 30): d = √(0.5² + 1.5²) = √2.5 ≥ 1.5, no force penalty
    assert reward == pytest.approx(1 / math.sqrt(2.5))
    np.testing.assert_allclose(info["target"], [34.0, 28.0])
    np.testing.assert_allclose(observation, np.array([31, 30, 30.5, 28.5, 34, 28]) / 60, rtol=1e-6)
    assert not terminated and not truncated

    observation, reward, terminated, truncated, info = env.step(action)
    # Step 2: Λ − Υ = (−0.5, −1.5); F_T = 0.006·(−0.5, −1.5) = (−0.003, −0.009),
    # F_L = −0.018·(−0.5, −1.5) = (0.009, 0.027); oracle: clip((34, 28) − (31, 30)) = (2, −2).
    np.testing.assert_allclose(info["teacher_action"], [2.0, -2.0])
    np.testing.assert_allclose(info["learner_force"], [0.009, 0.027], atol=1e-12)
    # Υ = (31 − 0.003 + 2, 30 − 0.009 − 2) = (32.997, 27.991) → (33.00, 27.99)
    np.testing.assert_allclose(info["teacher"], [33.0, 27.99])
    # Λ = (30.5 + 0.009 + 0.5, 28.5 + 0.027 − 1.5) = (31.009, 27.027) → (31.01, 27.03)
    np.testing.assert_allclose(info["learner"], [31.01, 27.03])
    # d = ‖(34, 28) − (31.01, 27.03)‖ = √(2.99² + 0.97²) = √9.881, + 50·‖(0.009, 0.027)‖ = 50·√0.00081
    expected = 1 / (math.sqrt(9.881) + 50 * math.sqrt(0.00081))
    assert reward == pytest.approx(expected, rel=1e-9)
    assert reward == pytest.approx(0.218989, abs=1e-6)
    assert not truncated


def test_first_step_on_the_fc_episode_by_hand():
    """FC constant offset, connected HH, oracle, noise none, learner action (−2, 2)."""
    env = learner_env(task=TASK, modality="HH", noise="none")
    env.reset(seed=3)
    observation, reward, _, _, info = env.step(np.array([-2.0, 2.0], dtype=np.float32))
    assert tuple(info["teacher"]) == (31.0, 30.0)
    assert tuple(info["learner"]) == (28.0, 32.0)
    assert reward == pytest.approx(1 / math.hypot(3.0, 2.0))
    expected_target = _fc_target(1)
    np.testing.assert_allclose(info["target"], expected_target)
    np.testing.assert_allclose(observation[4:], np.array(expected_target) / 60, rtol=1e-6)


def test_not_connected_removes_forces_and_step_scale_scales_the_learner():
    env = learner_env(task=TASK, connected=False, noise="none", step_scale=0.5)
    target = np.array([[31.0, 30.0], [40.0, 30.0], [40.0, 30.0]])
    env.reset(options={"target": target})
    env.step(np.array([2.0, 0.0], dtype=np.float32))
    _, reward, _, _, info = env.step(np.array([2.0, 0.0], dtype=np.float32))
    # teacher (31, 30) → +2 (oracle clip) = (33, 30); learner 30 → 31 → 32 with c = 0.5; no spring
    np.testing.assert_allclose(info["teacher"], [33.0, 30.0])
    np.testing.assert_allclose(info["learner"], [32.0, 30.0])
    np.testing.assert_allclose(info["learner_force"], [0.0, 0.0])
    assert reward == pytest.approx(1 / 8.0)  # d = 40 − 32, no force term


def test_custom_teacher_callable_sees_the_true_target():
    seen = []

    def teacher(observation):
        seen.append(np.array(observation))
        return [0.0, 0.0]

    env = learner_env(task=TASK, teacher=teacher, noise="normal", noise_level=10.0)
    observation, info = env.reset(seed=5)
    env.step(np.zeros(2, dtype=np.float32))
    assert seen[0].shape == (6,)
    np.testing.assert_allclose(seen[0][4:] * 60, [31.0, 30.0], atol=1e-4)  # true target at reset
    assert not np.allclose(observation[4:] * 60, [31.0, 30.0], atol=1e-3)  # the learner's view is noisy
    np.testing.assert_allclose(env.state.teacher[0], [30.0, 30.0], atol=0.1)  # teacher did not act


# ---------------------------------------------------------------------------------------------
# episode ends


def test_truncates_exactly_at_T_and_target_stays_at_the_last_row():
    target = np.column_stack([np.linspace(20, 40, 5), np.full(5, 30.0)])
    env = learner_env(task=TASK, noise="none")
    env.reset(options={"target": target})
    flags = []
    for _ in range(5):
        _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        flags.append((terminated, truncated))
    assert flags == [(False, False)] * 4 + [(False, True)]
    np.testing.assert_array_equal(info["target"], target[-1])
    assert info["step"] == 5
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, dtype=np.float32))


def test_fc_episode_is_250_steps_and_max_steps_caps_it():
    env = teacher_env(task=TASK, noise="none")
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated
        steps += 1
    assert steps == fc_cursor.FC_EPISODE_STEPS
    capped = learner_env(task=TASK, max_steps=10)
    capped.reset(seed=0)
    results = [capped.step(np.zeros(2, dtype=np.float32))[3] for _ in range(10)]
    assert results == [False] * 9 + [True]


def test_options_target_is_used_and_validated():
    env = learner_env(task=TASK, noise="none")
    target = np.array([[10.0, 50.0], [12.0, 48.0], [14.0, 46.0]])
    _, info = env.reset(options={"target": target})
    np.testing.assert_array_equal(info["target"], [10.0, 50.0])
    np.testing.assert_array_equal(env.episode, target)
    assert env.offsets.shape == (3, 2)
    with pytest.raises(ValueError, match=r"\(T, 2\)"):
        env.reset(options={"target": np.zeros((4, 3))})
    with pytest.raises(ValueError, match="NaN"):
        env.reset(options={"target": np.array([[1.0, np.nan], [2.0, 2.0]])})


# ---------------------------------------------------------------------------------------------
# the teacher environment


def test_teacher_env_heuristic_learner_and_diagnostic_reward():
    env = teacher_env(task=TASK, connected=False, noise="none")
    target = np.array([[56.0, 30.0]] * 30)  # out of reach in 10 steps of at most 2 units
    env.reset(seed=1, options={"target": target})
    steps = set()
    for _ in range(10):
        before = env.state.learner[0].copy()
        _, reward, _, _, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
        step = np.linalg.norm(info["learner"] - before)
        steps.add(round(float(step), 6))
        np.testing.assert_allclose(info["learner_action"] / max(np.linalg.norm(info["learner_action"]), 1e-12), [1.0, 0.0])
        assert reward == pytest.approx(-np.linalg.norm(info["teacher"] - target[0]))
    assert steps == {1.0, 2.0}  # f is drawn from {1, 2}


def test_teacher_env_is_coupled_by_default():
    env = teacher_env(task=TASK, modality="HL", noise="none")
    env.reset(seed=0, options={"target": np.array([[31.0, 30.0], [31.0, 30.0], [31.0, 30.0]])})
    _, _, _, _, before = env.step(np.array([2.0, 2.0], dtype=np.float32))
    _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert np.linalg.norm(info["learner_force"]) > 0
    # the learner's force is k_L/100 · (Υ − Λ) with k_L = 0.6 for HL, from the positions before the move
    np.testing.assert_allclose(info["learner_force"], 0.6 * (before["teacher"] - before["learner"]) / 100, rtol=1e-12)
    assert env.stiffness == physics.Stiffness(1.8, 0.6)


# ---------------------------------------------------------------------------------------------
# bad keyword arguments


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"modality": "XX"}, "XX"),
        ({"noise": "gaussian"}, "gaussian"),
        ({"noise_level": -1.0}, "-1.0"),
        ({"noise_level": float("nan")}, "noise_level"),
        ({"step_scale": 0}, "step_scale"),
        ({"stiffness": (-1.0, 1.0)}, "stiffness"),
        ({"max_steps": 0}, "max_steps"),
        ({"teacher": 42}, "42"),
        ({"render_mode": "human"}, "human"),
    ],
)
def test_bad_kwargs_raise_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        learner_env(task=TASK, **kwargs)


def test_unknown_task_is_a_plugin_error_naming_it():
    with pytest.raises(PluginError, match="nosuchtask"):
        teacher_env(task="nosuchtask")


def test_bad_actions_raise_value_error():
    env = learner_env(task=TASK)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="expected 2 numbers"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0.0]))
    broken = learner_env(task=TASK, teacher=lambda observation: [1.0, 2.0, 3.0])
    broken.reset(seed=0)
    with pytest.raises(ValueError, match="teacher action"):
        broken.step(np.zeros(2))


def test_real_fc_plugin_if_installed(monkeypatch):
    monkeypatch.setattr(task_registry, "_default_registry", None)
    try:
        registry = task_registry.get_registry(refresh=True)
    except PluginError as exc:
        pytest.skip(f"installed plugins do not load: {exc}")
    if "fc" not in registry:
        pytest.skip("the FC plugin is not installed")
    env = learner_env()  # all defaults: task "fc"
    check_env(env, skip_render_check=True)
    env.reset(seed=0)
    assert env.episode.shape == (fc_cursor.FC_EPISODE_STEPS, 2)

