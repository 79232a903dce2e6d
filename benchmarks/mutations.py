"""Mutation check: does the suite see a change of sign in the compiled equations?

Each mutation below changes one term of one equation in ``src/rotorsmc/compiled/`` (the hot
path only; the reference model is left as it is). For each, the repository is copied to a
temporary folder, the one line is changed, and pytest runs there on the test files given (by
default the suite's whole ``tests/`` folder) with empty numba and rotorsmc caches; the script
prints, per mutation, how many tests failed and which. A mutation that no test sees is a hole in
the differential tests (docs/architecture.md, "the reference model as the source of truth").

    python benchmarks/mutations.py                      # the whole suite, five times (~30 min)
    python benchmarks/mutations.py tests/test_differential.py tests/test_kernels.py
    python benchmarks/mutations.py --only 1 3 -- -k paper

Not a benchmark (nothing is timed): it lives here beside the other scripts that CI does not run.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COPIED = ("src", "tests", "scenarios", "examples", "docs", "benchmarks", "pyproject.toml",
          "README.md")  # fmt: skip
"""What the tests read of the repository (no .git, no run outputs)."""


@dataclass(frozen=True)
class Mutation:
    equation: str
    file: str  # relative to src/rotorsmc
    before: str
    after: str


MUTATIONS = (
    Mutation(
        "eq 3, plant: a gyroscopic term of the roll acceleration",
        "compiled/plant.py",
        "a2 = dtheta * (dpsi * iyy - dphi * ixz - dpsi * izz)",
        "a2 = dtheta * (dpsi * iyy + dphi * ixz - dpsi * izz)",
    ),
    Mutation(
        "eq 41, thrust feedback linearisation: /(cφ cθ) -> /(cφ cθ²)",
        "compiled/outer_loop.py",
        "return mass * (g + uz_bar) / (cphi * cth)",
        "return mass * (g + uz_bar) / (cphi * cth * cth)",
    ),
    Mutation(
        "eq 48, virtual roll reference: tan θ sin ψ -> -tan θ sin ψ",
        "compiled/outer_loop.py",
        "a9 = sth * inv_cth * spsi",
        "a9 = -sth * inv_cth * spsi",
    ),
    Mutation(
        "eq 14, RC law: + C3 u -> - C3 u",
        "compiled/laws.py",
        "cp[i, C_C3] * u + cp[i, C_RHO] * sw",
        "-cp[i, C_C3] * u + cp[i, C_RHO] * sw",
    ),
    Mutation(
        "eq 49, cosine terms on the hot path: the carried phase's rotation",
        "compiled/disturbances.py",
        "a * (c0 * trig[k, s, 0] - s0 * trig[k, s, 1]) + off",
        "a * (c0 * trig[k, s, 0] + s0 * trig[k, s, 1]) + off",
    ),
)


def _apply(root: Path, m: Mutation) -> None:
    path = root / "src" / "rotorsmc" / m.file
    text = path.read_text()
    if text.count(m.before) != 1:
        raise SystemExit(f"mutation {m.equation!r}: {m.before!r} is not once in {m.file}")
    path.write_text(text.replace(m.before, m.after))


def run(m: Mutation, tests: list[str], pytest_args: list[str]) -> tuple[int, list[str]]:
    """(tests passed, failed test ids) of the suite on a copy with mutation ``m``."""
    with tempfile.TemporaryDirectory(prefix="rotorsmc-mutation-") as tmp:
        root = Path(tmp) / "repo"
        for name in COPIED:
            source = REPO / name
            if source.is_dir():
                shutil.copytree(source, root / name, ignore=shutil.ignore_patterns("__pycache__"))
            elif source.exists():
                shutil.copy2(source, root / name)
        _apply(root, m)
        env = {
            **os.environ,
            "PYTHONPATH": str(root / "src"),
            "NUMBA_CACHE_DIR": str(Path(tmp) / "numba"),
            "ROTORSMC_CACHE_DIR": str(Path(tmp) / "rotorsmc"),
        }
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-rf", "--no-header", *tests, *pytest_args],
            cwd=root,
            env=env,
            capture_output=True,
            text=True,
        )
    failed = sorted(set(re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, flags=re.M)))
    passed = re.search(r"(\d+) passed", proc.stdout)
    if not failed and not passed:
        raise SystemExit(f"pytest ran no test:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return (int(passed.group(1)) if passed else 0), failed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("tests", nargs="*", default=["tests"], help="test files (default: all)")
    parser.add_argument("--only", nargs="+", type=int, help="mutation numbers (1-based)")
    args, pytest_args = parser.parse_known_args()
    pytest_args = [a for a in pytest_args if a != "--"]
    chosen = args.only or range(1, len(MUTATIONS) + 1)
    blind = 0
    for number in chosen:
        m = MUTATIONS[number - 1]
        passed, failed = run(m, args.tests, pytest_args)
        print(f"{number}. {m.equation} ({m.file}): {len(failed)} failed, {passed} passed")
        for test in failed:
            print(f"     {test}")
        blind += not failed
        sys.stdout.flush()
    if blind:
        print(f"{blind} mutation(s) left every test green")
    return 1 if blind else 0


if __name__ == "__main__":
    raise SystemExit(main())
