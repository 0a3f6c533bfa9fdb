"""Record the sha256 of each shipped model file in its metadata (models written before checksums
existed); `aptk` checks them on every load. Run after replacing a model file by hand:

    .venv/bin/python scripts/stamp_model_checksums.py [models]

Detectors: models/detectors/NAME.json gets "sha256" of NAME.onnx. NLU: models/nlu/NAME.json gets
"sha256" of NAME.safetensors (parser.json has no separate weights file).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from toolkit.atomic import write_text_atomic  # noqa: E402
from toolkit.integrity import sha256_file  # noqa: E402


def stamp(meta_path: Path, weights: Path) -> bool:
    text = meta_path.read_text(encoding="utf-8")
    meta = json.loads(text)
    digest = sha256_file(weights)
    if meta.get("sha256") == digest:
        return False
    meta["sha256"] = digest
    indent = 1 if text.startswith("{\n ") and not text.startswith("{\n  ") else 2
    write_text_atomic(meta_path, json.dumps(meta, indent=indent) + "\n")
    return True


def main(models: Path) -> int:
    changed = 0
    for onnx in sorted((models / "detectors").glob("*.onnx")):
        if onnx.with_suffix(".json").is_file():
            changed += stamp(onnx.with_suffix(".json"), onnx)
    for st in sorted((models / "nlu").glob("*.safetensors")):
        if st.with_suffix(".json").is_file():
            changed += stamp(st.with_suffix(".json"), st)
    print(f"{changed} metadata files updated under {models}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "models"))
