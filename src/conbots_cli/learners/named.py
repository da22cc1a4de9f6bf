"""Named learner entries: an existing algorithm under another name with other default
hyper-parameters (e.g. a recommended SAC setting), declared in one line::

    SAC_FAST = named_algorithm("sac-fast", SAC_ALGORITHM, "fewer gradient steps", gradient_steps=…)

The entry trains, resumes and evaluates exactly as its base (same state layout, same batch
policy); only its hyper-parameter model's defaults differ, so ``[sac-fast]`` tables are checked
against the base's fields and constraints, and ``conbots algos`` shows the entry's defaults.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import BaseModel, create_model
from pydantic.fields import FieldInfo

from conbots_cli.errors import ConbotsError
from conbots_cli.learners.population import has_population
from conbots_cli.learners.protocol import BatchPolicy, Learner, LearnerAlgorithm


def with_defaults(model: type[BaseModel], name: str, defaults: Mapping[str, Any]) -> type[BaseModel]:
    """A subclass of the pydantic ``model`` called ``name`` whose fields ``defaults`` have those
    defaults (constraints and descriptions kept); ``ValueError`` for a field ``model`` lacks or a
    default its constraints refuse."""
    unknown = sorted(set(defaults) - set(model.model_fields))
    if unknown:
        raise ValueError(f"{model.__name__} has no field {', '.join(unknown)}")
    model.model_validate(dict(defaults))  # a default the base's constraints refuse fails here, not in a run
    fields: dict[str, Any] = {}
    for field, value in defaults.items():
        info = model.model_fields[field]
        fields[field] = (info.annotation, FieldInfo.merge_field_infos(info, default=value))
    return create_model(name, __base__=model, **fields)


class NamedAlgorithm:
    """``base`` under ``name`` with other default hyper-parameters (module docstring)."""

    def __init__(self, name: str, base: LearnerAlgorithm, description: str, defaults: Mapping[str, Any]) -> None:
        self.name = name
        self.base = base
        self.description = description
        self.defaults = dict(defaults)
        self.source = f"{base.source}, {description}"
        title = "".join(part.capitalize() for part in name.replace("_", "-").split("-")) + "Config"
        self.hyperparameters = with_defaults(base.hyperparameters, title, defaults)

    def unit_granularity(self, params: BaseModel) -> int:
        return self.base.unit_granularity(params)

    def build(self, env: Any, params: BaseModel, seed: int) -> Learner:
        return self.base.build(env, params, seed)

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> BatchPolicy:
        return self.base.batch_policy(states)

    def population_supports(self, params: BaseModel) -> bool:
        """Whether the base has a batched implementation for ``params`` (population training)."""
        return has_population(self.base, params)

    def population(self, params: BaseModel, init_seeds: Sequence[int]) -> Any:
        """The base's batched learners (:mod:`conbots_cli.learners.population`)."""
        if not has_population(self.base, params):
            raise ConbotsError(f"learner algorithm {self.name!r} has no batched implementation: use --engine sb3")
        return self.base.population(params, init_seeds)  # type: ignore[attr-defined]


def named_algorithm(name: str, base: LearnerAlgorithm, description: str, **defaults: Any) -> NamedAlgorithm:
    """The one-line declaration of a named entry (module docstring)."""
    return NamedAlgorithm(name, base, description, defaults)


__all__ = ["NamedAlgorithm", "named_algorithm", "with_defaults"]
