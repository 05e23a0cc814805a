#!/usr/bin/env bash
# CTest fixture of the MCAP conformance test: installs the pinned npm packages of package.json into the build
# tree (never into the source tree). Always exits 0; the outcome is written to STATUS_FILE ("ok" or
# "unavailable: <reason>"), which the test reads to run or to skip with that reason.
#   npm_install.sh SOURCE_DIR DEST_DIR
set -u
src="$1"; dest="$2"; status="$dest/STATUS"
mkdir -p "$dest"
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "unavailable: node/npm not on PATH (Debian: apt-get install nodejs npm)" > "$status"; cat "$status"; exit 0
fi
cp "$src/package.json" "$src"/*.js "$dest/"
if [[ -f "$dest/node_modules/.pbd-installed" ]] && cmp -s "$src/package.json" "$dest/node_modules/.pbd-installed"; then
  echo ok > "$status"; echo "npm packages already installed in $dest"; exit 0
fi
if (cd "$dest" && timeout 300 npm install --no-audit --no-fund --ignore-scripts --no-package-lock >"$dest/npm.log" 2>&1); then
  cp "$src/package.json" "$dest/node_modules/.pbd-installed"
  echo ok > "$status"; echo "installed the npm packages into $dest"
else
  echo "unavailable: npm install failed (registry unreachable?), see $dest/npm.log: $(tail -1 "$dest/npm.log")" > "$status"
  cat "$status"
fi
exit 0
