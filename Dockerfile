# cosim batch image: the package, its built FMUs, entry point `cosim`; runs as a non-root user and
# needs no network at run time.  The base is a build argument so that a machine without a registry
# can build from a local Debian base (see .ci/image-check):
#   docker build -t cosim .
#   podman build --build-arg BASE_IMAGE=localhost/debian-base:bookworm -t cosim .
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}

ENV DEBIAN_FRONTEND=noninteractive \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    COSIM_FMU_CACHE=/opt/cosim/fmus \
    MPLBACKEND=Agg

# A bare Debian base has no Python: install python3 with venv (and the C++ runtime that pythonfmu's
# FMU binary links against).  CA certificates mounted at /usr/local/share/ca-certificates at build
# time (a network that re-signs TLS) are trusted by pip.
RUN if ! python3 -c "import venv, ensurepip" 2>/dev/null; then \
        apt-get update && \
        apt-get install -y --no-install-recommends python3 python3-venv libstdc++6 ca-certificates && \
        rm -rf /var/lib/apt/lists/*; \
    fi && \
    if command -v update-ca-certificates >/dev/null; then update-ca-certificates; fi

COPY pyproject.toml README.md /src/
COPY src /src/src
COPY fmus /src/fmus
RUN python3 -m venv /opt/cosim/venv && \
    /opt/cosim/venv/bin/pip install --cert /etc/ssl/certs/ca-certificates.crt /src && \
    /opt/cosim/venv/bin/cosim build-fmus && \
    chmod -R a+rX /opt/cosim && \
    useradd --create-home --uid 1000 cosim

COPY orchestrations /home/cosim/orchestrations
RUN chown -R cosim:cosim /home/cosim
ENV PATH=/opt/cosim/venv/bin:$PATH
USER cosim
WORKDIR /home/cosim
ENTRYPOINT ["cosim"]
CMD ["--help"]
