# The stand-in of eclipse/zenoh:<version> (docker/images.py standins): a router with zenohd's command line on the
# eclipse-zenoh wheel, for hosts with no image registry. A real cell host pulls the official image.
FROM python:3.11-slim
ARG ZENOH_VERSION
# PIP_CERT_URL: where pip's CA bundle is served during the build (behind a TLS-inspecting proxy; docker/images.py),
# fetched and deleted in the same step: no layer keeps it
ARG PIP_CERT_URL=""
RUN if [ -n "$PIP_CERT_URL" ]; then \
        python -c "import sys, urllib.request; urllib.request.urlretrieve(sys.argv[1], '/tmp/pip-cert.pem')" "$PIP_CERT_URL" \
        && export PIP_CERT=/tmp/pip-cert.pem; fi \
    && pip install --no-cache-dir --disable-pip-version-check "eclipse-zenoh==${ZENOH_VERSION}" \
    && rm -f /tmp/pip-cert.pem
COPY zenohd.py /zenohd.py
EXPOSE 7447
ENTRYPOINT ["python", "/zenohd.py"]
