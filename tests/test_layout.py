"""The rooms hold: import-linter's contracts in pyproject.toml ([tool.importlinter]) are kept.

No service imports another (they talk over the bus), schemas/ imports nothing of ours, services/common imports no
service, and no package's modules import each other in a cycle.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_are_kept() -> None:
    linter = Path(sys.executable).parent / "lint-imports"
    r = subprocess.run([str(linter)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert r.stdout.count(" KEPT") == 4, r.stdout[-2000:]
