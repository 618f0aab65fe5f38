"""Independent check of the Rust BVH reader, forward kinematics and retargeting.

A BVH parser and forward kinematics written here from scratch with numpy and
scipy.spatial.transform.Rotation (sharing no logic with the Rust code) are applied to the bundled
capture assets/mocap/Boxing_Toes.bvh. The joint positions they give must match, within 0.1 mm, the
positions that `ringside convert Boxing_Toes.bvh OUT.npz` writes (key `positions`, float32, shape
(1, T, 21, 3), metres, policy-skeleton order; key `fps`), at the capture's native 100 fps.

Run with: .venv/bin/python -m pytest tests/python/test_bvh_fk.py
"""

import pathlib
import subprocess

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

REPO = pathlib.Path(__file__).resolve().parents[2]
CAPTURE = REPO / "assets" / "mocap" / "Boxing_Toes.bvh"
CM = 0.01
TOLERANCE_M = 1e-4

# The capture's joints in the order of the 21-joint policy skeleton (assets/mocap NOTICE.md).
CAPTURE_JOINTS = [
    "Hips", "Ab", "Chest", "Neck", "Head",
    "LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist",
    "RightCollar", "RightShoulder", "RightElbow", "RightWrist",
    "LeftHip", "LeftKnee", "LeftAnkle", "LeftToes",
    "RightHip", "RightKnee", "RightAnkle", "RightToes",
]
POLICY_PARENTS = [-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19]


def parse_bvh(path):
    """Returns (joints, frame_time, frames): joints as dicts with name, parent, offset and channels,
    frames as a (T, channels) array. Reads exactly the declared number of frames."""
    lines = path.read_text().splitlines()
    tokens = []
    motion_line = None
    for i, line in enumerate(lines):
        if line.strip() == "MOTION":
            motion_line = i
            break
        tokens.extend(line.split())
    assert motion_line is not None, "no MOTION section"

    joints, stack, pos = [], [], 0
    while pos < len(tokens):
        tok = tokens[pos]
        if tok in ("ROOT", "JOINT"):
            joints.append({"name": tokens[pos + 1], "parent": stack[-1] if stack else None,
                           "offset": None, "channels": []})
            stack.append(len(joints) - 1)
            assert tokens[pos + 2] == "{"
            pos += 3
        elif tok == "End":
            # End Sites carry no channels and no joint of their own: skip the block.
            assert tokens[pos + 1:pos + 3] == ["Site", "{"] and tokens[pos + 3] == "OFFSET"
            assert tokens[pos + 7] == "}"
            pos += 8
        elif tok == "OFFSET":
            joints[stack[-1]]["offset"] = np.array([float(t) for t in tokens[pos + 1:pos + 4]])
            pos += 4
        elif tok == "CHANNELS":
            n = int(tokens[pos + 1])
            joints[stack[-1]]["channels"] = tokens[pos + 2:pos + 2 + n]
            pos += 2 + n
        elif tok == "}":
            stack.pop()
            pos += 1
        elif tok == "HIERARCHY":
            pos += 1
        else:
            raise ValueError(f"unexpected token {tok!r}")
    assert not stack, "unbalanced braces"

    count = int(lines[motion_line + 1].split(":")[1])
    frame_time = float(lines[motion_line + 2].split(":")[1])
    rows = [l.split() for l in lines[motion_line + 3:] if l.strip()][:count]
    assert len(rows) == count, "truncated"
    return joints, frame_time, np.array(rows, dtype=np.float64)


def forward_kinematics(joints, frames):
    """Global joint positions (T, J, 3) in file units: position channels replace offset components,
    rotation channels compose intrinsically in the listed order."""
    n_frames = frames.shape[0]
    positions = np.zeros((n_frames, len(joints), 3))
    rotations = [None] * len(joints)
    column = 0
    for j, joint in enumerate(joints):
        local_t = np.tile(joint["offset"], (n_frames, 1))
        axes, angles = "", []
        for name in joint["channels"]:
            values = frames[:, column]
            column += 1
            axis = "XYZ".index(name[0])
            if name.endswith("position"):
                local_t[:, axis] = values
            else:
                axes += name[0]
                angles.append(values)
        # Upper-case axes are intrinsic rotations: R = R_a0 · R_a1 · R_a2, as BVH defines them.
        local_r = Rotation.from_euler(axes, np.stack(angles, axis=1), degrees=True) if axes \
            else Rotation.identity(n_frames)
        p = joint["parent"]
        if p is None:
            positions[:, j] = local_t
            rotations[j] = local_r
        else:
            positions[:, j] = positions[:, p] + rotations[p].apply(local_t)
            rotations[j] = rotations[p] * local_r
    return positions


@pytest.fixture(scope="module")
def reference():
    joints, frame_time, frames = parse_bvh(CAPTURE)
    positions = forward_kinematics(joints, frames) * CM
    names = [j["name"] for j in joints]
    order = [names.index(n) for n in CAPTURE_JOINTS]
    return positions[:, order], 1.0 / frame_time, joints


@pytest.fixture(scope="module")
def exported(tmp_path_factory, ringside_bin):
    """Positions and fps of the npz that the CLI writes for the capture."""
    out = tmp_path_factory.mktemp("convert") / "capture.npz"
    subprocess.run([str(ringside_bin), "convert", str(CAPTURE), str(out)],
                   cwd=REPO, check=True)
    with np.load(out) as npz:
        return npz["positions"], float(np.asarray(npz["fps"]).reshape(-1)[0])


def test_reference_parser_reads_the_capture(reference):
    positions, fps, joints = reference
    assert positions.shape == (3069, 21, 3)
    assert fps == pytest.approx(100.0, abs=1e-9)
    # The capture's hierarchy has the policy skeleton's parent structure.
    index = {j["name"]: i for i, j in enumerate(joints)}
    for k, name in enumerate(CAPTURE_JOINTS[1:], start=1):
        parent = joints[index[name]]["parent"]
        assert parent == index[CAPTURE_JOINTS[POLICY_PARENTS[k]]], name
    # A standing adult, metres, Y-up: the head is well above the toes on the first frame.
    assert 1.2 < positions[0, 4, 1] - positions[0, 16, 1] < 2.2


def test_exported_positions_match_independent_fk(reference, exported):
    expected, fps, _ = reference
    positions, exported_fps = exported
    assert positions.dtype == np.float32
    assert positions.shape == (1,) + expected.shape
    assert exported_fps == pytest.approx(fps, abs=1e-9)
    error = np.linalg.norm(positions[0].astype(np.float64) - expected, axis=-1)
    worst = np.unravel_index(np.argmax(error), error.shape)
    assert error.max() < TOLERANCE_M, f"frame {worst[0]}, joint {worst[1]}: {error.max():.3g} m"
