"""Throughput of the Python layer over the Rust env, beside the same work in Rust measured in this run.

    .venv/bin/python examples/bench_env.py

Prints frames per second of the vector env through Gymnasium (`make_vec`, 64 bouts, all cores) and of the
single env, the Python overhead per step (Python step time minus the Rust core's own step time, measured
by `ringside bench env` in the same run), and their ratio.
"""

import json
import pathlib
import subprocess
import time

import gymnasium as gym
import numpy as np

import ringside  # noqa: F401

REPO = pathlib.Path(__file__).resolve().parents[1]


def vector_fps(num_envs, steps, opponent):
    envs = gym.make_vec("ringside/Boxing-v0", num_envs=num_envs, vectorization_mode="vector_entry_point",
                        opponent=opponent, max_frames=1800)
    envs.reset(seed=0)
    a = np.zeros(envs.action_space.shape, dtype=np.float32)
    for _ in range(10):
        envs.step(a)
    t = time.perf_counter()
    for _ in range(steps):
        envs.step(a)
    return num_envs * steps / (time.perf_counter() - t)


def single_step_us(steps):
    env = gym.make("ringside/Boxing-v0", max_frames=100000).unwrapped
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    t = time.perf_counter()
    for _ in range(steps):
        if any(env.step(a)[2:4]):
            env.reset()
    return (time.perf_counter() - t) / steps * 1e6


def main():
    binary = REPO / "target" / "release" / "ringside"
    rust = json.loads(subprocess.run([str(binary), "bench", "env", "--json", "--steps", "200"], check=True,
                                     capture_output=True, text=True).stdout)
    py_vec = vector_fps(64, 200, "replay")
    py_single = single_step_us(2000)
    rust_vec = rust["external_pose_vs_replay_fps"]
    overhead_vec_us = (64 / py_vec - 64 / rust_vec) * 1e6
    print(f"vector env, 64 bouts, external (pose) vs replay: Python {py_vec:,.0f} frames/s, Rust {rust_vec:,.0f} frames/s "
          f"(Python/Rust {py_vec / rust_vec:.2f}); Python overhead {overhead_vec_us:.0f} us per vector step")
    print(f"single env step through Gymnasium: {py_single:.1f} us (Rust core with 2 threads: {1e6 / rust_vec:.1f} us per frame)")


if __name__ == "__main__":
    main()
