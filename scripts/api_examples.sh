#!/usr/bin/env bash
# The README's API examples: start the real server, run each curl, print it with its answer
# (long arrays cut to their first values). Paste the output into the README's API section.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-.venv/bin/python}"
# shellcheck source=scripts/server.sh
source scripts/server.sh
start_server "${EXAMPLES_PORT:-8766}"
curl -s -o /dev/null -F file=@examples/mug.ply -F class_id=mug "$BASE/segment"  # one warm-up request

shorten() {  # long number arrays to their first six values; long objects to their first fields
  "$PY" -c '
import re, sys
text = sys.stdin.read().strip()
text = re.sub(r"\[((?:-?[0-9.e]+,){6})[-0-9.e,]+\]", lambda m: "[" + m.group(1) + "…]", text)
print(text if len(text) < 900 else text[:420] + " … " + text[-420:])'
}
run() {  # run SHOWN-COMMAND curl-args...
  local shown="$1"; shift
  echo "\$ $shown"
  curl -s "$@" | shorten
}
run "curl -s localhost:8000/readyz" "$BASE/readyz"
run "curl -s -F file=@examples/mug.ply -F class_id=mug localhost:8000/segment" -F file=@examples/mug.ply -F class_id=mug "$BASE/segment"
run "curl -s -F file=@examples/mug.ply -F class_id=cup localhost:8000/segment" -F file=@examples/mug.ply -F class_id=cup "$BASE/segment"
echo "\$ curl -s -F file=@examples/mug.ply -F class_id=4 'localhost:8000/segment?format=ply' -o mug_segmented.ply"
echo "\$ graspseg-client segment examples/knife.npy --class knife --labels examples/knife_labels.txt"
"$(dirname "$PY")/graspseg-client" --url "$BASE" segment examples/knife.npy --class knife --labels examples/knife_labels.txt
echo "\$ graspseg-segment examples/mug.ply --class mug --out labels/"
"$(dirname "$PY")/graspseg-segment" examples/mug.ply --class mug --out "$(mktemp -d)" 2>/dev/null
