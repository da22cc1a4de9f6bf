"""The package versions a stage's results depend on, recorded in every manifest (one collector)."""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, entry_points, version

PACKAGES: tuple[str, ...] = (
    "conbots",
    "numpy",
    "scipy",
    "torch",
    "stable-baselines3",
    "sb3-contrib",
    "gymnasium",
    "pydantic",
    "pyarrow",
    "safetensors",
)
"""The distributions whose versions every manifest records (besides Python itself)."""


def package_versions() -> dict[str, str]:
    """``{"python": "3.11.7", "conbots": "0.1.0", …}`` for :data:`PACKAGES`; a distribution that is
    not installed is recorded as ``"not installed"``."""
    found = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    return found


def entry_point_version(group: str, name: str) -> str | None:
    """``"<distribution> <version>"`` of the distribution that provides entry point ``name`` in
    ``group`` (a task plugin, a learner algorithm), or ``None`` when none does."""
    for point in entry_points(group=group):
        if point.name == name and point.dist is not None:
            return f"{point.dist.name} {point.dist.version}"
    return None


__all__ = ["PACKAGES", "entry_point_version", "package_versions"]
