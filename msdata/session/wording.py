"""The words of the manifest's problems: how a found value is shown, what a type is called, the
"did you mean" hint. Every text :mod:`msdata.session` reports uses these."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any


def _hint(word: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _as_tuple(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def _type_name(kind: type | tuple[type, ...]) -> str:
    names = {
        str: "a string",
        int: "an integer",
        float: "a number",
        bool: "true/false",
        dict: "a table",
        list: "a list",
    }
    return " or ".join(names.get(k, k.__name__) for k in _as_tuple(kind))


def _show(val: Any) -> str:
    tname = {
        str: "string",
        int: "integer",
        float: "number",
        bool: "boolean",
        dict: "table",
        list: "list",
    }.get(type(val), type(val).__name__)
    text = repr(val)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{tname} {text}"
