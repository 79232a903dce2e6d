"""Run every benchmark and print the figures as Markdown tables for docs/performance.md.

Usage::

    python benchmarks/run_all.py [--quick] [--only single batch ...] [--out figures.md]
                                 [--rotorpy-python /path/to/python] [--baseline REV]

Each benchmark runs in its own fresh process (so one's compiled kernels and memory do not
colour another's figures) with ``--json``; ``bench_design.py``'s printed table is parsed.
The output is one summary table (the performance targets and the side-by-side ratios), the
full table of figures, the command that made each, and the machine. ``--quick`` runs
shortened settings, as a smoke test of the scripts, not for figures to publish.
``--rotorpy-python`` runs ``bench_rotorpy.py`` with another interpreter (e.g. a virtual
environment that has RotorPy installed). ``--baseline REV`` also runs ``bench_versions.py``
(the compiled backend of revision REV against the working tree); without it that script is
skipped.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import format_value, machine_info, machine_line

HERE = Path(__file__).resolve().parent

FULL = {
    "single": ["--repeats", "10"],
    "batch": ["--repeats", "2"],
    "numpy": ["--repeats", "3"],
    "rotorpy": ["--repeats", "5", "--rotorpy-repeats", "1"],
    "compile": ["--repeats", "3"],
    "memory": [],
    "design": ["--repeats", "20"],
    "backends": ["--repeats", "3", "--compiled-repeats", "10"],
    "versions": ["--repeats", "10"],
}
QUICK = {
    "single": ["--repeats", "2", "--log-every", "0", "1"],
    "batch": ["--repeats", "1", "--sizes", "64", "256", "--duration", "2"],
    "numpy": ["--repeats", "1", "--duration", "0.5", "--check-duration", "0.5"],
    "rotorpy": ["--repeats", "2", "--duration", "0.5"],
    "compile": ["--repeats", "1"],
    "memory": ["--log-every", "1", "0"],
    "design": ["--repeats", "2"],
    "backends": ["--repeats", "1", "--compiled-repeats", "2", "--duration", "0.5"],
    "versions": (
        "--rounds 1 --repeats 2 --batch-size 16 --batch-duration 1 --batch-repeats 1".split()
    ),
}
DESIGN_ROW = re.compile(
    r"^\s*(?P<sub>\S+)\s{2}(?P<design>.+?)\s+(?P<median>[\d.]+)\s+(?P<min>[\d.]+)\s+"
    r"(?P<max>[\d.]+)\s+R = (?P<result>.*)$"
)
TARGET_SINGLE = 2.0e6  # steps/s, one 100 s run on one core (< 50 ms)
TARGET_BATCH = 5.0e6  # vehicle-steps/s on the 2-core machine


def run_script(name: str, extra: list[str], python: str) -> tuple[dict, str, int]:
    """Run ``bench_<name>.py``; (its JSON report, the command line, its exit code)."""
    script = HERE / f"bench_{name}.py"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "figures.json"
        cmd = [python, str(script), *extra]
        json_args = [] if name == "design" else ["--json", str(out)]
        shown = " ".join(["python", f"benchmarks/bench_{name}.py", *extra])
        print(f"\n$ {shown}", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd + json_args, capture_output=True, text=True, check=False)
        sys.stdout.write(proc.stdout)
        sys.stderr.write(proc.stderr)
        print(f"({time.perf_counter() - t0:.0f} s, exit {proc.returncode})", flush=True)
        rc = proc.returncode
        if name == "design":
            report = design_report(proc.stdout)
            return report, shown, rc if report["figures"] else (rc or 1)
        if rc != 0 or not out.exists():
            return (
                {
                    "benchmark": f"bench_{name}",
                    "figures": [],
                    "notes": [f"failed with exit code {rc}"],
                },
                shown,
                rc or 1,
            )
        return json.loads(out.read_text()), shown, rc


def design_report(stdout: str) -> dict:
    """Figures from ``bench_design.py``'s table (median wall time per design call)."""
    figures = []
    for line in stdout.splitlines():
        m = DESIGN_ROW.match(line)
        if m:
            figures.append(
                {
                    "name": f"LMI design, {m['sub']}, {m['design'].strip()}",
                    "value": float(m["median"]),
                    "unit": "ms",
                    "note": f"median; min {m['min']}, max {m['max']} ms",
                }
            )
    return {"benchmark": "bench_design", "figures": figures, "notes": []}


def find(reports: dict, name: str, pattern: str) -> float | None:
    """The first figure of benchmark ``name`` whose name matches ``pattern``."""
    for fig in reports.get(name, {}).get("figures", []):
        if re.search(pattern, fig["name"]):
            return fig["value"]
    return None


def summary_rows(reports: dict) -> list[tuple[str, str, str]]:
    """(what, measured, target or remark) for the headline figures."""
    rows = []
    single = find(reports, "single", r"^pd \(metrics only\): steps per second")
    wall = find(reports, "single", r"^pd \(metrics only\): wall time")
    if single is not None:
        ok = "met" if single >= TARGET_SINGLE else "NOT met"
        rows.append(
            (
                "one 100 s, 1 kHz paper run (PD), one core",
                f"{wall:.1f} ms, {format_value(single, 'steps/s')}",
                f"< 50 ms, >= 2 M steps/s: {ok}",
            )
        )
    figs = reports.get("batch", {}).get("figures", [])
    tops = [f for f in figs if re.search(r"threads: vehicle-steps per second", f["name"])]
    if tops:
        best = max(tops, key=lambda f: f["value"])
        ok = "met" if best["value"] >= TARGET_BATCH else "NOT met"
        rows.append(
            (
                f"batched runs, all cores ({best['name'].split(':')[0]})",
                format_value(best["value"], "vehicle-steps/s"),
                f">= 5 M vehicle-steps/s on 2 cores: {ok}",
            )
        )
    for f in figs:
        if "scaling" in f["name"]:
            rows.append((f["name"], f"{f['value']:.2f} x", "rises with the core count"))
    for name, pattern, label in (
        ("numpy", r"^ratio", "rotorsmc / plain numpy loop, same closed loop"),
        (
            "rotorpy",
            r"^ratio rotorsmc \(paper run\) / RotorPy Environment",
            "rotorsmc / RotorPy (different vehicles)",
        ),
        ("compile", r"^cold cache: compile time of the single", "first-call compile, cold cache"),
        ("compile", r"^warm cache: first simulate", "first run in a new process, warm cache"),
        ("memory", r"^log_every=1: tracemalloc", "one 100 s run with full logging"),
        ("backends", r"^pd: reference backend, steps", "reference backend, PD, steps/s"),
        ("backends", r"^pd: ratio", "compiled / reference backend, PD"),
        (
            "versions",
            r"^paper run, PD, 100 s, metrics only: current / baseline",
            "PD paper run, current / baseline wall time",
        ),
        (
            "versions",
            r"^cold cache: first simulate\(\) \(PD, 100 s\): current$",
            "first simulate() in a fresh process, cold cache (bench_versions)",
        ),
    ):
        v = find(reports, name, pattern)
        if v is not None:
            unit = {
                "numpy": "x",
                "rotorpy": "x",
                "compile": "s",
                "memory": "MiB",
                "backends": "x" if "ratio" in pattern else "steps/s",
                "versions": "x" if "baseline" in pattern else "s",
            }[name]
            rows.append((label, format_value(v, unit), ""))
    design = reports.get("design", {}).get("figures", [])
    if design:
        worst = max(design, key=lambda f: f["value"])
        rows.append(
            (
                "LMI design, slowest subsystem (median)",
                f"{worst['value']:.1f} ms",
                worst["name"].removeprefix("LMI design, "),
            )
        )
    return rows


def markdown(reports: dict, commands: dict) -> str:
    lines = ["## Summary", "", "| what | measured | target |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in summary_rows(reports)]
    lines += ["", "## All figures", "", "| benchmark | figure | value | how |", "|---|---|---|---|"]
    for name, rep in reports.items():
        for fig in rep.get("figures", []):
            lines.append(
                f"| {name} | {fig['name']} | {format_value(fig['value'], fig['unit'])} "
                f"| {fig.get('note', '')} |"
            )
    notes = [(name, n) for name, rep in reports.items() for n in rep.get("notes", [])]
    if notes:
        lines += ["", "Notes:", ""] + [f"* {name}: {n}" for name, n in notes]
    lines += ["", "## Commands", "", "```"] + list(commands.values()) + ["```"]
    lines += ["", "## Machine", "", machine_line(machine_info()), ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short settings (smoke test)")
    parser.add_argument("--only", nargs="+", choices=sorted(FULL), help="benchmarks to run")
    parser.add_argument("--out", help="also write the Markdown here")
    parser.add_argument(
        "--rotorpy-python",
        default=sys.executable,
        help="interpreter for bench_rotorpy.py (one with RotorPy installed)",
    )
    parser.add_argument(
        "--baseline",
        metavar="REV",
        help="also run bench_versions.py against this git revision (skipped without it)",
    )
    args = parser.parse_args(argv)
    settings = QUICK if args.quick else FULL
    print(machine_line(machine_info()), flush=True)
    reports, commands, codes = {}, {}, {}
    for name in args.only or list(FULL):
        extra = list(settings[name])
        if name == "versions":
            if not args.baseline:
                print("\nbench_versions.py skipped: no --baseline REV given", flush=True)
                continue
            extra = ["--baseline", args.baseline, *extra]
        python = args.rotorpy_python if name == "rotorpy" else sys.executable
        reports[name], commands[name], codes[name] = run_script(name, extra, python)
    text = markdown(reports, commands)
    print("\n" + text)
    if args.out:
        Path(args.out).write_text(text)
    failed = [n for n, rc in codes.items() if rc != 0]
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
