"""Learning curves of training logs (`*.train.json`, as `ringside train` writes them) in one PNG: the running
training loss and the held-out loss of each run, a run placed on the step axis after the one it continues.

    .venv/bin/python scripts/plot_learning_curves.py --out PNG LOG[=LABEL[@FIRST_STEP]]...
"""
import argparse
import json
from pathlib import Path


def run(spec):
    path, _, rest = spec.partition("=")
    label, _, first = rest.partition("@")
    log = json.loads(Path(path).read_text())
    return log, label or Path(path).name, int(first or 0)


def plot_run(ax, log, label, first=0, train="train"):
    """One training log on `ax`: its running training loss as a thin line, its held-out loss as dots."""
    tr = log.get("train_loss", [])
    line = ax.plot([first + s for s, _ in tr], [v for _, v in tr], lw=1, alpha=0.5, label=f"{label}: {train}")[0]
    ho = log.get("held_out", [])
    ax.plot([first + s for s, _ in ho], [v for _, v in ho], "o-", ms=3, color=line.get_color(), label=f"{label}: held-out")


def loss_axes(ax, title):
    ax.set_title(title)
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+", help="LOG[=LABEL[@FIRST_STEP]]: a training log, its label, its first step")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stages = {}
    for spec in a.runs:
        log, label, first = run(spec)
        stages.setdefault(log["stage"], []).append((log, label, first))
    fig, axes = plt.subplots(1, len(stages), figsize=(5.5 * len(stages), 4), squeeze=False)
    for ax, (stage, runs) in zip(axes[0], stages.items()):
        for log, label, first in runs:
            plot_run(ax, log, label, first)
        loss_axes(ax, f"{a.title} {stage}".strip())
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
