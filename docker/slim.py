"""Slim an installed site-packages in the image's pip step (Dockerfile): the C++ headers and static libraries the
wheels of pinocchio, coal and their cmeel dependencies ship for building against them (nothing runs them), the test
suites of scipy and numpy, and
the libraries of the wheels' shared prefix no extension module loads, the symbols nothing links by (with
binutils' strip, where it is installed), and one copy of each shared library the wheels carry several times under
their versioned names (a wheel has no symlinks): the others become symbolic links to it, as an installed library's
names are.

    python docker/slim.py          # every site-packages of this Python
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import site
import subprocess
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
    saved += prune_unlinked(site)
    libraries = [p for p in sorted(site.rglob("*.so*")) if p.is_file() and not p.is_symlink()]
    if shutil.which("strip"):  # the symbols no one loads by (debugging information, local symbols)
        for path in libraries:
            size = path.stat().st_size
            subprocess.run(["strip", "--strip-unneeded", str(path)], capture_output=True, timeout=120)
            saved += size - path.stat().st_size
    first: dict[tuple[int, str], Path] = {}
    for path in libraries:
        size = path.stat().st_size
        key = (size, hashlib.sha256(path.read_bytes()).hexdigest())
        if key in first:
            path.unlink()
            path.symlink_to(os.path.relpath(first[key], path.parent))
            saved += size
        else:
            first[key] = path
    return saved


def prune_unlinked(site: Path) -> int:
    """Remove the libraries of the wheels' shared prefix (cmeel.prefix/lib: all of boost, say) that no extension
    module loads, directly or through another library (ldd); the bytes saved."""
    libs = [d for d in (site / "cmeel.prefix" / "lib", site / "cmeel.prefix" / "lib64") if d.is_dir()]
    if not libs:
        return 0
    shared = [f for d in libs for f in d.iterdir() if f.is_file() and ".so" in f.name]
    todo = [f for f in site.rglob("*.so*") if f.is_file() and f.parent not in libs]
    kept: set[tuple[int, int]] = set()
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        out = subprocess.run(["ldd", str(path)], capture_output=True, text=True, timeout=60).stdout
        for found in re.findall(r"=> (/\S+)", out):
            lib = Path(found).resolve()
            if lib.parent in libs:
                st = lib.stat()
                kept.add((st.st_dev, st.st_ino))
                todo.append(lib)
    saved = 0
    for lib in shared:
        st = lib.stat()
        if (st.st_dev, st.st_ino) not in kept:
            saved += st.st_size
            lib.unlink()
    return saved


if __name__ == "__main__":
    for where in map(Path, site.getsitepackages()):
        if where.is_dir():
            print(f"slim: {slim(where) / 1e6:.0f} MB saved in {where}")
