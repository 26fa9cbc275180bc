#!/usr/bin/env bash
# Rebuild the viewer's vendored three.js bundle (pipelines/viewer/assets/three.min.js) and its
# licence from the npm registry. Needs node and npm; `make test` and the viewer do not: the
# bundle is committed. Versions are pinned, so a rerun gives the same file.
set -euo pipefail
THREE_VERSION=0.187.0
ESBUILD_VERSION=0.28.2
ASSETS="$(cd "$(dirname "$0")/.." && pwd)/pipelines/viewer/assets"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
npm init -y >/dev/null
npm install --no-audit --no-fund --silent "three@$THREE_VERSION" "esbuild@$ESBUILD_VERSION"
cp "$ASSETS/three_entry.js" entry.js
npx esbuild entry.js --bundle --minify --format=iife --global-name=THREE --legal-comments=none \
  --target=es2020 --outfile="$ASSETS/three.min.js"
{ echo "three.js $THREE_VERSION (npm package three), bundled into three.min.js by scripts/build_viewer_assets.sh"; echo; cat node_modules/three/LICENSE; } > "$ASSETS/LICENSE-three.txt"
echo "wrote $ASSETS/three.min.js ($(wc -c < "$ASSETS/three.min.js") bytes)"
