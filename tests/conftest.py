"""Shared test set-up: the test folders mirror the package's stages; helpers at this level
(``reference_data``) are importable from every one of them."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
