"""README's two commands stay true: CI calls the README's test command."""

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
    import re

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
