# The Tsunami2D job service with its job table and results on a named volume.
# The image: docker/make-base.sh (the Debian base, once), then docker/build.sh (docs/service.md
# "Container"); then
#   docker compose -f docker/compose.yaml up
# (`up --build` builds with the build section below: it needs Compose v2 with BuildKit for the
# CA secret; not tried on our machines, which have no Compose v2.)
#   curl http://127.0.0.1:8000/health
# Set TSUNAMI2D_API_KEYS (comma-separated) in the environment or an .env file to require keys.
#
# On Dask (profile "dask": a scheduler and two workers next to the API; docs/dask.md):
#   TSUNAMI2D_EXECUTOR=dask://dask-scheduler:8786 \
#     docker compose -f docker/compose.yaml --profile dask up --build
# The workers return each result to the API, which writes it to the volume "results": the
# workers need no shared filesystem (and never touch the job table). To use a cluster of your
# own instead, set TSUNAMI2D_EXECUTOR=dask://HOST:PORT (its workers need this image's
# packages, or `pip install "tsunami2d[dask]"`) and leave the profile off.
name: tsunami2d

x-engine-env: &engine-env
  # One Numba thread per run and a passive OpenMP wait: each worker runs one job at a time.
  NUMBA_NUM_THREADS: ${TSUNAMI2D_NUMBA_THREADS:-1}
  NUMBA_THREADING_LAYER: omp
  OMP_WAIT_POLICY: PASSIVE

services:
  tsunami2d:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      network: host
      args:
        BASE: ${TSUNAMI2D_BASE_IMAGE:-tsunami2d-base:bookworm}
      secrets: [ca]
    image: tsunami2d-service:latest
    # Non-root (the image's user tsunami), read-only root; writable: the volume and /tmp.
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: [no-new-privileges:true]
    # tini as PID 1: forwards SIGTERM to uvicorn (graceful shutdown) and reaps workers.
    init: true
    ports:
      - "127.0.0.1:8000:8000"
    environment:
      TSUNAMI2D_DATA_DIR: /data
      TSUNAMI2D_WORKERS: ${TSUNAMI2D_WORKERS:-1}
      TSUNAMI2D_EXECUTOR: ${TSUNAMI2D_EXECUTOR:-local}
      TSUNAMI2D_API_KEYS: ${TSUNAMI2D_API_KEYS:-}
      TSUNAMI2D_MAX_DISCS: ${TSUNAMI2D_MAX_DISCS:-200000}
      TSUNAMI2D_MAX_STEPS: ${TSUNAMI2D_MAX_STEPS:-20000000}
      TSUNAMI2D_MAX_SIMULATED_TIME: ${TSUNAMI2D_MAX_SIMULATED_TIME:-600}
      TSUNAMI2D_MAX_QUEUED_JOBS_PER_CLIENT: ${TSUNAMI2D_MAX_QUEUED_JOBS_PER_CLIENT:-20}
      TSUNAMI2D_MAX_SWEEP_POINTS: ${TSUNAMI2D_MAX_SWEEP_POINTS:-500}
      TSUNAMI2D_RESTART_POLICY: ${TSUNAMI2D_RESTART_POLICY:-rerun}
    volumes:
      - results:/data
    restart: unless-stopped
    # Running jobs are re-run (or failed) after a restart; a short grace period is enough.
    stop_grace_period: 30s

  dask-scheduler:
    profiles: ["dask"]
    image: tsunami2d-service:latest
    init: true
    read_only: true
    tmpfs: [/tmp]
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786",
              "--dashboard-address", ":8787"]
    ports:
      - "127.0.0.1:8787:8787"   # the Dask dashboard
    restart: unless-stopped

  dask-worker:
    profiles: ["dask"]
    image: tsunami2d-service:latest
    init: true
    read_only: true
    tmpfs: [/tmp]   # the numba cache and the worker's local directory
    # Under a nanny (the default): a worker that dies, or loses its scheduler, is restarted.
    # One thread per worker: one simulation at a time, the service's unit of capacity.
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nthreads", "1",
              "--death-timeout", "300"]
    environment:
      <<: *engine-env
    # The same results volume as the API, mounted read-only: the workers do not need it
    # (results are returned to the API, which writes them), it is there for inspection only.
    volumes:
      - results:/data:ro
    deploy:
      replicas: ${TSUNAMI2D_DASK_WORKERS:-2}
    restart: unless-stopped

volumes:
  results:

# The host's CA bundle, for the build's pip (a build secret: in no layer of the image).
secrets:
  ca:
    file: ${TSUNAMI2D_CA_BUNDLE:-/etc/ssl/certs/ca-certificates.crt}
