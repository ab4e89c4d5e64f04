"""``workbench lesson``: list the guided lessons, check one, or write its handout.

``workbench lesson --list`` prints each shipped lesson's name and title; ``workbench lesson
NAME --out DIR`` runs every step with the engine and writes ``DIR/index.html``
(:mod:`workbench.reports.handout`); ``workbench lesson NAME`` alone checks the lesson and
lists its steps. Every step is checked before anything runs.
"""

from __future__ import annotations

import argparse
import sys


def add_lesson_parser(sub) -> None:
    p = sub.add_parser("lesson", help="guided lessons: list them, or write one's handout "
                       "(every step run by the engine)")
    p.add_argument("lesson", nargs="?", help="a shipped lesson's name (see --list) or a "
                   "lesson file (TOML)")
    p.add_argument("--list", action="store_true", help="list the shipped lessons (name, title)")
    p.add_argument("--out", metavar="DIR", help="write the handout DIR/index.html (one "
                   "self-contained page: each step's text and its plotly figures)")
    p.set_defaults(func=_cmd_lesson)


def _cmd_lesson(args: argparse.Namespace) -> int:
    from models import ConfigError

    from ..reports.lessons import list_lessons, load_lesson, shipped_lessons

    if args.list:
        for name, title in list_lessons():
            print(f"{name:<24}{title}")
        return 0
    if args.lesson is None:
        raise ConfigError("lesson", "give a lesson file or the name of a shipped one "
                          f"({', '.join(shipped_lessons())}), or --list")
    lesson = load_lesson(args.lesson)  # every step checked before anything runs
    if args.out is None:
        print(f"{lesson.name}: {lesson.title} ({len(lesson.steps)} steps, checked)")
        for s in lesson.steps:
            print(f"  {s.number}. {s.heading} [{s.run}]")
        return 0
    from ..reports.handout import write_handout

    print(f"lesson {lesson.name}: {len(lesson.steps)} steps → {args.out}", file=sys.stderr)
    path, outcomes = write_handout(lesson, args.out,
                                   progress=lambda line: print(line, file=sys.stderr,
                                                               flush=True))
    print(f"wrote {path}", file=sys.stderr)
    return 0 if all(o.ok for o in outcomes) else 3
