# One image for every Python service of the cell; compose.yaml picks the command (docs/containers.md).
FROM python:3.11-slim

# pinocchio's wheel links the system OpenMP runtime, which the slim image leaves out.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/*

ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONPATH=/cell
WORKDIR /cell

# The dependencies first, from pyproject.toml alone, so a code change does not reinstall them.
COPY pyproject.toml ./
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" \
        > /tmp/requirements.txt \
    && pip install -r /tmp/requirements.txt

# The code runs from /cell (PYTHONPATH): config/ and var/ are found beside services/ as in the repository.
COPY schemas ./schemas
COPY services ./services
COPY config ./config
RUN python -m compileall -q schemas services  # the unprivileged user cannot write __pycache__ later

# State lives in var/ (compose mounts a volume on each service's own folder); an unprivileged user owns it,
# and a named volume created on these folders starts out owned by that user.
RUN useradd --system --uid 10001 --home-dir /cell --shell /usr/sbin/nologin cell \
    && mkdir -p var/process var/ft var/vision var/api var/opcua var/recordings \
    && chown -R cell:cell var
USER cell

# EGM (UDP), the API (HTTP), OPC UA, a Zenoh peer listener; the simulator's RWS (HTTP) and Net F/T RDT (UDP).
EXPOSE 6510/udp 8080 4840 8765 7448 8880 49152/udp
CMD ["python", "-m", "services.api"]
