# Multi-machine deployment of the mesocrete lab service (DESIGN §1). The commands and
# environment are those of `make run` (scripts/run.sh); tests/service/test_compose.py
# keeps the two in step. Scale the solvers with: docker compose up --scale worker=4
name: mesocrete

x-app-environment: &app-environment
  DATABASE_URL: postgresql+psycopg://mesocrete:mesocrete@postgres:5432/mesocrete
  REDIS_URL: redis://redis:6379/0
  QUEUE_NAME: mesocrete
  NUMBA_CACHE_DIR: /numba-cache
  WRITE_TOKENS: ${WRITE_TOKENS:-}

services:
  redis:
    image: redis:7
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
    # Migrations first, then the API (same commands as scripts/run.sh).
    command: ["sh", "-c", "python -m backend.migrate && exec uvicorn backend.main:app --host 0.0.0.0 --port 8000 --workers 2"]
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
    stop_grace_period: 30s

volumes:
  data:
  numba-cache:
  redis-data:
  postgres-data:
