"""H3's Kaplan–Meier figure: the fraction of learners not yet above θ after each game unit.

Input: :class:`conbots_cli.analysis.valid_results.KaplanMeier` (``scipy.stats.ecdf`` on the
first crossings, right-censored at the end of the run). Drawn as step functions in the report's
condition colours (:mod:`conbots_cli.reporting.figures`); matplotlib is imported with this module,
so import it only when a figure is drawn.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from conbots_cli.analysis.valid_results import KaplanMeier
from conbots_cli.reporting.figures import CONDITION_COLORS, CONDITION_LABELS, save_figure


def km_figure(km: KaplanMeier, threshold: float, title: str) -> Figure:
    """One panel: ``survival_conn`` and ``survival_alone`` against the game unit (0..U), steps
    after each unit; y is the fraction of learners whose similarity has not yet exceeded θ."""
    fig = Figure(figsize=(5.0, 3.4))
    ax = fig.add_subplot(1, 1, 1)
    # not connected first and wider, connected dashed on top: equal curves stay visible as two
    for condition, curve, style, width in (("alone", km.survival_alone, "-", 3.0),
                                           ("connected", km.survival_conn, "--", 2.0)):
        ax.step(km.units, curve, where="post", color=CONDITION_COLORS[condition], label=CONDITION_LABELS[condition],
                linestyle=style, linewidth=width)
    ax.set_xlabel("game unit")
    ax.set_ylabel(f"fraction not yet above θ = {threshold:g}")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xticks(list(km.units))
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def save_km_figure(km: KaplanMeier, threshold: float, title: str, path: str | Path) -> Path:
    """:func:`km_figure` written as PNG to ``path`` (atomically); returns ``path``."""
    return save_figure(km_figure(km, threshold, title), path)


__all__ = ["km_figure", "save_km_figure"]
