"""The command line both PyTorch peers of `ringside bench` share: the model config, torch's thread count
(one inter-op thread, as tch runs), the batch and the number of timed steps."""
import argparse
import json
from pathlib import Path

import torch


def parse(default_batch, extra=()):
    """Parses the shared flags plus `extra` (pairs of a flag and its add_argument keywords), sets torch's
    threads and returns (args, the config as a dict)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batch", type=int, default=default_batch)
    ap.add_argument("--steps", type=int, default=10)
    for flag, kw in extra:
        ap.add_argument(flag, **kw)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already set in this process
        pass
    return a, json.loads(Path(a.config).read_text())
