"""Chooses a policy checkpoint by the main job, on seeds other than the reported ones: plays `ringside bout`
(policy vs policy, physics `resolve`) with each model on each seed and ranks the models by whole bouts
(no early end), then hits landed per fighter per bout, then the least foot sliding. Prints a table and the
choice; with --json writes the ranking there. With --scripted each model also plays red against the scripted
boxer on the same seeds, and the table shows hits landed and taken there (#11 asks at least half as many landed
as taken) and RO; those figures are reported, not ranked on.

  .venv/bin/python scripts/select_checkpoint.py out/train/diffusion_at4000 out/train/diffusion \\
      [--seeds 10-19] [--frames 1800] [--scripted] [--bouts-dir out/train/selection] [--json out/train/selection.json]
"""
import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def seed_list(text):
    """`10-19` or `10,12,15`."""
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


def play(bin_path, model, seed, frames, out, blue="policy"):
    r = subprocess.run([str(bin_path), "bout", "--model", str(model), "--seed", str(seed), "--frames", str(frames),
                        "--blue", blue, "--out", str(out), "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"select_checkpoint: the bout of {model} (blue: {blue}) on seed {seed} failed: {r.stderr.strip()}")
    return json.loads(r.stdout)


def score(bouts):
    n = len(bouts)
    return {
        "whole_bouts": sum(b["ended"] == "" for b in bouts),
        "bouts": n,
        "hits_per_fighter": sum(sum(b["hits"]) for b in bouts) / (2 * n),
        "foot_slide_cm": sum(b["foot_slide_cm"] for b in bouts) / n,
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="+", type=Path)
    ap.add_argument("--seeds", type=seed_list, default=list(range(10, 20)))
    ap.add_argument("--frames", type=int, default=1800)
    ap.add_argument("--ringside", type=Path, default=REPO / "target" / "release" / "ringside")
    ap.add_argument("--scripted", action="store_true",
                    help="also play each model (red) against the scripted boxer on the same seeds and report it")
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

    with tempfile.TemporaryDirectory() as tmp:
        where = a.bouts_dir or Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        rows = []
        for k, m in enumerate(a.models):
            bouts = [play(a.ringside, m, s, a.frames, where / f"model{k}_seed{s}.npz") for s in a.seeds]
            row = {"model": str(m), **score(bouts)}
            if a.scripted:
                vs = [play(a.ringside, m, s, a.frames, where / f"model{k}_scripted_seed{s}.npz", "scripted")
                      for s in a.seeds]
                row.update(score_scripted(vs))
            rows.append(row)
    ranked = sorted(rows, key=lambda r: (-r["whole_bouts"], -r["hits_per_fighter"], r["foot_slide_cm"]))
    extra = " against the scripted boxer: landed / taken | RO there |" if a.scripted else ""
    print(f"| model | whole bouts of {len(a.seeds)} | hits per fighter | foot sliding cm/frame | ended early |{extra}")
    print("|---|---|---|---|---|" + ("---|---|" if a.scripted else ""))
    for r in rows:
        early = ", ".join(f"seed {s}: {e}" for s, e in r["ended_early"].items()) or "-"
        line = f'| {r["model"]} | {r["whole_bouts"]} | {r["hits_per_fighter"]:.1f} | {r["foot_slide_cm"]:.2f} | {early} |'
        if a.scripted:
            ratio = "-" if r["scripted_ratio"] is None else f'{r["scripted_ratio"]:.2f}'
            line += f' {r["scripted_landed"]} / {r["scripted_taken"]} = {ratio} | {100 * r["scripted_root_orient"]:.1f} % |'
        print(line)
    print(f'chosen: {ranked[0]["model"]}')
    if a.json:
        a.json.write_text(json.dumps({"seeds": a.seeds, "frames": a.frames, "chosen": ranked[0]["model"],
                                      "ranking": ranked}, indent=2))


if __name__ == "__main__":
    main()
