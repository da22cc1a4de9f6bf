"""The report's sections, each a function returning document blocks (:mod:`conbots_cli.reporting.document`)."""
