# colcos in a container: the same scripts as on a host (docker/compose.yaml runs the arena
# and each robot in its own container). CI builds and runs it with podman (docker/check.sh;
# docs/docker.md); without a registry, docker/build-base.sh makes the base image.
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends procps iproute2 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /colcos
COPY pyproject.toml README.md ./
COPY src ./src
COPY scripts ./scripts
COPY config ./config
# scripts/setup.sh makes the venv at $COLCOS_VENV; scripts/env.sh finds it there.
ENV COLCOS_VENV=/opt/colcos
RUN bash -c 'source scripts/setup.sh'
ENV PATH=/opt/colcos/bin:$PATH
# Separate containers must discover each other: SUBNET, not env.sh's LOCALHOST default.
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
CMD ["scripts/arena.sh", "--out", "/runs/latest"]
