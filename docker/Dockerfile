# The Tsunami2D job service (tsunami2d serve) with the embedded SQLite queue and local workers;
# the same image runs a Dask scheduler or worker (`dask scheduler`, `dask worker ...`: the
# compose profile "dask", docs/dask.md), with the plot extra for the sweep plots.
#
# No Docker Hub: the base is made from Debian's packages by docker/make-base.sh (debootstrap;
# python3, python3-venv, ca-certificates, libgomp1). Build from the repository root with
# docker/build.sh, which runs (BuildKit: the CA bundle is a build secret, never in a layer)
#
#   DOCKER_BUILDKIT=1 docker build --network host \
#       --secret id=ca,src=/etc/ssl/certs/ca-certificates.crt \
#       -f docker/Dockerfile -t tsunami2d-service .
#
# (No "# syntax=" line: it would pull the Dockerfile frontend from Docker Hub. The frontend
# built into dockerd >= 20.10 knows RUN --mount.) Run it read-only (docs/service.md "Container"):
#
#   docker run --init --read-only --tmpfs /tmp -v tsunami2d-data:/data -p 127.0.0.1:8000:8000 \
#       tsunami2d-service
ARG BASE=tsunami2d-base:bookworm
FROM ${BASE}

# Numba: the cache is warmed below at build time into /opt/numba-cache (read-only at run time);
# the entrypoint copies it to NUMBA_CACHE_DIR on the /tmp tmpfs, since numba needs a writable
# cache directory even to load from it. The OpenMP threading layer (TBB was up to 50x slower on
# our 2-core machines); a passive wait so that idle OpenMP threads do not spin.
ENV LANG=C.UTF-8 \
    PATH=/opt/venv/bin:$PATH \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_THREADING_LAYER=omp \
    OMP_WAIT_POLICY=PASSIVE \
    MPLCONFIGDIR=/tmp/matplotlib \
    TSUNAMI2D_DATA_DIR=/data

RUN useradd --create-home --uid 1000 --shell /usr/sbin/nologin tsunami \
    && mkdir -p /data /opt/numba-cache \
    && chown tsunami:tsunami /data /opt/numba-cache \
    && python3 -m venv /opt/venv

WORKDIR /src
COPY pyproject.toml README.md ./
COPY engine ./engine
COPY service ./service
COPY clients ./clients
# The registries are reached through the host's network (--network host), whose TLS needs the
# host's CA bundle: the build secret "ca", mounted for this step only.
RUN --mount=type=secret,id=ca \
    export PIP_CERT=/run/secrets/ca REQUESTS_CA_BUNDLE=/run/secrets/ca SSL_CERT_FILE=/run/secrets/ca \
    && pip install ".[service,dask,plot]" \
    && cd / && rm -rf /src

COPY --chmod=0755 docker/entrypoint.sh /usr/local/bin/tsunami2d-entrypoint

USER tsunami
WORKDIR /home/tsunami
# Warm the JIT cache once, at build: compile every kernel by running two tiny scenes. (Numba
# keys its cache by CPU; on a host with another CPU the first worker recompiles once, alone,
# before the others start.)
RUN NUMBA_CACHE_DIR=/opt/numba-cache python -c "from tsunami2d_service.jobs.worker import warm_up; \
print(f'numba cache warmed in {warm_up():.1f} s')"
ENV NUMBA_CACHE_DIR=/tmp/numba-cache

EXPOSE 8000
VOLUME ["/data"]
HEALTHCHECK --interval=30s --timeout=5s --start-period=120s --retries=3 \
    CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4)"]

ENTRYPOINT ["/usr/local/bin/tsunami2d-entrypoint"]
# --workers is the number of simulation worker processes (uvicorn itself runs one process:
# the scheduler and the SQLite queue live in it).
CMD ["tsunami2d", "serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data"]
