"""A study as one record: its name, help text, options with their defaults, and how it runs.

Each study module exports its ``Study``; ``cyborgsim.studies.registry`` lists them and the CLI
builds its flags, ``--help`` and refusals from them.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable
from pathlib import Path

from cyborgsim.studies.runner import RunnerConfig

SEED_MAX = 2**31 - 1  # as a scenario's seed and cohort_seed

# Run a study: (output folder, the options by name, the runner's config or None) -> summary.
StudyRun = Callable[[Path, dict[str, object], RunnerConfig | None], dict]


def number(kind: type, low: float, high: float, exclusive_low: bool = False
           ) -> Callable[[str], int | float]:
    """An argparse type: ``kind`` (int or float) in [low, high] (low excluded if asked)."""
    noun = "an integer" if kind is int else "a number"
    shown = (lambda v: str(int(v))) if kind is int else (lambda v: f"{v:g}")
    allowed = f"{noun} {'>' if exclusive_low else '>='} {shown(low)} and <= {shown(high)}"

    def parse(text: str) -> int | float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {noun}; allowed: {allowed}"
                                             ) from None
        if not (value > low if exclusive_low else value >= low) or not value <= high:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range; allowed: {allowed}")
        return value
    parse.__name__ = noun
    return parse


@dataclasses.dataclass(frozen=True)
class Option:
    """One option of a study: ``--name`` (underscores become dashes) with its default.

    ``parse`` is the argparse type (None: text); ``choices`` the values allowed (checked per
    study, so two studies may allow different ones); ``default_text`` what ``--help`` shows
    for a default of None; ``metavar`` the argparse metavar.
    """

    name: str
    default: object
    help: str
    parse: Callable[[str], object] | None = None
    choices: tuple[str, ...] | None = None
    default_text: str | None = None
    metavar: str | None = None

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")


def seed_option() -> Option:
    """``--seed``: the cohort and random-stream seed, default 0."""
    return Option("seed", 0, "cohort and random-stream seed (default 0)",
                  number(int, 0, SEED_MAX))


def insects_option(default: int) -> Option:
    """``--insects``: the cohort size."""
    return Option("insects", default, "insects (cohort size)", number(int, 1, 1000))


def trials_option(default: int | None, help: str, default_text: str | None = None) -> Option:
    """``--trials``: the study's trial count (what a trial is: ``help``)."""
    return Option("trials", default, help, number(int, 1, 10000), default_text=default_text)


def minutes_option(default: float) -> Option:
    """``--minutes``: simulated minutes per insect or trial."""
    return Option("minutes", default, "simulated minutes per insect or trial",
                  number(float, 0.0, 1440.0, exclusive_low=True))


@dataclasses.dataclass(frozen=True)
class Study:
    """One study: ``python -m cyborgsim study NAME``.

    ``options`` in the order ``--help`` lists them; ``on_runner``: its trials run on
    ``cyborgsim.studies.runner`` (it also takes ``--workers`` and ``--scheduler``, and its
    ``--out`` resumes); ``check``: called with the options before anything is written or any
    cluster starts, returns them (perhaps with values read, e.g. an earlier run), raises
    ``ScenarioError`` for bad ones; ``bad_input``: exceptions ``run`` raises for bad
    parameters, reported in one line (exit 2).
    """

    name: str
    help: str
    options: tuple[Option, ...]
    run: StudyRun
    on_runner: bool = False
    check: Callable[[dict[str, object]], dict[str, object]] | None = None
    bad_input: tuple[type[Exception], ...] = ()

    def option(self, name: str) -> Option:
        """The option called ``name``; KeyError if the study has none."""
        for o in self.options:
            if o.name == name:
                return o
        raise KeyError(name)
