"""Validated configs of one board setting: coupling, visual noise, step scale (pydantic)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BeforeValidator, Field, field_validator

from conbots_cli.board import physics
from conbots_cli.runtime.config import StrictModel

NoiseName = Literal["normal", "uniform", "uniform-redraw", "none"]

ConditionName = Literal["connected", "alone"]
"""A learner's training condition: coupled to the teacher by the spring, or alone (no forces)."""
CONDITIONS: tuple[ConditionName, ConditionName] = ("connected", "alone")
"""Both conditions, in the order every table and figure shows them."""


def _check_modality(value: str) -> str:
    name = value.upper()
    if name not in physics.MODALITIES:
        raise ValueError(f"unknown modality {value!r}, expected one of {', '.join(physics.MODALITIES)}")
    return name


def _check_offset(value: str | float) -> str | float:
    if isinstance(value, str) and value not in ("constant", "random"):
        try:
            return float(value)
        except ValueError:
            raise ValueError(f"offset {value!r}: expected 'constant', 'random' or a number") from None
    return value


Modality = Annotated[str, AfterValidator(_check_modality)]
"""A modality name (HH, LL, HL, LH; case-insensitive, stored upper-case)."""
Offset = Annotated[str | float, BeforeValidator(_check_offset)]
"""An FC offset strategy: ``constant`` (α = 3), ``random``, or a number (α itself)."""


class CouplingConfig(StrictModel):
    """The virtual spring: a modality name or explicit stiffness values (teacher, learner)."""

    modality: Modality = Field("LH", description="HH, LL, HL or LH (first letter: on the teacher)")
    stiffness: tuple[float, float] | None = Field(
        None, description="explicit (teacher, learner) stiffness, N/m / 100; overrides modality"
    )

    @field_validator("stiffness")
    @classmethod
    def _non_negative(cls, value: tuple[float, float] | None) -> tuple[float, float] | None:
        if value is not None and (value[0] < 0 or value[1] < 0):
            raise ValueError(f"stiffness {value}: expected values >= 0")
        return value

    def resolve(self) -> physics.Stiffness:
        """The stiffness pair this coupling stands for."""
        return physics.resolve_stiffness(self.modality, self.stiffness)


class NoiseConfig(StrictModel):
    """The learner's visual noise on the target."""

    kind: NoiseName = "normal"
    level: float | None = Field(
        None, ge=0, description="normal: standard deviation (default 16); uniform: radius (default 4)"
    )

    @property
    def effective_level(self) -> float:
        return physics.DEFAULT_NOISE_LEVEL[self.kind] if self.level is None else float(self.level)


class EnvConfig(StrictModel):
    """Everything that defines one board setting for a learner or a teacher."""

    task: str = "fc"
    coupling: CouplingConfig = Field(default_factory=CouplingConfig)
    connected: bool = True
    noise: NoiseConfig = Field(default_factory=NoiseConfig)
    step_scale: float = Field(1.0, gt=0, description="learner's mitigation factor c")
    offset: Offset = Field("constant", description="FC offset: constant (α = 3), random, or a number")
