"""Rapier's contacts against MuJoCo's, through the `mujoco` Python package (independent of the Rust
binding): `ringside crosscheck --dump` writes a sample of frames of the ten capture bouts (every capsule's
segment and radius, and the capsule pairs Rapier finds penetrating with their depths); this test builds its
own MJCF of those capsules, poses them through free joints, runs mj_kinematics + mj_collision, and
compares the penetrating pairs (precision and recall >= 0.99 above 1 mm) and their depths (<= 1 mm)."""

import json
import subprocess

import mujoco
import numpy as np
import pytest

MIN_DEPTH_M = 1e-3


def model_xml(radii):
    bodies = []
    for f, (contype, conaffinity) in enumerate([(1, 2), (2, 1)]):
        for c, r in enumerate(radii[f]):
            bodies.append(f'<body name="f{f}c{c}"><freejoint/><geom type="capsule" size="{r} 0.1" '
                          f'contype="{contype}" conaffinity="{conaffinity}"/></body>')
    return f'<mujoco><worldbody>{"".join(bodies)}</worldbody></mujoco>'


def quat_z_to(d):
    """wxyz quaternion turning +z onto the unit vector d."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -1 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, d)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def mujoco_pairs(model, data, segments, n):
    for f in range(2):
        for c in range(n):
            a, b = np.array(segments[f][c][0]), np.array(segments[f][c][1])
            g = f * n + c
            half = max(0.5 * np.linalg.norm(b - a), 1e-6)
            model.geom_size[g] = [model.geom_size[g][0], half, 0]
            model.geom_rbound[g] = model.geom_size[g][0] + half
            model.geom_aabb[g] = [0, 0, 0, model.geom_size[g][0], model.geom_size[g][0], model.geom_size[g][0] + half]
            d = (b - a) / max(np.linalg.norm(b - a), 1e-12)
            data.qpos[7 * g:7 * g + 7] = [*(0.5 * (a + b)), *quat_z_to(d)]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    pairs = {}
    for k in range(data.ncon):
        con = data.contact[k]
        g1, g2 = int(con.geom1), int(con.geom2)
        (f1, c1), (f2, c2) = divmod(g1, n), divmod(g2, n)
        if f1 == f2:
            continue
        key = (c1, c2) if f1 == 0 else (c2, c1)
        pairs[key] = max(pairs.get(key, -np.inf), -float(con.dist))
    return {k: v for k, v in pairs.items() if v > 0}


@pytest.fixture(scope="module")
def dumped(ringside_bin, tmp_path_factory):
    out = tmp_path_factory.mktemp("crosscheck") / "frames.json"
    subprocess.run([str(ringside_bin), "crosscheck", "--dump", str(out), "--dump-every", "15", "--json"],
                   check=True, capture_output=True)
    return json.loads(out.read_text())["frames"]


def test_rapier_agrees_with_the_mujoco_python_package(dumped):
    n = len(dumped[0]["radii"][0])
    model = mujoco.MjModel.from_xml_string(model_xml(dumped[0]["radii"]))
    data = mujoco.MjData(model)
    confirmed = rapier_n = mujoco_n = mujoco_confirmed = 0
    max_diff = 0.0
    frames_with_contact = 0
    for fr in dumped:
        for f in range(2):
            model.geom_size[f * n:(f + 1) * n, 0] = fr["radii"][f]
        rapier = {(a, b): d for a, b, d in fr["rapier_pairs"]}
        mj = mujoco_pairs(model, data, fr["segments"], n)
        frames_with_contact += bool(rapier)
        for k, d in rapier.items():
            if d > MIN_DEPTH_M:
                rapier_n += 1
                if k in mj:
                    confirmed += 1
                    max_diff = max(max_diff, abs(d - mj[k]))
        for k, d in mj.items():
            if d > MIN_DEPTH_M:
                mujoco_n += 1
                mujoco_confirmed += k in rapier
    print(f"{len(dumped)} frames, {rapier_n} Rapier pairs, {mujoco_n} MuJoCo pairs, max depth diff {max_diff * 1000:.4f} mm")
    assert frames_with_contact > 50 and rapier_n > 200
    assert confirmed / rapier_n >= 0.99
    assert mujoco_confirmed / mujoco_n >= 0.99
    assert max_diff <= 1e-3
