"""User-facing errors.

Every error a user can cause (bad input, a missing or corrupt file, a broken plugin) is raised as a
:class:`ConbotsError` whose message is one line naming the file, field or value and what was
expected. The CLI prints that line and exits with code 2, never a traceback.
"""

from __future__ import annotations


class ConbotsError(Exception):
    """An error caused by the user's input or environment; its message is shown as is."""

    exit_code: int = 2
