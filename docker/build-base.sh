#!/usr/bin/env bash
# Builds the base image of docker/Dockerfile from Debian packages, for machines that reach a
# Debian mirror but no container registry: a minimal bookworm (mmdebstrap) with Python 3.11,
# venv, pip, CA certificates, procps and iproute2, imported into podman and tagged
# python:3.11-slim-bookworm, so that the Dockerfile builds as it is, without a pull.
# Where a registry is reachable, build the Dockerfile and skip this.
# podman keeps its usual configuration: CONTAINERS_CONF and CONTAINERS_STORAGE_CONF choose
# another store (docker/check.sh does).
set -euo pipefail

usage() {
    cat <<'USAGE'
usage: docker/build-base.sh [options]

options:
  --mirror URL           Debian mirror (default http://deb.debian.org/debian)
  --security-mirror URL  Debian security mirror (default http://deb.debian.org/debian-security)
  -h, --help             show this help and exit

Tags: localhost/colcos-base:bookworm and docker.io/library/python:3.11-slim-bookworm.
Needs mmdebstrap and podman (apt-get install mmdebstrap podman); run as root.
USAGE
}

mirror=http://deb.debian.org/debian
security=http://deb.debian.org/debian-security
need() { [ $# -ge 2 ] || { echo "build-base.sh: $1 needs a value" >&2; exit 2; }; }
while [ $# -gt 0 ]; do
    case "$1" in
        --mirror) need "$@"; mirror="$2"; shift 2 ;;
        --security-mirror) need "$@"; security="$2"; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "build-base.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    esac
done
for tool in mmdebstrap podman; do
    command -v "$tool" >/dev/null || {
        echo "build-base.sh: $tool not found (apt-get install $tool)" >&2; exit 1; }
done

base=localhost/colcos-base:bookworm
python=docker.io/library/python:3.11-slim-bookworm
work="$(mktemp -d "${TMPDIR:-/var/tmp}/colcos-base.XXXXXX")"
trap 'rm -rf "$work"' EXIT

echo "build-base: bookworm minbase from $mirror (log: $work/mmdebstrap.log)"
# Documentation, manuals and translations stay out (copyright files stay in); dpkg does
# not fsync each file (the tree becomes a tarball).
mmdebstrap --variant=minbase --hook-dir=/usr/share/mmdebstrap/hooks/merged-usr \
    --include=python3,python3-venv,python3-pip,ca-certificates,procps,iproute2 \
    --dpkgopt=force-unsafe-io \
    --dpkgopt='path-exclude=/usr/share/man/*' \
    --dpkgopt='path-exclude=/usr/share/info/*' \
    --dpkgopt='path-exclude=/usr/share/locale/*' \
    --dpkgopt='path-exclude=/usr/share/doc/*' \
    --dpkgopt='path-include=/usr/share/doc/*/copyright' \
    bookworm "$work/rootfs.tar" \
    "deb $mirror bookworm main" \
    "deb $mirror bookworm-updates main" \
    "deb $security bookworm-security main" > "$work/mmdebstrap.log" 2>&1 || {
    tail -n 30 "$work/mmdebstrap.log" >&2
    echo "build-base.sh: mmdebstrap failed (above: the end of its log)" >&2
    exit 1
}

echo "build-base: importing as $base"
podman import --quiet \
    --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'ENV LANG=C.UTF-8' \
    --change 'CMD ["python3"]' \
    "$work/rootfs.tar" "$base" >/dev/null
podman tag "$base" "$python"
python_version="$(podman run --rm --network=none "$base" python3 -c \
    'import sys; print("%d.%d.%d" % sys.version_info[:3])')"
size="$(podman image inspect --format '{{.Size}}' "$base")"
echo "build-base: $base = $python (Python $python_version, $((size / 1000000)) MB)"
