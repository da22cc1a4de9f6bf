"""No ``nan`` in a report: the last pass over the document blocks before they are rendered.

A number that cannot be computed (a test that cannot be run, a median of no learner) must say so
in words where it is made (e.g. :mod:`conbots_cli.reporting.learning`). This pass is the safety
net: any cell or text that still holds ``nan`` / ``inf`` as a word is rewritten as
:data:`NOT_COMPUTABLE`, and a table where that happened gets a caption sentence saying what it means.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import replace

from conbots_cli.reporting.document import Block, Bullets, Code, Para, Table

NOT_COMPUTABLE = "n/a"
CAPTION_NOTE = (f" {NOT_COMPUTABLE}: not computable (too few learners or values, no spread, or a hypothesis "
                "that is not testable on these scores; see the notes and details).")
_NONFINITE = re.compile(r"(?<![\w.])[-+]?(nan|inf)(?![\w])", re.IGNORECASE)


def clean(text: str) -> str:
    """``text`` with every stand-alone ``nan``/``inf``/``-inf`` replaced by :data:`NOT_COMPUTABLE`."""
    return _NONFINITE.sub(NOT_COMPUTABLE, text)


def without_nan(blocks: Sequence[Block]) -> list[Block]:
    """The blocks with non-finite numbers written as :data:`NOT_COMPUTABLE` (module docstring)."""
    out: list[Block] = []
    for block in blocks:
        if isinstance(block, Table):
            rows = tuple(tuple(clean(cell) for cell in row) for row in block.rows)
            caption = clean(block.caption)
            if rows != block.rows and CAPTION_NOTE not in caption:
                caption += CAPTION_NOTE
            out.append(replace(block, header=tuple(clean(h) for h in block.header), rows=rows, caption=caption))
        elif isinstance(block, (Para, Code)):
            out.append(replace(block, text=clean(block.text)))
        elif isinstance(block, Bullets):
            out.append(replace(block, items=tuple(clean(item) for item in block.items)))
        else:
            out.append(block)
    return out


__all__ = ["CAPTION_NOTE", "NOT_COMPUTABLE", "clean", "without_nan"]
