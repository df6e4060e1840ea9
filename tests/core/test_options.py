"""Each stage's settings dataclass is the one definition of its options.

For every subcommand: every option is a settings field (or one of the few arguments that say
what to work on, where to write, or how verbose to be), and every settings field is an option;
every field has a docstring (its --help); the defaults the parser gives are the dataclass's; the
options a user tunes are in --help, the experimental ones are accepted but not shown.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib

import pytest

from stillwave.cli import STAGE_MODULES, build_parser
from stillwave.options import _META, field_docs, from_args, option_flag

#: The arguments a command may have beyond its settings: what it works on (a photo, a scene, a
#: parameter file, a mask made elsewhere, --set edits), where it writes, how it talks.
NOT_SETTINGS = {"photo", "scene", "dir", "input", "out", "output", "mask", "reflection", "params", "set", "full",
                "force", "quiet", "example", "serve", "port", "no_balls", "photos", "photo_or_scene"}


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _declared() -> dict[str, tuple]:
    out = {}
    for name in STAGE_MODULES:
        out.update(importlib.import_module(name).OPTIONS)
    return out


def _fields(entries) -> dict[str, tuple[type, dataclasses.Field]]:
    out = {}
    for entry in entries:
        cls, only = entry if isinstance(entry, tuple) else (entry, None)
        for f in dataclasses.fields(cls):
            if only is None or f.name in only:
                out[f.name] = (cls, f)
    return out


PARSER = build_parser()
SUBS = _subparsers(PARSER)
DECLARED = _declared()


def test_every_subcommand_declares_its_options():
    assert set(SUBS) == set(DECLARED)


@pytest.mark.parametrize("command", sorted(DECLARED))
def test_options_are_the_settings_fields_and_the_reverse(command):
    entries, inputs = DECLARED[command]
    fields = _fields(entries)
    dests = {a.dest for a in SUBS[command]._actions if a.dest != "help"}
    assert not set(inputs) & set(fields), "an argument that is also a settings field"
    assert set(inputs) <= NOT_SETTINGS, f"{sorted(set(inputs) - NOT_SETTINGS)}: a setting outside the settings class"
    assert dests - set(inputs) - set(fields) == set(), "options that are no settings field"
    assert set(fields) - dests == set(), "settings fields without an option"
    assert set(inputs) - dests == set(), "declared arguments the command does not have"


@pytest.mark.parametrize("command", sorted(DECLARED))
def test_fields_have_help_and_the_parser_their_defaults(command):
    entries, _ = DECLARED[command]
    actions = {a.dest: a for a in SUBS[command]._actions}
    for name, (cls, f) in _fields(entries).items():
        assert field_docs(cls).get(name), f"{cls.__name__}.{name} has no docstring (its --help)"
        assert option_flag(f) in actions[name].option_strings
    # parsed with no option at all, the settings come out as the dataclass's defaults
    required = {"render": ["D", "-o", "x.mp4"], "animate": ["-o", "D"], "timelapse": ["P", "-o", "D"],
                "scene": ["P", "-o", "D"], "batch": ["P", "-o", "D"], "segment": ["P"], "fit": ["D"], "energy": ["D"], "view": ["D"], "reflect": ["D"], "studio": []}
    args = PARSER.parse_args([command, *required[command]])
    for entry in entries:
        cls, only = entry if isinstance(entry, tuple) else (entry, None)
        if only is None and command != "energy":
            assert from_args(cls, args) == cls(), f"{command}: the parser's defaults are not {cls.__name__}'s"


@pytest.mark.parametrize("command", sorted(DECLARED))
def test_help_lists_what_a_user_tunes_and_hides_experiments(command):
    entries, _ = DECLARED[command]
    text = SUBS[command].format_help()
    for name, (cls, f) in _fields(entries).items():
        experimental = f.metadata.get(_META, {}).get("experimental", False)
        if command == "energy":  # a diagnostic command: it shows the fit's energy options
            experimental = False
        shown = option_flag(f) + " " in text or option_flag(f) + "\n" in text or option_flag(f) + "," in text
        assert shown != experimental, f"{command} --help {'hides' if not shown else 'shows'} {option_flag(f)}"


def test_fit_help_lists_only_what_a_user_tunes():
    text = SUBS["fit"].format_help()
    options = sorted(s for a in SUBS["fit"]._actions for s in a.option_strings
                     if s.startswith("--") and s in text)
    assert options == ["--budget-seconds", "--help", "--max-evals", "--quiet", "--resume", "--seed", "--vgg16"]


def test_an_experimental_option_is_still_accepted():
    from stillwave.fit.settings import FitSettings

    args = PARSER.parse_args(["fit", "D", "--optimizer", "cmaes", "--refine", "none", "--fine-share", "0.5"])
    s = from_args(FitSettings, args)
    assert (s.optimizer, s.refine, s.fine_share) == ("cmaes", None, 0.5)
