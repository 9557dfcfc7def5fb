"""Regenerate ``constraints.txt``: the exact versions of everything the extras pull in.

    python tools/lock.py

makes a temporary virtual environment, installs this project with the extras
``all,test,bench,postgresql,ur`` from the newest releases (no constraints), and
writes ``pip freeze --exclude-editable``, sorted, under a header. ``pip install -c
constraints.txt -e ".[...]"`` then installs those versions, for any of the extras.
"""

from __future__ import annotations

import platform
import subprocess
import sys
import tempfile
import venv
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXTRAS = "all,test,bench,postgresql,ur"


def _name(requirement: str) -> str:
    """The normalised project name of a ``name==version`` line (PEP 503)."""
    return requirement.split("==")[0].lower().replace("_", "-").replace(".", "-")


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="timbertwin-lock-") as tmp:
        venv.create(tmp, with_pip=True)
        python = str(Path(tmp) / "bin" / "python")
        pip = [python, "-m", "pip", "--disable-pip-version-check", "--quiet"]
        subprocess.run([*pip, "install", "--upgrade", "pip"], check=True)
        subprocess.run([*pip, "install", "-e", f"{ROOT}[{EXTRAS}]"], check=True)
        frozen = subprocess.run(
            [*pip, "freeze", "--exclude-editable"], check=True, capture_output=True, text=True
        ).stdout
    lines = sorted({ln.strip() for ln in frozen.splitlines() if ln.strip()}, key=_name)
    header = [
        "# Exact versions for a reproducible install (pip constraints file):",
        '#   pip install -c constraints.txt -e ".[all]"',
        "# Regenerate with: python tools/lock.py  (the newest releases of the extras",
        f"# {EXTRAS}). Written {datetime.now(UTC):%Y-%m-%d} with Python",
        f"# {platform.python_version()} on {platform.system()} {platform.machine()}.",
    ]
    out = ROOT / "constraints.txt"
    out.write_text("\n".join(header + lines) + "\n")
    print(f"{out}: {len(lines)} packages")
    return 0


if __name__ == "__main__":
    sys.exit(main())
