#!/usr/bin/env bash
# `make run`: apply the archive's migrations, find or start Redis, then serve the API and
# UI with uvicorn on http://127.0.0.1:8000 and start $WORKERS RQ workers under a supervisor
# that restarts a worker that dies (with a back-off, saying so here). Ctrl-C stops all:
# the workers' work-horses too, and a run that was running goes back to the queue.
#
# Environment (all optional): WORKERS (1), API_PROCESSES (uvicorn processes, 1; 2 for many concurrent clients), HOST (127.0.0.1), PORT (8000), DATABASE_URL
# (SQLite file data/mesocrete.db), REDIS_URL (else 127.0.0.1:6379 if it answers, else a
# private redis-server on 127.0.0.1:$PRIVATE_REDIS_PORT), NUMBA_CACHE_DIR, NUMBA_NUM_THREADS
# (default: CPU count / WORKERS), plus every Settings field of backend/core/config.py.
# docker-compose.yml runs the same three commands (tests/service/test_compose.py checks it):
MIGRATE_CMD="python -m backend.migrate"
# uvicorn keeps an idle connection 75 s (its default, 5 s, is httpx's and requests' own
# keep-alive expiry: a client reusing a connection as the server closes it gets "Server
# disconnected without sending a response").
API_CMD="uvicorn backend.main:app --timeout-keep-alive 75"
WORKER_CMD="python -m worker"

set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$PWD"
BIN="$ROOT/.venv/bin"
WORKERS="${WORKERS:-1}"
API_PROCESSES="${API_PROCESSES:-${WEB_CONCURRENCY:-1}}"
HOST="${HOST:-127.0.0.1}"
PORT="${PORT:-8000}"
PRIVATE_REDIS_PORT="${PRIVATE_REDIS_PORT:-6390}"

[[ "$WORKERS" =~ ^[0-9]+$ ]] || { echo "WORKERS must be a number, got '$WORKERS'" >&2; exit 2; }
[[ "$API_PROCESSES" =~ ^[1-9][0-9]*$ ]] || { echo "API_PROCESSES must be a positive number, got '$API_PROCESSES'" >&2; exit 2; }
mkdir -p "$ROOT/data"
export DATABASE_URL="${DATABASE_URL:-sqlite:///$ROOT/data/mesocrete.db}"
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$ROOT/data/numba-cache}"
export BIND_HOST="$HOST"   # anonymous reading is allowed by default only on loopback
if [ -z "${NUMBA_NUM_THREADS:-}" ] && [ "$WORKERS" -gt 0 ]; then
  cpus="$(nproc 2>/dev/null || echo 1)"
  threads=$(( cpus / WORKERS )); [ "$threads" -ge 1 ] || threads=1
  export NUMBA_NUM_THREADS="$threads"   # workers x threads <= cores (results do not depend on it)
fi
export PATH="$BIN:$PATH"

pids=()
stop_all() {
  trap - INT TERM EXIT
  echo; echo "stopping ..."
  # The worker supervisor stops its workers (warm, then cold after 2 s: a running run is
  # re-queued) within about 15 s; uvicorn and Redis stop at the first TERM.
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for _ in $(seq 1 60); do
    alive=0; for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break; sleep 0.25
  done
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  sleep 1
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap stop_all INT TERM EXIT

answers() { (exec 3<>"/dev/tcp/$1/$2") 2>/dev/null; }

if [ -n "${REDIS_URL:-}" ]; then
  echo "Redis: REDIS_URL=$REDIS_URL"
elif answers 127.0.0.1 6379; then
  export REDIS_URL="redis://127.0.0.1:6379/0"
  echo "Redis: the server on 127.0.0.1:6379"
else
  if ! command -v redis-server >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
      echo "Redis: installing Debian's redis-server package ..."
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq redis-server >/dev/null
    else
      echo "No Redis is reachable on 127.0.0.1:6379 and redis-server is not installed." >&2
      echo "Install it (Debian/Ubuntu: sudo apt-get install redis-server; macOS: brew install redis)," >&2
      echo "or point REDIS_URL at a running server, then run 'make run' again." >&2
      exit 1
    fi
  fi
  mkdir -p "$ROOT/data/redis"
  redis-server --bind 127.0.0.1 --port "$PRIVATE_REDIS_PORT" --dir "$ROOT/data/redis" \
    --appendonly yes --maxmemory-policy noeviction --save "" --daemonize no \
    --logfile "$ROOT/data/redis/redis.log" &
  pids+=($!)
  for _ in $(seq 1 40); do answers 127.0.0.1 "$PRIVATE_REDIS_PORT" && break; sleep 0.25; done
  answers 127.0.0.1 "$PRIVATE_REDIS_PORT" || { echo "private redis-server did not start (see data/redis/redis.log)" >&2; exit 1; }
  export REDIS_URL="redis://127.0.0.1:$PRIVATE_REDIS_PORT/0"
  echo "Redis: private redis-server on 127.0.0.1:$PRIVATE_REDIS_PORT (data/redis)"
fi

echo "Archive: ${DATABASE_URL%%\?*}"
$MIGRATE_CMD

if [ "$WORKERS" -gt 0 ]; then
  $WORKER_CMD --workers "$WORKERS" &
  pids+=($!)
fi
# The handlers are CPU-bound Python: a second process halves GET latency under load, but on
# SQLite the processes' writers then wait in SQLite's busy handler (POST p99 1 s instead of
# 0.3 s at 50 clients; docs/BENCHMARKS.md), so one is the default for the SQLite archive.
$API_CMD --host "$HOST" --port "$PORT" --workers "$API_PROCESSES" &
pids+=($!)
echo "mesocrete: http://$HOST:$PORT (API /api, docs /docs), $WORKERS worker(s); Ctrl-C stops all"

# Stop everything as soon as any part exits (or on Ctrl-C, through the trap).
set +e
wait -n
status=$?
echo "a service exited (status $status)" >&2
exit "$status"
