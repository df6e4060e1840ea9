"""Command-line options generated from a stage's frozen settings dataclass.

A settings class is the one definition of its stage's options: each field becomes an option
(``budget_seconds`` -> ``--budget-seconds``), its attribute docstring becomes the option's help,
its default the option's default. ``setting(...)`` adds what a field alone cannot say (choices,
a metavar, a flag for a bool that defaults to True, a parser for values that are not a plain
number or string). A field marked ``experimental`` is accepted on the command line but left out
of ``--help``: it is there for the benchmarks in bench/, not for users.

    @dataclass(frozen=True)
    class FitSettings(Validated):
        budget_seconds: float = 60.0
        \"\"\"wall-clock budget of the search\"\"\"

    add_options(parser, FitSettings)          # in the subcommand
    settings = from_args(FitSettings, args)   # validated on construction (InputError)

A small generator of our own rather than tyro, cyclopts or jsonargparse: the settings classes
stay plain frozen dataclasses with attribute docstrings (the Python API's documentation too),
the subcommands keep argparse (the one parser `stillwave --help` assembles), and the package
gains no dependency.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import textwrap
import types
import typing
from pathlib import Path
from typing import Any, Callable, Iterable

__all__ = ["setting", "Validated", "field_docs", "add_options", "from_args", "option_dests", "option_flag"]

_META = "stillwave.option"


def setting(default: Any = dataclasses.MISSING, *, choices: Iterable | None = None, metavar: str | None = None,
            flag: str | None = None, parse: Callable[[Any], Any] | None = None, repeat: bool = False,
            experimental: bool = False, help_default: bool = True) -> Any:
    """A settings field with what its option needs beyond its type and default.

    ``flag``: the option's name when it is not the field's (``--no-sheet`` for ``sheet=True``);
    ``parse``: turns the command-line string (or, with ``repeat``, the list of strings) into the
    field's value; ``repeat``: the option may be given several times; ``experimental``: accepted
    but hidden from ``--help``; ``help_default``: append "(default X)" to the help."""
    meta = {"choices": None if choices is None else tuple(choices), "metavar": metavar, "flag": flag,
            "parse": parse, "repeat": repeat, "experimental": experimental, "help_default": help_default}
    if isinstance(default, (list, dict, set)):
        frozen = default
        return dataclasses.field(default_factory=lambda: type(frozen)(frozen), metadata={_META: meta})
    return dataclasses.field(default=default, metadata={_META: meta})


class Validated:
    """Mixin for the settings dataclasses: ``validate()`` runs once, on construction, and raises
    InputError named after the command line's option."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:  # pragma: no cover - each settings class has its own
        pass


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """{field name: its attribute docstring} of a dataclass (the string literal that follows the
    field in the class body), through its base classes."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if klass is object or not dataclasses.is_dataclass(klass):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for a, b in zip(body, body[1:]):
            if (isinstance(a, ast.AnnAssign) and isinstance(a.target, ast.Name) and isinstance(b, ast.Expr)
                    and isinstance(b.value, ast.Constant) and isinstance(b.value.value, str)):
                docs[a.target.id] = " ".join(b.value.value.split())
    return docs


def option_flag(f: dataclasses.Field) -> str:
    """The option of a field: its ``flag``, or ``--`` and the name with dashes."""
    meta = f.metadata.get(_META, {})
    return meta.get("flag") or "--" + f.name.replace("_", "-")


def _base_type(tp: Any) -> tuple[Any, bool]:
    """(the type without None, whether None is allowed)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        optional = len(args) < len(typing.get_args(tp))
        # str | Path (| None): a path given as a string
        if len(args) > 1 and all(a in (str, Path) for a in args):
            return str, optional
        return (args[0] if len(args) == 1 else str), optional
    return tp, False


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return None


def _shown(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (tuple, list)) and v and all(isinstance(x, int) for x in v) and len(v) == 2:
        return f"{v[0]}x{v[1]}"
    return str(v)


def add_options(parser: argparse.ArgumentParser, cls: type, *, only: Iterable[str] | None = None,
                skip: Iterable[str] = (), defaults: dict[str, Any] | None = None, show_experimental: bool = False) -> None:
    """Add an option for each field of ``cls`` (or of those in ``only``, less ``skip``).
    ``defaults`` replaces a field's default on this command (the default shown in --help too);
    ``show_experimental`` lists the experimental fields in --help too (a diagnostic command)."""
    hints = typing.get_type_hints(cls)
    docs = field_docs(cls)
    only = None if only is None else set(only)
    skip = set(skip)
    defaults = defaults or {}
    for f in dataclasses.fields(cls):
        if (only is not None and f.name not in only) or f.name in skip:
            continue
        meta = f.metadata.get(_META, {})
        tp, optional = _base_type(hints[f.name])
        default = defaults.get(f.name, _default(f))
        help_text = docs.get(f.name, "")
        kw: dict[str, Any] = {"dest": f.name}
        if tp is bool and not meta.get("parse"):
            # a bool that defaults to True is switched off by its flag (--no-sheet)
            kw["action"] = "store_false" if default else "store_true"
            kw["default"] = default
            if default:
                help_text = f"{help_text} (on by default: this option turns it off)"
        else:
            kw["default"] = default
            if meta.get("repeat"):
                kw["action"] = "append"
                kw["default"] = None
            elif not meta.get("parse"):
                kw["type"] = tp if tp in (int, float, str) else str
            if meta.get("choices"):
                kw["choices"] = meta["choices"]
            if meta.get("metavar"):
                kw["metavar"] = meta["metavar"]
            if meta.get("help_default", True) and not (default is None or default is False or default in ((), [], "", {})):
                help_text = f"{help_text} (default {_shown(default)})"
        kw["help"] = argparse.SUPPRESS if meta.get("experimental") and not show_experimental else help_text
        parser.add_argument(option_flag(f), **kw)


def option_dests(cls: type) -> set[str]:
    """The argparse destinations :func:`add_options` makes for ``cls``: its field names."""
    return {f.name for f in dataclasses.fields(cls)}


def from_args(cls: type, args: argparse.Namespace, **overrides: Any) -> Any:
    """An instance of ``cls`` from the parsed options that :func:`add_options` added (fields whose
    option the command did not add keep their defaults); ``overrides`` win. Validated on
    construction."""
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name in overrides or not hasattr(args, f.name):
            continue
        v = getattr(args, f.name)
        meta = f.metadata.get(_META, {})
        if meta.get("repeat"):
            v = tuple(v or ())
            if meta.get("parse"):
                v = meta["parse"](v)
            elif not v:
                continue
        elif meta.get("parse") and isinstance(v, str):
            v = meta["parse"](v)
        kw[f.name] = v
    kw.update(overrides)
    return cls(**kw)
