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


__all__ = ["install"]
