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
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 MAVLINK20=1
WORKDIR /app
COPY pyproject.toml README.md ./
COPY tablegen ./tablegen
COPY service ./service
COPY configs ./configs
# a regular install: the shipped configs/ travel inside the package as tablegen.data (pyproject.toml)
RUN pip install --no-cache-dir ".[service,plot,fast]"
RUN useradd --create-home --uid 10001 qsam && mkdir -p /app/out /tables && chown qsam /app/out
USER qsam
VOLUME ["/tables"]
ENTRYPOINT ["qsam", "run", "--config", "/app/configs/service.toml", "--table", "/tables/bell206b3.h5"]
CMD []
