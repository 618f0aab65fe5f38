#!/usr/bin/env bash
# The package outside the checkout: builds the wheel, installs it into a new virtual environment (pip pulls
# torch==2.13.0, numpy and gymnasium as a user's install would), then, from a folder outside the checkout and
# with the checkout's assets/ hidden (a private mount namespace binds an empty folder over it, where the
# machine allows one), plays a policy-vs-policy bout and a Gymnasium episode. Prints the wheel's size and the
# figures it measured. Usage: bash scripts/wheel_check.sh [WORK_DIR] (default: a temporary folder, removed after).
#
# Dependencies: a fresh install of torch from PyPI needs about 10 GiB of disk while pip unpacks it (torch and its
# CUDA wheels), and a CI run out of disk fails however good the wheel is. So WHEEL_CHECK_DEPS picks:
#   fresh   pip installs the wheel with all its dependencies, as a user's `pip install` would;
#   shared  pip resolves the wheel's dependencies against PyPI (--dry-run: metadata only, nothing unpacked), installs
#           the wheel alone, and the new environment borrows those dependencies from the checkout's .venv (a .pth
#           file); the wheel's own files, assets included, still come from the new environment;
#   auto    (default) fresh when the work folder's disk has WHEEL_CHECK_FRESH_GIB (default 16) GiB free, else shared.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
if [ $# -ge 1 ]; then
  work=$1
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT   # a new venv with torch is GBs
fi
mkdir -p "$work"

echo "wheel_check: building the wheel"
bash scripts/build_wheel.sh "$work/dist"
wheel=$(ls -t "$work"/dist/ringside-*.whl | head -1)
echo "wheel_check: $(basename "$wheel"), $(du -h "$wheel" | cut -f1)"
listing=$(unzip -Z1 "$wheel")
grep -q "^ringside/assets/models/default/" <<<"$listing" || { echo "wheel_check: the wheel lacks ringside/assets/models/default" >&2; exit 1; }

deps=${WHEEL_CHECK_DEPS:-auto}
if [ "$deps" = auto ]; then
  free_gib=$(( $(df -Pk "$work" | awk 'NR==2 {print $4}') / 1024 / 1024 ))
  if [ "$free_gib" -ge "${WHEEL_CHECK_FRESH_GIB:-16}" ]; then deps=fresh; else deps=shared; fi
  echo "wheel_check: $free_gib GiB free under $work: dependencies $deps"
fi
echo "wheel_check: installing it into a new virtual environment"
rm -rf "$work/venv"
python3 -m venv "$work/venv"
pip=("$work/venv/bin/pip" install -q --disable-pip-version-check --no-cache-dir)
start=$SECONDS
case "$deps" in
  fresh)
    "${pip[@]}" "$wheel"
    echo "wheel_check: installed with its dependencies in $((SECONDS - start)) s" ;;
  shared)
    [ -x "$repo/.venv/bin/python" ] || { echo "wheel_check: shared dependencies need the checkout's .venv (bash scripts/setup.sh)" >&2; exit 1; }
    "${pip[@]}" --dry-run --ignore-installed --report "$work/resolved.json" "$wheel"
    python3 scripts/wheel_resolved.py "$work/resolved.json"
    "${pip[@]}" --no-deps "$wheel"
    site=$("$work/venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
    "$repo/.venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])' > "$site/zz_borrowed_deps.pth"
    echo "wheel_check: installed without its dependencies (borrowed from .venv) in $((SECONDS - start)) s" ;;
  *) echo "wheel_check: WHEEL_CHECK_DEPS must be auto, fresh or shared, not '$deps'" >&2; exit 1 ;;
esac

mkdir -p "$work/elsewhere"
cat > "$work/elsewhere/play.py" <<'EOF'
import os, sys, time
import gymnasium
import numpy as np
import ringside

repo = sys.argv[1]
where = str(ringside.assets_dir())
assert where.startswith(sys.prefix), f"assets from {where}, not from the installed package under {sys.prefix}"
if sys.argv[2] == "hidden":
    assert not os.path.exists(os.path.join(repo, "assets", "mocap")), "the checkout's assets are reachable"
print(f"assets: {where}")

# A policy-vs-policy bout (both fighters driven by the bundled reaction policy), 300 frames.
t = time.perf_counter()
env = ringside.Env(red="policy", blue="policy", max_frames=300)
env.reset(seed=0)
frames, hits = 0, [0, 0]
while True:
    obs, rewards, term, trunc, infos = env.step(None, None)
    frames += env.frames_per_step
    hits = [hits[i] + infos[i]["hits_landed"] for i in range(2)]
    if term or trunc:
        break
print(f"policy vs policy: {frames} frames, hits landed {hits}, {time.perf_counter() - t:.1f} s")

# A Gymnasium episode against the scripted boxer, random body actions, by the id that works in any process.
t = time.perf_counter()
e = gymnasium.make(ringside.ENV_ID, opponent="scripted", max_frames=300)
obs, info = e.reset(seed=0)
ret, steps = 0.0, 0
while True:
    obs, r, term, trunc, info = e.step(e.action_space.sample())
    ret += r
    steps += 1
    if term or trunc:
        break
print(f"gymnasium episode: {steps} steps, return {ret:.1f}, {time.perf_counter() - t:.1f} s")
EOF
cd "$work/elsewhere"
play=("$work/venv/bin/python" play.py "$repo")
if unshare -m true 2>/dev/null; then
  mkdir -p "$work/empty"
  unshare -m sh -c "mount --bind '$work/empty' '$repo/assets' && exec \"\$@\"" sh "${play[@]}" hidden
else
  echo "wheel_check: no private mount namespace here; the checkout's assets stay visible" >&2
  "${play[@]}" visible
fi
