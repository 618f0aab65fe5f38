#!/usr/bin/env bash
# Trains the `paper` preset (the spec's network sizes) within a fixed wall-clock budget on a CUDA GPU, then
# measures it under the selection protocol: the one prepared script for the day a GPU is at hand.
#
#   bash scripts/train_paper_gpu.sh                      # BUDGET_S=540 (9 minutes of training), DEVICE=cuda
#   BUDGET_S=0 OUT=out/paper_gpu bash scripts/train_paper_gpu.sh   # only the figures of a trained run
#   BUDGET_S=300 DEVICE=cpu EVAL_EVERY=1 DATA=out/sparring8 SKIP_FIGURES=1 OUT=out/paper_smoke \
#     bash scripts/train_paper_gpu.sh     # a smoke run on the CPU (8 bouts: `ringside synth --bouts 8 ...`)
#
# Stages, each under `timeout` so that the budget holds whatever the GPU's pace: the sparring set ($DATA, made
# when missing), the VQ-VAE (a share VQ_SHARE of the budget, default 0.25) and stage 2 with the default
# model's flags (--ring --history-noise 0.05 --decode-samples) for the rest. Each stage saves a checkpoint
# every EVAL_EVERY steps with atomic writes, so what the budget cuts off is only the steps after the last one;
# running the same command again continues both stages from there (with a fresh budget). Then, on the CPU
# machine or here: `scripts/select_checkpoint.py` (validation seeds 1000-1019) puts the new model beside the
# default, and the held-out FIDs beside the default's regression baseline ($BASELINE) are in $OUT/figures.md.
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=${OUT:-out/paper_gpu}
DATA=${DATA:-out/sparring40}
BUDGET_S=${BUDGET_S:-540}
VQ_SHARE=${VQ_SHARE:-0.25}
DEVICE=${DEVICE:-cuda}
EVAL_EVERY=${EVAL_EVERY:-200}
THREADS=${THREADS:-8}
SEED=${SEED:-0}
# A cap well past what the budget allows: the budget, not the step count, ends each stage.
MAX_STEPS=${MAX_STEPS:-200000}
SKIP_FIGURES=${SKIP_FIGURES:-0}
# Frames of the evaluation's long-term run (spec §6).
LONG_FRAMES=${LONG_FRAMES:-1800}
# The validation bouts of the selection protocol.
SELECT_SEEDS=${SELECT_SEEDS:-1000-1019}
SELECT_FRAMES=${SELECT_FRAMES:-1800}
# The regression baseline whose FIDs are measured beside the new model's: the default's (a reference point; a
# baseline of the paper preset's own would need its own run in the budget).
BASELINE=${BASELINE:-checkpoints/regression_baseline_ss}

[ -x target/release/ringside ] || cargo build --release -q
RS=./target/release/ringside
mkdir -p "$OUT"
if [ ! -f "$DATA/manifest.json" ]; then
  echo "== sparring set: 40 bouts of 60 s -> $DATA"
  $RS synth --bouts 40 --seconds 60 --seed 0 --out "$DATA"
fi

vq_s=$(python3 -c "import sys; b = float(sys.argv[1]); print(max(1, int(b * float(sys.argv[2]))) if b > 0 else 0)" "$BUDGET_S" "$VQ_SHARE")
policy_s=$((BUDGET_S - vq_s)); [ "$BUDGET_S" -gt 0 ] && [ "$policy_s" -lt 1 ] && policy_s=1
steps_done() { # state file: steps of its last checkpoint (0 when none)
  [ -f "$1" ] || { echo 0; return; }
  python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get("step", 0))' "$1"
}
budgeted() { # seconds stage dir args...: trains until the budget runs out (exit 124) or MAX_STEPS
  local seconds=$1 stage=$2 dir=$3 resume=() rc=0; shift 3
  [ "$(steps_done "$dir/$stage.train.json")" -gt 0 ] && resume=(--resume)
  echo "== $stage ($DEVICE, paper preset): $seconds s from step $(steps_done "$dir/$stage.train.json") -> $dir"
  timeout --signal=TERM "$seconds" $RS train "$stage" --preset paper --steps "$MAX_STEPS" --eval-every "$EVAL_EVERY" \
    --device "$DEVICE" --threads "$THREADS" --seed "$SEED" --out "$dir" "${resume[@]}" "$@" || rc=$?
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 124 ]; then
    echo "train_paper_gpu: $stage failed (exit $rc)" >&2
    exit "$rc"
  fi
  local have; have=$(steps_done "$dir/$stage.train.json")
  if [ "$have" -eq 0 ]; then
    echo "train_paper_gpu: $stage saved no checkpoint within $seconds s (one comes every EVAL_EVERY=$EVAL_EVERY steps, after a held-out evaluation): give it a larger BUDGET_S or a smaller EVAL_EVERY" >&2
    exit 1
  fi
  echo "== $stage: $have steps in the checkpoint"
}

start=$(date +%s)
if [ "$BUDGET_S" -gt 0 ]; then
  budgeted "$vq_s" vqvae "$OUT/vq" --data "$DATA"
  budgeted "$policy_s" policy "$OUT/policy" --vqvae "$OUT/vq" --data "$DATA" --ring --history-noise 0.05 --decode-samples
elif [ ! -f "$OUT/policy/config.json" ]; then
  echo "train_paper_gpu: BUDGET_S=0 measures a trained model, and $OUT/policy has none" >&2
  exit 1
fi
train_s=$(( $(date +%s) - start ))

{
  echo "# The paper preset: $OUT/policy"
  echo
  echo "- VQ-VAE: $(steps_done "$OUT/vq/vqvae.train.json") steps; stage 2: $(steps_done "$OUT/policy/policy.train.json") steps"
  [ "$BUDGET_S" -gt 0 ] && echo "- this run: $train_s s of training on $DEVICE (budget $BUDGET_S s)"
  echo "- held-out losses: \`$OUT/vq/vqvae.train.json\`, \`$OUT/policy/policy.train.json\`"
} > "$OUT/figures.md"
if [ "$SKIP_FIGURES" != 1 ]; then
  echo "== held-out FIDs (spec §6) of the new model and of the regression baseline $BASELINE"
  for m in "$OUT/policy" "$BASELINE"; do
    echo; echo "## $m"; echo '```'
    RINGSIDE_THREADS=$THREADS cargo run -q -p ringside-policy --release --example evaluate -- "$m" "$DATA" 1 "$LONG_FRAMES"
    echo '```'
  done >> "$OUT/figures.md"
  echo "== the selection protocol: the new model beside the default, validation seeds $SELECT_SEEDS"
  { echo; echo "## Validation bouts"; echo; .venv/bin/python scripts/select_checkpoint.py "$OUT/policy" assets/models/default \
      --seeds "$SELECT_SEEDS" --frames "$SELECT_FRAMES" --json "$OUT/selection.json"; } >> "$OUT/figures.md"
fi
echo "== figures: $OUT/figures.md"
