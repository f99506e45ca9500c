# Multi-machine deployment of the mesocrete lab service (DESIGN §1). The commands and
# environment are those of `make run` (scripts/run.sh); tests/service/test_compose.py
# keeps the two in step. Scale the solvers with: docker compose up --scale worker=4
name: mesocrete

x-app-environment: &app-environment
  DATABASE_URL: postgresql+psycopg://mesocrete:mesocrete@postgres:5432/mesocrete
  REDIS_URL: redis://redis:6379/0
  QUEUE_NAME: mesocrete
  NUMBA_CACHE_DIR: /numba-cache
  # Serves every interface: reading needs a token once one exists (ANONYMOUS_READ=yes to
  # open it). Tokens: docker compose exec backend python -m backend token create --scope admin NAME
  BIND_HOST: 0.0.0.0
  ANONYMOUS_READ: ${ANONYMOUS_READ:-auto}

services:
  redis:
    image: redis:7
    restart: unless-stopped
    command: ["redis-server", "--appendonly", "yes", "--maxmemory-policy", "noeviction"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20

  postgres:
    image: postgres:16
    restart: unless-stopped
    environment:
      POSTGRES_USER: mesocrete
      POSTGRES_PASSWORD: mesocrete
      POSTGRES_DB: mesocrete
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U mesocrete -d mesocrete"]
      interval: 5s
      timeout: 3s
      retries: 20

  backend:
    build: .
    restart: unless-stopped
    # Migrations first, then the API (same commands as scripts/run.sh).
    command: ["sh", "-c", "python -m backend.migrate && exec uvicorn backend.main:app --timeout-keep-alive 75 --host 0.0.0.0 --port 8000 --workers 2"]
    environment: *app-environment
    ports:
      - "8000:8000"
    volumes:
      - data:/app/data
      - numba-cache:/numba-cache
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health')"]
      interval: 10s
      timeout: 5s
      retries: 30

  worker:
    build: .
    # One worker per container; the restart policy is its supervisor (`make run` has
    # worker/supervision.py instead).
    restart: unless-stopped
    command: ["python", "-m", "worker"]
    environment: *app-environment
    volumes:
      - data:/app/data
      - numba-cache:/numba-cache
    depends_on:
      backend:
        condition: service_healthy    # the backend has applied the migrations
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-m", "worker", "--healthcheck"]
      interval: 15s
      timeout: 10s
      retries: 5
      start_period: 120s    # compiling or loading the numba kernels
    stop_grace_period: 30s

volumes:
  data:
  numba-cache:
  redis-data:
  postgres-data:
