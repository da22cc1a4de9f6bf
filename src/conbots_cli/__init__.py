"""conbots: virtual AI teachers of fine motor skills.

Importing the package registers the gymnasium environments ``conbots/Learner-v0`` and
``conbots/Teacher-v0``.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("conbots")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from . import envs as _envs  # noqa: E402  (registers the environments)

_envs.register_environments()

__all__ = ["__version__"]
