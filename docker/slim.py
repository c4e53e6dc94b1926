"""Slim an installed site-packages in the image's pip step (Dockerfile): the C++ headers and static libraries the
wheels of pinocchio, coal and their cmeel dependencies ship for building against them (nothing runs them), the test
suites of scipy and numpy, and
one copy of each shared library the wheels carry several times under their versioned names (a wheel has no
symlinks): identical files become hard links, which a layer stores once.

    python docker/slim.py          # every site-packages of this Python
"""

from __future__ import annotations

import hashlib
import os
import shutil
import site
from pathlib import Path


def slim(site: Path) -> int:
    """Remove the build-only files and link duplicates under ``site``; the bytes saved."""
    saved = 0
    for headers in site.glob("cmeel.prefix/include"):
        saved += sum(f.stat().st_size for f in headers.rglob("*") if f.is_file())
        shutil.rmtree(headers)
    for tests in [*site.glob("scipy/**/tests"), *site.glob("numpy/**/tests")]:  # their own test suites
        if tests.is_dir():
            saved += sum(f.stat().st_size for f in tests.rglob("*") if f.is_file())
            shutil.rmtree(tests)
    for archive in site.glob("cmeel.prefix/lib*/*.a"):
        saved += archive.stat().st_size
        archive.unlink()
    first: dict[tuple[int, str], Path] = {}
    for path in sorted(site.rglob("*.so*")):
        if not path.is_file() or path.is_symlink():
            continue
        size = path.stat().st_size
        key = (size, hashlib.sha256(path.read_bytes()).hexdigest())
        if key in first:
            path.unlink()
            os.link(first[key], path)
            saved += size
        else:
            first[key] = path
    return saved


if __name__ == "__main__":
    for where in map(Path, site.getsitepackages()):
        if where.is_dir():
            print(f"slim: {slim(where) / 1e6:.0f} MB saved in {where}")
