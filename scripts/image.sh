#!/usr/bin/env bash
# Build the service image from the Dockerfile and prove it works: it starts with the image's own
# command as a non-root user, becomes ready, answers /segment for the examples, and its
# HEALTHCHECK command succeeds. Prints the build time, the image size and each check.
#
#   scripts/image.sh            # `make image`
#   IMAGE=graspseg:test PORT=18080 scripts/image.sh
#
# Uses docker where a daemon answers, else buildah (installed with apt when missing; as root,
# chroot isolation, no daemon). When the Dockerfile's base cannot be pulled (no registry
# reachable), it is made locally with debootstrap from Debian's mirror. pip inside the build
# gets the host's CA bundle and CPU wheel folder (pip's `cert` and `find-links` settings), so
# the image installs the CPU build of torch, not the CUDA one.
set -euo pipefail
cd "$(dirname "$0")/.."

VERSION=$(python3 -c 'import json; print(json.load(open("weights/graspseg_dgcnn.json"))["version"])')
IMAGE=${IMAGE:-localhost/graspseg:${VERSION}}
PORT=${PORT:-18080}
BASE=$(sed -n 's/^FROM \([^ ]*\).*/\1/p' Dockerfile | head -1)
pip_setting() { python3 -m pip config get "global.$1" 2>/dev/null || printenv "PIP_$(echo "$1" | tr a-z- A-Z_)" || true; }
CERT=$(pip_setting cert)
WHEELS=$(pip_setting find-links)

step() { printf '\n== %s\n' "$*"; }

if command -v docker >/dev/null && docker info >/dev/null 2>&1; then
  TOOL=docker
else
  TOOL=buildah
  if ! command -v buildah >/dev/null; then
    step "installing buildah and debootstrap (apt)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq buildah debootstrap >/dev/null
  fi
fi

build_args=()
volumes=()
if [ -n "$CERT" ] && [ -f "$CERT" ]; then
  build_args+=(--build-arg PIP_CERT=/run/pip/cert.pem)
  volumes+=(-v "$CERT:/run/pip/cert.pem:ro")
fi
if [ -n "$WHEELS" ] && [ -d "$WHEELS" ]; then
  build_args+=(--build-arg PIP_FIND_LINKS=/run/pip/wheels)
  volumes+=(-v "$WHEELS:/run/pip/wheels:ro")
fi
[ -n "${PIP_EXTRA_INDEX_URL:-}" ] && build_args+=(--build-arg "PIP_EXTRA_INDEX_URL=$PIP_EXTRA_INDEX_URL")

local_base() {
  # debian:bookworm-slim is Debian's minbase bookworm with docs trimmed: debootstrap gives the same.
  step "making $BASE locally with debootstrap (no registry reachable)"
  local root
  root=$(mktemp -d)
  debootstrap --variant=minbase bookworm "$root" http://deb.debian.org/debian >/dev/null
  rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/*
  local ctr
  ctr=$(buildah from scratch)
  tar -C "$root" -c . | tar -C "$(buildah mount "$ctr")" -x
  buildah umount "$ctr" >/dev/null
  buildah config --cmd /bin/bash "$ctr"
  buildah commit -q "$ctr" "$BASE" >/dev/null
  buildah rm "$ctr" >/dev/null
  rm -rf "$root"
}

started=$(date +%s)
if [ "$TOOL" = docker ]; then
  step "building $IMAGE with docker"
  [ ${#volumes[@]} -gt 0 ] && echo "note: docker build cannot mount the host's pip folders; pass PIP_EXTRA_INDEX_URL for the CPU wheel"
  docker build -t "$IMAGE" "${build_args[@]/\/run\/pip\/*/}" .
else
  if ! buildah inspect --type image "$BASE" >/dev/null 2>&1; then
    buildah pull -q "$BASE" >/dev/null 2>&1 || local_base
  fi
  step "building $IMAGE with buildah"
  BUILD_LOG=$(mktemp)
  if ! buildah bud --isolation chroot --network host --format docker --pull=false --layers \
    "${volumes[@]}" "${build_args[@]}" -t "$IMAGE" . >"$BUILD_LOG" 2>&1; then
    tail -40 "$BUILD_LOG"; echo "the build failed (whole log: $BUILD_LOG)"; exit 1
  fi
  grep -E '^(STEP|COMMIT)' "$BUILD_LOG" || true
fi
echo "build: $(( $(date +%s) - started )) s"

if [ "$TOOL" = docker ]; then
  size=$(docker image inspect -f '{{.Size}}' "$IMAGE")
else
  size=$(buildah images --noheading --format '{{.Size}}' "$IMAGE" | head -1)
fi
echo "image: $IMAGE, size: $(python3 -c "import sys; s=sys.argv[1]; print(f'{int(s)/1e6:.0f} MB' if s.isdigit() else s)" "$size")"

step "running the image's own command on 127.0.0.1:$PORT"
LOG=$(mktemp)
if [ "$TOOL" = docker ]; then
  CTR=$(docker run -d -p "127.0.0.1:$PORT:8000" "$IMAGE")
  stop() { docker rm -f "$CTR" >/dev/null 2>&1 || true; }
  in_image() { docker exec "$CTR" "$@"; }
  uid_of_server() { docker exec "$CTR" sh -c 'stat -c %u /proc/1'; }
else
  CTR=$(buildah from --pull=false "$IMAGE")
  buildah config --env "GRASPSEG_PORT=$PORT" "$CTR"
  # the image's CMD, as `docker run` would run it, under the image's USER
  mapfile -t CMD < <(buildah inspect --type image "$IMAGE" | python3 -c 'import json,sys; print("\n".join(json.load(sys.stdin)["OCIv1"]["config"]["Cmd"]))')
  buildah run --isolation chroot --network host "$CTR" -- "${CMD[@]}" >"$LOG" 2>&1 &
  RUNNER=$!
  stop() { pkill -TERM -f "python -m app" -U 10001 2>/dev/null || true; wait "$RUNNER" 2>/dev/null || true; buildah rm "$CTR" >/dev/null 2>&1 || true; }
  in_image() { buildah run --isolation chroot --network host "$CTR" -- "$@"; }
  uid_of_server() { ps -o uid= -p "$(pgrep -f "python -m app" -U 10001 | head -1)" | tr -d ' '; }
fi
trap stop EXIT

ready=""
t0=$(date +%s.%N)
for _ in $(seq 1 240); do
  if curl -fsS "http://127.0.0.1:$PORT/readyz" >/dev/null 2>&1; then ready=yes; break; fi
  sleep 0.5
done
[ -n "$ready" ] || { echo "the image never became ready:"; cat "$LOG"; exit 1; }
printf 'ready after %.1f s: ' "$(echo "$(date +%s.%N) - $t0" | bc)"
curl -fsS "http://127.0.0.1:$PORT/readyz"; echo

uid=$(uid_of_server)
echo "server runs as uid $uid"
[ "$uid" != 0 ] || { echo "the server runs as root"; exit 1; }

step "POST /segment"
curl -fsS -F class_id=mug -F file=@examples/mug.ply "http://127.0.0.1:$PORT/segment" \
  | python3 -c 'import json,sys; a=json.load(sys.stdin); print(a["class_name"], a["num_points"], "points, graspable", round(a["graspable_fraction"], 3), "model", a["model"], "timings_ms", a["timings_ms"])'
curl -fsS -F class_id=knife -F file=@examples/knife.npy -F labels=@examples/knife_labels.txt "http://127.0.0.1:$PORT/segment" \
  | python3 -c 'import json,sys; a=json.load(sys.stdin); print("knife with its labels: iou", a["iou"])'

step "HEALTHCHECK"
if [ "$TOOL" = docker ]; then
  hc=$(docker inspect -f '{{json .Config.Healthcheck.Test}}' "$IMAGE")
else
  hc=$(buildah inspect --type image "$IMAGE" | python3 -c 'import json,sys; print(json.dumps(json.load(sys.stdin)["Docker"]["config"]["Healthcheck"]["Test"]))')
fi
mapfile -t HC < <(python3 -c 'import json,sys; t=json.loads(sys.argv[1]); print("\n".join(t[1:] if t[0]=="CMD" else ["sh","-c",t[1]]))' "$hc")
in_image env "GRASPSEG_PORT=$PORT" "${HC[@]}" && echo "healthcheck: exit 0"
echo "image checks passed"
