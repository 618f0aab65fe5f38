"""Per-frame signals of assets/mocap/Boxing_Toes.bvh (100 fps) for reviewing the sparring label cut points.

Usage: .venv/bin/python scripts/sparring/capture_signals.py OUT_DIR [labels.json]
Writes signals.csv and PNG strips (5 s per row) with hand speeds/extension, root height/speed, toe heights,
and, if a labels file is given, the labelled segments shaded over them.
"""
import json
import sys
from pathlib import Path

import numpy as np


def rot(axis, deg):
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def read_bvh(path):
    lines = Path(path).read_text().splitlines()
    joints, stack, i = [], [], 0
    while not lines[i].strip().startswith("MOTION"):
        tok = lines[i].split()
        if tok and tok[0] in ("ROOT", "JOINT"):
            joints.append({"name": tok[1], "parent": stack[-1] if stack else -1})
        elif tok and tok[0] == "End":
            joints.append({"name": None, "parent": stack[-1]})
        elif tok and tok[0] == "{":
            stack.append(len(joints) - 1)
        elif tok and tok[0] == "}":
            stack.pop()
        elif tok and tok[0] == "OFFSET":
            joints[-1]["offset"] = np.array([float(v) for v in tok[1:4]])
        elif tok and tok[0] == "CHANNELS":
            joints[-1]["channels"] = tok[2:]
        i += 1
    frame_time = float(lines[i + 2].split()[-1])
    data = np.array([[float(v) for v in l.split()] for l in lines[i + 3:] if l.strip()])
    real = [j for j in joints if j["name"]]
    idx = {id(j): k for k, j in enumerate(real)}
    parents = [idx[id(joints[j["parent"]])] if j["parent"] >= 0 else -1 for j in real]
    T = len(data)
    pos = np.zeros((T, len(real), 3))
    col = 0
    R = [None] * len(real)
    for k, j in enumerate(real):
        ch = j.get("channels", [])
        vals = data[:, col:col + len(ch)]
        col += len(ch)
        Rl = np.tile(np.eye(3), (T, 1, 1))
        t = np.tile(j["offset"], (T, 1))
        for c, name in enumerate(ch):
            if name.endswith("rotation"):
                Rl = np.einsum("tij,tjk->tik", Rl, np.stack([rot(name[0], v) for v in vals[:, c]]))
            else:
                t[:, "XYZ".index(name[0])] = vals[:, c]
        p = parents[k]
        if p < 0:
            R[k], pos[:, k] = Rl, t
        else:
            R[k] = np.einsum("tij,tjk->tik", R[p], Rl)
            pos[:, k] = pos[:, p] + np.einsum("tij,tj->ti", R[p], t)
    return [j["name"] for j in real], pos * 0.01, 1.0 / frame_time


def main():
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    names, pos, fps = read_bvh("assets/mocap/Boxing_Toes.bvh")
    J = {n: k for k, n in enumerate(names)}
    T = len(pos)
    hips = pos[:, 0]
    across = (pos[:, J["LeftHip"]] - pos[:, J["RightHip"]]) + (pos[:, J["LeftShoulder"]] - pos[:, J["RightShoulder"]])
    across[:, 1] = 0
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    fwd = np.cross(across, np.array([0, 1, 0]))
    yaw = np.unwrap(np.arctan2(fwd[:, 0], fwd[:, 2]))
    ground = hips.copy(); ground[:, 1] = 0
    def speed(j):
        v = np.zeros(T); v[1:] = np.linalg.norm(np.diff(pos[:, j], axis=0), axis=1) * fps; return v
    # hand forward extension relative to the chest, along the heading of a smoothed root
    k = np.ones(31) / 31
    sfwd = np.stack([np.convolve(np.pad(fwd[:, c], 15, mode="edge"), k, "valid") for c in range(3)], 1)
    sfwd /= np.linalg.norm(sfwd, axis=1, keepdims=True)
    chest = pos[:, J["Chest"]]
    sig = {
        "frame": np.arange(T), "hips_x": hips[:, 0], "hips_y": hips[:, 1], "hips_z": hips[:, 2],
        "head_y": pos[:, J["Head"]][:, 1], "yaw_deg": np.degrees(yaw),
        "lh_ext": np.einsum("ti,ti->t", pos[:, J["LeftWrist"]] - chest, sfwd),
        "rh_ext": np.einsum("ti,ti->t", pos[:, J["RightWrist"]] - chest, sfwd),
        "lh_y": pos[:, J["LeftWrist"], 1], "rh_y": pos[:, J["RightWrist"], 1],
        "lh_speed": speed(J["LeftWrist"]), "rh_speed": speed(J["RightWrist"]),
        "ltoe_y": pos[:, J["LeftToes"], 1], "rtoe_y": pos[:, J["RightToes"], 1],
        "root_speed": np.r_[0, np.linalg.norm(np.diff(ground, axis=0), axis=1) * fps],
    }
    keys = list(sig)
    np.savetxt(out / "signals.csv", np.stack([sig[k] for k in keys], 1), delimiter=",", header=",".join(keys), comments="", fmt="%.4f")
    print("frames", T, "fps", fps, "min toe y", min(sig["ltoe_y"].min(), sig["rtoe_y"].min()))
    labels = json.loads(Path(sys.argv[2]).read_text())["segments"] if len(sys.argv) > 2 else []
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    per = 500
    for page in range(0, T, per * 3):
        fig, axes = plt.subplots(3 * 3, 1, figsize=(16, 20))
        for r in range(3):
            a0 = page + r * per
            if a0 >= T:
                break
            sl = slice(a0, min(a0 + per, T))
            f = sig["frame"][sl]
            ax = axes[3 * r]
            ax.plot(f, sig["lh_speed"][sl], "b", label="L wrist speed m/s")
            ax.plot(f, sig["rh_speed"][sl], "r", label="R wrist speed m/s")
            ax.legend(loc="upper right", fontsize=7); ax.grid(alpha=.3)
            ax = axes[3 * r + 1]
            ax.plot(f, sig["lh_ext"][sl], "b", label="L ext (m)")
            ax.plot(f, sig["rh_ext"][sl], "r", label="R ext")
            ax.plot(f, sig["lh_y"][sl] - 1, "b:", label="L y-1")
            ax.plot(f, sig["rh_y"][sl] - 1, "r:", label="R y-1")
            ax.legend(loc="upper right", fontsize=7); ax.grid(alpha=.3)
            ax = axes[3 * r + 2]
            ax.plot(f, sig["hips_y"][sl], "k", label="hips y")
            ax.plot(f, sig["head_y"][sl] - 0.8, "g", label="head y-0.8")
            ax.plot(f, sig["root_speed"][sl] / 4, "m", label="root speed/4")
            ax.plot(f, sig["ltoe_y"][sl] * 5, "b--", label="L toe y x5")
            ax.plot(f, sig["rtoe_y"][sl] * 5, "r--", label="R toe y x5")
            ax.plot(f, (sig["yaw_deg"][sl] - sig["yaw_deg"][sl].mean()) / 200, "c", label="yaw/200 deg")
            ax.legend(loc="upper right", fontsize=7); ax.grid(alpha=.3)
            for s in labels:
                if s["end"] < a0 or s["start"] > a0 + per:
                    continue
                for ax in axes[3 * r:3 * r + 3]:
                    ax.axvspan(s["start"], s["end"], alpha=0.12, color="C%d" % (hash(s["label"]) % 10))
                axes[3 * r].text(s["start"], axes[3 * r].get_ylim()[1] * 0.9, s["label"], fontsize=7)
            for ax in axes[3 * r:3 * r + 3]:
                ax.set_xlim(a0, a0 + per)
                ax.set_xticks(range(a0, a0 + per + 1, 25), minor=False)
                ax.tick_params(labelsize=6)
        fig.tight_layout()
        fig.savefig(out / f"signals_{page // (per * 3)}.png", dpi=70)
        plt.close(fig)


if __name__ == "__main__":
    main()
