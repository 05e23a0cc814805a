#!/usr/bin/env bash
# CTest fixture of the view tests: installs the npm packages pinned by package-lock.json (`npm ci`) into the build
# tree (never into the source tree). Always exits 0; the outcome is written to DEST_DIR/STATUS ("ok" or
# "unavailable: <reason>"), which the tests read to run or to skip with that reason.
#   npm_install.sh SOURCE_DIR DEST_DIR
set -u
src="$1"; dest="$2"; status="$dest/STATUS"
mkdir -p "$dest"
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "unavailable: node/npm not on PATH (Debian: apt-get install nodejs npm)" > "$status"; cat "$status"; exit 0
fi
cp "$src/package.json" "$src/package-lock.json" "$src"/*.js "$dest/"
if [[ -f "$dest/node_modules/.pbd-installed" ]] && cmp -s "$src/package-lock.json" "$dest/node_modules/.pbd-installed"; then
  echo ok > "$status"; echo "npm packages already installed in $dest"; exit 0
fi
if (cd "$dest" && timeout 300 npm ci --no-audit --no-fund --ignore-scripts >"$dest/npm.log" 2>&1); then
  cp "$src/package-lock.json" "$dest/node_modules/.pbd-installed"
  echo ok > "$status"; echo "installed the npm packages into $dest"
else
  echo "unavailable: npm ci failed (registry unreachable?), see $dest/npm.log: $(tail -1 "$dest/npm.log")" > "$status"
  cat "$status"
fi
exit 0
