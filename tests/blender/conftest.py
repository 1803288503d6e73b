"""Makes the add-on package (integrations/blender/aomap_bake) importable in the tests."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ADDON_DIR = ROOT / "integrations" / "blender"
TESTS_DIR = Path(__file__).resolve().parent

for p in (str(ADDON_DIR), str(TESTS_DIR)):
    if p not in sys.path:
        sys.path.insert(0, p)
