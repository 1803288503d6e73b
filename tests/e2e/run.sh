#!/usr/bin/env bash
# End-to-end test of `aomap serve`: builds the release binary, starts the server on a free
# port, drives the page in headless Chromium (tests/e2e/e2e.mjs) and stops the server, also
# when the test fails. Screenshots and downloads go to target/e2e/.
#
#   bash tests/e2e/run.sh                    run the test
#   bash tests/e2e/run.sh --docs-screenshot  also write docs/serve.png
#
# Installs Chromium with apt (Debian's `chromium` package) when it is missing, and the pinned
# playwright-core with `npm ci`. No browser is downloaded by npm.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
ART="$ROOT/target/e2e"
rm -rf "$ART"
mkdir -p "$ART"

DOCS=""
for arg in "$@"; do
  case "$arg" in
    --docs-screenshot) DOCS="$ROOT/docs/serve.png" ;;
    *) echo "usage: $0 [--docs-screenshot]" >&2; exit 2 ;;
  esac
done

if ! command -v chromium >/dev/null 2>&1; then
  echo "e2e: installing chromium with apt"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
fi
CHROMIUM="$(command -v chromium)"

echo "e2e: npm ci"
(cd tests/e2e && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --silent)

echo "e2e: building the release binary"
cargo build --release --quiet -p aomap-cli
AOMAP="$ROOT/target/release/aomap"
if "$AOMAP" --help 2>/dev/null | grep -qE '^[[:space:]]+serve([[:space:]]|$)'; then
  SERVE=("$AOMAP" serve)
else
  # Until the command line has its `serve` subcommand, the library's example binary runs the
  # same server with the same options.
  echo "e2e: 'aomap serve' is not available; using the aomap-server example binary"
  cargo build --release --quiet -p aomap-server --example serve
  SERVE=("$ROOT/target/release/examples/serve")
fi

PORT="$(node -e 'const s=require("net").createServer();s.listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close()})')"
SERVER_PID=""
cleanup() {
  if [ -n "$SERVER_PID" ] && kill -0 "$SERVER_PID" 2>/dev/null; then
    kill "$SERVER_PID" 2>/dev/null || true
    for _ in $(seq 50); do
      kill -0 "$SERVER_PID" 2>/dev/null || break
      sleep 0.1
    done
    kill -9 "$SERVER_PID" 2>/dev/null || true
    wait "$SERVER_PID" 2>/dev/null || true
  fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

"${SERVE[@]}" --port "$PORT" >"$ART/server.log" 2>&1 &
SERVER_PID=$!
URL="http://127.0.0.1:$PORT/"
for _ in $(seq 100); do
  if node -e 'fetch(process.argv[1]).then(r=>process.exit(r.ok?0:1),()=>process.exit(1))' "${URL}api/info"; then
    break
  fi
  if ! kill -0 "$SERVER_PID" 2>/dev/null; then
    echo "e2e: the server exited:" >&2
    cat "$ART/server.log" >&2
    exit 1
  fi
  sleep 0.1
done
echo "e2e: server at $URL"

AOMAP_URL="$URL" AOMAP_BIN="$AOMAP" CHROMIUM="$CHROMIUM" SAMPLE="$ROOT/examples/bricks_normal.png" \
  ARTEFACTS="$ART" DOCS_SCREENSHOT="$DOCS" \
  timeout 240 node tests/e2e/e2e.mjs
if [ -n "$DOCS" ] && python3 -c 'import PIL' 2>/dev/null; then
  # A 256-colour palette keeps the documentation screenshot small.
  python3 -c 'import sys; from PIL import Image; Image.open(sys.argv[1]).convert("RGB").quantize(256, dither=Image.Dither.NONE).save(sys.argv[1], optimize=True)' "$DOCS"
fi
echo "e2e: screenshots in $ART"
