"""Validated run configurations (pydantic): the base model and the file-plus-flags builder.

Config files (TOML, YAML or JSON) and command-line flags both end in these models; flags override
the file. Every model forbids unknown keys so that a typo is an error, not a silent default.
"""

from __future__ import annotations

import types
import typing
from pathlib import Path
from typing import Annotated, Any, TypeVar

from pydantic import AllowInfNan, BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator

from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.io import read_config_file


FiniteFloat = Annotated[float, AllowInfNan(False)]
"""A float that must be finite (no ``inf``, ``nan``): what every float of a :class:`StrictModel` is."""


def _is_number(annotation: Any) -> bool:
    """Whether a field's annotation is ``int`` or ``float`` (alone or in a union without ``bool``)."""
    if annotation in (int, float):
        return True
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        options = typing.get_args(annotation)
        return bool not in options and any(option in (int, float) for option in options)
    return False


class StrictModel(BaseModel):
    """Base of every config: unknown keys are errors, values are validated on assignment.

    Numbers are numbers: every float field must be finite (``allow_inf_nan=False``, as
    :data:`FiniteFloat`; ``a2c.learning_rate = inf`` would otherwise pass ``gt=0`` and break torch
    mid-run), and ``true``/``false`` is refused where a number is expected (``learners = true``
    would otherwise count as 1). Ranges are each field's own (``Field(gt=…, le=…)``).
    """

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_a_number(cls, value: Any, info: ValidationInfo) -> Any:
        if isinstance(value, bool) and info.field_name is not None:
            field = cls.model_fields.get(info.field_name)
            if field is not None and _is_number(field.annotation):
                raise ValueError(f"expected a number, not {str(value).lower()}")
        return value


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
