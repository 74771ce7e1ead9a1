#!/usr/bin/env bash
# Start the real server with uvicorn and exercise it with curl, as a user or a probe would.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-.venv/bin/python}"
TMP="$(mktemp -d)"
EXTRA_CLEANUP="rm -rf $TMP"
# shellcheck source=scripts/server.sh
source scripts/server.sh
start_server "${SMOKE_PORT:-8765}"

fail() { echo "FAIL: $*"; cat "$LOG"; exit 1; }
check() {  # check NAME EXPECTED_STATUS curl-args...
  local name="$1" expected="$2"; shift 2
  local status
  status=$(curl -sS -o "$TMP/body" -w '%{http_code}' "$@")
  [[ "$status" == "$expected" ]] || fail "$name: HTTP $status, expected $expected: $(head -c 300 "$TMP/body")"
  echo "ok  $name -> $status $(head -c 160 "$TMP/body" | tr -d '\n')"
}

check healthz 200 "$BASE/healthz"
check readyz 200 "$BASE/readyz"
check classes 200 "$BASE/classes"
check model 200 "$BASE/model"
check "ply with labels" 200 -F file=@examples/mug.ply -F class_id=mug "$BASE/segment"
"$PY" - "$TMP/body" <<'PYEOF' || fail "mug response"
import json, sys
body = json.load(open(sys.argv[1]))
assert body["iou"] is not None and 0 <= body["iou"]["mean"] <= 1, body["iou"]
assert len(body["labels"]) == body["num_points"] == 2048
print(f"    mug: iou {body['iou']}, graspable fraction {body['graspable_fraction']:.3f}, timings {body['timings_ms']}")
PYEOF
check "npy without labels" 200 -F file=@examples/knife.npy -F class_id=3 "$BASE/segment"
"$PY" -c "import json,sys; b=json.load(open(sys.argv[1])); assert b['iou'] is None and len(b['labels'])==b['num_points']" "$TMP/body" \
  || fail "knife response"
check "ply output" 200 -F file=@examples/mug.ply -F class_id=4 "$BASE/segment?format=ply"
head -c 3 "$TMP/body" | grep -q ply || fail "format=ply did not return a PLY"
head -c 2000 /dev/urandom > "$TMP/random.bin"
check "random bytes" 415 -F file=@"$TMP/random.bin" -F class_id=mug "$BASE/segment"
printf 'ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\nabc' \
  > "$TMP/lying.ply"
check "lying PLY header" 413 -F file=@"$TMP/lying.ply" -F class_id=mug "$BASE/segment"
check "unknown class" 422 -F file=@examples/mug.ply -F class_id=cup "$BASE/segment"
check "still ready" 200 "$BASE/readyz"
curl -fsS "$BASE/metrics" | grep -q 'graspseg_requests_total' || fail "metrics"
echo "ok  metrics"
echo "smoke: all checks passed"
