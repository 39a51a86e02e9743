# The Tsunami2D job service with its job table and results on a named volume.
#   docker compose -f docker/compose.yaml up --build
#   curl http://127.0.0.1:8000/health
# Set TSUNAMI2D_API_KEYS (comma-separated) in the environment or an .env file to require keys.
name: tsunami2d

services:
  tsunami2d:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: tsunami2d-service:latest
    # tini as PID 1: forwards SIGTERM to uvicorn (graceful shutdown) and reaps workers.
    init: true
    ports:
      - "127.0.0.1:8000:8000"
    environment:
      TSUNAMI2D_DATA_DIR: /data
      TSUNAMI2D_WORKERS: ${TSUNAMI2D_WORKERS:-1}
      TSUNAMI2D_API_KEYS: ${TSUNAMI2D_API_KEYS:-}
      TSUNAMI2D_MAX_DISCS: ${TSUNAMI2D_MAX_DISCS:-200000}
      TSUNAMI2D_MAX_STEPS: ${TSUNAMI2D_MAX_STEPS:-20000000}
      TSUNAMI2D_MAX_SIMULATED_TIME: ${TSUNAMI2D_MAX_SIMULATED_TIME:-600}
      TSUNAMI2D_MAX_QUEUED_JOBS_PER_CLIENT: ${TSUNAMI2D_MAX_QUEUED_JOBS_PER_CLIENT:-20}
      TSUNAMI2D_RESTART_POLICY: ${TSUNAMI2D_RESTART_POLICY:-rerun}
    volumes:
      - results:/data
    restart: unless-stopped
    # Running jobs are re-run (or failed) after a restart; a short grace period is enough.
    stop_grace_period: 30s

volumes:
  results:
