#!/usr/bin/env bash
# Trains the reaction policy end to end, unattended and resumable, then evaluates it and measures the
# main job with it: the one command behind the default model's card.
#
#   bash scripts/train_policy.sh            # CPU or the CUDA GPU libtorch sees (DEVICE=auto)
#   OUT=out/train VQ_STEPS=3000 REG_STEPS=2000 ROPE_FROM=4000 STEPS=4500 bash scripts/train_policy.sh
#   SEED=1 OUT=out/train_seed1 bash scripts/train_policy.sh   # another training seed of every stage
#   POLICY_SEED=2 STEPS=4000 DIFFUSION_FLAGS=--decode-samples OUT=out/candidate bash scripts/train_policy.sh
#       # the recipe of the candidate in checkpoints/decode_samples_seed2_at4000 (not the default: the model card)
#   FINETUNE_STEPS=500 FINETUNE_LR=1e-4 FINETUNE_LR_FINAL=0 FINETUNE_DATA=out/rope8 FINETUNE_BOUTS=8 \
#   POLICY_SEED=2 ROPE_FROM=4000 STEPS=4000 DIFFUSION_FLAGS=--decode-samples OUT=out/lr_fall bash scripts/train_policy.sh
#       # that candidate's recipe and a fine-tune of both heads with a falling rate (the card's section of that name)
#   FINETUNE_STEPS=500 FINETUNE_LR=1e-3 FINETUNE_LR_FINAL=0 FINETUNE_SEED=3 \
#   FINETUNE_BOTH_FLAGS="--train-only network.embed_ring" EVAL_EVERY=250 THREADS=1 \
#   POLICY_SEED=2 ROPE_FROM=4000 STEPS=4000 DIFFUSION_FLAGS=--decode-samples OUT=out/ring_only bash scripts/train_policy.sh
#       # that candidate's recipe and a fine-tune of the ring's embedding alone, on the whole rope set, in both heads
#   FINETUNE_STEPS=500 FINETUNE_LR=3e-4 FINETUNE_LR_FINAL=0 FINETUNE_SEEDS="2 3 4 5" \
#   FINETUNE_BOTH_FLAGS="--train-only network.embed_ring" EVAL_EVERY=250 THREADS=1 \
#   POLICY_SEED=2 ROPE_FROM=4000 STEPS=4000 DIFFUSION_FLAGS=--decode-samples OUT=out/ring_soup bash scripts/train_policy.sh
#       # the same at a third of the rate with four fine-tune seeds, each head's four averaged (the default's recipe)
#
# Every stage writes checkpoints into $OUT as it goes; run the same command again after an interruption
# and each stage continues from its last checkpoint (a finished stage is skipped). Stages:
#   1. the sparring set ($DATA; made with `ringside synth` when missing) and the rope set ($ROPE_DATA:
#      short bouts started off-centre, near the ropes and in the corners),
#   2. the VQ-VAE ($OUT/vq, on $DATA),
#   3. stage 2 with the diffusion head ($OUT/diffusion, with $DIFFUSION_FLAGS: $ROPE_FROM steps on $DATA, its
#      checkpoint at $REG_STEPS kept as $OUT/diffusion_at$REG_STEPS, then on to $STEPS on $DATA and $ROPE_DATA
#      together; with STEPS = ROPE_FROM the rope set is not used)
#      and the regression baseline ($OUT/regression, the same steps, data and checkpoint kept), trained the
#      same way on the same VQ-VAE, so the two heads are compared at the same number of steps on the same data
#      (KEEP_AT="4000 5000" keeps the diffusion head's checkpoints at those steps too, as $OUT/diffusion_at$N,
#      and ranks them with $OUT/diffusion by the main job on seeds $SELECT_SEEDS (default 1000-1019, the validation seeds), into
#      $OUT/selection.json: how the default's $STEPS was chosen, see the model card),
#   3b. with FINETUNE_STEPS > 0, a fine-tune of $OUT/diffusion ($OUT/finetuned, `--init`, a fresh optimiser)
#      for that many steps on $DATA and $FINETUNE_DATA (default $ROPE_DATA) with $FINETUNE_FLAGS (the decoder
#      on sampled latents; FINETUNE_BOUTS=N makes $FINETUNE_DATA as the rope set's first N bouts when it is
#      missing), the learning rate $FINETUNE_LR (default the preset's) falling on a half cosine to
#      $FINETUNE_LR_FINAL when that is set, the seed $FINETUNE_SEED (default $POLICY_SEED), and the baseline
#      fine-tuned the same way from $OUT/regression ($OUT/regression_finetuned, the same steps, data, rates, seed
#      and $FINETUNE_BOTH_FLAGS, which both heads get: `--train-only network.embed_ring` trains the ring's
#      embedding alone); the fine-tuned pair is then the new model and its baseline below; with several seeds in
#      FINETUNE_SEEDS (default $FINETUNE_SEED), each head is fine-tuned once per seed ($OUT/finetuned_seed$S,
#      $OUT/regression_finetuned_seed$S) and the new model and its baseline are the uniform weight averages of
#      each head's fine-tunes (`ringside average`: a model soup),
#   3c. with SELF_STEPS > 0, self-imitation of the model and of its baseline, each on its own: SELF_BOUTS bouts of it
#      in the env (seeds from SELF_FIRST_SEED, default 3000: outside the validation and test seeds), the SELF_WINDOWS (80) windows (spread over all) of 90
#      frames before and 30 after each punch that landed (`ringside windows`), and a fine-tune from it of
#      $SELF_ONLY (default `network.`, the condition transformer and the diffusion or regression head; the decoder
#      stays) for SELF_STEPS steps on $DATA, $ROPE_DATA and those windows, the rate SELF_LR (1e-4) falling to 0,
#      the seed SELF_SEED (default $FINETUNE_SEED), the diffusion head with SELF_FLAGS (default its fine-tune's
#      flags); the pair is then the new model and its baseline below,
#   4. held-out metrics of the four (`evaluate`, $OUT/*/eval.json),
#   5. the main job with the new model over seeds 0-4 and against the scripted boxer ($OUT/bouts/*.json),
#   6. the model card's figures: $OUT/figures.md, figures.json and learning_curves.png.
set -euo pipefail
cd "$(dirname "$0")/.."

DATA=${DATA:-out/sparring40}
ROPE_DATA=${ROPE_DATA:-out/sparring_ropes40}
OUT=${OUT:-out/train}
BOUTS=${BOUTS:-40}
VQ_STEPS=${VQ_STEPS:-3000}
ROPE_FROM=${ROPE_FROM:-4000}
STEPS=${STEPS:-4500}
REG_STEPS=${REG_STEPS:-2000}
KEEP_AT=${KEEP_AT:-}
EVAL_EVERY=${EVAL_EVERY:-500}
DEVICE=${DEVICE:-auto}
THREADS=${THREADS:-2}
# The training seeds (`ringside train --seed`: the initial weights, the batches, dropout and the noise): SEED
# for the VQ-VAE, POLICY_SEED (default SEED) for both stage-2 heads, so that heads of several seeds can share
# one VQ-VAE.
SEED=${SEED:-0}
POLICY_SEED=${POLICY_SEED:-$SEED}
# Beyond the paper (see the model card): the ring condition, noise on the conditioning history and a
# nonlinear diffusion head (HEAD_BLOCKS=0 is the paper's affine head).
HEAD_BLOCKS=${HEAD_BLOCKS:-0}
POLICY_FLAGS=${POLICY_FLAGS:---ring --history-noise 0.05 --head-blocks $HEAD_BLOCKS}
# The diffusion head's own flags, which the baseline does not get (`--decode-samples`: the decoder trained on
# sampled latents, the model card's section of that name; empty: the paper's training, the default's).
DIFFUSION_FLAGS=${DIFFUSION_FLAGS:-}
SKIP_BOUTS=${SKIP_BOUTS:-0}
FINETUNE_STEPS=${FINETUNE_STEPS:-0}
FINETUNE_FLAGS=${FINETUNE_FLAGS:---decode-samples}
FINETUNE_DATA=${FINETUNE_DATA:-$ROPE_DATA}
FINETUNE_LR=${FINETUNE_LR:-}
FINETUNE_LR_FINAL=${FINETUNE_LR_FINAL:-}
FINETUNE_SEED=${FINETUNE_SEED:-$POLICY_SEED}
FINETUNE_BOTH_FLAGS=${FINETUNE_BOTH_FLAGS:-}
FINETUNE_SEEDS=${FINETUNE_SEEDS:-$FINETUNE_SEED}
SELF_STEPS=${SELF_STEPS:-0}
SELF_BOUTS=${SELF_BOUTS:-60}
SELF_FIRST_SEED=${SELF_FIRST_SEED:-3000}
SELF_WINDOWS=${SELF_WINDOWS:-80}
SELF_LR=${SELF_LR:-1e-4}
SELF_ONLY=${SELF_ONLY:-network.}
SELF_SEED=${SELF_SEED:-$FINETUNE_SEED}
if [ "$FINETUNE_STEPS" -gt 0 ]; then SELF_FLAGS=${SELF_FLAGS:-$FINETUNE_FLAGS}; else SELF_FLAGS=${SELF_FLAGS:-$DIFFUSION_FLAGS}; fi

[ -x target/release/ringside ] || cargo build --release -q
RS=./target/release/ringside
mkdir -p "$OUT"

# The rope set's bouts (`synth` draws bout k from the seed and k alone, so N bouts are the first N of any larger set).
rope_set() { # bouts dir
  $RS synth --bouts "$1" --seconds 20 --seed 1 --start-offset 1.3 --out "$2"
}
if [ ! -f "$DATA/manifest.json" ]; then
  echo "== sparring set: $BOUTS bouts of 60 s -> $DATA"
  $RS synth --bouts "$BOUTS" --seconds 60 --seed 0 --out "$DATA"
fi
if [ ! -f "$ROPE_DATA/manifest.json" ]; then
  echo "== rope set: $BOUTS bouts of 20 s started off-centre -> $ROPE_DATA"
  rope_set "$BOUTS" "$ROPE_DATA"
fi

# Steps already done by a stage (0 when it never started).
done_steps() {
  local f="$1"
  [ -f "$f" ] || { echo 0; return; }
  python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get("step", 0))' "$f"
}

train() { # stage dir steps extra-args...
  local stage=$1 dir=$2 steps=$3 seed=$SEED; shift 3
  [ "$stage" = policy ] && seed=${STAGE_SEED:-$POLICY_SEED}
  local state="$dir/$stage.train.json" resume=()
  local have; have=$(done_steps "$state")
  if [ "$have" -ge "$steps" ]; then
    echo "== $stage $dir: done ($have steps)"
    return
  fi
  [ "$have" -gt 0 ] && resume=(--resume)
  echo "== $stage $dir: steps $have -> $steps"
  $RS train "$stage" --preset small --steps "$steps" --eval-every "$EVAL_EVERY" \
    --out "$dir" --device "$DEVICE" --threads "$THREADS" --seed "$seed" "${resume[@]}" "$@"
}

train vqvae "$OUT/vq" "$VQ_STEPS" --data "$DATA"

# Both heads through the same curriculum: $REG_STEPS steps on $DATA (that checkpoint kept, for the comparison
# at equal steps), on to $ROPE_FROM, then to $STEPS with the rope set added; the diffusion head's checkpoints at
# the steps in $KEEP_AT are kept as well.
keep() { # dir steps: a copy of dir once it has trained exactly that many steps
  if [ ! -d "${1}_at$2" ] && [ "$(done_steps "$1/policy.train.json")" -eq "$2" ]; then
    cp -r "$1" "${1}_at$2"
  fi
}
stage2() { # dir keep-steps extra-args...
  local dir=$1 kept=$2 t data; shift 2
  for t in $(printf '%s\n' "$REG_STEPS" "$ROPE_FROM" $kept "$STEPS" | sort -n -u); do
    [ "$t" -le "$STEPS" ] || continue
    data=(--data "$DATA")
    [ "$t" -gt "$ROPE_FROM" ] && data+=(--data "$ROPE_DATA")
    # shellcheck disable=SC2086
    train policy "$dir" "$t" "${data[@]}" --vqvae "$OUT/vq" $POLICY_FLAGS "$@"
    if [ "$t" -eq "$REG_STEPS" ] || [[ " $kept " == *" $t "* ]]; then keep "$dir" "$t"; fi
  done
}
# shellcheck disable=SC2086
stage2 "$OUT/diffusion" "$KEEP_AT" $DIFFUSION_FLAGS
if [ -n "$KEEP_AT" ] && [ ! -f "$OUT/selection.json" ]; then
  echo "== checkpoint choice by the main job on the validation seeds ${SELECT_SEEDS:-1000-1019} (not the README's 0-4 nor the test seeds 2000-2049)"
  models=()
  for t in $KEEP_AT; do [ -d "$OUT/diffusion_at$t" ] && models+=("$OUT/diffusion_at$t"); done
  .venv/bin/python scripts/select_checkpoint.py "${models[@]}" "$OUT/diffusion" --seeds "${SELECT_SEEDS:-1000-1019}" \
    --json "$OUT/selection.json.tmp" | tee "$OUT/selection.md"
  mv "$OUT/selection.json.tmp" "$OUT/selection.json"
fi
stage2 "$OUT/regression" "" --regression

MODEL=diffusion
BASELINE=regression
finetune() { # from into extra-args...: the first call starts from the trained weights, a later one resumes
  local from=$1 into=$2 start=(); shift 2
  if [ "$(done_steps "$into/policy.train.json")" -eq 0 ]; then
    rm -rf "$into"
    start=(--init "$from")
    [ -n "$FINETUNE_LR" ] && start+=(--lr "$FINETUNE_LR")
    [ -n "$FINETUNE_LR_FINAL" ] && start+=(--lr-final "$FINETUNE_LR_FINAL")
  fi
  # shellcheck disable=SC2086
  STAGE_SEED=$FINETUNE_SEED train policy "$into" "$FINETUNE_STEPS" --data "$DATA" --data "$FINETUNE_DATA" --vqvae "$OUT/vq" $POLICY_FLAGS "$@" "${start[@]}"
}
if [ "$FINETUNE_STEPS" -gt 0 ]; then
  if [ ! -f "$FINETUNE_DATA/manifest.json" ]; then
    if [ -z "${FINETUNE_BOUTS:-}" ]; then
      echo "FINETUNE_DATA=$FINETUNE_DATA: no bout set there (set FINETUNE_BOUTS=N to make the rope set's first N bouts)" >&2
      exit 2
    fi
    echo "== fine-tune set: the rope set's first $FINETUNE_BOUTS bouts -> $FINETUNE_DATA"
    rope_set "$FINETUNE_BOUTS" "$FINETUNE_DATA"
  fi
  MODEL=finetuned
  BASELINE=regression_finetuned
  read -r -a seeds <<< "$FINETUNE_SEEDS"
  soup=() regression_soup=()
  for s in "${seeds[@]}"; do
    # One seed: the fine-tune is the model itself; several: each is one ingredient of the average below.
    part=""
    [ "${#seeds[@]}" -gt 1 ] && part="_seed$s"
    # shellcheck disable=SC2086
    FINETUNE_SEED=$s finetune "$OUT/diffusion" "$OUT/finetuned$part" $FINETUNE_FLAGS $FINETUNE_BOTH_FLAGS
    # shellcheck disable=SC2086
    FINETUNE_SEED=$s finetune "$OUT/regression" "$OUT/regression_finetuned$part" --regression $FINETUNE_BOTH_FLAGS
    soup+=("$OUT/finetuned$part") regression_soup+=("$OUT/regression_finetuned$part")
  done
  if [ "${#seeds[@]}" -gt 1 ]; then
    # Written once every fine-tune has finished; a rerun keeps it (the fine-tunes are finished then too).
    [ -f "$OUT/finetuned/average.json" ] || $RS average "${soup[@]}" --out "$OUT/finetuned"
    [ -f "$OUT/regression_finetuned/average.json" ] || $RS average "${regression_soup[@]}" --out "$OUT/regression_finetuned"
  fi
fi

# Self-imitation: each head's own bouts in the env (physics `resolve`, seeds from $SELF_FIRST_SEED, never the
# reported or selection seeds), the windows around the punches that landed (`ringside windows`), and a fine-tune of
# the condition network ($SELF_ONLY) on them beside the sparring data: history and target from one motion.
self_imitate() { # from into extra-args...
  local from=$1 into=$2 start=() s last; shift 2
  local bouts="$OUT/selfplay/${into##*/}.bouts" windows="$OUT/selfplay/${into##*/}.windows"
  if [ "$(done_steps "$into/policy.train.json")" -eq 0 ]; then
    mkdir -p "$bouts"
    last=$((SELF_FIRST_SEED + SELF_BOUTS - 1))
    echo "== own bouts of $from: seeds $SELF_FIRST_SEED-$last -> $bouts"
    for s in $(seq "$SELF_FIRST_SEED" "$last"); do
      [ -f "$bouts/bout_$s.npz" ] || $RS bout --model "$from" --seed "$s" --out "$bouts/bout_$s.npz" --json > "$bouts/bout_$s.json"
    done
    rm -rf "$windows" "$into"
    $RS windows "$bouts" --out "$windows" --around hits --before 90 --after 30 --max "$SELF_WINDOWS"
    start=(--init "$from" --lr "$SELF_LR" --lr-final 0 --train-only "$SELF_ONLY")
  fi
  # shellcheck disable=SC2086
  STAGE_SEED=$SELF_SEED train policy "$into" "$SELF_STEPS" --data "$DATA" --data "$ROPE_DATA" --data "$windows" \
    --vqvae "$OUT/vq" $POLICY_FLAGS "$@" "${start[@]}"
}
if [ "$SELF_STEPS" -gt 0 ]; then
  # shellcheck disable=SC2086
  self_imitate "$OUT/$MODEL" "$OUT/self_imitated" $SELF_FLAGS
  self_imitate "$OUT/$BASELINE" "$OUT/regression_self_imitated" --regression
  MODEL=self_imitated
  BASELINE=regression_self_imitated
fi

for m in "$MODEL" diffusion "diffusion_at$REG_STEPS" "$BASELINE" regression "regression_at$REG_STEPS"; do
  [ -d "$OUT/$m" ] || continue
  if [ ! -f "$OUT/$m/eval.json" ] || [ "$OUT/$m/eval.json" -ot "$OUT/$m/policy.safetensors" ]; then
    echo "== held-out metrics: $m"
    cargo run -q --release -p ringside-policy --example evaluate -- "$OUT/$m" "$DATA" "${EVAL_K:-3}" 1800 > "$OUT/$m/eval.json.tmp"
    mv "$OUT/$m/eval.json.tmp" "$OUT/$m/eval.json"
  fi
done

if [ "$SKIP_BOUTS" != 1 ]; then
  mkdir -p "$OUT/bouts"
  for seed in 0 1 2 3 4; do
    echo "== main job, seed $seed"
    $RS bout --model "$OUT/$MODEL" --seed "$seed" --out "$OUT/bouts/policy_$seed.npz" --json > "$OUT/bouts/policy_$seed.json"
    $RS bout --model "$OUT/$MODEL" --blue scripted --seed "$seed" --out "$OUT/bouts/scripted_$seed.npz" --json > "$OUT/bouts/scripted_$seed.json"
  done
fi
echo "== figures"
.venv/bin/python scripts/policy_figures.py "$OUT" --model "$MODEL" --baseline "$BASELINE" --baseline-of "diffusion_at$REG_STEPS" \
  --regression-at "regression_at$REG_STEPS" | tee "$OUT/figures.md"
echo "== done: $OUT"
