# syntax=docker/dockerfile:1
# The Tsunami2D job service (tsunami2d serve) with the embedded SQLite queue and local workers;
# the same image runs a Dask scheduler or worker (`dask scheduler`, `dask worker ...`: the
# compose profile "dask", docs/dask.md), with the plot extra for the sweep plots.
# Build from the repository root:   docker build -f docker/Dockerfile -t tsunami2d-service .
# or with compose:                  docker compose -f docker/compose.yaml up --build
FROM python:3.11-slim

# Numba: one cache directory outside site-packages, warmed below at build time; the OpenMP
# threading layer (TBB was up to 50x slower on our 2-core machines); a passive wait so that
# idle OpenMP threads do not spin.
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/opt/numba-cache \
    NUMBA_THREADING_LAYER=omp \
    OMP_WAIT_POLICY=PASSIVE \
    TSUNAMI2D_DATA_DIR=/data

# libgomp: the OpenMP runtime of Numba's "omp" threading layer (not in the slim image).
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/*

RUN useradd --create-home --uid 1000 tsunami \
    && mkdir -p /data /opt/numba-cache \
    && chown tsunami:tsunami /data /opt/numba-cache

WORKDIR /src
COPY pyproject.toml README.md ./
COPY engine ./engine
COPY service ./service
COPY clients ./clients
RUN pip install ".[service,dask,plot]" && rm -rf /src/build

USER tsunami
WORKDIR /home/tsunami
# Warm the JIT cache once, at build: compile every kernel by running two tiny scenes. (Numba
# keys its cache by CPU; on a host with another CPU the first worker recompiles once, alone,
# before the others start.)
RUN python -c "from tsunami2d_service.jobs.worker import warm_up; \
print(f'numba cache warmed in {warm_up():.1f} s')"

EXPOSE 8000
VOLUME ["/data"]
HEALTHCHECK --interval=30s --timeout=5s --start-period=120s --retries=3 \
    CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4)"]

# --workers is the number of simulation worker processes (uvicorn itself runs one process:
# the scheduler and the SQLite queue live in it).
CMD ["tsunami2d", "serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data"]
