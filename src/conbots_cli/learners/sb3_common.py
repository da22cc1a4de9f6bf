"""What every stable-baselines3 learner entry shares: a quiet logger, a per-step progress callback
and the training-log callback (:class:`~conbots_cli.runtime.training_log.TrainingLog` rows).

SB3 (and torch) are imported inside the functions: importing them takes seconds, and the CLI starts
without them.

The training-log callback (:func:`training_callback`) leaves every number of the training as it is:
it reads SB3's ``locals`` (rewards, actions, dones) after each step, captures what SB3's ``train()``
records through a logger of its own for the duration of ``learn`` (SB3's logger otherwise writes
nothing here), and measures gradient norms with tensor hooks that only read the gradients
(``register_post_accumulate_grad_hook``: the norm before SB3 clips it) and are removed at the end
of ``learn``. It draws no random numbers, so a unit trained with a log gives the same snapshot as
one trained without (checked by the tests).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from conbots_cli.learners.protocol import Progress
from conbots_cli.runtime.training_log import ROW_STEPS

RowSink = Callable[[Mapping[str, float | int | None]], None]
"""Receives one training-log row (the columns of
:data:`~conbots_cli.runtime.training_log.LEARNER_COLUMNS` but ``unit``, which the chain adds)."""

LOSS_KEYS: Mapping[str, str] = {
    "train/policy_loss": "policy_loss",
    "train/actor_loss": "policy_loss",
    "train/policy_gradient_loss": "policy_loss",
    "train/value_loss": "value_loss",
    "train/critic_loss": "value_loss",
    "train/ent_coef": "ent_coef",
    "train/explained_variance": "explained_variance",
}
"""SB3 logger keys → training-log columns (``train/entropy_loss`` becomes ``entropy`` = −loss)."""


def step_callback(progress: Progress) -> Any:
    """An SB3 callback calling ``progress(steps done in the unit)`` after every step."""
    return training_callback(progress, None)


def _optimizers(model: Any) -> dict[str, Any]:
    """The optimizers whose gradient norms are logged, by column: the actor's and the critic's for
    an actor-critic off-policy model (SAC, TD3), the policy's for A2C/PPO."""
    if hasattr(model, "actor") and hasattr(model, "critic"):
        return {"grad_norm": model.actor.optimizer, "critic_grad_norm": model.critic.optimizer}
    return {"grad_norm": model.policy.optimizer}


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


class _Window:
    """What one training-log row aggregates: the steps and updates since the previous row."""

    def __init__(self) -> None:
        self.rewards: list[float] = []
        self.actions: list[np.ndarray] = []
        self.returns: list[float] = []
        self.records: dict[str, list[float]] = defaultdict(list)

    def row(self, steps: int, updates: int) -> dict[str, float | int | None]:
        actions = np.concatenate(self.actions) if self.actions else np.empty(0)
        row: dict[str, float | int | None] = {
            "steps": steps,
            "updates": updates,
            "reward": _mean(self.rewards),
            "episode_return": _mean(self.returns),
            "action_mean": float(actions.mean()) if actions.size else None,
            "action_std": float(actions.std()) if actions.size else None,
        }
        for key, values in self.records.items():
            row[key] = _mean(values)
        return row


def training_callback(progress: Progress | None, log: RowSink | None, row_steps: int = ROW_STEPS) -> Any:
    """An SB3 callback: ``progress(steps done in the unit)`` after every step, and, with ``log``,
    one training-log row per update (A2C) or per ``row_steps`` steps (SAC, TD3: one update per
    step), emitted after the update (module docstring). Rows of episodes: a return counts in the
    row whose steps end the episode; an episode cut by the unit's end is not counted."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger

    class CapturingLogger(Logger):
        def __init__(self, window: Callable[[], _Window]) -> None:
            super().__init__(folder=None, output_formats=[])
            self._window = window

        def record(self, key: str, value: Any, exclude: Any = None) -> None:
            super().record(key, value, exclude)
            if key in LOSS_KEYS:
                self._window().records[LOSS_KEYS[key]].append(float(value))
            elif key == "train/entropy_loss":
                self._window().records["entropy"].append(-float(value))

    class TrainingCallback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.done = 0
            self.window = _Window()
            self.window_steps = 0
            self.episode = 0.0
            self.handles: list[Any] = []
            self.previous_logger: Any = None

        def _on_training_start(self) -> None:
            if log is None:
                return
            self.previous_logger = self.model.logger
            self.model.set_logger(CapturingLogger(lambda: self.window))
            for column, optimizer in _optimizers(self.model).items():
                self._hook(column, optimizer)

        def _hook(self, column: str, optimizer: Any) -> None:
            squares: dict[int, Any] = {}
            for group in optimizer.param_groups:
                for parameter in group["params"]:
                    def keep(tensor: Any, key: int = id(parameter)) -> None:
                        squares[key] = tensor.grad.detach().square().sum()
                    self.handles.append(parameter.register_post_accumulate_grad_hook(keep))

            def before_step(optimizer: Any, args: Any, kwargs: Any) -> None:
                if squares:
                    self.window.records[column].append(math.sqrt(float(sum(squares.values()))))

            self.handles.append(optimizer.register_step_pre_hook(before_step))

        def _on_step(self) -> bool:
            self.done += 1
            if progress is not None:
                progress(self.done)
            if log is not None:
                locals_ = self.locals
                rewards = np.asarray(locals_["rewards"], dtype=float).reshape(-1)
                actions = locals_.get("clipped_actions", locals_["actions"])
                self.window.rewards.extend(rewards.tolist())
                self.window.actions.append(np.asarray(actions, dtype=float).reshape(-1))
                self.window_steps += 1
                for reward, done in zip(rewards, np.asarray(locals_["dones"]).reshape(-1)):
                    self.episode += float(reward)
                    if done:
                        self.window.returns.append(self.episode)
                        self.episode = 0.0
            return True

        def _emit(self) -> None:
            assert log is not None
            log(self.window.row(int(self.model.num_timesteps), int(self.model._n_updates)))
            self.window = _Window()
            self.window_steps = 0

        def _on_rollout_start(self) -> None:
            # called after the previous rollout's update, so the row holds its losses
            if log is not None and self.window_steps >= row_steps:
                self._emit()

        def _on_training_end(self) -> None:
            if log is None:
                return
            if self.window_steps:
                self._emit()
            for handle in self.handles:
                handle.remove()
            self.handles = []
            self.model.set_logger(self.previous_logger)

    return TrainingCallback()


def quiet(model: Any) -> Any:
    """``model`` with a logger that writes nothing (SB3's default logger makes an empty
    ``SB3-<time>`` folder in the temporary directory at every ``learn`` call)."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


__all__ = ["LOSS_KEYS", "RowSink", "quiet", "step_callback", "training_callback"]
