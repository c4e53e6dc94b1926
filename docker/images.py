"""The cell's images: the project's two (``cell`` and ``sim``, from the Dockerfile) and, for a Docker host that
reaches no image registry, stand-ins for the two registry images compose.yaml names.

    python3 docker/images.py cell              # panel-cell:latest and panel-cell-sim:latest (docs/containers.md)
    sudo python3 docker/images.py standins     # python:3.11-slim and eclipse/zenoh:<compose.yaml's version>

``python:3.11-slim`` is Debian bookworm (debootstrap, minbase) with python3.11 and pip, imported with
``docker import``; ``eclipse/zenoh:<version>`` is a router with zenohd's command line on the eclipse-zenoh wheel of
that version (docker/zenohd.py, docker/zenoh.Dockerfile). compose.yaml keeps the official names, which a real cell
host pulls. Each image carries the hash of its inputs (label ``cell.standin.inputs``): a stand-in whose inputs did
not change is not built again. Needs root, debootstrap and Debian's mirror, PyPI; only the standard library.
Behind a proxy that inspects TLS, set ``PIP_CERT`` to its CA bundle: it is served on loopback while the images
build (build argument ``PIP_CERT_URL``), and pip's step fetches and deletes it: no layer keeps it.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
LABEL = "cell.standin.inputs"
BASE_TAG = "python:3.11-slim"
SUITE, MIRROR = "bookworm", "http://deb.debian.org/debian"
PACKAGES = ["python3.11", "python3-pip", "ca-certificates"]
# python:3.11-slim's python and pip on PATH; pip may install into the system's Python (the image is the venv)
# apt and dpkg as in Debian's own images: no package caches, no manuals, documentation or translations
FIXUP = ("ln -sf /usr/bin/python3.11 /usr/local/bin/python && ln -sf /usr/bin/pip3 /usr/local/bin/pip "
         "&& rm -f /usr/lib/python3.11/EXTERNALLY-MANAGED "
         "&& printf 'Dir::Cache::pkgcache \"\";\nDir::Cache::srcpkgcache \"\";\n' > /etc/apt/apt.conf.d/docker-clean "
         "&& printf 'path-exclude /usr/share/doc/*\npath-include /usr/share/doc/*/copyright\n"
         "path-exclude /usr/share/man/*\n"
         "path-exclude /usr/share/locale/*\npath-exclude /usr/share/info/*\n' > /etc/dpkg/dpkg.cfg.d/docker "
         "&& find /usr/share/doc -type f ! -name copyright -delete && rm -rf /usr/share/man/* /usr/share/locale/* "
         "/usr/share/info/* && apt-get clean && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin")
CHANGES = ["ENV LANG=C.UTF-8", "ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin",
           'CMD ["python"]']
BUILD_TIMEOUT_S = 1200.0  # debootstrap, or one image's build [s]
CELL_IMAGE, SIM_IMAGE = "panel-cell:latest", "panel-cell-sim:latest"  # the Dockerfile's targets cell and sim
# where PIP_CERT is served during a build: a fixed address, since a build argument is part of the layer cache's key
CERT_ADDRESS = ("127.0.0.1", int(os.environ.get("CELL_PIP_CERT_PORT", "47471")))
CERT_WAIT_S = 10.0


class StandinError(RuntimeError):
    """A stand-in could not be built; carries the command and its output's tail."""


def run(argv: list[str], timeout: float = BUILD_TIMEOUT_S, **kw) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, **kw)
    if proc.returncode != 0:
        tail = (proc.stdout + proc.stderr)[-3000:]
        raise StandinError(f"{' '.join(argv[:6])} ... exited {proc.returncode}:\n{tail}")
    return proc


def digest(*parts: object) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


def label_of(tag: str) -> str | None:
    """The inputs hash the image ``tag`` was built from; None when there is no such image."""
    proc = subprocess.run(["docker", "image", "inspect", "--format", f'{{{{index .Config.Labels "{LABEL}"}}}}', tag],
                          capture_output=True, text=True, timeout=60)
    return proc.stdout.strip() if proc.returncode == 0 else None


def image_id(tag: str) -> str:
    return run(["docker", "image", "inspect", "--format", "{{.Id}}", tag], timeout=60).stdout.strip()


def router_version(compose: Path = ROOT / "compose.yaml") -> str:
    """The eclipse/zenoh version compose.yaml's router service names."""
    m = re.search(r"image:\s*eclipse/zenoh:(\d+\.\d+\.\d+)", compose.read_text())
    if not m:
        raise StandinError(f"no eclipse/zenoh:<version> image in {compose}")
    return m[1]


def build_base(tag: str = BASE_TAG, say=print) -> bool:
    """python:3.11-slim from Debian packages; False when the image of these inputs is there already."""
    inputs = digest(SUITE, MIRROR, PACKAGES, FIXUP, CHANGES)
    if label_of(tag) == inputs:
        say(f"{tag}: up to date ({LABEL}={inputs})")
        return False
    if shutil.which("debootstrap") is None:
        raise StandinError("debootstrap is not installed (apt-get install -y debootstrap)")
    with tempfile.TemporaryDirectory(prefix="standin-") as tmp:
        rootfs = Path(tmp) / "rootfs"
        t0 = time.monotonic()
        run(["debootstrap", "--variant=minbase", f"--include={','.join(PACKAGES)}", SUITE, str(rootfs), MIRROR])
        run(["chroot", str(rootfs), "/bin/sh", "-c", FIXUP])
        say(f"{tag}: debootstrap {SUITE} in {time.monotonic() - t0:.0f} s")
        changes = [a for c in [*CHANGES, f"LABEL {LABEL}={inputs}"] for a in ("--change", c)]
        tar = subprocess.Popen(["tar", "-C", str(rootfs), "--numeric-owner", "-c", "."], stdout=subprocess.PIPE)
        try:
            run(["docker", "import", *changes, "-", tag], stdin=tar.stdout)
        finally:
            assert tar.stdout is not None
            tar.stdout.close()
            tar.wait(timeout=60)
    say(f"{tag}: imported ({LABEL}={inputs})")
    return True


@contextlib.contextmanager
def build_options() -> Iterator[list[str]]:
    """docker build's options for pip: the host's network, and with PIP_CERT set, the URL its copy is served at on
    loopback (a small HTTP server, stopped when the block ends)."""
    opts = ["--network", "host"]
    cert = os.environ.get("PIP_CERT")
    if not cert or not Path(cert).is_file():
        yield opts
        return
    with tempfile.TemporaryDirectory(prefix="pip-cert-") as tmp:
        shutil.copyfile(cert, Path(tmp) / "pip-cert.pem")
        host, port = CERT_ADDRESS
        server = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind", host, "--directory", tmp],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + CERT_WAIT_S
            while True:
                with contextlib.suppress(OSError), socket.create_connection(CERT_ADDRESS, timeout=1.0):
                    break
                if server.poll() is not None or time.monotonic() > deadline:
                    raise StandinError(f"could not serve PIP_CERT on {host}:{port} (CELL_PIP_CERT_PORT moves it)")
                time.sleep(0.1)
            yield [*opts, "--build-arg", f"PIP_CERT_URL=http://{host}:{port}/pip-cert.pem"]
        finally:
            server.terminate()
            server.wait(timeout=10)


def docker_build(*args: str) -> None:
    with build_options() as opts:
        run(["docker", "build", "--force-rm", *opts, *args])  # no container left by a failed step


def build_router(version: str | None = None, base: str = BASE_TAG, say=print) -> bool:
    """eclipse/zenoh:<version>, a router on the eclipse-zenoh wheel; False when up to date."""
    version = version or router_version()
    tag = f"eclipse/zenoh:{version}"
    files = {name: (HERE / name).read_text() for name in ("zenoh.Dockerfile", "zenohd.py")}
    inputs = digest(version, image_id(base), files)
    if label_of(tag) == inputs:
        say(f"{tag}: up to date ({LABEL}={inputs})")
        return False
    t0 = time.monotonic()
    docker_build("--build-arg", f"ZENOH_VERSION={version}", "--label", f"{LABEL}={inputs}",
                 "--file", str(HERE / "zenoh.Dockerfile"), "--tag", tag, str(HERE))
    say(f"{tag}: built in {time.monotonic() - t0:.0f} s ({LABEL}={inputs})")
    return True


def build_cell(context: Path = ROOT, say=print) -> None:
    """The project's images from the Dockerfile: the real cell's (target cell) and the simulated cell's (target sim;
    the cell's and the simulator's dependencies). Docker's layer cache keeps what did not change."""
    for target, tag in (("cell", CELL_IMAGE), ("sim", SIM_IMAGE)):
        t0 = time.monotonic()
        docker_build("--target", target, "--tag", tag, str(context))
        say(f"{tag}: built in {time.monotonic() - t0:.0f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["cell", "standins"], help="the project's images, or the registry's stand-ins")
    args = ap.parse_args(argv)
    try:
        if args.what == "standins":
            build_base()
            build_router()
        else:
            build_cell()
    except (StandinError, subprocess.TimeoutExpired) as exc:
        print(f"standins: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
