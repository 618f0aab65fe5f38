"""Chooses the main job's policy under the project's protocol: models are compared on validation seeds only
(main-job seeds 1000-1019 by default), never on the test seeds the model card reports (2000-2049) nor on the
README's example (0-4).

Each model (optionally at several sampler temperatures, `--temperatures`, and classifier-free guidance scales on
the opponent, `--guidance`) plays `ringside bout` policy vs
policy (physics `resolve`, or `--physics dynamic`) and, red, against the scripted boxer, on every seed. The ranking is, in order:
bouts whole with both roots in the ring; how many of the boxing targets it meets (hits landed per fighter
per bout, fast punches per fighter-minute against half the sparring data's, landed at least as many as taken
against the scripted boxer, RO); then hits per fighter; then fast punches. Prints a Markdown table and the
choice; with --json writes every figure and the ranking.

  .venv/bin/python scripts/select_checkpoint.py assets/models/default checkpoints/previous_default \\
      [--temperatures 1.0,1.2] [--guidance 1,2] [--seeds 1000-1019] [--frames 1800] [--bouts-dir DIR] [--json OUT.json]
"""
import argparse
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
# The sparring data's fast punches per fighter-minute (`ringside synth --bouts 40 --seconds 60 --seed 0
# --stats`, the same count as `ringside bout --json`'s `fast_punches_per_min`).
DATA_FAST_PUNCHES = 18.4
# The targets of the policy's boxing (issue #40).
HITS_TARGET = 5.0
RO_TARGET = 0.08


def seed_list(text):
    """`1000-1019` or `10,12,15`."""
    try:
        if "-" in text:
            lo, hi = text.split("-", 1)
            seeds = list(range(int(lo), int(hi) + 1))
        else:
            seeds = [int(s) for s in text.split(",") if s]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seeds {text!r}: expected FIRST-LAST or a comma-separated list")
    if not seeds:
        raise argparse.ArgumentTypeError(f"--seeds {text!r}: no seed")
    return seeds


def number_list(flag, low, high, low_open):
    """A parser of comma-separated numbers in (low, high] (`low_open`) or [low, high]."""
    def parse(text):
        try:
            xs = [float(t) for t in text.split(",") if t]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected numbers separated by commas")
        inside = (lambda x: low < x <= high) if low_open else (lambda x: low <= x <= high)
        if not xs or not all(inside(x) for x in xs):
            span = f"({low:g}, {high:g}]" if low_open else f"[{low:g}, {high:g}]"
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: each must be in {span}")
        return xs
    return parse


temperature_list = number_list("--temperatures", 0.0, 4.0, True)
guidance_list = number_list("--guidance", 0.0, 10.0, False)


def own_setting(model, key):
    """The model's `stage2.KEY` (`sample_temperature` or `guidance_scale`; 1 when its config predates it)."""
    return float(json.loads((model / "config.json").read_text())["stage2"].get(key, 1.0))


def with_settings(model, temperature, guidance, where):
    """`model` itself when it already samples at `temperature` with `guidance`, else a copy in a new folder
    under `where` (links to its files and a config.json that differs in those two settings only)."""
    if own_setting(model, "sample_temperature") == temperature and own_setting(model, "guidance_scale") == guidance:
        return model
    out = where / f"{len(list(where.glob('*'))) if where.is_dir() else 0}_{model.name}_t{temperature:g}_w{guidance:g}"
    out.mkdir(parents=True)
    for f in model.iterdir():
        if f.name != "config.json":
            (out / f.name).symlink_to(f.resolve())
    cfg = json.loads((model / "config.json").read_text())
    cfg["stage2"]["sample_temperature"] = temperature
    cfg["stage2"]["guidance_scale"] = guidance
    (out / "config.json").write_text(json.dumps(cfg, indent=2) + "\n")
    return out


def play(bin_path, model, seed, frames, out, blue, physics):
    r = subprocess.run([str(bin_path), "bout", "--model", str(model), "--seed", str(seed), "--frames", str(frames),
                        "--blue", blue, "--physics", physics, "--out", str(out), "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"select_checkpoint: the bout of {model} (blue: {blue}) on seed {seed} failed: {r.stderr.strip()}")
    return json.loads(r.stdout)


def score(bouts, frames):
    n = len(bouts)
    mean = lambda f: sum(f(b) for b in bouts) / n
    return {
        "bouts": n,
        "whole_bouts": sum(b["ended"] == "" and b["frames"] == frames + 1 for b in bouts),
        "roots_in_ring_bouts": sum(b["frames_both_roots_in_ring"] == b["frames"] for b in bouts),
        "hits_per_fighter": mean(lambda b: sum(b["hits"]) / 2),
        "fast_punches_per_fighter_minute": mean(lambda b: sum(b["fast_punches_per_min"]) / 2),
        "root_orient": mean(lambda b: b["root_orient"]),
        "foot_slide_cm": mean(lambda b: b["foot_slide_cm"]),
        "jitter": mean(lambda b: b["jitter"]),
        "max_bone_deviation_mm": max(b["max_bone_deviation_mm"] for b in bouts),
        "ended_early": {str(b["seed"]): f'{b["ended"]} at {b["frames"]}' for b in bouts if b["ended"]},
    }


def score_scripted(bouts):
    """The policy is red, the scripted boxer blue."""
    landed = sum(b["hits"][0] for b in bouts)
    taken = sum(b["hits"][1] for b in bouts)
    return {
        "scripted_landed": landed,
        "scripted_taken": taken,
        "scripted_ratio": landed / taken if taken else None,
        "scripted_root_orient": sum(b["root_orient"] for b in bouts) / len(bouts),
    }


def targets(row, data_fast):
    """Which of the boxing targets the row meets."""
    return {
        "hits": row["hits_per_fighter"] >= HITS_TARGET,
        "fast_punches": row["fast_punches_per_fighter_minute"] >= data_fast / 2,
        "scripted": row["scripted_landed"] >= row["scripted_taken"],
        "root_orient": row["root_orient"] <= RO_TARGET,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="+", type=Path)
    ap.add_argument("--seeds", type=seed_list, default=list(range(1000, 1020)), help="validation seeds (default 1000-1019)")
    ap.add_argument("--temperatures", type=temperature_list, default=None,
                    help="sampler temperatures to try each model at (default: each model's own)")
    ap.add_argument("--guidance", type=guidance_list, default=None,
                    help="classifier-free guidance scales on the opponent to try each model at (default: each model's own)")
    ap.add_argument("--frames", type=int, default=1800)
    ap.add_argument("--physics", default="resolve", choices=["resolve", "dynamic"], help="the bouts' physics (default resolve)")
    ap.add_argument("--jobs", type=int, default=2, help="bouts played at once (default 2)")
    ap.add_argument("--data-fast-punches", type=float, default=DATA_FAST_PUNCHES,
                    help=f"the sparring data's fast punches per fighter-minute (default {DATA_FAST_PUNCHES})")
    ap.add_argument("--ringside", type=Path, default=REPO / "target" / "release" / "ringside")
    ap.add_argument("--bouts-dir", type=Path, default=None, help="where the bouts go (default: a temporary folder)")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    for m in a.models:
        if not (m / "config.json").is_file():
            sys.exit(f"select_checkpoint: {m} is not a model directory (no config.json)")
    if not a.ringside.is_file():
        sys.exit(f"select_checkpoint: no ringside binary at {a.ringside} (run scripts/setup.sh)")
    if a.frames < 1:
        sys.exit(f"select_checkpoint: --frames {a.frames} must be at least 1")
    if a.jobs < 1:
        sys.exit(f"select_checkpoint: --jobs {a.jobs} must be at least 1")
    if any(s <= 4 or 2000 <= s <= 2049 for s in a.seeds):
        print("select_checkpoint: note: these seeds include the README's (0-4) or the test seeds (2000-2049), "
              "which the protocol keeps out of any choice", file=sys.stderr)

    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(a.jobs) as pool:
        where = a.bouts_dir or Path(tmp) / "bouts"
        where.mkdir(parents=True, exist_ok=True)
        variants = []
        for m in a.models:
            for t in a.temperatures or [own_setting(m, "sample_temperature")]:
                for w in a.guidance or [own_setting(m, "guidance_scale")]:
                    variants.append((m, t, w, with_settings(m, t, w, Path(tmp) / "variants")))
        rows = []
        for k, (m, t, w, path) in enumerate(variants):
            vs_policy = list(pool.map(lambda s: play(a.ringside, path, s, a.frames, where / f"model{k}_seed{s}.npz", "policy", a.physics), a.seeds))
            vs_scripted = list(pool.map(lambda s: play(a.ringside, path, s, a.frames, where / f"model{k}_scripted_seed{s}.npz", "scripted", a.physics), a.seeds))
            row = {"model": str(m), "temperature": t, "guidance": w, **score(vs_policy, a.frames), **score_scripted(vs_scripted)}
            row["targets_met"] = targets(row, a.data_fast_punches)
            rows.append(row)
            print(f"select_checkpoint: {m} at temperature {t:g}, guidance {w:g} played {2 * len(a.seeds)} bouts", file=sys.stderr)
    key = lambda r: (-(r["whole_bouts"] + r["roots_in_ring_bouts"]), -sum(r["targets_met"].values()),
                     -r["hits_per_fighter"], -r["fast_punches_per_fighter_minute"])
    ranked = sorted(rows, key=key)
    n = len(a.seeds)
    print(f"Seeds {a.seeds[0]}-{a.seeds[-1]} ({n} bouts each), {a.frames} frames, physics {a.physics}. Targets: "
          f"hits >= {HITS_TARGET:g}, fast punches >= {a.data_fast_punches / 2:g} (half the data's), landed >= taken, RO <= {100 * RO_TARGET:g} %.\n")
    print("| model | temperature, guidance | whole, in the ring | hits per fighter | fast punches per fighter-minute | "
          "vs scripted: landed / taken | RO | jitter | foot sliding cm/frame | largest bone deviation mm | targets met |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = "-" if r["scripted_ratio"] is None else f'{r["scripted_ratio"]:.2f}'
        print(f'| {r["model"]} | {r["temperature"]:g}, {r["guidance"]:g} | {r["whole_bouts"]}, {r["roots_in_ring_bouts"]} of {n} | '
              f'{r["hits_per_fighter"]:.2f} | {r["fast_punches_per_fighter_minute"]:.2f} | '
              f'{r["scripted_landed"]} / {r["scripted_taken"]} = {ratio} | {100 * r["root_orient"]:.1f} % | '
              f'{r["jitter"]:.1f} | {r["foot_slide_cm"]:.2f} | {r["max_bone_deviation_mm"]:.2g} | {sum(r["targets_met"].values())} of 4 |')
    best = ranked[0]
    print(f'\nchosen: {best["model"]} at temperature {best["temperature"]:g}, guidance {best["guidance"]:g}')
    if a.json:
        a.json.write_text(json.dumps({"seeds": a.seeds, "frames": a.frames, "physics": a.physics, "chosen": best["model"],
                                      "chosen_temperature": best["temperature"], "chosen_guidance": best["guidance"],
                                      "ranking": ranked}, indent=2) + "\n")


if __name__ == "__main__":
    main()
