"""What made a stage's outputs: a key over the stage's options and the files it read.

Every stage's report (``reconstruction.json``, ``segment.json``, ``localize.json``) is its
completion record: written last, under a temporary name renamed into place, and carrying
``made_from``, a hash of the stage's options and of its inputs' bytes (the images, or the reports
of the stages before it, which carry their own keys). A stage is done when its report holds the
key that its options and inputs give now; otherwise it runs again, so an interrupted stage is
redone and a change anywhere upstream (other photos, other weights, another inference plan)
reaches every stage after it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import asdict, is_dataclass
from pathlib import Path

KEY_FIELD = "made_from"
NOT_PART_OF_THE_KEY = ("overwrite",)
"""Options that say how to run a stage, not what it makes."""


def file_digest(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def options_doc(options: object) -> dict:
    """A stage's options (a dataclass) as JSON values, without those that do not change its outputs."""
    doc = json.loads(json.dumps(asdict(options) if is_dataclass(options) else options, default=str))
    return {k: v for k, v in doc.items() if k not in NOT_PART_OF_THE_KEY}


def stage_key(options: object, inputs: Iterable[Path]) -> str:
    """The key of a stage run with these options on these files (by name and content)."""
    digest = hashlib.sha256(json.dumps(options_doc(options), sort_keys=True).encode())
    for path in sorted(Path(p) for p in inputs):
        digest.update(f"{path.name}:{file_digest(path)};".encode())
    return digest.hexdigest()


def is_done(report: Path, key: str) -> bool:
    """Whether the report exists and was made from the inputs and options the key stands for."""
    try:
        return json.loads(Path(report).read_text()).get(KEY_FIELD) == key
    except (OSError, ValueError, AttributeError):  # missing, half-written or foreign: not done
        return False


def write_record(path: Path, doc: dict, key: str | None = None) -> None:
    """Write a JSON file under a temporary name and rename it into place, with the key when given:
    a full disk or an interrupt leaves the old file or none, never half a one."""
    path = Path(path)
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(json.dumps(doc if key is None else {**doc, KEY_FIELD: key}, indent=1) + "\n")
    partial.replace(path)
