# colcos in a container: the same scripts as on a host. NOT exercised by CI here (no Docker
# engine on these machines); kept minimal and consistent with scripts/setup.sh.
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends procps iproute2 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /colcos
COPY pyproject.toml README.md ./
COPY src ./src
COPY scripts ./scripts
COPY config ./config
RUN COLCOS_VENV=/opt/colcos bash -c 'source scripts/setup.sh'
ENV COLCOS_VENV=/opt/colcos PATH=/opt/colcos/bin:$PATH
# Containers on one compose network must discover each other: SUBNET, not LOCALHOST.
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
CMD ["scripts/arena.sh", "--out", "/runs/latest"]
