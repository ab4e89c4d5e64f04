"""README stays true: its two commands (CI calls the test one), the tests it cites, its
exit-status table (each command's --help and behaviour), the setup scripts' hint, and what it
says the reproduction shows."""

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_starts_with_the_two_commands_and_ci_runs_the_test_one():
    text = (ROOT / "README.md").read_text()
    block = text.split("```sh", 1)[1].split("```", 1)[0]
    commands = [line.split("#")[0].strip() for line in block.strip().splitlines()]
    assert commands == ["./scripts/start.sh", "./scripts/test.sh"]
    assert "./scripts/test.sh" in (ROOT / ".ci" / "run").read_text()
    for cmd in commands:
        assert (ROOT / cmd).stat().st_mode & 0o111, f"{cmd} is not executable"


def test_every_test_the_readme_cites_exists():
    """'What it guarantees' names tests: `file.py::name`, or `::name` for the file before."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## What it guarantees", 1)[1].split("\n## ", 1)[0]
    spans = re.findall(r"`((?:::)?test_[^`]*)`", section)
    bad = [x for x in spans if not re.fullmatch(r"(test_\w+\.py)?(::test_\w+)?", x)]
    assert not bad, f"cite tests as `file.py::name` or `::name`: {bad}"
    cited, current = [], None
    for file, name in re.findall(r"`(test_\w+\.py)?(?:::(test_\w+))?`", section):
        if file:
            current = file
            assert (ROOT / "tests" / file).is_file(), file
        if name:
            assert current, name
            cited.append((current, name))
    assert len(cited) >= 15
    for file, name in cited:
        source = (ROOT / "tests" / file).read_text()
        assert f"def {name}(" in source, f"README cites {file}::{name}, which does not exist"


# -- exit statuses: one table per command, held by --help and by behaviour ---------------------
def _words(text: str) -> str:
    """Text compared as words: without Markdown's backticks and quotes, whitespace collapsed."""
    return " ".join(text.replace("`", "").replace('"', "").split())


def readme_exit_codes() -> dict[str, dict[int, str]]:
    """README's exit-status table: {command: {code: what it means}} ("—": no such code)."""
    text = (ROOT / "README.md").read_text()
    lines = text.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("| command | 0 |"))
    codes = [int(c) for c in _cells(lines[header])[1:]]
    assert set(lines[header + 1]) <= set("|- "), "a Markdown table"
    table = {}
    for line in lines[header + 2:]:
        cells = _cells(line)
        if not line.startswith("| `"):
            break
        assert len(cells) == len(codes) + 1, line
        table[cells[0].strip("`")] = {code: _words(cell) for code, cell in zip(codes, cells[1:])
                                      if cell != "—"}
    return table


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_the_readme_exit_table_is_each_commands_help():
    from workbench.apps.cli import EXIT_CODES, build_parser

    table = readme_exit_codes()
    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    assert sorted(table) == sorted(sub.choices), "one row per sub-command"
    for command, codes in table.items():
        assert {c: _words(t) for c, t in EXIT_CODES[command].items()} == codes, command
        helped = _words(sub.choices[command].format_help())
        epilog = helped[helped.index("exit status: "):]
        assert epilog == _words("exit status: " + "; ".join(
            f"{code} {text}" for code, text in codes.items())), command
        assert codes.get(1, "").startswith("internal error"), command  # 1: always a crash
    assert "drifted" in table["regress"][3] and "drift" not in table["regress"][1]


TINY = 'model = "birotor"\nduration = 1.0\n[initial]\ntheta1 = 5.0\n'
SWINGS_OVER = {"model": "birotor_appendage", "duration": 20.0, "initial": {"theta1": 5.0},
               "reference": {"x": 1.0, "z": 1.0},
               "weights": {"Q": [10, 1, 10, 0, 1, 1, 1, 0], "R": [1, 1, 0.01]}}
"""Table 6.3 row 5 with the appendage: LQR lets θ2 swing over the top at t ≈ 2 s (diverged)."""


def _fake_group(figures):
    return lambda *, log=None, quick=False: dict(figures)


def _exit_cases(tmp_path, monkeypatch, capsys):
    """{(command, code): a function that does what gives that code, returning main's status}."""
    from workbench.apps.cli import main
    from workbench.apps import bench
    from workbench.batch import study as st

    scenario = tmp_path / "tiny.toml"
    scenario.write_text(TINY)
    diverging = tmp_path / "row5.json"
    diverging.write_text(json.dumps(SWINGS_OVER))
    study = tmp_path / "study.toml"
    study.write_text('[base]\nmodel = "birotor"\nduration = 1.0\n'
                     '[grid]\n"initial.theta1" = [5.0, 10.0]\n')
    suite = tmp_path / "suite"
    suite.mkdir()
    swings = tmp_path / "swings.toml"  # a lesson whose one step diverges
    swings.write_text('title = "Row 5"\n[[steps]]\nheading = "over the top"\ntext = "x"\n'
                      '[steps.settings]\nmodel = "birotor_appendage"\nduration = 20.0\n'
                      '[steps.settings.initial]\ntheta1 = 5.0\n'
                      '[steps.settings.reference]\nx = 1.0\nz = 1.0\n'
                      '[steps.settings.weights]\nQ = [10, 1, 10, 0, 1, 1, 1, 0]\n'
                      'R = [1, 1, 0.01]\n[steps.look_at]\ntext = "theta2"\n')
    (suite / "tiny.toml").write_text(TINY)
    monkeypatch.setitem(bench.GROUPS, "fake_ok", _fake_group({"fake": 1.0}))
    monkeypatch.setitem(bench.GROUPS, "fake_null", _fake_group({"fake": None}))

    def drifted():
        assert main(["regress", str(suite), "--update", "--processes", "0"]) == 0
        golden = suite / "tiny.golden.json"
        data = json.loads(golden.read_text())
        data["summary"]["thrust_effort"] *= 2
        golden.write_text(json.dumps(data))
        return main(["regress", str(suite), "--processes", "0"])

    def incomplete():  # the sweep stopped after its first row: a real incomplete sweep
        import threading

        real, stop = st.run_study, threading.Event()

        def first_row_only(*args, progress=None, **kw):
            def seen(p):
                progress(p)
                if p.done:
                    stop.set()
            return real(*args, progress=seen, cancel=stop, **kw)

        monkeypatch.setattr(st, "run_study", first_row_only)
        return main(["sweep", str(study), "--out", str(tmp_path / "part"), "--processes", "0"])

    def raising(module, name, exc, *args):
        """A case: main(args) with ``module.name`` raising ``exc`` when called."""
        def broken(*_, **__):
            raise exc

        def call():
            with monkeypatch.context() as m:
                m.setattr(module, name, broken)
                return main(list(args))
        return call

    from workbench.apps import cli, lesson_cli, plan_cli, server

    def lost_cluster():
        from workbench.batch import jobs

        status = raising(st, "run_study", jobs.BatchLost("the scheduler went away"), "sweep",
                         str(study), "--out", str(tmp_path / "lost"), "--processes", "0")()
        err = capsys.readouterr().err
        assert "error: --scheduler: the scheduler went away: 0 of 2 rows kept" in err, err
        return status

    cases = {
        ("run", 0): lambda: main(["run", str(scenario)]),
        ("run", 2): lambda: main(["run", str(tmp_path / "nope.toml")]),
        ("run", 3): lambda: main(["run", str(diverging)]),
        ("reproduce", 0): lambda: main(["reproduce", "--list"]),
        ("reproduce", 2): lambda: main(["reproduce", "table_9_9"]),
        ("bench", 0): lambda: main(["bench", "--only", "fake_ok"]),
        ("bench", 2): lambda: main(["bench", "--only", "no_such_group"]),
        ("bench", 3): lambda: main(["bench", "--only", "fake_null"]),
        ("sweep", 0): lambda: main(["sweep", str(study), "--out", str(tmp_path / "all"),
                                    "--processes", "0"]),
        ("sweep", 1): lost_cluster,
        ("sweep", 2): lambda: main(["sweep", str(study), "--out", str(tmp_path / "no"),
                                    "--processes", "-1"]),
        ("sweep", 3): incomplete,
        ("sweep", 130): raising(st, "run_study", KeyboardInterrupt(), "sweep", str(study),
                                "--out", str(tmp_path / "stop"), "--processes", "0"),
        ("regress", 0): lambda: main(["regress", str(suite), "--update", "--processes", "0"]),
        ("regress", 2): lambda: main(["regress", str(tmp_path / "no_suite")]),
        ("regress", 3): drifted,
        ("plan", 0): lambda: main(["plan", "thesis"]),
        ("plan", 2): lambda: main(["plan", "thesis", "--monte-carlo", "0"]),
        ("plan", 3): lambda: main(["plan", "thesis", "--time-limit", "1"]),
        ("serve", 2): lambda: main(["serve", "--port", "-1"]),
        ("lesson", 0): lambda: main(["lesson", "--list"]),
        ("lesson", 2): lambda: main(["lesson", "no_such_lesson"]),
        ("lesson", 3): lambda: main(["lesson", str(swings), "--out", str(tmp_path / "h")]),
    }
    # 1 and 130 of every other command: main's one mapping of a crash and of Ctrl-C.
    commands = {"run": (cli, "_cmd_run"), "reproduce": (cli, "_cmd_reproduce"),
                "bench": (cli, "_cmd_bench"), "regress": (cli, "_cmd_regress"),
                "plan": (plan_cli, "_cmd_plan"), "serve": (server, "_cmd_serve"),
                "sweep": (cli, "_cmd_sweep"), "lesson": (lesson_cli, "_cmd_lesson")}
    args = {"run": ["tiny"], "reproduce": ["--list"], "bench": [], "regress": ["x"],
            "plan": ["thesis"], "serve": [], "sweep": ["x", "--out", "y"], "lesson": ["--list"]}
    for command, (module, name) in commands.items():
        cases.setdefault((command, 1), raising(module, name, RuntimeError("a bug"), command,
                                               *args[command]))
        cases.setdefault((command, 130), raising(module, name, KeyboardInterrupt(), command,
                                                 *args[command]))
    return cases


ELSEWHERE = {("serve", 0): ("test_cli.py",
                            "test_serve_says_clearly_when_it_is_reachable_from_other_machines")}
"""Codes a real process shows best, with the test that checks them."""


def test_each_documented_exit_code_is_what_the_command_does(tmp_path, monkeypatch, capsys):
    table = readme_exit_codes()
    cases = _exit_cases(tmp_path, monkeypatch, capsys)
    documented = {(command, code) for command, codes in table.items() for code in codes}
    assert documented == set(cases) | set(ELSEWHERE), "every documented code has its case"
    for file, name in ELSEWHERE.values():
        assert f"def {name}(" in (ROOT / "tests" / file).read_text()
    for (command, code), case in sorted(cases.items()):
        assert case() == code, (command, code, capsys.readouterr())
        capsys.readouterr()


# -- what the reproduction shows ---------------------------------------------------------------
def test_the_readme_says_what_the_report_computes_for_table_6_3_row_5():
    """Each variant of row 5 with the appendage, flown as `workbench reproduce table_6_3`
    flies it under `thesis`: the README names it with its outcome — "fails" and the engine's
    reason when it failed, its overshoot when it flew."""
    from workbench import Scenario, run
    from workbench.reports import experiments

    text = (ROOT / "README.md").read_text()
    section = text.split("## What the reproduction shows", 1)[1].split("\n## ", 1)[0]
    bullet = " ".join(next(b for b in section.split("\n* ") if b.startswith("Table 6.3"))
                      .split())
    clauses = {}
    for clause in bullet.split(";"):
        for label in re.findall(r"`(5[^`]*)`", clause):
            clauses[label] = clause
    exp = experiments.get_experiment("table_6_3")
    variants = [r for r in experiments.runs(exp)
                if r["row"].startswith("5") and r["vehicle"] == "birotor_appendage"]
    assert len(variants) == 3
    for variant in variants:
        label = variant["row"]
        assert label in clauses, f"README's Table 6.3 text does not say what row {label!r} does"
        clause = clauses[label]
        result = run(Scenario.from_dict({**variant["scenario"], "preset": "thesis"}))
        if result.status == "ok":
            peak = f"−{abs(result.metrics['theta1']['peak_min_deg']):.1f}°"
            assert "fails" not in clause and peak in clause, (label, peak, clause)
        else:
            why = result.reason.split(": ")[-1].split(" (")[0]  # "the body turned sideways"
            assert "fails" in clause and why in clause, (label, why, clause)
