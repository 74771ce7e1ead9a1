#!/usr/bin/env bash
# Vendor three.js into app/static/vendor/three/ from the npm registry, at the pinned version, with
# its licence: the viewer page (app/static/viewer.html) loads it from the service itself, never
# from a CDN. Run once after changing THREE_VERSION (`make vendor`); the files are committed.
#
# The tarball's sha512 is checked against the registry's integrity field, pinned below. The one
# edit: OrbitControls.js imports the bare specifier 'three', which a browser resolves only through
# an import map (an inline script the page's Content-Security-Policy forbids), so it is pointed at
# the vendored module file instead.
set -euo pipefail
cd "$(dirname "$0")/.."
THREE_VERSION=0.169.0
# `npm view three@0.169.0 dist.integrity`
INTEGRITY=sha512-Ed906MA3dR4TS5riErd4QBsRGPcx+HBDX2O5yYE5GqJeFQTPU+M56Va/f/Oph9X7uZo3W3o4l2ZhBZ6f6qUv0w==
OUT=app/static/vendor/three
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
(cd "$tmp" && npm pack --silent "three@${THREE_VERSION}" >/dev/null)
tarball="$tmp/three-${THREE_VERSION}.tgz"
actual="sha512-$(openssl dgst -sha512 -binary "$tarball" | base64 -w0)"
[ "$actual" = "$INTEGRITY" ] || { echo "integrity mismatch: got $actual, pinned $INTEGRITY"; exit 1; }
tar -C "$tmp" -xzf "$tarball" package/build/three.module.min.js package/examples/jsm/controls/OrbitControls.js package/LICENSE
mkdir -p "$OUT"
cp "$tmp/package/build/three.module.min.js" "$OUT/"
sed "s#from 'three';#from './three.module.min.js';#" "$tmp/package/examples/jsm/controls/OrbitControls.js" >"$OUT/OrbitControls.js"
cp "$tmp/package/LICENSE" "$OUT/LICENSE"
printf 'three.js %s from the npm registry (%s), MIT licence (LICENSE).\nVendored by scripts/vendor_three.sh.\n' "$THREE_VERSION" "$INTEGRITY" >"$OUT/VERSION"
grep -q "from './three.module.min.js'" "$OUT/OrbitControls.js"
echo "vendored three.js $THREE_VERSION into $OUT"
