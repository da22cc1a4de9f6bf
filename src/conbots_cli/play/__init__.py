"""``conbots play`` and ``conbots replay``: people in the loop in a browser, any episode animated (docs/play.md)."""
