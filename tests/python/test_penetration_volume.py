"""The paper's penetration volume (Ready-to-React Table 12), Rust against trimesh + manifold3d.

The Rust example `volume_cases` poses 200 random pairs of synthetic boxers that overlap by varied amounts
(clinches with arms inside torsos, punches at range), builds each body's 20 bone prisms (triangular, 5 cm
centroid-to-vertex, vertices rounded to 1 mm) and writes the prism vertices, the joint positions and its
penetration volumes to an `.npz`. Here:

1. The prism vertices are rebuilt in numpy from the joints by the documented construction (ring basis
   u = normalize(cross(d, +x)), or +y when that vanishes, v = cross(d, u), angles linspace(0, 2π, 4)[:3],
   np.round(·, 3)) and must equal the Rust ones.
2. Each prism becomes a watertight convex trimesh (qhull's hull of its 6 vertices, duplicates merged), each
   body the manifold3d union of its 20 prisms, and `a.intersection(b)` (manifold engine) gives the volume
   in cm³. Rust must agree within max(2%, 0.5 cm³) on every frame, and its union volume of each body within
   the same tolerance.
3. At least 150 frames overlap by more than 1 cm³, so the comparison exercises real overlaps.

The example is built by `rust_examples.example` (or taken from $RINGSIDE_VOLUME_CASES, a path to the built
example binary).

Run with: .venv/bin/python -m pytest tests/python/test_penetration_volume.py -q
"""

import os
import pathlib
import subprocess

import numpy as np
import pytest
import trimesh

from rust_examples import example

REPO = pathlib.Path(__file__).resolve().parents[2]
FRAMES = 200
RADIUS = 0.05
KINEMATIC_CHAINS = [[0, 1, 2, 3, 4], [2, 5, 6, 7, 8], [2, 9, 10, 11, 12], [0, 13, 14, 15, 16], [0, 17, 18, 19, 20]]
BONES = [(c[i], c[i + 1]) for c in KINEMATIC_CHAINS for i in range(len(c) - 1)]
M3_TO_CM3 = 1e6
REL_TOL = 0.02
ABS_TOL_CM3 = 0.5


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    out = tmp_path_factory.mktemp("volume") / "cases.npz"
    exe = os.environ.get("RINGSIDE_VOLUME_CASES")
    if exe:
        cmd = [exe, str(out)]
    else:
        cmd = [str(example("volume_cases")), str(out)]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stderr}"
    print(proc.stderr.strip())
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


def reference_prism(p, c):
    """The prism vertices of bone p -> c by the documented construction, in numpy."""
    axis = c - p
    n = np.linalg.norm(axis)
    d = axis / n if n > 0 else np.array([0.0, 1.0, 0.0])
    u = np.cross(d, [1.0, 0.0, 0.0])
    if np.linalg.norm(u) < 1e-6:
        u = np.cross(d, [0.0, 1.0, 0.0])
    u = u / np.linalg.norm(u)
    v = np.cross(d, u)
    theta = np.linspace(0.0, 2.0 * np.pi, 4)[:3]
    ring = RADIUS * (np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * v)
    return np.round(np.concatenate([p + ring, c + ring]), 3)


def body_mesh(prism_vertices):
    parts = []
    for verts in prism_vertices:
        hull = trimesh.convex.convex_hull(verts)
        hull.merge_vertices()
        assert hull.is_watertight and hull.is_volume and len(hull.vertices) == 6
        parts.append(hull)
    return trimesh.boolean.union(parts, engine="manifold")


def test_shapes(cases):
    assert cases["vertices_a"].shape == (FRAMES, 20, 6, 3)
    assert cases["vertices_b"].shape == (FRAMES, 20, 6, 3)
    assert cases["volume_cm3"].shape == (FRAMES,)
    assert np.isfinite(cases["volume_cm3"]).all() and (cases["volume_cm3"] >= 0).all()


def test_prism_vertices_follow_the_protocol(cases):
    for side in "ab":
        joints, verts = cases[f"joints_{side}"], cases[f"vertices_{side}"]
        for t in range(FRAMES):
            expect = np.stack([reference_prism(joints[t, p], joints[t, c]) for p, c in BONES])
            np.testing.assert_allclose(verts[t], expect, rtol=0, atol=1e-12, err_msg=f"body {side}, frame {t}")
        # On the millimetre grid, and 5 cm from the bone axis up to the rounding.
        assert np.abs(verts * 1000 - np.round(verts * 1000)).max() < 1e-9
        p = joints[:, [b[0] for b in BONES]][:, :, None]
        c = joints[:, [b[1] for b in BONES]][:, :, None]
        d = (c - p) / np.linalg.norm(c - p, axis=-1, keepdims=True)
        w = verts - p
        radial = np.linalg.norm(w - (w * d).sum(-1, keepdims=True) * d, axis=-1)
        assert np.abs(radial - RADIUS).max() <= 0.5e-3 * np.sqrt(3) + 1e-12


def test_volume_matches_trimesh_manifold(cases):
    rust = cases["volume_cm3"]
    ref = np.zeros(FRAMES)
    union_ref = np.zeros((FRAMES, 2))
    for t in range(FRAMES):
        a = body_mesh(cases["vertices_a"][t])
        b = body_mesh(cases["vertices_b"][t])
        ref[t] = a.intersection(b, engine="manifold").volume * M3_TO_CM3
        union_ref[t] = a.volume * M3_TO_CM3, b.volume * M3_TO_CM3
    err = np.abs(rust - ref)
    tol = np.maximum(REL_TOL * ref, ABS_TOL_CM3)
    print(f"penetration volume vs trimesh: max abs {err.max():.3g} cm³, "
          f"max rel {(err / np.maximum(ref, 1e-9))[ref > 1].max():.3g} (frames > 1 cm³)")
    bad = np.flatnonzero(err > tol)
    assert bad.size == 0, f"frames {bad[:10].tolist()}: rust {rust[bad[:10]]} vs trimesh {ref[bad[:10]]}"
    union_rust = np.stack([cases["union_volume_a_cm3"], cases["union_volume_b_cm3"]], axis=1)
    assert (np.abs(union_rust - union_ref) <= np.maximum(REL_TOL * union_ref, ABS_TOL_CM3)).all()
    overlapping = int((ref > 1.0).sum())
    assert overlapping >= 150, f"only {overlapping} frames overlap by more than 1 cm³"
