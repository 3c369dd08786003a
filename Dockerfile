# Q-SAM: the live advisory daemon (qsam run, docs/service.md §6-7); the table builder is in the image too.
#   docker build -t qsam .
#   docker run --rm --network host -v "$PWD/tables:/tables:ro" qsam                  # the daemon
#   docker run --rm --network host -v "$PWD/tables:/tables:ro" qsam --mavlink udpin:127.0.0.1:14550 \
#       --gcs udpout:127.0.0.1:14551
#   docker run --rm -v "$PWD/out:/app/out" --entrypoint tablegen qsam demo          # the table builder's demo
# Networking: the shipped configuration listens on loopback only (MAVLink udpin:127.0.0.1:14550, zenoh
# tcp/127.0.0.1:7447, Prometheus off). Use host networking (--network host) so that loopback is the host's;
# with a bridge network, listen on 0.0.0.0 in your own configuration and publish the ports
# (-p 14550:14550/udp -p 7447:7447). The table is mounted read-only at /tables (the default path below).
# Latency: as the non-root user the daemon cannot open /dev/cpu_dma_latency ([daemon] cpu_latency_us); it says
# so in its log and runs with the pre-warm alone. Make the CPU latency request on the host where it matters
# (e.g. tuned's latency-performance profile): it is system-wide (docs/service.md §6-7).
# Base: any Debian-like image with python3 >= 3.11 and its venv module (--build-arg BASE=...); the package
# index for pip: --build-arg PIP_INDEX_URL=... (and PIP_EXTRA_INDEX_URL, PIP_TRUSTED_HOST), default PyPI; a CA
# bundle for it: --secret id=pip_cert,src=FILE (a build secret: not in any layer).
# scripts/container-check.sh builds it on a local Debian base and runs the daemon in it (docs/service.md §7).
ARG BASE=python:3.11-slim
ARG EXTRAS=service,plot,fast

# deps: the dependencies of the package and its extras (from pyproject.toml) in a virtual environment, a layer
# rebuilt only when pyproject.toml changes, without the test suites the packages ship; pip's cache is a cache
# mount, the CA bundle a secret: neither is in a layer. pip ignores the index arguments left empty (PyPI).
FROM ${BASE} AS deps
ARG EXTRAS
ARG PIP_INDEX_URL=""
ARG PIP_EXTRA_INDEX_URL=""
ARG PIP_TRUSTED_HOST=""
ENV PYTHONDONTWRITEBYTECODE=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
COPY pyproject.toml ./
RUN --mount=type=cache,target=/root/.cache/pip --mount=type=secret,id=pip_cert \
    if [ -s /run/secrets/pip_cert ]; then export PIP_CERT=/run/secrets/pip_cert; fi \
    && python3 -m venv /opt/venv \
    && /opt/venv/bin/python -c 'import sys, tomllib; p = tomllib.load(open("pyproject.toml", "rb"))["project"]; \
        req, todo = list(p["dependencies"]), sys.argv[1].split(","); \
        [todo.extend(r.split("[", 1)[1].rstrip("]").split(",")) if r.startswith(p["name"] + "[") else req.append(r) \
         for e in todo for r in p["optional-dependencies"][e]]; print("\n".join(dict.fromkeys(req)))' "$EXTRAS" \
        > requirements.txt \
    && /opt/venv/bin/pip install -r requirements.txt \
    && find /opt/venv -depth -type d -name tests -path "*/site-packages/*" -exec rm -rf {} +

# build: the package itself (a regular install: the shipped configs/ travel inside it as tablegen.data), under
# /opt/qsam in the virtual environment's layout; the sources and the build tree stay in this stage
FROM deps AS build
ARG EXTRAS
COPY README.md ./
COPY tablegen ./tablegen
COPY service ./service
COPY qsam_contract ./qsam_contract
COPY configs ./configs
RUN --mount=type=cache,target=/root/.cache/pip --mount=type=secret,id=pip_cert \
    if [ -s /run/secrets/pip_cert ]; then export PIP_CERT=/run/secrets/pip_cert; fi \
    && /opt/venv/bin/pip install --no-deps --prefix /opt/qsam ".[$EXTRAS]"

# the image: the base, the virtual environment with the package, and the shipped configuration
FROM ${BASE}
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 MAVLINK20=1 PATH=/opt/venv/bin:$PATH
COPY --from=deps /opt/venv /opt/venv
COPY --from=build /opt/qsam/ /opt/venv/
WORKDIR /app
COPY configs ./configs
RUN qsam --version && tablegen --version \
    && useradd --create-home --uid 10001 qsam && mkdir -p /app/out /tables && chown qsam /app/out
USER qsam
VOLUME ["/tables"]
ENTRYPOINT ["qsam", "run", "--config", "/app/configs/service.toml", "--table", "/tables/bell206b3.h5"]
CMD []
