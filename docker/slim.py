"""Slim an installed site-packages in the image's pip step (Dockerfile): the C++ headers, static libraries, CMake
files and tools the wheels of pinocchio, coal and their cmeel dependencies ship for building against them (nothing
runs them), C sources, Cython declarations and type stubs, OpenCV's Haar cascades (the cell uses ArUco), the test
suites of scipy and numpy, the libraries of the wheels' shared prefix no extension module loads, the symbols
nothing links by (with binutils' strip, where it is installed), and one copy of each shared library the wheels
carry several times under their versioned names (a wheel has no symlinks): the others become symbolic links to it,
as an installed library's names are.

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

# the cmeel prefix's folders for building against its libraries (headers, CMake and pkg-config files) and its tools
BUILD_ONLY = ("include", "bin", "share", "lib/cmake", "lib/pkgconfig")
SOURCES = {".h", ".hpp", ".c", ".cpp", ".pxd", ".pyx", ".pyi"}  # what a compiler or a type checker reads


def slim(site: Path) -> int:
    """Remove the build-only files and link duplicates under ``site``; the bytes saved."""
    saved = 0
    for folder in [*(site / "cmeel.prefix" / d for d in BUILD_ONLY), site / "include",
                   *site.glob("scipy/**/tests"), *site.glob("numpy/**/tests")]:
        if folder.is_dir():
            saved += sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())
            shutil.rmtree(folder)
    unused = [*site.glob("cmeel.prefix/lib*/*.a"), *site.glob("cv2/data/*.xml"),
              *(f for f in site.rglob("*") if f.suffix in SOURCES and f.is_file())]
    for path in unused:
        saved += path.stat().st_size
        path.unlink()
    saved += prune_unlinked(site)
    libraries = [p for p in sorted(site.rglob("*.so*")) if p.is_file() and not p.is_symlink()]
    if shutil.which("strip"):  # the symbols no one loads by (debugging information, local symbols)
        for path in libraries:
            saved += strip(path)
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


def strip(path: Path) -> int:
    """Strip a copy of the library and keep it if the loader still maps it (a library auditwheel patched with
    patchelf can come out of strip with misaligned segments: then the original stays); the bytes saved."""
    copy = path.with_name(path.name + ".stripped")
    shutil.copy2(path, copy)
    try:
        stripped = subprocess.run(["strip", "--strip-unneeded", str(copy)], capture_output=True, timeout=120)
        loads = subprocess.run(["ldd", str(copy)], capture_output=True, text=True, timeout=60)
        if stripped.returncode != 0 or loads.returncode != 0 \
                or "not a dynamic executable" in loads.stdout + loads.stderr:
            return 0
        saved = path.stat().st_size - copy.stat().st_size
        os.replace(copy, path)
        return saved
    finally:
        copy.unlink(missing_ok=True)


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
