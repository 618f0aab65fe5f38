"""Look at a synthetic sparring bout: root paths in the ring and stick figures at a few landed hits.

Usage: .venv/bin/python scripts/sparring/plot_bout.py BOUT.npz OUT.png
"""
import json
import sys

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

z = np.load(sys.argv[1])
pos = z["positions"]  # (2, T, 21, 3)
parents = z["parents"]
labels = z["action_labels"]
meta = json.loads(str(z["metadata"]))
names = meta["action_label_names"]
landed = np.argwhere(z["hits_landed"] > 0)
T = pos.shape[1]
fig = plt.figure(figsize=(18, 9))
ax = fig.add_subplot(4, 5, 1)
for f, c in ((0, "r"), (1, "b")):
    ax.plot(pos[f, :, 0, 0], pos[f, :, 0, 2], c, lw=0.6)
ax.add_patch(plt.Rectangle((-2.45, -2.45), 4.9, 4.9, fill=False, ec="k"))
ax.set_aspect("equal"); ax.set_title("root paths (top view), ring 4.9 m", fontsize=8)
picks = [int(t) for _, t in landed[:9]] or list(np.linspace(0, T - 1, 9).astype(int))
for i, t in enumerate(picks[:9]):
    # Side view across the line between the fighters (x: along red -> blue, y: up), and a top view below it.
    ax = fig.add_subplot(4, 5, (i // 4) * 10 + i % 4 + 2 if i < 8 else 0 + 20)
    ax2 = fig.add_subplot(4, 5, (i // 4) * 10 + i % 4 + 7 if i < 8 else 20)
    r0, r1 = pos[0, t, 0], pos[1, t, 0]
    u = np.array([r1[0] - r0[0], 0, r1[2] - r0[2]]); u /= np.linalg.norm(u)
    v = np.cross([0, 1, 0], u)
    mid = (r0 + r1) / 2
    mid[1] = 0.0
    for f, c in ((0, "r"), (1, "b")):
        p = pos[f, t] - mid
        for j in range(1, 21):
            q = parents[j]
            ax.plot([p[j] @ u, p[q] @ u], [p[j, 1], p[q, 1]], c, lw=1.5)
            ax2.plot([p[j] @ u, p[q] @ u], [p[j] @ v, p[q] @ v], c, lw=1.5)
    ax.set_xlim(-1, 1); ax.set_ylim(0, 2); ax.set_aspect("equal"); ax.tick_params(labelsize=5)
    ax2.set_xlim(-1, 1); ax2.set_ylim(-0.6, 0.6); ax2.set_aspect("equal"); ax2.tick_params(labelsize=5)
    ax.set_title(f"{t}: red {names[labels[0, t]]} / blue {names[labels[1, t]]}", fontsize=7)
    if i == 7:
        break
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=70)
