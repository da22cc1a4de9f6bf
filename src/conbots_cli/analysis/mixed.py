"""The learner × unit mixed model (optional: ``pip install conbots[stats]``, statsmodels).

``score ~ condition * C(unit) + (1 | learner)``: fixed effects for condition, unit and their
interaction, a random intercept per learner (a learner is one seed in one condition), fitted by
maximum likelihood (``statsmodels`` ``MixedLM``, ``reml=False``, so nested fixed-effect models can
be compared). Three likelihood-ratio tests (χ² = 2 ΔlogL):

* ``condition × unit`` (df U − 1): does the gap between the conditions change over units, i.e. do
  connected learners learn faster;
* ``condition`` (df 1): the main effect, in the additive model;
* ``per-condition learner variance`` (df 1): one learner-intercept variance per condition
  (variance components on condition indicators) against one shared variance: H4's question in
  the model. The null puts no parameter on the boundary of its space, but each variance can be
  on its own boundary (0); the χ²₁ p is then conservative.

Without statsmodels, or when a fit fails, the result says why (:class:`MixedModelResult`).
Pairing is not modelled (a learner id is nested in its condition); docs/statistics.md says so.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import NDArray
from scipy import stats as sps

from conbots_cli.analysis.valid_results import LikelihoodRatio, MixedModelResult

try:  # the optional extra conbots[stats]
    import pandas as pd
    import statsmodels.formula.api as smf
except ImportError:  # pragma: no cover - exercised where the extra is absent
    pd = None
    smf = None

INSTALL_HINT = "statsmodels is not installed (pip install 'conbots[stats]')"


def available() -> bool:
    """Whether statsmodels (and pandas) can be imported."""
    return smf is not None


def long_table(conn: NDArray[np.float64], alone: NDArray[np.float64]):  # type: ignore[no-untyped-def]
    """The two ``(n_learners, U)`` matrices as one long pandas table: ``score``, ``condition``
    (``"connected"`` / ``"alone"``), ``unit`` (1..U), ``learner`` (``"c0"``, ``"a0"``, …),
    ``is_conn`` / ``is_alone`` (0/1)."""
    rows = []
    for tag, name, m in (("c", "connected", conn), ("a", "alone", alone)):
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                rows.append((float(m[i, j]), name, j + 1, f"{tag}{i}", int(tag == "c"), int(tag == "a")))
    return pd.DataFrame(rows, columns=["score", "condition", "unit", "learner", "is_conn", "is_alone"])


OPTIMIZERS: tuple[str, ...] = ("lbfgs", "powell", "nm")
"""Tried in turn: L-BFGS fails with a singular matrix when a learner variance is at 0 (its
boundary), where the derivative-free Powell and Nelder–Mead still reach the maximum."""


def _fit(formula: str, data, **kwargs):  # type: ignore[no-untyped-def]
    """The ML fit of ``formula`` with a random intercept per learner; the first optimizer of
    :data:`OPTIMIZERS` that succeeds (the last one's error otherwise)."""
    model = smf.mixedlm(formula, data, groups=data["learner"], **kwargs)
    error: Exception | None = None
    for method in OPTIMIZERS:
        try:
            return model.fit(reml=False, method=method)
        except (ValueError, np.linalg.LinAlgError) as exc:
            error = exc
    raise error  # type: ignore[misc]


def _lr(name: str, full, reduced, df: int) -> LikelihoodRatio:  # type: ignore[no-untyped-def]
    stat = max(0.0, 2.0 * (float(full.llf) - float(reduced.llf)))
    return LikelihoodRatio(name, stat, df, float(sps.chi2.sf(stat, df)))


def mixed_model(conn: NDArray[np.float64], alone: NDArray[np.float64]) -> MixedModelResult:
    """The fits and likelihood-ratio tests of the module docstring on ``conn`` / ``alone``
    (``(n_learners, U)`` each, similarity in ``[0, 1]``)."""
    if not available():
        return MixedModelResult(False, INSTALL_HINT)
    n_units = conn.shape[1]
    if conn.shape[0] < 2 or alone.shape[0] < 2:
        return MixedModelResult(False, "needs at least 2 learners per condition")
    if n_units < 2:
        return MixedModelResult(False, "needs at least 2 game units")
    data = long_table(conn, alone)
    if float(np.ptp(data["score"].to_numpy())) == 0.0:
        return MixedModelResult(False, "every score is the same: nothing to model")
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            full = _fit("score ~ C(condition) * C(unit)", data)
            additive = _fit("score ~ C(condition) + C(unit)", data)
            units_only = _fit("score ~ C(unit)", data)
        except (ValueError, np.linalg.LinAlgError) as exc:
            return MixedModelResult(False, f"the fit failed ({str(exc).splitlines()[0]})")
        try:
            split = _fit("score ~ C(condition) * C(unit)", data, re_formula="0",
                         vc_formula={"sd_conn": "0 + is_conn", "sd_alone": "0 + is_alone"})
        except (ValueError, np.linalg.LinAlgError) as exc:
            split = None
            notes.append(f"the per-condition variance model failed ({str(exc).splitlines()[0]}): no variance test")
    kinds = sorted({type(w.message).__name__ for w in caught if "Convergence" in type(w.message).__name__})
    if kinds:
        notes.append("statsmodels warned (" + ", ".join(kinds) + "): a variance may be on its boundary (0)")
    sd: dict[str, float] = {}
    if split is not None:
        vc = dict(zip(split.model.exog_vc.names, np.asarray(split.vcomp, dtype=np.float64)))
        sd = {k: math.sqrt(max(0.0, float(v))) for k, v in vc.items()}
    return MixedModelResult(
        True,
        interaction=_lr("condition × unit", full, additive, n_units - 1),
        condition=_lr("condition (additive model)", additive, units_only, 1),
        variance=None if split is None else _lr("per-condition learner variance", split, full, 1),
        sd_conn=sd.get("sd_conn"),
        sd_alone=sd.get("sd_alone"),
        notes=tuple(notes),
    )


__all__ = ["INSTALL_HINT", "available", "long_table", "mixed_model"]
