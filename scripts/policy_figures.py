"""The model card's figures from a training folder written by scripts/train_policy.sh: the learning curves
(PNG), the held-out metrics of the diffusion policy against the regression baseline, and the main job over
seeds 0-4 (policy vs policy and policy vs the scripted boxer), as Markdown tables and one JSON file.

    .venv/bin/python scripts/policy_figures.py out/train [--png docs/policy_learning_curves.png]
"""
import argparse
import json
import sys
from pathlib import Path

from plot_learning_curves import loss_axes, plot_run


def load(p):
    try:
        return json.loads(Path(p).read_text())
    except FileNotFoundError:
        return None


def start_step(out, d, model, baseline="regression"):
    """Where run `d` starts on the step axis: a fine-tune (the --model that is not `diffusion`, the --baseline
    that is not `regression`) counts its own steps from 0, so it starts where its initial model stopped (the
    diffusion head, the regression baseline); every other run at 0."""
    if d == model and model != "diffusion":
        return (load(out / "diffusion" / "policy.train.json") or {}).get("step", 0)
    if d == baseline and baseline != "regression":
        return (load(out / "regression" / "policy.train.json") or {}).get("step", 0)
    return 0


def curves(out, png, model, baseline="regression"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, (title, runs) in zip(axes, [
        ("stage 1: VQ-VAE", [("vq", "vqvae", "VQ-VAE")]),
        ("stage 2", [("diffusion", "policy", "diffusion head"), ("regression", "policy", "regression baseline")]
         + ([(model, "policy", f"{model} (from the diffusion head's last step)")] if model != "diffusion" else [])
         + ([(baseline, "policy", f"{baseline} (from the baseline's last step)")] if baseline != "regression" else [])),
    ]):
        for d, stage, label in runs:
            s = load(out / d / f"{stage}.train.json")
            if not s:
                continue
            plot_run(ax, s, label, start_step(out, d, model, baseline), train="train (EMA)")
        loss_axes(ax, title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("--png", type=Path, default=None)
    ap.add_argument("--baseline-of", default=None,
                    help="an earlier diffusion checkpoint (a folder in OUT), shown beside the final one")
    ap.add_argument("--regression-at", default=None,
                    help="the regression baseline's checkpoint at the same steps as --baseline-of (a folder in OUT)")
    ap.add_argument("--model", default="diffusion",
                    help="the new model (a folder in OUT): `diffusion`, or `finetuned` when the recipe fine-tunes it")
    ap.add_argument("--baseline", default="regression",
                    help="the new model's baseline (a folder in OUT): `regression`, or `regression_finetuned` when the recipe fine-tunes both")
    a = ap.parse_args()
    out = a.out
    png = a.png or out / "learning_curves.png"
    curves(out, png, a.model, a.baseline)
    figs = {"learning_curves": str(png)}
    for d, stage in [("vq", "vqvae"), ("diffusion", "policy"), ("regression", "policy")] + (
            [(a.model, "policy")] if a.model != "diffusion" else []) + (
            [(a.baseline, "policy")] if a.baseline != "regression" else []):
        s = load(out / d / f"{stage}.train.json")
        if s:
            figs[f"{d}_training"] = {"steps": s["step"], "wall_s": s["wall_s"], "held_out": s["held_out"],
                                     "components": s.get("last_components")}
    models = [a.model] + (["diffusion"] if a.model != "diffusion" else []) + ([a.baseline_of] if a.baseline_of else []) + (
        [a.baseline] if a.baseline != "regression" else []) + ["regression"] + ([a.regression_at] if a.regression_at else [])
    ev = {m: load(out / m / "eval.json") for m in models}
    figs["held_out"] = ev
    steps = {m: (load(out / m / "policy.train.json") or {}).get("step") for m in models}
    steps = {m: None if n is None else n + start_step(out, m, a.model, a.baseline) for m, n in steps.items()}
    for m in models:  # a weight average (`ringside average`) has no steps of its own: name what it averages
        avg = load(out / m / "average.json")
        if avg:
            parts = [(load(Path(i["model"]) / "policy.train.json") or {}).get("step") for i in avg["weight_average_of"]]
            steps[m] = f"the average of {len(parts)} fine-tunes, each of {'/'.join(sorted({str(p) for p in parts}))}"
    if all(ev.values()):
        cols = [(mode, m) for mode in ("reactive", "two_agent") for m in models]
        print("| | " + " | ".join(f"{mode.replace('_', '-')}: {m} ({steps[m]} steps)" for mode, m in cols) + " |")
        print("|---" * (len(cols) + 1) + "|")
        rows = [("FID per-frame / per-transition / per-clip", lambda m: f"{m['fid_perframe']:.2f} / {m['fid_pertrans']:.2f} / {m['fid_perclip']:.1f}"),
                ("jitter (GT {gt_jitter:.1f})", lambda m: f"{m['jitter']:.1f}"),
                ("FS cm (GT {gt_foot_slide_cm:.2f})", lambda m: f"{m['foot_slide_cm']:.2f}"),
                ("RO (GT {gt_root_orient_pct:.1f} %)", lambda m: f"{m['root_orient_pct']:.1f} %"),
                ("APD", lambda m: "-" if m["apd"] is None else f"{m['apd']:.2f}")]  # None: one sample (EVAL_K=1)
        for name, f in rows:
            cells = [f(ev[m][mode]) for mode, m in cols]
            print(f"| {name.format(**ev[a.model]['reactive'])} | " + " | ".join(cells) + " |")
        for m in models:
            lt = ev[m]["long_term"]
            print(f"\nlong-term (1800 frames, two-agent, {m}): inside the ring {lt['inside_ring_pct']:.1f} % of frames, "
                  f"largest root |x|,|z| {lt['max_root_coord']:.2f} m, RO {lt['root_orient_pct']:.1f} %, "
                  f"FS {lt['foot_slide_cm']:.2f}, jitter {lt['jitter']:.1f}, root speed {lt['mean_root_speed']:.2f} m/s "
                  f"(data {lt['data_root_speed']:.2f}), finite {lt['finite']}")
    bouts = {}
    for kind in ("policy", "scripted"):
        rows = [load(out / "bouts" / f"{kind}_{s}.json") for s in range(5)]
        rows = [r for r in rows if r]
        if not rows:
            continue
        bouts[kind] = rows
        n = len(rows)
        mean = lambda k: sum(float(r[k]) for r in rows) / n
        print(f"\nmain job, red policy vs {'policy' if kind == 'policy' else 'scripted'} blue, seeds 0-{n - 1} (resolve):")
        print("| seed | frames | ended | hits red/blue | blocks red/blue | RO % | FS cm | jitter | bone dev mm (frames > 1 mm) | frames both roots in ring |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['seed']} | {r['frames']} | {r['ended'] or '-'} | {r['hits'][0]}/{r['hits'][1]} | {r['blocks'][0]}/{r['blocks'][1]} | "
                  f"{100 * r['root_orient']:.1f} | {r['foot_slide_cm']:.2f} | {r['jitter']:.1f} | "
                  f"{r['max_bone_deviation_mm']:.3f} ({r['frames_with_a_bone_over_1mm']}) | {r['frames_both_roots_in_ring']} |")
        hr = sum(r["hits"][0] for r in rows) / n
        hb = sum(r["hits"][1] for r in rows) / n
        print(f"| mean | {mean('frames'):.0f} | | {hr:.1f}/{hb:.1f} | {sum(r['blocks'][0] for r in rows) / n:.1f}/{sum(r['blocks'][1] for r in rows) / n:.1f} | "
              f"{100 * mean('root_orient'):.1f} | {mean('foot_slide_cm'):.2f} | {mean('jitter'):.1f} | | |")
    figs["main_job"] = bouts
    (out / "figures.json").write_text(json.dumps(figs, indent=1))
    print(f"\nwrote {out / 'figures.json'} and {png}", file=sys.stderr)


if __name__ == "__main__":
    main()
