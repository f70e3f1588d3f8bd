"""The reader registry: every format module registers its reader here.

A reader is a format module's four declarations, put together by :func:`register` when the module is
imported (``msdata.io`` imports the built-in ones in sniffing order):

- ``sniff(path, head, options) -> bool``: cheap recognition from the first bytes (or the folder layout);
- an **options dataclass** (frozen, every field with a default): its fields *are* the reader's keyword
  options, with their types, defaults and docstrings;
- ``read(path, options) -> list[Stream]``: the reading, given an instance of that dataclass;
- the writer producing files the reader reads back (or ``None``).

Everything that checks option names derives them from the dataclass: :func:`msdata.io.load` (an
unknown option is a :class:`~msdata.errors.ParameterError` with a "did you mean"),
:func:`msdata.io.reader_options`, the session manifest's checks and the choice between several readers
that recognise a file. A new keyword is accepted by adding a field, nothing else::

    @dataclass(frozen=True)
    class MyOptions:
        gain: float = 1.0
        \"\"\"Factor applied to the accelerations.\"\"\"

    READER = register("mine", "my logger's files", options=MyOptions, sniff=sniff, read=read)
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Generic, TypeVar

from msdata.errors import ParameterError, describe

if TYPE_CHECKING:
    from msdata.stream import Stream

__all__ = [
    "ReaderInfo",
    "did_you_mean",
    "format_names",
    "reader_by_name",
    "readers",
    "register",
    "unregister",
]

OptionsT = TypeVar("OptionsT")
SniffFn = Callable[[Path, bytes, Mapping[str, Any]], bool]


@dataclass(frozen=True)
class ReaderInfo(Generic[OptionsT]):
    """One entry of the reader registry.

    Attributes
    ----------
    name
        Format name, the value of ``load(..., format=name)``.
    description
        One line for ``msdata`` help texts and error messages.
    options_type
        The reader's options dataclass (frozen; one field per keyword option).
    sniff
        ``sniff(path, head, options) -> bool``: whether the reader recognises the file (header bytes
        ``head`` or the folder layout only; ``options`` are the caller's, e.g. a column map).
    read
        ``read(path, options) -> list[Stream]`` with ``options`` an instance of ``options_type``.
    write
        The writer of the format (its files read back to the same samples), or ``None``.
    suffixes
        Usual file suffixes (informative only: the choice is made by content).
    aliases
        Further names ``format=`` accepts.
    """

    name: str
    description: str
    options_type: type[OptionsT]
    sniff: SniffFn
    read: Callable[[Path, OptionsT], list[Stream]]
    write: Callable[..., Path] | None = None
    suffixes: tuple[str, ...] = ()
    aliases: tuple[str, ...] = ()

    @property
    def options(self) -> tuple[str, ...]:
        """The keyword options the reader accepts: the fields of its options dataclass, in order."""
        return tuple(f.name for f in dataclasses.fields(self.options_type))  # type: ignore[arg-type]

    def make_options(self, path: Path | str, given: Mapping[str, Any]) -> OptionsT:
        """The options dataclass from keyword options; an unknown name is a :class:`ParameterError`
        naming the file, the option, what the reader accepts and the closest accepted name."""
        unknown = sorted(set(given) - set(self.options))
        if unknown:
            raise ParameterError(
                describe(
                    f"option(s) not accepted by the {self.name!r} reader",
                    file=path,
                    field=", ".join(unknown),
                    expected="one of " + ", ".join(self.options),
                    found=", ".join(f"{k}={given[k]!r}{did_you_mean(k, self.options)}" for k in unknown),
                )
            )
        return self.options_type(**given)


_READERS: dict[str, ReaderInfo[Any]] = {}
_ALIASES: dict[str, str] = {}


def register(
    name: str,
    description: str,
    *,
    options: type[OptionsT],
    sniff: SniffFn,
    read: Callable[[Path, OptionsT], list[Stream]],
    write: Callable[..., Path] | None = None,
    suffixes: Iterable[str] = (),
    aliases: Iterable[str] = (),
    replace: bool = False,
) -> ReaderInfo[OptionsT]:
    """Add a reader to the registry (after those registered before it: the sniffing order).

    Parameters
    ----------
    name
        Format name (lower case), unique among readers and aliases.
    description
        One line for help texts and error messages.
    options
        A frozen dataclass whose fields, all with defaults, are the reader's keyword options.
    sniff, read, write
        The format module's functions (see :class:`ReaderInfo`).
    suffixes, aliases
        Usual file suffixes; further names ``format=`` accepts.
    replace
        Replace the reader already registered under ``name`` (e.g. a lab's variant of a built-in
        reader), keeping its place in the sniffing order.

    Returns
    -------
    ReaderInfo
        The registry entry.

    Raises
    ------
    TypeError
        ``options`` is not a frozen dataclass with a default for every field.
    ValueError
        The name or an alias is taken (by another reader, or by this one without ``replace``).
    """
    _check_options_type(name, options)
    info = ReaderInfo(
        name, description, options, sniff, read, write, tuple(suffixes), tuple(a.lower() for a in aliases)
    )
    replaced = _READERS.get(info.name) if replace else None
    own = {info.name, *replaced.aliases} if replaced is not None else set()
    taken = [n for n in (info.name, *info.aliases) if (n in _READERS or n in _ALIASES) and n not in own]
    if taken:
        raise ValueError(f"reader {name!r}: format name(s) already registered: {', '.join(taken)}")
    if replaced is not None:
        for a in replaced.aliases:
            del _ALIASES[a]
    _READERS[info.name] = info  # a replaced reader keeps its place
    _ALIASES.update(dict.fromkeys(info.aliases, info.name))
    return info


def _check_options_type(name: str, options: type) -> None:
    params = getattr(options, "__dataclass_params__", None)
    if not dataclasses.is_dataclass(options) or params is None or not params.frozen:
        raise TypeError(f"reader {name!r}: options must be a frozen dataclass, got {options!r}")
    required = [
        f.name
        for f in dataclasses.fields(options)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    if required:
        raise TypeError(f"reader {name!r}: every option needs a default ({', '.join(required)} has none)")


def unregister(name: str) -> None:
    """Remove a reader (and its aliases) from the registry, e.g. a plugin registered by a test."""
    info = _READERS.pop(name)
    for a in info.aliases:
        _ALIASES.pop(a, None)


def readers() -> tuple[ReaderInfo[Any], ...]:
    """The registered readers, in sniffing order."""
    return tuple(_READERS.values())


def format_names(*, aliases: bool = True) -> tuple[str, ...]:
    """Every name ``format=`` accepts: the readers' names, then (``aliases``) their aliases."""
    return (*_READERS, *(_ALIASES if aliases else ()))


def reader_by_name(name: str) -> ReaderInfo[Any]:
    """The reader called ``name`` or one of its aliases (case-insensitive); an unknown name is a
    :class:`ParameterError` listing the readers, with the closest name."""
    key = _ALIASES.get(name.lower(), name.lower())
    if key in _READERS:
        return _READERS[key]
    close = difflib.get_close_matches(name.lower(), list(format_names()), n=1, cutoff=0.6)
    hint = f" (did you mean {_ALIASES.get(close[0], close[0])!r}?)" if close else ""
    raise ParameterError(
        describe(
            "unknown format name",
            field="format",
            expected=" / ".join(repr(r) for r in _READERS),
            found=repr(name) + hint,
        )
    )


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices``, or ``""``.

    >>> did_you_mean("rate", ("rate_hz", "name")), did_you_mean("zzz", ("rate_hz",))
    (" (did you mean 'rate_hz'?)", '')
    """
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
