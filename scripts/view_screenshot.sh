#!/usr/bin/env bash
# A screenshot of `ringside view`'s page taken by a real headless browser (Chromium, from Debian's packages:
# `apt-get install chromium`). Usage: bash scripts/view_screenshot.sh BOUT.npz FRAME OUT.png
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -eq 3 ] || { echo "usage: $0 BOUT.npz FRAME OUT.png" >&2; exit 2; }
command -v chromium >/dev/null || { echo "view_screenshot: needs chromium (apt-get install chromium)" >&2; exit 1; }
page=$(mktemp --suffix=.html)
trap 'rm -f "$page"' EXIT
./target/release/ringside view "$1" --out "$page"
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=990,900 \
  --screenshot="$(realpath -m "$3")" "file://$page#frame=$2" 2>/dev/null
echo "view_screenshot: $3"
