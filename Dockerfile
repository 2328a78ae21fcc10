# Grid path-planning service: `planner serve` (the README's run command) as a non-root user
# that can run on a read-only root filesystem. Built and run in CI with podman
# (tests/system/test_container.py); commands and measured figures in docs/DEPLOY.md.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PLANNER_HOST=0.0.0.0 \
    PLANNER_PORT=8000 \
    PLANNER_DATA_DIR=/data \
    NUMBA_CACHE_DIR=/tmp/numba-cache

WORKDIR /app

# dependencies in their own layer: only pyproject.toml invalidates it
COPY pyproject.toml README.md ./
RUN mkdir -p planner_core app \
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
    && python -m compileall -q planner_core app \
    && NUMBA_CACHE_DIR=/opt/numba-cache \
       python -c "from app.warmup import warm_up; print(f'kernels compiled in {warm_up():.1f} s')" \
    && chmod -R a+rX /opt/numba-cache

RUN groupadd --system --gid 10001 planner \
    && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent planner \
    && mkdir -p /data && chown planner:planner /data
USER 10001:10001

EXPOSE 8000
VOLUME ["/data"]
HEALTHCHECK --interval=15s --timeout=3s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('PLANNER_PORT', '8000'), timeout=2).status != 200)"]
ENTRYPOINT ["container-entrypoint"]
CMD ["planner", "serve"]
