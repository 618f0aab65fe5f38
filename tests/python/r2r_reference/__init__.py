"""An independent PyTorch implementation of Ready-to-React, written from the spec
(shared/reference/ready-to-react.md §3-§5), sharing no code with the Rust crate. Used by the parity tests
(tests/python/test_policy_*.py) and as the PyTorch peer of `ringside bench policy`.

Module names follow the reference state-dict layout, so a Rust checkpoint (safetensors) loads with
`load_state_dict(strict=False)` (the Rust files also hold the quantiser's EMA statistics).
"""

from .config import load_config  # noqa: F401
from .vqvae import VQVAE  # noqa: F401
from .network import ConditionNet, OnlineDecoder, Stage2  # noqa: F401
from .diffusion import CosineSchedule  # noqa: F401
from .io import load_safetensors  # noqa: F401
