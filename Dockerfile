# Grid path-planning service. The CMD is `planner serve`, the README's run command, which the
# test suite starts too (tests/server.py); no Docker engine runs in this project's CI.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PLANNER_HOST=0.0.0.0 \
    PLANNER_PORT=8000 \
    PLANNER_DATA_DIR=/data

WORKDIR /app

# dependencies in their own layer: only pyproject.toml invalidates it
COPY pyproject.toml README.md ./
RUN mkdir -p planner_core app \
    && touch planner_core/__init__.py app/__init__.py \
    && pip install . \
    && pip uninstall -y gridplanner \
    && rm -rf planner_core app build *.egg-info

COPY planner_core planner_core
COPY app app
COPY static static
COPY maps maps
RUN pip install --no-deps -e . \
    # compile the numba kernels into their cache now, not on the first request
    && python -c "from app.warmup import warm_up; print(f'warm in {warm_up():.1f} s')"

RUN useradd --system --uid 10001 --home-dir /app planner \
    && mkdir -p /data && chown planner /data
USER planner

EXPOSE 8000
VOLUME ["/data"]
HEALTHCHECK --interval=15s --timeout=3s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status != 200)"]
CMD ["planner", "serve"]
