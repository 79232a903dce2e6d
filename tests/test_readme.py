"""The README's commands and example stay true."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

import rotorsmc
from rotorsmc.cli import _parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_readme_has_exactly_the_two_setup_commands_and_ci_runs_the_test_one():
    setup = [b.strip() for b in _blocks("bash") if b.strip().startswith("pip install")]
    assert setup == [
        "pip install -e . && rotorsmc study paper --out results/paper",
        'pip install -e ".[test]" && python -m pytest -q',
    ]
    assert 'pip install -e ".[test]" && python -m pytest -q' in (ROOT / ".ci" / "run").read_text()


def test_every_rotorsmc_command_in_the_readme_parses_and_names_existing_files():
    commands = []
    for block in _blocks("bash"):
        for line in block.splitlines():
            line = line.split("#")[0].strip()
            for part in line.split("&&"):
                part = part.strip()
                if part.startswith("rotorsmc "):
                    commands.append(shlex.split(part)[1:])
    assert len(commands) >= 5
    for argv in commands:
        args = _parser().parse_args(argv)
        for attr in ("scenario", "sweep"):
            value = getattr(args, attr, None)
            if value:
                assert (ROOT / value).exists(), value


def test_readme_python_example_runs(tmp_path, monkeypatch):
    (code,) = _blocks("python")
    monkeypatch.chdir(ROOT)
    code = code.replace(
        'result.save("ismc.parquet")', f'result.save(r"{tmp_path / "ismc.parquet"}")'
    )
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["result"].status == "completed"
    assert (tmp_path / "ismc.parquet").exists()
    assert namespace["same"] == pytest.approx(
        rotorsmc.simulate(namespace["short"]).metrics["iae"], rel=1e-9
    )


@pytest.mark.parametrize(
    "doc",
    [
        "architecture.md",
        "conventions.md",
        "extending.md",
        "linearize.md",
        "paper-notes.md",
        "performance.md",
        "scenarios.md",
        "sweeps.md",
        "tabulated-signals.md",
    ],
)
def test_docs_exist(doc):
    assert (ROOT / "docs" / doc).stat().st_size > 1000
