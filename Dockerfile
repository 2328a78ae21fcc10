# Grid path-planning service: `planner serve` (the README's run command) as a non-root user
# that can run on a read-only root filesystem. Built and run in CI with podman
# (tests/system/test_container.py); commands and measured figures in docs/DEPLOY.md.
#
# Two stages. `build` installs the service into a virtual environment, compiles every
# kernel into numba's cache and the bytecode, strips llvmlite's library, then removes
# what a running service never reads (apt's lists and caches, docs, man pages, locales,
# pip, the packages' test suites).
# The final stage is that file tree alone, as one layer: no compiler, no tests, no
# package caches (a multi-stage build whose last stage starts FROM the base would carry
# the base's layers, apt lists included, whatever is deleted later).

FROM python:3.11-slim AS build

ENV PYTHONDONTWRITEBYTECODE=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin

WORKDIR /app

# dependencies in their own layer: only pyproject.toml invalidates it
COPY pyproject.toml README.md ./
RUN python -m venv /opt/venv \
    && mkdir -p planner_core app \
    && touch planner_core/__init__.py app/__init__.py \
    && pip install ".[service]" \
    && pip uninstall -y gridplanner \
    && rm -rf planner_core app build *.egg-info

COPY planner_core planner_core
COPY planner_cli planner_cli
COPY app app
COPY static static
COPY maps maps
COPY deploy/container-entrypoint.sh /usr/local/bin/container-entrypoint
# the kernels are compiled now, into /opt/numba-cache (copied to NUMBA_CACHE_DIR at start),
# and the bytecode too (the runtime user writes neither)
RUN pip install --no-deps -e . \
    && python -m compileall -q planner_core planner_cli app /opt/venv/lib \
    && NUMBA_CACHE_DIR=/opt/numba-cache planner warm \
    && chmod -R a+rX /opt/numba-cache

# llvmlite's LLVM carries 19 MB of symbols it never needs: strip them (binutils for this
# step only). The wheels' other libraries stay as built: auditwheel's patched ones (numpy's
# OpenBLAS) no longer load once stripped.
RUN apt-get update -qq \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends binutils \
       >/dev/null \
    && strip --strip-unneeded /opt/venv/lib/python3.11/site-packages/llvmlite/binding/*.so \
    && apt-get purge -y -qq --auto-remove binutils >/dev/null

RUN groupadd --system --gid 10001 planner \
    && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent planner \
    && mkdir -p /data && chown planner:planner /data \
    && site=/opt/venv/lib/python3.11/site-packages \
    && find "$site" -depth -type d -name tests -prune -exec rm -rf {} + \
    && rm -rf "$site"/pip "$site"/pip-* "$site"/setuptools "$site"/setuptools-* \
              "$site"/_distutils_hack "$site"/distutils-precedence.pth \
              /opt/venv/bin/pip* /usr/bin/pip /usr/bin/pip3* \
              /var/lib/apt/lists/* /var/cache/apt/* /var/cache/debconf/*-old \
              /usr/share/doc/* /usr/share/man/* /usr/share/info/* /usr/share/locale/* \
              /usr/share/python-wheels /usr/lib/python3/dist-packages/pip \
              /root/.cache

FROM scratch
COPY --from=build / /
# COPY --from hands every file to root: give the data directory back to the service's user
RUN chown 10001:10001 /data

ENV PYTHONDONTWRITEBYTECODE=1 \
    PATH=/opt/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 \
    PLANNER_HOST=0.0.0.0 \
    PLANNER_PORT=8000 \
    PLANNER_DATA_DIR=/data \
    NUMBA_CACHE_DIR=/tmp/numba-cache
WORKDIR /app
USER 10001:10001
EXPOSE 8000
VOLUME ["/data"]
HEALTHCHECK --interval=15s --timeout=3s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('PLANNER_PORT', '8000'), timeout=2).status != 200)"]
ENTRYPOINT ["container-entrypoint"]
CMD ["planner", "serve"]
