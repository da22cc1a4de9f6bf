"""``LearnerEnv`` against an independent replay of the board written from docs/dynamics.md.

The replay (:func:`reference_data.replay_episode`, plain Python, no ``physics`` import) re-derives
positions, springs, clip and round, the target rows and the reward of every step of whole noisy
episodes, connected and alone, for the four modalities and the four noise kinds. The noise offsets
are the environment's own draws (``env.offsets``, drawn at reset as docs/dynamics.md says): the
replay takes them as given, and a separate check asserts that they have the documented law
(uniform: radius exactly r; uniform-redraw: a whole radius in 4..17; normal: sd ≈ σ; none: 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conbots_cli.board.envs import LearnerEnv
from conbots_cli.tasks.environments import learner_env
from reference_data import STIFFNESS, fc_rows, replay_episode


def teacher_policy(teacher, learner, target):
    """Toward the true target with a gain > 1 and a position-dependent wobble (often clipped)."""
    return (1.3 * (target[0] - teacher[0]) + 0.6 * math.cos(3.0 * teacher[1]),
            1.3 * (target[1] - teacher[1]) + 0.6 * math.sin(2.0 * teacher[0]))


def learner_policy(teacher, learner, seen):
    """Toward the seen target, with a wobble and a pull to the teacher (often clipped)."""
    return (0.9 * (seen[0] - learner[0]) + 1.7 * math.sin(7.0 * learner[0]) + 0.1 * (teacher[0] - learner[0]),
            0.9 * (seen[1] - learner[1]) + 1.7 * math.cos(5.0 * learner[1]) - 0.1 * (teacher[1] - learner[1]))


def positions(observation):
    """(teacher, learner, target) in board units from an observation: positions are multiples of 0.01."""
    board = [round(float(v) * 60.0, 2) for v in observation]
    return (board[0], board[1]), (board[2], board[3]), (board[4], board[5])


def env_episode(env: LearnerEnv, seed: int):
    """Step ``env`` through one whole episode with :func:`learner_policy`; the teacher callable is
    :func:`teacher_policy` on the decoded teacher observation."""
    observation, info = env.reset(seed=seed)
    infos, rewards, observations = [], [], []
    truncated = False
    while not truncated:
        observation, reward, terminated, truncated, info = env.step(learner_policy(*positions(observation)))
        assert not terminated
        infos.append(info)
        rewards.append(reward)
        observations.append(observation)
    return infos, rewards, observations


CASES = [(m, c, "normal", None, 1.0) for m in STIFFNESS for c in (True, False)] + [
    ("LH", True, "uniform", None, 1.0),
    ("HL", True, "uniform-redraw", None, 1.0),
    ("HH", False, "none", None, 1.0),
    ("LL", True, "normal", 4.0, 0.7),
]


@pytest.mark.parametrize("modality, connected, noise, level, scale", CASES)
def test_learner_env_follows_the_documented_board_over_whole_episodes(modality, connected, noise, level, scale):
    env = learner_env(task="fc", offset="constant", modality=modality, connected=connected, noise=noise,
                      noise_level=level, step_scale=scale,
                      teacher=lambda obs: teacher_policy(*positions(obs)))
    infos, rewards, observations = env_episode(env, seed=17)
    offsets = [tuple(map(float, row)) for row in env.offsets]
    rows = fc_rows(3.0)
    # the task's episode is the documented formula (clipped and rounded like every target)
    np.testing.assert_allclose(env.episode, rows, atol=0.005 + 1e-9)
    replay = replay_episode(rows, offsets, teacher_policy, learner_policy, stiffness=STIFFNESS[modality],
                            connected=connected, step_scale=scale)
    assert len(infos) == len(rows) == 250
    for t, info in enumerate(infos):
        assert tuple(info["teacher"]) == replay.teacher[t], t
        assert tuple(info["learner"]) == replay.learner[t], t
        assert tuple(info["target"]) == replay.target[t], t
        assert tuple(info["seen_target"]) == replay.seen[t], t
        assert rewards[t] == pytest.approx(replay.reward[t], rel=1e-12), t
        expected = np.array([*replay.teacher[t], *replay.learner[t], *replay.seen[t]]) / 60.0
        np.testing.assert_allclose(observations[t], expected, atol=1e-6)
    path = np.array(replay.learner)
    assert np.ptp(path, axis=0).min() > 5.0  # the learner went places: not a trivial episode
    clipped_teacher = [info["teacher_action"] for info in infos if np.abs(info["teacher_action"]).max() == 2.0]
    assert clipped_teacher  # the action clip was exercised
    if connected:
        assert max(np.linalg.norm(info["learner_force"]) for info in infos) > 0.01
    else:
        assert all(not np.any(info["learner_force"]) for info in infos)
    if noise != "none":
        assert sum(r > 15 for r in rewards) < len(rewards)  # not everything reached


def test_the_replay_is_not_trivially_equal_across_settings():
    """The replay separates what the board distinguishes: modality, coupling and the step scale."""
    rows = fc_rows(3.0)
    offsets = [(0.0, 0.0)] * len(rows)
    paths = {}
    for key, stiffness, connected, scale in (("LH", STIFFNESS["LH"], True, 1.0), ("HL", STIFFNESS["HL"], True, 1.0),
                                             ("alone", STIFFNESS["LH"], False, 1.0), ("c", STIFFNESS["LH"], True, 0.7)):
        paths[key] = replay_episode(rows, offsets, teacher_policy, learner_policy, stiffness=stiffness,
                                    connected=connected, step_scale=scale).learner
    keys = list(paths)
    for i, a in enumerate(keys):
        for b in keys[i + 1:]:
            assert paths[a] != paths[b], (a, b)


@pytest.mark.parametrize("noise, level", [("normal", 16.0), ("uniform", 4.0), ("uniform-redraw", None), ("none", None)])
def test_the_envs_noise_offsets_have_the_documented_law(noise, level):
    env = learner_env(task="fc", noise=noise, noise_level=level)
    draws = []
    for seed in range(8):
        env.reset(seed=seed)
        draws.append(np.asarray(env.offsets))
    offsets = np.concatenate(draws)
    radius = np.linalg.norm(offsets, axis=1)
    if noise == "none":
        assert not offsets.any()
    elif noise == "uniform":
        np.testing.assert_allclose(radius, 4.0, rtol=1e-12)
        assert np.abs(np.arctan2(offsets[:, 1], offsets[:, 0]).mean()) < 0.2  # angles spread round the circle
    elif noise == "uniform-redraw":
        np.testing.assert_allclose(radius, np.round(radius), atol=1e-9)
        assert set(np.round(radius).astype(int)) == set(range(4, 18))
    else:  # σ = 16 per axis (the level is the standard deviation), 2000 draws: sd within ~5 %
        assert offsets.std(axis=0) == pytest.approx([16.0, 16.0], rel=0.06)
        assert np.abs(offsets.mean(axis=0)).max() < 1.5
