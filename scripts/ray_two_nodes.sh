#!/usr/bin/env bash
# RLlib self-play across a real two-node Ray cluster on this one machine, the multi-node recipe of
# docs/scale-out.md run as written: each node is its own `ray start`, with its own Python environment,
# working folder and temporary folder, on loopback only.
#   head node    the checkout's .venv with .venv/rllib (scripts/setup_rllib.sh), resource ringside_head;
#   worker node  a new venv outside the checkout holding only the ringside wheel, ray[rllib] (the head's Ray
#                version) and their dependencies; torch, and only torch with what it needs, borrowed from the
#                checkout's .venv (scripts/borrow_torch.py: links and a .pth, no second 2.7 GB download);
#                started from a folder outside the checkout, from an empty environment, with the checkout's
#                assets/ hidden (a private mount namespace binds an empty folder over it, where the machine
#                allows one); resource ringside_worker.
# Then examples/rllib_selfplay.py --address HEAD pins every env runner to the worker node, checks inside
# each runner that it imported ringside and found the assets in the worker's venv, trains self-play,
# measures sampling there and, in turns, with the runners on the head node, saves a checkpoint and evaluates
# it; then the single agent in physics dynamic, saved and evaluated. Both nodes are stopped on exit, failure
# included.
#
# Usage: bash scripts/ray_two_nodes.sh [--smoke] [EXTRA ARGS FOR THE SELF-PLAY RUN...]
#   --smoke  one short iteration on 2 env runners (CI); default: 4 iterations of 2000 env steps.
# Environment: RAY_TWO_NODES_DIR (work folder, kept; default a temporary one, removed), RAY_TWO_NODES_PORT
# (the head's GCS port, default 6390; the head takes the next 6 ports and PORT+100..199 for its workers, the
# worker node PORT+11..16 and PORT+200..299). Ray binds its ports on every interface: on a shared network,
# firewall them.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
start=$SECONDS
mode=full
if [ "${1:-}" = --smoke ]; then mode=smoke; shift; fi

if [ -n "${RAY_TWO_NODES_DIR:-}" ]; then
  work=$(realpath -m "$RAY_TWO_NODES_DIR"); keep=1
else
  work=$(mktemp -d); keep=0
fi
case "$work/" in
  "$repo"/*) echo "ray_two_nodes: RAY_TWO_NODES_DIR=$work is inside the checkout; the worker node must be outside it" >&2
             exit 2 ;;
esac
mkdir -p "$work"
port=${RAY_TWO_NODES_PORT:-6390}
# Two loopback addresses, one a node. Ray replaces 127.0.0.1 (and localhost) by the host's routable address;
# any other address of 127.0.0.0/8 it keeps, and Linux answers on all of them without configuration.
head_ip=127.0.0.2
worker_ip=127.0.0.3
runners=2

stop_nodes() {
  # Only this cluster's processes: each carries its node's temporary folder on its command line.
  local pattern="$work/(head|worker)-tmp"
  pkill -TERM -f -- "$pattern" 2>/dev/null || true
  for _ in $(seq 20); do pgrep -f -- "$pattern" >/dev/null || break; sleep 0.5; done
  pkill -KILL -f -- "$pattern" 2>/dev/null || true
}
cleanup() {
  local rc=$?
  stop_nodes
  [ "$rc" -eq 0 ] || { echo "ray_two_nodes: FAILED (exit $rc); node logs: $work/{head,worker}-tmp/session_latest/logs" >&2; keep=1; }
  [ "$keep" = 1 ] || rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT

bash scripts/setup_rllib.sh >/dev/null
head_py=("$repo/.venv/bin/python")
head_env=(env PYTHONPATH="$repo/.venv/rllib" RAY_USAGE_STATS_ENABLED=0)
ray_version=$("${head_env[@]}" "${head_py[@]}" -c 'import ray; print(ray.__version__)')

echo "ray_two_nodes: building the wheel"
wheel=$(bash scripts/build_wheel.sh "$work/dist")
echo "ray_two_nodes: $(basename "$wheel")"

venv=$work/worker-venv
if ! "$venv/bin/python" -c "import ray, ringside; assert ray.__version__ == '$ray_version'" 2>/dev/null; then
  echo "ray_two_nodes: the worker node's venv: the wheel, ray[rllib]==$ray_version"
  rm -rf "$venv"
  python3 -m venv "$venv"
  t=$SECONDS
  # ringside's own dependencies but torch (numpy, gymnasium, pettingzoo) come with ray[rllib] and the
  # wheel's pettingzoo extra; torch is borrowed below.
  "$venv/bin/pip" install -q --disable-pip-version-check "ray[rllib]==$ray_version" "pettingzoo>=1.24"
  echo "ray_two_nodes: ray[rllib] installed in $((SECONDS - t)) s"
fi
"$venv/bin/pip" install -q --disable-pip-version-check --no-deps --force-reinstall "$wheel"
site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
"${head_py[@]}" scripts/borrow_torch.py "$work/borrowed-torch" "$site"

stop_nodes   # a cluster a killed run left behind in this work folder
# Ray's token authentication (on by default in this Ray): one token, made here, that the head node, the
# worker node and the driver all read, as a real cluster's nodes share one.
rm -rf "$work/auth-home" && mkdir -p "$work/auth-home"
HOME="$work/auth-home" "${head_env[@]}" "${head_py[@]}" "$repo/.venv/rllib/bin/ray" get-auth-token --generate >"$work/auth-token.log" 2>&1 \
  || { cat "$work/auth-token.log" >&2; exit 1; }
auth=(RAY_AUTH_MODE=token RAY_AUTH_TOKEN_PATH="$work/auth-home/.ray/auth_token")
head_env+=("${auth[@]}")
echo "ray_two_nodes: head node on $head_ip:$port"
# Every port is named: two raylets on one host must not meet on a default one.
"${head_env[@]}" "${head_py[@]}" "$repo/.venv/rllib/bin/ray" start --head --disable-usage-stats \
  --node-ip-address="$head_ip" --port="$port" --num-cpus="$runners" --resources="{\"ringside_head\": $runners}" \
  --include-dashboard=false --temp-dir="$work/head-tmp" \
  --node-manager-port=$((port + 1)) --object-manager-port=$((port + 2)) \
  --dashboard-agent-listen-port=$((port + 3)) --dashboard-agent-grpc-port=$((port + 4)) \
  --runtime-env-agent-port=$((port + 5)) --metrics-export-port=$((port + 6)) \
  --min-worker-port=$((port + 100)) --max-worker-port=$((port + 199)) >"$work/head-start.log" 2>&1 \
  || { cat "$work/head-start.log" >&2; exit 1; }

mkdir -p "$work/worker-home" "$work/empty"
worker_start=("$venv/bin/ray" start --address="$head_ip:$port" --disable-usage-stats
  --node-ip-address="$worker_ip" --num-cpus="$runners" --resources="{\"ringside_worker\": $runners}"
  --temp-dir="$work/worker-tmp"
  --node-manager-port=$((port + 11)) --object-manager-port=$((port + 12))
  --dashboard-agent-listen-port=$((port + 13)) --dashboard-agent-grpc-port=$((port + 14))
  --runtime-env-agent-port=$((port + 15)) --metrics-export-port=$((port + 16))
  --min-worker-port=$((port + 200)) --max-worker-port=$((port + 299)))
# A fresh environment: nothing of the head's (PYTHONPATH, the checkout's venv) leaks into the worker node.
worker_env=(env -i HOME="$HOME" PATH="$venv/bin:/usr/local/bin:/usr/bin:/bin" RAY_USAGE_STATS_ENABLED=0 "${auth[@]}")
cd "$work/worker-home"
if unshare -m true 2>/dev/null; then
  echo "ray_two_nodes: worker node from $work/worker-home, the checkout's assets hidden"
  "${worker_env[@]}" unshare -m sh -c "mount --bind '$work/empty' '$repo/assets' && exec \"\$@\"" sh \
    "${worker_start[@]}" >"$work/worker-start.log" 2>&1 || { cat "$work/worker-start.log" >&2; exit 1; }
  expect_hidden=1
else
  echo "ray_two_nodes: no private mount namespace here; the checkout's assets stay visible to the worker node" >&2
  "${worker_env[@]}" "${worker_start[@]}" >"$work/worker-start.log" 2>&1 || { cat "$work/worker-start.log" >&2; exit 1; }
  expect_hidden=0
fi
cd "$repo"

if [ "$mode" = smoke ]; then
  sizes=(--iterations 1 --batch 400 --minibatch 200 --epochs 1 --bout-frames 100 --sample-steps 400 --eval-bouts 1)
  single=(--iterations 1 --batch 200 --minibatch 100 --epochs 1 --bout-frames 100 --sample-steps 200 --eval-bouts 1
    --envs-per-runner 2)
else
  sizes=(--iterations 4 --batch 2000 --minibatch 500 --epochs 4 --bout-frames 300 --sample-steps 8000 --eval-bouts 4)
  single=(--iterations 2 --batch 4000 --minibatch 1000 --epochs 4 --bout-frames 300 --sample-steps 8000 --eval-bouts 4
    --envs-per-runner 8)
fi
example=("${head_env[@]}" "${head_py[@]}" examples/rllib_selfplay.py --address "$head_ip:$port" --env-runners "$runners"
  --runner-resource ringside_worker --expect-package-under "$venv")
quiet() { grep -v -E "DeprecationWarning|gputil|core_worker.cc|new API stack|^\s*$"; }
echo "ray_two_nodes: self-play, $runners env runners on the worker node, then on the head node (sampling only)"
"${example[@]}" --compare-on ringside_head "${sizes[@]}" --checkpoint "$work/checkpoint" --json "$work/selfplay.json" \
  "$@" 2>&1 | quiet
# The Gymnasium id path: each runner's gymnasium.make resolves "ringside:..." in a fresh worker process, here on
# the simulated bodies, with the native vector env inside each runner.
echo "ray_two_nodes: single agent, physics dynamic, the native vector env in each of $runners env runners on the worker node"
"${example[@]}" --single-agent --physics dynamic "${single[@]}" --checkpoint "$work/checkpoint_single" \
  --json "$work/single.json" 2>&1 | quiet

# A path valid only on the head node: the checkout's bundled policy, which the worker node cannot see. The run
# must fail, and its error must name the worker node and the path.
if [ "$expect_hidden" = 1 ]; then
  echo "ray_two_nodes: a model path only the head node has (this run must fail on the worker node)"
  if "${example[@]}" --action-mode residual --policy-model "$repo/assets/models/default" --iterations 1 \
      --batch 200 --minibatch 100 --epochs 1 --bout-frames 100 --sample-steps 200 \
      >"$work/head_only_path.log" 2>&1; then
    echo "ray_two_nodes: a run with a model path hidden from the worker node succeeded" >&2; exit 1
  fi
  refusal=$(grep -o "the env cannot be built where the env runners go: ringside env on node $worker_ip [^)]*): [^(]*" \
    "$work/head_only_path.log" | head -1)
  [ -n "$refusal" ] || { tail -30 "$work/head_only_path.log" >&2; echo "ray_two_nodes: no error naming the worker node" >&2; exit 1; }
  echo "ray_two_nodes: refused as it should be: $refusal"
fi

# The runners' own view, from the figures files: the worker node, and nothing from the checkout.
"${head_py[@]}" scripts/ray_two_nodes_check.py "$venv" "$repo" "$expect_hidden" "$work/selfplay.json" "$work/single.json"
echo "ray_two_nodes: passed in $((SECONDS - start)) s"
