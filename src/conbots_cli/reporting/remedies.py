"""What to run to add what a report lacks (an evaluation view, the reference lines), worded for the
folder being reported, so every command a report names works when pasted.

* A learner run (or a reproduce folder, reported through its ``run/``): ``conbots evaluate PATH
  --view …``, which keeps finished evaluations.
* A ``conbots play`` folder (human sessions): its views are fixed by the protocol it was played
  with (practice trials are the under-guidance view, retention trials one of the two views without
  the spring), so no command adds a view to the sessions already played; the note says which
  sessions to play instead. Its reference lines are written by ``play`` itself (learner mode).
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from conbots_cli.evaluation.views import SKILL_ALONE, WITH_DEMONSTRATION, view_named


@dataclass(frozen=True)
class Remedies:
    """The commands that complete a report of one folder.

    ``folder`` is the folder as a command takes it (``RUN`` when unknown); ``play`` is true for a
    ``conbots play`` folder, whose retention trials are in the view ``retention_view``.
    """

    folder: str = "RUN"
    play: bool = False
    retention_view: str | None = None
    evaluate_flags: tuple[str, ...] = ()
    """The ``conbots evaluate`` flags that repeat the folder's recorded evaluations
    (:func:`conbots_cli.evaluation.recorded.repeat_flags`)."""

    def command(self, views: Sequence[str] | None = None) -> str:
        """``conbots evaluate FOLDER`` with the flags of the folder's recorded evaluations, so that
        ``evaluate`` takes the same settings; ``views``: ``--view`` flags instead of the recorded ones
        (``[]``: none, every view by default)."""
        words = list(self.evaluate_flags)
        if views is not None:
            if "--view" in words:
                at = words.index("--view")
                del words[at:at + 2]
            words = [word for name in views for word in ("--view", name)] + words
        return " ".join(["conbots evaluate", self.folder, *(shlex.quote(word) for word in words)])

    def add_views(self, names: Sequence[str]) -> str:
        """How to add the views ``names`` (view names, e.g. ``["skill-alone"]``), as a clause."""
        titles = " and ".join(view_named(name).title.lower() for name in names) or "missing"
        if self.play:
            played = f"the {view_named(self.retention_view).title.lower()} view" if self.retention_view else "one view"
            retention = [name for name in names if name in (SKILL_ALONE.name, WITH_DEMONSTRATION.name)]
            how = (f"new sessions in another folder, e.g. `conbots play --out NEW_FOLDER --view {retention[0]}`"
                   if retention else "new sessions")
            return (f"this play folder's retention trials were played in {played}, fixed for the sessions already "
                    f"played; the {titles} view needs {how}")
        return f"add it with `{self.command(names)}` (finished evaluations are kept) and report again"

    def rerun_evaluation(self) -> str:
        """How to score a folder that holds only the under-guidance view, as a clause."""
        if self.play:
            return "this play folder holds practice trials only: play the sessions to their retention trials"
        return f"run `{self.command([])}` (every view by default) and report again"

    def score_every_unit(self) -> str:
        """How to score the snapshots of every game unit of a run evaluated at some, as a clause
        (with the flags of its recorded evaluations, so ``evaluate`` takes the same settings)."""
        return f"`{self.command()}` scores the others (finished evaluations are kept)"

    def add_references(self) -> str:
        """How to add the reference lines of a view, as a clause."""
        if self.play:
            return ("`conbots play` writes them in learner mode when a session starts (pair-mode folders have none); "
                    "no command adds them to sessions already played")
        return f"rerun `{self.command()}` to add them (finished snapshot evaluations are kept)"


GENERIC = Remedies()
"""Wording for a folder not known (library calls without a run)."""


def remedies_for(root: Any, manifest: Mapping[str, Any]) -> Remedies:
    """The :class:`Remedies` of the folder at ``root`` with run manifest ``manifest``."""
    config = manifest.get("config") if isinstance(manifest, Mapping) else None
    play = config.get("play") if isinstance(config, Mapping) else None
    folder = shlex.quote(str(root))
    if isinstance(play, Mapping):
        hidden = play.get("retention_teacher", "hidden") == "hidden"
        return Remedies(folder, True, SKILL_ALONE.name if hidden else WITH_DEMONSTRATION.name)
    from conbots_cli.evaluation.recorded import repeat_flags

    return Remedies(folder, evaluate_flags=tuple(repeat_flags(root, manifest)))


__all__ = ["GENERIC", "Remedies", "remedies_for"]
