import json
from pathlib import Path


def load_config(path):
    p = Path(path)
    if p.is_dir():
        p = p / "config.json"
    return json.loads(p.read_text())
