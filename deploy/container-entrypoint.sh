#!/bin/sh
# The image's entrypoint. numba needs a writable cache directory even to load a cache, and
# the root filesystem may be read-only, so the kernels compiled at build time
# (/opt/numba-cache) are copied into NUMBA_CACHE_DIR (on /tmp: a tmpfs with --read-only,
# an emptyDir on Kubernetes) before the command starts. Copying takes well under a second;
# compiling at start takes tens of seconds (docs/DEPLOY.md).
set -e
if [ -n "$NUMBA_CACHE_DIR" ] && [ -d /opt/numba-cache ]; then
    mkdir -p "$NUMBA_CACHE_DIR"
    cp -R /opt/numba-cache/. "$NUMBA_CACHE_DIR"/
fi
exec "$@"
