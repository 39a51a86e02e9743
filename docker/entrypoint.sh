#!/bin/sh
# The image's entrypoint: make Numba's cache writable, then run the command (tsunami2d serve,
# dask scheduler, dask worker ...).
#
# The root filesystem may be read-only (docker run --read-only): Numba needs a writable cache
# directory even to load what was compiled at build time, so the warmed cache in
# /opt/numba-cache is copied to NUMBA_CACHE_DIR (default /tmp/numba-cache, on the /tmp tmpfs)
# when that is another, not yet made, directory.
set -eu
WARMED=/opt/numba-cache
if [ -n "${NUMBA_CACHE_DIR:-}" ] && [ "$NUMBA_CACHE_DIR" != "$WARMED" ] \
    && [ ! -e "$NUMBA_CACHE_DIR" ]; then
    if mkdir -p "$NUMBA_CACHE_DIR" 2>/dev/null && cp -a "$WARMED/." "$NUMBA_CACHE_DIR/"; then
        :
    else
        echo "tsunami2d-entrypoint: NUMBA_CACHE_DIR=$NUMBA_CACHE_DIR is not writable;" \
            "with --read-only give a tmpfs (--tmpfs /tmp) or point it at the data volume" >&2
    fi
fi
exec "$@"
