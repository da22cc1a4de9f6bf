"""Where the tests look for the paper authors' published archives (never part of this repository).

Tests that need them skip cleanly when the folder is absent.
"""

from pathlib import Path

ARCHIVES = Path(__file__).resolve().parents[2] / "shared/reference/sax-eaai24"
"""``../shared/reference/sax-eaai24/`` beside the repository: ``{HH,HL,LL}_teacher.zip``."""
