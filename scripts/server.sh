# Sourced by the scripts that exercise a real server: start_server PORT starts `python -m app` on
# loopback, stops it on exit and returns once /readyz answers; it sets BASE, SERVER and LOG.
start_server() {
  local port="$1"
  BASE="http://127.0.0.1:${port}"
  LOG="$(mktemp)"
  GRASPSEG_PORT="$port" "${PYTHON:-.venv/bin/python}" -m app >"$LOG" 2>&1 &
  SERVER=$!
  trap 'kill "$SERVER" 2>/dev/null || true; wait "$SERVER" 2>/dev/null || true; ${EXTRA_CLEANUP:-true}' EXIT
  for _ in $(seq 1 120); do
    curl -fsS "$BASE/readyz" >/dev/null 2>&1 && return 0
    kill -0 "$SERVER" 2>/dev/null || { echo "server died:"; cat "$LOG"; exit 1; }
    sleep 0.5
  done
  echo "the server never became ready:"; cat "$LOG"; exit 1
}
