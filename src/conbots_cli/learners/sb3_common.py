"""What every stable-baselines3 learner entry shares: a quiet logger and a per-step progress callback.

SB3 (and torch) are imported inside the functions: importing them takes seconds, and the CLI starts
without them.
"""

from __future__ import annotations

from typing import Any

from conbots_cli.learners.protocol import Progress


def step_callback(progress: Progress) -> Any:
    """An SB3 callback calling ``progress(steps done in the unit)`` after every step."""
    from stable_baselines3.common.callbacks import BaseCallback

    class StepCallback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.done = 0

        def _on_step(self) -> bool:
            self.done += 1
            progress(self.done)
            return True

    return StepCallback()


def quiet(model: Any) -> Any:
    """``model`` with a logger that writes nothing (SB3's default logger makes an empty
    ``SB3-<time>`` folder in the temporary directory at every ``learn`` call)."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


__all__ = ["quiet", "step_callback"]
