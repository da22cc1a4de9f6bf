"""Reporting: the report's document, its renderers and its figures."""
