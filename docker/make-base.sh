#!/bin/sh
# Make the base image of docker/Dockerfile from Debian's packages alone (no Docker Hub):
# a minimal Debian root made by debootstrap, with Python 3, venv, CA certificates and the
# OpenMP runtime (libgomp1: Numba's "omp" threading layer), imported as a docker image.
#
#   sudo docker/make-base.sh [IMAGE] [SUITE] [MIRROR]
#   defaults: tsunami2d-base:bookworm  bookworm  http://deb.debian.org/debian
#
# Needs root, debootstrap and a running docker daemon. Takes a few minutes (downloads ~50 MB).
set -eu

IMAGE=${1:-tsunami2d-base:bookworm}
SUITE=${2:-bookworm}
MIRROR=${3:-http://deb.debian.org/debian}
PACKAGES=python3,python3-venv,ca-certificates,libgomp1

if [ "$(id -u)" -ne 0 ]; then
    echo "make-base.sh: debootstrap needs root" >&2
    exit 1
fi
command -v debootstrap >/dev/null || { echo "make-base.sh: apt-get install debootstrap" >&2; exit 1; }

ROOT=$(mktemp -d "${TMPDIR:-/tmp}/tsunami2d-base.XXXXXX")
trap 'rm -rf "$ROOT"' EXIT

nice -n 19 debootstrap --variant=minbase --include="$PACKAGES" "$SUITE" "$ROOT" "$MIRROR"

# The security and updates suites too, so that a later apt-get upgrade in the image works.
case "$SUITE" in
    sid|unstable) printf 'deb %s %s main\n' "$MIRROR" "$SUITE" > "$ROOT/etc/apt/sources.list" ;;
    *) cat > "$ROOT/etc/apt/sources.list" <<SOURCES
deb $MIRROR $SUITE main
deb $MIRROR $SUITE-updates main
deb http://deb.debian.org/debian-security $SUITE-security main
SOURCES
    ;;
esac

# Smaller: no package lists, no downloaded .debs, no docs or man pages.
chroot "$ROOT" apt-get clean
rm -rf "$ROOT"/var/lib/apt/lists/* "$ROOT"/usr/share/doc/* "$ROOT"/usr/share/man/* \
    "$ROOT"/usr/share/info/* "$ROOT"/var/cache/debconf/*-old "$ROOT"/var/log/*.log

tar --numeric-owner -C "$ROOT" -c . \
    | docker import \
        --change 'ENV LANG=C.UTF-8' \
        --change 'CMD ["/bin/bash"]' \
        - "$IMAGE"
docker image ls "$IMAGE"
