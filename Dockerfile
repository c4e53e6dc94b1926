# The cell's images; compose.yaml picks each service's command (docs/containers.md):
#   --target cell  panel-cell:latest      every service of a real cell (no simulator, no benchmarks' dependencies)
#   --target sim   panel-cell-sim:latest  the same and the simulator's dependencies (pybullet): sim_robot
FROM python:3.11-slim AS base

# pinocchio's wheel links the system OpenMP runtime, which the slim image leaves out. The services' unprivileged
# user is made here, where both images get it.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin \
    && useradd --system --uid 10001 --home-dir /cell --shell /usr/sbin/nologin cell

ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONPATH=/cell
WORKDIR /cell

# The dependencies first, from pyproject.toml alone, so a code change does not reinstall them. PIP_CERT_URL: where
# pip's CA bundle is served during the build behind a TLS-inspecting proxy (docker/images.py), fetched and deleted
# in the same step, so no layer keeps it. binutils strips the wheels' libraries (docker/slim.py) and goes again in
# the same step.
FROM base AS deps
ARG PIP_CERT_URL=""
COPY pyproject.toml ./
COPY docker/slim.py /usr/local/bin/cell-slim-site
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" \
        > /tmp/requirements.txt \
    && apt-get update \
    && apt-get install -y --no-install-recommends binutils \
    && if [ -n "$PIP_CERT_URL" ]; then \
        python -c "import sys, urllib.request; urllib.request.urlretrieve(sys.argv[1], '/tmp/pip-cert.pem')" "$PIP_CERT_URL" \
        && export PIP_CERT=/tmp/pip-cert.pem; fi \
    && pip install -r /tmp/requirements.txt \
    && python /usr/local/bin/cell-slim-site \
    && python -c "import numpy, scipy.sparse, pinocchio, coal, piqp, ruckig, cv2, zenoh, foxglove, cryptography, asyncua" \
    && apt-get purge -y --auto-remove binutils \
    && rm -rf /tmp/pip-cert.pem /tmp/requirements.txt /var/lib/apt/lists/* /var/cache/apt/*.bin

FROM deps AS cell
# The code runs from /cell (PYTHONPATH): config/ and var/ are found beside services/ as in the repository.
COPY schemas ./schemas
COPY services ./services
COPY config ./config
RUN python -m compileall -q schemas services  # the unprivileged user cannot write __pycache__ later

# State lives in var/ (compose mounts a volume on each service's own folder); the unprivileged user owns it,
# and a named volume created on these folders starts out owned by that user.
RUN mkdir -p var/process var/ft var/vision var/api var/opcua var/recordings \
    && chown -R cell:cell var
USER cell

# EGM (UDP), the API (HTTP), OPC UA, a Zenoh peer listener.
EXPOSE 6510/udp 8080 4840 8765 7448
CMD ["python", "-m", "services.api"]

# The simulator's dependencies (the optional extra `sim`), on top of the cell's.
FROM deps AS sim-deps
ARG PIP_CERT_URL=""
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['optional-dependencies']['sim']))" \
        > /tmp/requirements.txt \
    && if [ -n "$PIP_CERT_URL" ]; then \
        python -c "import sys, urllib.request; urllib.request.urlretrieve(sys.argv[1], '/tmp/pip-cert.pem')" "$PIP_CERT_URL" \
        && export PIP_CERT=/tmp/pip-cert.pem; fi \
    && pip install -r /tmp/requirements.txt \
    && rm -f /tmp/pip-cert.pem /tmp/requirements.txt

# The simulated cell: the cell's code and state folders over the simulator's dependencies.
FROM sim-deps AS sim
COPY --from=cell /cell /cell
COPY --from=cell --chown=cell:cell /cell/var /cell/var
USER cell
# The simulator's RWS (HTTP) and Net F/T RDT (UDP), a Zenoh peer listener.
EXPOSE 8880 49152/udp 7448
CMD ["python", "-m", "services.sim_robot"]
