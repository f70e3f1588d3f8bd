"""Smaller sessions made from the bundled sample (for the report, README and CLI tests)."""

from __future__ import annotations

import re
import shutil
import tomllib
from pathlib import Path

from msdata.runner import sample_session_path

SAMPLE = sample_session_path()


def make_session(dst: Path, drives: list[str], rename: dict[str, str] | None = None) -> Path:
    """The sample session restricted to ``drives`` (and their participants); ids renamed by
    ``rename`` (drive and participant ids, in the manifest only: the files keep their folders)."""
    text = (SAMPLE / "session.toml").read_text(encoding="utf-8")
    data = tomllib.loads(text)
    keep = [d for d in data["drives"] if d["id"] in drives]
    people = {d["driver"] for d in keep} | {d["passenger"] for d in keep if d.get("passenger")}
    head, _, rest = text.partition("[[drives]]")
    blocks = ["[[drives]]" + b for b in ("[[drives]]" + rest).split("[[drives]]")[1:]]
    kept = [b for b in blocks if _block_id(b) in drives]
    pre, _, parts = head.partition("[[participants]]")
    pblocks = ["[[participants]]" + b for b in ("[[participants]]" + parts).split("[[participants]]")[1:]]
    pkept = [b for b in pblocks if _block_id(b) in people]
    body = "".join(pkept) + "".join(kept)
    for old, new in (rename or {}).items():
        body = re.sub(rf'(id|driver|passenger) = "{re.escape(old)}"', rf'\1 = "{new}"', body)
    dst.mkdir(parents=True)
    (dst / "session.toml").write_text(pre + body, encoding="utf-8")
    for d in keep:
        shutil.copytree(SAMPLE / "raw" / d["id"], dst / "raw" / d["id"])
        ratings = dst / "raw" / d["id"] / "ratings.csv"
        if ratings.is_file() and rename:  # the raters are participants: their ids renamed too
            table = ratings.read_text(encoding="utf-8")
            for old, new in rename.items():
                table = re.sub(rf"^{re.escape(old)},", f"{new},", table, flags=re.M)
            ratings.write_text(table, encoding="utf-8")
    return dst


def _block_id(block: str) -> str:
    m = re.search(r'^id = "([^"]+)"', block, re.M)
    assert m is not None
    return m.group(1)
