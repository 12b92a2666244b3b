"""Write a generated reference doc, or check that the committed one is current (``--check``)."""
from __future__ import annotations

import sys
from pathlib import Path


def write_or_check(doc: Path, text: str, check: bool, script: str) -> int:
    """``--check``: 0 if ``doc`` holds ``text``, else 1 with how to regenerate it; otherwise write it."""
    if check:
        if not doc.exists() or doc.read_text() != text:
            print(f"{doc} is out of date: run scripts/{script}", file=sys.stderr)
            return 1
        return 0
    doc.write_text(text)
    print(f"wrote {doc}")
    return 0
