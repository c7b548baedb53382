"""The core is headless by contract: the engine, the scene, the exporter and the session never
import textual or rich."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

CHECK = """
import sys
import dilight_review.engine.correspond
import dilight_review.engine.inbetween
import dilight_review.engine.pivots_and_depth
import dilight_review.engine.easing
import dilight_review.export.sequence
import dilight_review.scene
import dilight_review.scene.io
import dilight_review.session
import dilight_review.workspace
loaded = sorted(name for name in sys.modules
                if name.split(".")[0] in ("textual", "rich"))
print(",".join(loaded))
"""


def test_core_modules_import_neither_textual_nor_rich() -> None:
    root = Path(__file__).resolve().parent.parent
    completed = subprocess.run([sys.executable, "-c", CHECK], cwd=root, capture_output=True,
                               text=True, timeout=120, check=False)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.strip() == ""


SMALL_SHOT = """
import sys
from pathlib import Path
from dilight_review.cli import cli
keys = sorted(str(path) for path in Path("dilight_review/samples/limb-swing").glob("*.svg"))
try:
    cli(["match", *keys], standalone_mode=False)
finally:
    heavy = sorted(name for name in sys.modules
                   if name.startswith(("scipy.spatial", "scipy.optimize", "scipy.sparse")))
    print("heavy:" + ",".join(heavy), file=sys.stderr)
"""


def test_a_small_shot_through_the_cli_never_loads_scipy_s_tree_or_solvers() -> None:
    root = Path(__file__).resolve().parent.parent
    completed = subprocess.run([sys.executable, "-c", SMALL_SHOT], cwd=root,
                               capture_output=True, text=True, timeout=300, check=False)
    assert completed.returncode == 0, completed.stderr
    assert completed.stderr.strip().splitlines()[-1] == "heavy:"
