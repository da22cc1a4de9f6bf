"""The ``conbots`` command: the typer app (:mod:`conbots_cli.cli.app`) and one thin module per
command, each with ``register(app)``."""

from conbots_cli.cli.app import app, main

__all__ = ["app", "main"]
