"""Validated run configurations (pydantic).

Config files (TOML, YAML or JSON) and command-line flags both end in these models; flags override
the file. Every model forbids unknown keys so that a typo is an error, not a silent default.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, field_validator

from . import physics
from .errors import ConbotsError
from .io import read_config_file

NoiseName = Literal["normal", "uniform", "uniform-redraw", "none"]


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


class StrictModel(BaseModel):
    """Base of every config: unknown keys are errors, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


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


Model = TypeVar("Model", bound=BaseModel)


def describe_validation_error(error: ValidationError, source: str | None = None) -> str:
    """One line naming the first invalid field and what was expected."""
    first = error.errors()[0]
    location = ".".join(str(part) for part in first.get("loc", ())) or "config"
    message = first.get("msg", "invalid value").removeprefix("Value error, ")
    value = first.get("input")
    shown = "" if isinstance(value, dict) else f" (got {value!r})"
    prefix = f"{source}: " if source else ""
    extra = f" (+{len(error.errors()) - 1} more)" if len(error.errors()) > 1 else ""
    return f"{prefix}{location}: {message}{shown}{extra}"


def build_config(model: type[Model], path: str | Path | None = None, **overrides: Any) -> Model:
    """Validate a config from an optional file plus flag ``overrides`` (``None`` values ignored).

    Overrides use dotted names for nested fields (``{"noise.kind": "uniform"}``). Raises
    :class:`ConbotsError` with one line naming the file and field on invalid input.
    """
    data: dict[str, Any] = read_config_file(path) if path is not None else {}
    for key, value in overrides.items():
        if value is None:
            continue
        target = data
        *parents, leaf = key.split(".")
        for parent in parents:
            target = target.setdefault(parent, {})
            if not isinstance(target, dict):
                raise ConbotsError(f"{path or 'config'}: {parent}: expected a table of settings")
        target[leaf] = value
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConbotsError(describe_validation_error(exc, str(path) if path else None)) from None
