#!/bin/sh
# Build the service image from the repository root, on the base made by docker/make-base.sh.
#
#   docker/build.sh [TAG] [BASE]
#   defaults: tsunami2d-service:latest  tsunami2d-base:bookworm
#   environment: DOCKER (the client), CA_BUNDLE (default /etc/ssl/certs/ca-certificates.crt)
#
# BuildKit is required (the host's CA bundle goes in as a build secret, RUN --mount). A docker
# CLI before 23.0 has it built in (DOCKER_BUILDKIT=1; Debian bookworm's docker.io, 20.10, is
# one); a newer CLI needs the buildx plugin. Without buildx, this script falls back to Debian's
# /usr/bin/docker, which talks to the same daemon.
set -eu
cd "$(dirname "$0")/.."

TAG=${1:-tsunami2d-service:latest}
BASE=${2:-tsunami2d-base:bookworm}
CA_BUNDLE=${CA_BUNDLE:-/etc/ssl/certs/ca-certificates.crt}
DOCKER=${DOCKER:-docker}

client_major() { "$1" version --format '{{.Client.Version}}' 2>/dev/null | cut -d. -f1; }

if ! "$DOCKER" buildx version >/dev/null 2>&1; then
    chosen=
    for c in "$DOCKER" /usr/bin/docker; do
        m=$(client_major "$c" || true)
        if [ -n "$m" ] && [ "$m" -lt 23 ] 2>/dev/null; then chosen=$c; break; fi
    done
    if [ -z "$chosen" ]; then
        echo "build.sh: no docker client with BuildKit (install buildx, or Debian's docker.io)" >&2
        exit 1
    fi
    DOCKER=$chosen
fi

if ! "$DOCKER" image inspect "$BASE" >/dev/null 2>&1; then
    echo "build.sh: no base image $BASE: run docker/make-base.sh first" >&2
    exit 1
fi

DOCKER_BUILDKIT=1 exec nice -n 19 "$DOCKER" build --network host \
    --secret id=ca,src="$CA_BUNDLE" \
    --build-arg BASE="$BASE" \
    -f docker/Dockerfile -t "$TAG" .
