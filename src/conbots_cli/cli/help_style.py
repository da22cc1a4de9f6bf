"""One help style for every command (installed by :mod:`conbots_cli.cli.app` at import).

typer 0.2x renders a few things the commands cannot change one option at a time; this module
adjusts them once, for every command, through three small overrides of typer's help rendering:

* flags (``--force``, ``--help``) show no ``<bool>`` type: a flag takes no value;
* an argument with a metavar (``RUN``, ``FILE``) shows the metavar only, in the usage line without
  typer's braces (``conbots report [OPTIONS] RUN``, not ``{run}``) and without a ``<path>`` type;
* a default given as text (``show_default="7"``: an option whose value otherwise comes from the
  config) reads ``[default: 7]`` like every other default, not ``[default: (7)]``.

The overrides wrap typer's own methods and change nothing else; when typer's internals move they
are skipped (``tests/cli/test_help.py`` then fails and says which).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from typer import core

_INSTALLED = {"done": False}


def install() -> None:
    """Apply the overrides (idempotent)."""
    if _INSTALLED["done"]:
        return
    _INSTALLED["done"] = True
    option_type = getattr(core.TyperOption, "display_type_rich", None)
    if option_type is not None:
        def flag_type(self: Any, ctx: Any) -> str | None:
            return None if getattr(self, "is_flag", False) and self.metavar is None else option_type(self, ctx)
        core.TyperOption.display_type_rich = flag_type
    argument_type = getattr(core.TyperArgument, "display_type_rich", None)
    if argument_type is not None:
        def metavar_type(self: Any, ctx: Any) -> str | None:
            return None if self.metavar is not None else argument_type(self, ctx)
        core.TyperArgument.display_type_rich = metavar_type
    if hasattr(core.TyperArgument, "_usage_display_name"):
        def usage_name(self: Any) -> str:
            name = self.display_name_raw if self.metavar is not None else self.display_name_raw.upper()
            name = name if self.required else f"[{name}]"
            return name + ("..." if self.nargs != 1 else "")
        core.TyperArgument._usage_display_name = usage_name
    default_string = getattr(core, "_get_default_string", None)
    if default_string is not None:
        def plain_default(obj: Any, *, ctx: Any, show_default_is_str: bool, default_value: Any) -> str:
            if show_default_is_str:
                return str(obj.show_default)
            return default_string(obj, ctx=ctx, show_default_is_str=show_default_is_str, default_value=default_value)
        core._get_default_string = plain_default


def _given_value(param: Any, argv: Sequence[str]) -> str | None:
    """The text the user gave for option ``param`` in ``argv`` (``--opt VALUE`` or ``--opt=VALUE``)."""
    for index, token in enumerate(argv):
        for name in getattr(param, "opts", ()):
            if token == name and index + 1 < len(argv):
                return argv[index + 1]
            if token.startswith(name + "="):
                return token[len(name) + 1:]
    return None


def usage_error_line(exc: Any, argv: Sequence[str] | None) -> str:
    """A click usage error as one line: ``--learners 'three': Input should be a valid integer, …
    (see conbots train-learner -h)`` instead of click's four lines (usage, try, blank, error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    param = getattr(exc, "param", None)
    raw = str(getattr(exc, "message", "") or "")
    message = exc.format_message() if hasattr(exc, "format_message") else raw
    value = _given_value(param, argv) if param is not None and type(exc).__name__ == "BadParameter" else None
    if value is not None and raw:
        name = max(getattr(param, "opts", ["?"]), key=len)
        message = f"{name} {value!r}: {raw}"
    ctx = getattr(exc, "ctx", None)
    command = getattr(ctx, "command_path", None) or "conbots"
    return f"{message.rstrip('.')} (see {command} -h)"


__all__ = ["install", "usage_error_line"]
