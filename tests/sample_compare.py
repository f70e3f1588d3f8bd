"""Value-by-value comparison of two generated sample sessions (``tests/test_sample_session.py``).

Across package versions and CPUs the generator's floats differ in their last bits, so two generations
are compared value by value, not byte by byte:

- **text files** (``.txt``, ``.csv``, ``.toml``, ``.md``): split into numbers and the text between them;
  the text must be identical, the numbers equal within ``rel`` (relative) or within one unit of the
  last digit printed (a value printed with 3 decimals is only defined to 0.001: a last-bit change of a
  value at a rounding boundary flips that digit);
- **JSON** (``truth.json``): the same structure, every string, int and bool identical, every float within
  ``rel`` (``abs_floor`` for values that are zero in one of them); the ``generated_with`` record of the
  package versions is not compared;
- **binary recordings** (ROS1 bags, MCAP): read with :func:`msdata.load`; the same streams, sample
  counts, metadata and times (int ns, within 1 ns), and every value within ``rel`` of the largest
  magnitude of its column (its scale: rounding noise of a near-zero sample is relative to the signal, not
  to itself).

Each difference is one line naming the file, the place (line and column, JSON path, stream and column)
and both values.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

TEXT_SUFFIXES = (".txt", ".csv", ".toml", ".md")
BINARY_SUFFIXES = (".bag", ".mcap")
UNCOMPARED_KEYS = ("generated_with",)

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def all_files(root: Path) -> list[str]:
    """Every file below ``root``, relative, sorted."""
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())


def _last_digit(token: str) -> float:
    """One unit of the last digit printed in ``token`` (``"-22.327"`` → 0.001; ``"1e-5"`` → 0)."""
    if "e" in token.lower() or "." not in token:
        return 0.0
    return 10.0 ** -len(token.split(".")[1])


def _close(a: float, b: float, rel: float, absolute: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= max(rel * max(abs(a), abs(b)), absolute)


def compare_text(name: str, a: str, b: str, rel: float) -> list[str]:
    """Differences of two text files: text between numbers identical, numbers close."""
    out: list[str] = []
    la, lb = a.splitlines(), b.splitlines()
    if len(la) != len(lb):
        return [f"{name}: {len(la)} lines against {len(lb)}"]
    for i, (x, y) in enumerate(zip(la, lb, strict=True), start=1):
        if x == y:
            continue
        if _NUMBER.split(x) != _NUMBER.split(y):
            out.append(f"{name}:{i}: text differs: {x!r} against {y!r}")
            continue
        for tx, ty in zip(_NUMBER.findall(x), _NUMBER.findall(y), strict=True):
            unit = max(_last_digit(tx), _last_digit(ty))
            if not _close(float(tx), float(ty), rel, unit * (1.0 + 1e-9)):
                out.append(f"{name}:{i}: {tx} against {ty}")
    return out


def compare_json(name: str, a: Any, b: Any, rel: float, abs_floor: float, path: str = "") -> list[str]:
    """Differences of two JSON documents (floats within ``rel``, everything else identical)."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = [k for k in a if k not in UNCOMPARED_KEYS or path]
        if set(keys) != {k for k in b if k not in UNCOMPARED_KEYS or path}:
            return [f"{name}:{path or '/'}: keys {sorted(set(a) ^ set(b))} differ"]
        return [d for k in keys for d in compare_json(name, a[k], b[k], rel, abs_floor, f"{path}/{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{name}:{path}: {len(a)} items against {len(b)}"]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in compare_json(name, x, y, rel, abs_floor, f"{path}[{i}]")
        ]
    if isinstance(a, float) or isinstance(b, float):
        ok = (
            isinstance(a, int | float)
            and isinstance(b, int | float)
            and _close(float(a), float(b), rel, abs_floor)
        )
        return [] if ok else [f"{name}:{path}: {a!r} against {b!r}"]
    return [] if a == b else [f"{name}:{path}: {a!r} against {b!r}"]


def _arrays(stream: Any) -> dict[str, np.ndarray]:
    """A stream's value arrays by name (``t`` in seconds from its epoch; acc, gyr, quat, extras)."""
    out = {"t": np.asarray(stream.t, dtype=np.float64)}
    for k in ("acc", "gyr", "quat"):
        if getattr(stream, k) is not None:
            out[k] = np.asarray(getattr(stream, k), dtype=np.float64)
    out.update({f"extras.{k}": np.asarray(v, dtype=np.float64) for k, v in stream.extras.items()})
    return out


def compare_binary(name: str, a: Path, b: Path, rel: float) -> list[str]:
    """Differences of two recordings read with :func:`msdata.load`: the same streams and metadata, every
    array within ``rel`` of its largest magnitude, the epochs within 1 ns."""
    import msdata

    sa, sb = msdata.load(a), msdata.load(b)
    if [s.name for s in sa] != [s.name for s in sb]:
        return [f"{name}: streams {[s.name for s in sa]} against {[s.name for s in sb]}"]
    out: list[str] = []
    meta = ("format", "device", "frame_id", "clock", "reference_frame", "sensor_axes", "vector_frame")
    for x, y in zip(sa, sb, strict=True):
        where = f"{name}[{x.name}]"
        out += [
            f"{where}.{m}: {getattr(x, m)!r} against {getattr(y, m)!r}"
            for m in meta
            if getattr(x, m) != getattr(y, m)
        ]
        if abs(int(x.epoch_ns) - int(y.epoch_ns)) > 1:
            out.append(f"{where}.epoch_ns: {x.epoch_ns} against {y.epoch_ns}")
        ax, ay = _arrays(x), _arrays(y)
        if {k: v.shape for k, v in ax.items()} != {k: v.shape for k, v in ay.items()}:
            shapes = [[(k, v.shape) for k, v in arrays.items()] for arrays in (ax, ay)]
            out.append(f"{where}: arrays {shapes[0]} against {shapes[1]}")
            continue
        for k, u in ax.items():
            v = ay[k]
            if not np.array_equal(np.isfinite(u), np.isfinite(v)):
                out.append(f"{where}.{k}: NaN at other samples")
                continue
            ok = np.isfinite(u)
            scale = float(np.max(np.abs(u[ok]), initial=0.0))
            err = float(np.max(np.abs(u[ok] - v[ok]), initial=0.0))
            if err > rel * scale:
                out.append(f"{where}.{k}: differs by up to {err:.3g} (scale {scale:.3g})")
    return out


def compare_trees(a: Path, b: Path, *, rel: float = 1e-9, abs_floor: float = 1e-12) -> list[str]:
    """Every difference between the sample sessions in ``a`` and ``b`` beyond the tolerances."""
    fa, fb = all_files(a), all_files(b)
    if fa != fb:
        return [f"files differ: {sorted(set(fa) ^ set(fb))}"]
    out: list[str] = []
    for f in fa:
        pa, pb = a / f, b / f
        if pa.read_bytes() == pb.read_bytes():
            continue
        if f.endswith(".json"):
            ja, jb = (json.loads(p.read_text(encoding="utf-8")) for p in (pa, pb))
            out += compare_json(f, ja, jb, rel, abs_floor)
        elif f.endswith(TEXT_SUFFIXES):
            out += compare_text(f, pa.read_text(encoding="utf-8"), pb.read_text(encoding="utf-8"), rel)
        elif f.endswith(BINARY_SUFFIXES):
            out += compare_binary(f, pa, pb, rel)
        else:
            out.append(f"{f}: bytes differ and no value comparison is defined for this kind of file")
    return out
