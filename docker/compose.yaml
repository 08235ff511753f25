# Two replicas of the service sharing hands through Redis, behind one port (nginx), from the repository root:
#
#     docker compose -f docker/compose.yaml up --build -d      # http://127.0.0.1:8000
#     docker compose -f docker/compose.yaml --profile sqlite up --build -d unigrasp-sqlite   # one instance, SQLite, :8001
#
# Hands live in Redis (its own volume, append-only file). Each replica's /data (temporary upload folders
# only, when the store is Redis) is its own anonymous volume from the image's VOLUME: replicas must not
# share one data folder, because a starting server empties <data>/uploads. The single-instance profile
# keeps its SQLite store on the named volume unigrasp-data.
name: unigrasp

x-unigrasp: &unigrasp
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: unigrasp:0.1.0
  # uvicorn lets in-flight requests finish for up to 30 s after SIGTERM; stop waits longer than that.
  stop_grace_period: 40s
  healthcheck:
    test: ["CMD", "python", "-c", "import sys, urllib.request as u; sys.exit(0 if u.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status == 200 else 1)"]
    interval: 15s
    timeout: 5s
    retries: 3
    start_period: 180s
  restart: unless-stopped

services:
  unigrasp:
    <<: *unigrasp
    environment:
      UNIGRASP_REDIS_URL: redis://redis:6379/0
      UNIGRASP_API_KEYS: ${UNIGRASP_API_KEYS:-}
      # Threads match the CPU limit: 2 requests at once, each single-threaded in BLAS and numba.
      UNIGRASP_MAX_CONCURRENCY: "2"
      OMP_NUM_THREADS: "1"
      OPENBLAS_NUM_THREADS: "1"
      NUMBA_NUM_THREADS: "1"
    expose: ["8000"]
    deploy:
      replicas: 2
      resources:
        limits: {cpus: "2", memory: 2g}
        reservations: {cpus: "1", memory: 1g}
    depends_on:
      redis: {condition: service_healthy}

  lb:
    image: nginx:1.27-alpine
    ports: ["8000:8000"]
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8000/lb-healthz"]
      interval: 10s
      timeout: 3s
      retries: 3
    depends_on:
      unigrasp: {condition: service_healthy}
    restart: unless-stopped

  redis:
    image: redis:7-alpine
    command: ["redis-server", "--appendonly", "yes", "--save", "60", "1"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 5
    restart: unless-stopped

  # One instance with the embedded SQLite store on a named volume (no Redis): --profile sqlite.
  unigrasp-sqlite:
    <<: *unigrasp
    profiles: ["sqlite"]
    environment:
      UNIGRASP_API_KEYS: ${UNIGRASP_API_KEYS:-}
      UNIGRASP_MAX_CONCURRENCY: "2"
      OMP_NUM_THREADS: "1"
      OPENBLAS_NUM_THREADS: "1"
      NUMBA_NUM_THREADS: "1"
    ports: ["8001:8000"]
    volumes:
      - unigrasp-data:/data
    deploy:
      resources:
        limits: {cpus: "2", memory: 2g}

volumes:
  redis-data: {}
  unigrasp-data: {}
