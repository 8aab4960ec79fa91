"""Build stamps: a target is up to date when it was made from the same inputs and has not changed since.

A stamp file beside the build records the digest of the inputs and of the target it gave.
"""

import hashlib
import json
from pathlib import Path


def _digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def up_to_date(target, stamp, inputs):
    target, stamp = Path(target), Path(stamp)
    if not (target.is_file() and stamp.is_file()):
        return False
    try:
        recorded = json.loads(stamp.read_text())
    except ValueError:
        return False
    return recorded == {"inputs": inputs, "target": _digest(target)}


def record(target, stamp, inputs):
    Path(stamp).write_text(json.dumps({"inputs": inputs, "target": _digest(target)}, indent=1) + "\n")
