"""Before and after: the compiled backend of two source trees, measured side by side.

Usage::

    python benchmarks/bench_versions.py --baseline REV [--current PATH|REV] [--repeats 10]
                                        [--rounds 2] [--cold-rounds N] [--batch-size 512]
                                        [--batch-duration 10] [--json versions.json]

``REV`` is checked out with ``git worktree add`` into a temporary folder (removed at the end);
the current tree is a snapshot of ``--current``'s ``src/`` (default: this repository's working
tree, uncommitted edits included) copied at the start, so edits made while the benchmark runs
do not change what is measured; a ``--current`` that is not a folder is a git revision, checked
out like the baseline. Every measurement runs in a fresh ``python`` subprocess with
``PYTHONPATH=<tree>/src`` (the child checks that it imported ``rotorsmc`` from that tree) and
its own ``NUMBA_CACHE_DIR``:

* **cold**: an empty cache folder, so every kernel compiles. ``rotorsmc`` stamps its cached
  functions with a hash of the package's sources and keeps them in ``NUMBA_CACHE_DIR`` when
  that is set (else in the package's ``__pycache__``); the child checks that numba's cache
  folder is the one given and counts the cache files numba wrote there, so a cold figure that
  found something to load would show.
* **warm**: the next process with the same folder (the cache files must not grow: nothing
  recompiled).

Each of these processes times ``import rotorsmc``, the first and second
:func:`rotorsmc.simulate` of the paper scenario (PD, 100 s, metrics only) and the first and
second :func:`rotorsmc.batch.simulate_batch` (2 runs of 1 s, after the simulate: the parallel
kernel is a separate compiled function); the whole process is timed from outside. A third
process per tree (warm cache) times the throughput: the 100 s, 1 kHz paper run per controller
(PD, ISMC, the designed RC; metrics only, best of ``--repeats`` after a warm-up) and
``bench_batch.py``'s batch (``--batch-size`` variants of the paper scenario flown by PD,
``--batch-duration`` s each, 2 threads, best of ``--batch-repeats``), in vehicle-steps per
second.

The trees alternate (baseline then current, the next round current then baseline; the cold
processes of a round, then the warm ones, then the throughput ones), so a drift of the
machine's load falls on both. Each figure is the best over the rounds; ``--cold-rounds``
limits how many rounds start with a cold process (the later ones run the warm and throughput
processes only, on the last cold cache: more samples of the throughput for less time). The
measurement uses only what both trees have (``simulate(scenario, log_every=...)``,
``rotorsmc.batch.simulate_batch``), in :func:`measure`, run by this same file with
``--measure``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CONTROLLERS = ("pd", "ismc", "rc-designed")


def measure(
    expected_src: str,
    phase: str,
    repeats: int,
    batch_size: int,
    batch_duration: float,
    batch_repeats: int,
) -> dict:
    """Inside a fresh process: first-call times, then (warm) the throughput figures."""
    t0 = time.perf_counter()
    import rotorsmc
    from rotorsmc import paper_scenario, simulate
    from rotorsmc.batch import simulate_batch

    out: dict = {"import": time.perf_counter() - t0}
    import numba
    import numpy as np

    src = Path(rotorsmc.__file__).resolve().parent.parent
    if src != Path(expected_src).resolve():
        raise RuntimeError(f"imported rotorsmc from {src}, expected {expected_src}")
    cache_dir = numba.config.CACHE_DIR
    if Path(cache_dir).resolve() != Path(os.environ["NUMBA_CACHE_DIR"]).resolve():
        raise RuntimeError(f"numba caches in {cache_dir!r}, not in NUMBA_CACHE_DIR")
    out["load_before"] = os.getloadavg()[0]

    def entries() -> int:
        """Numba's cache files (an index per function, a file per compiled specialisation)."""
        return sum(1 for p in Path(cache_dir).rglob("*") if p.suffix in (".nbi", ".nbc"))

    out["entries_before"] = entries()

    def timed(fn) -> float:
        t = time.perf_counter()
        fn()
        return time.perf_counter() - t

    pd = paper_scenario("pd").replace(log_every=0)
    out["first_simulate"] = timed(lambda: simulate(pd, log_every=0))
    out["second_simulate"] = timed(lambda: simulate(pd, log_every=0))
    short = [pd.replace(duration=1.0)] * 2
    out["first_batch"] = timed(lambda: simulate_batch(short, seed=0))
    out["second_batch"] = timed(lambda: simulate_batch(short, seed=0))
    # A user's compiled law (examples/paper_laws_as_plugins.py:UserPD, the paper's PD as a
    # plug-in): its kernel compiles on a cold cache, the built-ins' already done above.
    from rotorsmc.plugins import load_attribute

    user_pd = load_attribute(f"{REPO / 'examples' / 'paper_laws_as_plugins.py'}:UserPD")()
    plug = pd.replace(duration=1.0, controller=user_pd)
    out["first_plugin"] = timed(lambda: simulate(plug, log_every=0))
    out["entries_after_first_calls"] = entries()
    if phase != "throughput":
        return out

    # Building the designed RC runs its design pipeline, which compiles helpers of its own
    # (cached too): outside the timings, and before the cache is counted again.
    scenarios = {name: paper_scenario(name).replace(log_every=0) for name in CONTROLLERS}
    out["entries_before_timing"] = entries()
    for name, sc in scenarios.items():
        res = simulate(sc, log_every=0)  # warm-up
        times = []
        for _ in range(max(repeats, 1)):
            t = time.perf_counter()
            res = simulate(sc, log_every=0)
            times.append(time.perf_counter() - t)
        out[f"run_{name}"] = min(times)
        out[f"run_{name}_median"] = sorted(times)[len(times) // 2]
        out[f"run_{name}_steps"] = round(res.t_end / sc.step)
        out[f"run_{name}_status"] = res.status
        out[f"run_{name}_iae"] = float(res.metrics["iae"])
    # The paper file's default logging (every 10th step, with the interval envelopes).
    logged = scenarios["pd"]
    simulate(logged, log_every=10)
    times = []
    for _ in range(max(repeats, 1)):
        t = time.perf_counter()
        simulate(logged, log_every=10)
        times.append(time.perf_counter() - t)
    out["run_pd_logged"] = min(times)

    # bench_batch.py's batch: disturbance scale 0.5..1.5 and true mass -10 %..+10 % per run.
    import dataclasses

    from rotorsmc.scenario import Uncertainty

    base = paper_scenario("pd").replace(duration=batch_duration, log_every=0)
    scales, masses = np.linspace(0.5, 1.5, 11), np.linspace(-0.1, 0.1, 7)
    scs = [
        base.replace(
            disturbances=dataclasses.replace(base.disturbances, scale=float(scales[i % 11])),
            uncertainty=Uncertainty(mass=float(masses[i % 7])),
        )
        for i in range(batch_size)
    ]
    times = []
    for _ in range(max(batch_repeats, 1)):
        t = time.perf_counter()
        res = simulate_batch(scs, seed=2024, threads=2)
        times.append(time.perf_counter() - t)
    steps = int(np.rint(res.t_end / base.step).sum())
    out["batch_rate"] = steps / min(times)
    out["batch_best_s"] = min(times)
    out["batch_steps"] = steps
    out["batch_iae_sum"] = float(sum(m["iae"] for m in res.metrics))
    out["numba_threads"] = numba.config.NUMBA_NUM_THREADS
    out["entries_after"] = entries()
    out["load_after"] = os.getloadavg()[0]
    return out


def child(tree: Path, cache: Path, phase: str, args) -> dict:
    """Run :func:`measure` for ``tree`` in a fresh interpreter with ``cache`` as numba's cache."""
    src = tree / "src"
    # Both trees' kernels (a plug-in's generated ones too) in `cache`, cold with it.
    env = dict(
        os.environ,
        PYTHONPATH=str(src),
        NUMBA_CACHE_DIR=str(cache),
        ROTORSMC_CACHE_DIR=str(cache / "rotorsmc"),
    )
    env.pop("ROTORSMC_KERNEL", None)
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--measure",
        str(src),
        phase,
        "--repeats",
        str(args.repeats),
        "--batch-size",
        str(args.batch_size),
        "--batch-duration",
        str(args.batch_duration),
        "--batch-repeats",
        str(args.batch_repeats),
    ]
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False, cwd=tree)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"measurement in {tree} ({phase}) failed:\n{proc.stderr}")
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    out = json.loads(line[len("RESULT ") :])
    out["process"] = wall
    out["load_start"] = load
    return out


def snapshot_current(root: Path, dest: Path) -> Path:
    """Copy ``root/src`` (without caches) to ``dest/src``; return ``dest``."""
    shutil.copytree(
        root / "src", dest / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
    )
    return dest


def describe(root: Path) -> str:
    """HEAD's short hash of ``root``, and whether its tracked sources have uncommitted edits."""
    head = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=False,
    ).stdout.strip()
    dirty = subprocess.run(
        ["git", "-C", str(root), "status", "--porcelain", "--", "src"],
        capture_output=True,
        text=True,
        check=False,
    ).stdout.strip()
    return f"{head or '?'}" + (" + uncommitted edits under src/" if dirty else "")


# (key, label, kind): kind "time" in s, "ms" in ms, "rate" per s; the ratio is current/baseline.
ROWS = [
    ("cold:import", "cold cache: import rotorsmc", "time"),
    ("cold:first_simulate", "cold cache: first simulate() (PD, 100 s)", "time"),
    ("cold:first_batch", "cold cache: first simulate_batch() (after simulate)", "time"),
    ("cold:first_plugin", "cold cache: first run of a user's compiled PD (its kernel)", "time"),
    ("cold:process", "cold cache: whole process", "time"),
    ("warm:import", "warm cache: import rotorsmc", "time"),
    ("warm:first_simulate", "warm cache: first simulate() (PD, 100 s)", "time"),
    ("warm:first_batch", "warm cache: first simulate_batch()", "time"),
    ("warm:first_plugin", "warm cache: first run of a user's compiled PD", "time"),
    ("warm:process", "warm cache: whole process", "time"),
    ("tput:run_pd", "paper run, PD, 100 s, metrics only", "ms"),
    ("tput:run_ismc", "paper run, ISMC", "ms"),
    ("tput:run_rc-designed", "paper run, designed RC", "ms"),
    ("tput:run_pd_logged", "paper run, PD, logged every 10 steps", "ms"),
    ("tput:logged_ratio", "logged / metrics-only (PD)", "ratio"),
    ("tput:rate_pd", "PD paper run, steps/s", "rate"),
    ("tput:rate_ismc", "ISMC paper run, steps/s", "rate"),
    ("tput:rate_rc-designed", "designed RC paper run, steps/s", "rate"),
    ("tput:batch_rate", "batch, 2 threads, vehicle-steps/s", "rate"),
]


def fmt(value: float, kind: str) -> str:
    if kind == "time":
        return f"{value:.2f} s" if value >= 1 else f"{value * 1e3:.0f} ms"
    if kind == "ms":
        return f"{value * 1e3:.1f} ms"
    if kind == "ratio":
        return f"{value:.2f} x"
    return f"{value / 1e6:.2f} M"


def scaled(value: float, kind: str) -> tuple[float, str]:
    """(value, unit) for the JSON figures."""
    if kind == "ms":
        return value * 1e3, "ms"
    if kind == "ratio":
        return value, "x"
    return (value, "s") if kind == "time" else (value, "steps/s")


def best(results: list[dict], key: str, kind: str) -> float:
    vals = [r[key] for r in results if key in r]
    return max(vals) if kind == "rate" else min(vals)


def flatten(rounds: list[dict]) -> list[dict]:
    """One dict per round with ``cold:``, ``warm:``, ``tput:`` keys, plus the derived rates."""
    out = []
    for r in rounds:
        d = {f"{phase}:{k}": v for phase, res in r.items() for k, v in res.items()}
        for name in CONTROLLERS:
            d[f"tput:rate_{name}"] = d[f"tput:run_{name}_steps"] / d[f"tput:run_{name}"]
        if "tput:run_pd_logged" in d:
            d["tput:logged_ratio"] = d["tput:run_pd_logged"] / d["tput:run_pd"]
        out.append(d)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="git revision of the 'before' tree (e.g. 0cda062)")
    parser.add_argument(
        "--current",
        default=str(REPO),
        help="the 'after' tree: a folder or a git revision (default: this working tree)",
    )
    parser.add_argument("--repeats", type=int, default=10, help="paper runs per controller")
    parser.add_argument("--rounds", type=int, default=2, help="cold+warm processes per tree")
    parser.add_argument(
        "--cold-rounds",
        type=int,
        help="rounds with a cold process (default: every round); later rounds are warm and "
        "throughput processes only, on the last cold round's cache",
    )
    parser.add_argument("--batch-size", type=int, default=512)
    parser.add_argument("--batch-duration", type=float, default=10.0, help="simulated s per run")
    parser.add_argument("--batch-repeats", type=int, default=3)
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    parser.add_argument("--measure", nargs=2, metavar=("SRC", "PHASE"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.measure:
        src, phase = args.measure
        out = measure(
            src, phase, args.repeats, args.batch_size, args.batch_duration, args.batch_repeats
        )
        print("RESULT " + json.dumps(out), flush=True)
        return 0
    if not args.baseline:
        parser.error("--baseline REV is required")

    sys.path.insert(0, str(HERE))
    from _machine import machine_info, machine_line

    info = machine_info()
    print("== bench_versions: the compiled backend, baseline tree against current tree")
    print(machine_line(info), flush=True)
    current_is_rev = not Path(args.current).is_dir()
    current_root = Path(args.current).resolve()
    rev = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--short", args.baseline],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    if current_is_rev:
        current_desc = subprocess.run(
            ["git", "-C", str(REPO), "rev-parse", "--short", args.current],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        current_root = Path(args.current)
    else:
        current_desc = describe(current_root)
    print(f"baseline: {args.baseline} ({rev}); current: {current_root} at {current_desc}")
    print(
        f"{args.rounds} rounds; paper runs best of {args.repeats}; batch of {args.batch_size} "
        f"runs of {args.batch_duration:g} s, 2 threads, best of {args.batch_repeats}",
        flush=True,
    )

    tmp = Path(tempfile.mkdtemp(prefix="rotorsmc-versions-"))
    base_tree = tmp / "baseline"
    worktrees = [base_tree]
    rounds: dict[str, list[dict]] = {"baseline": [], "current": []}
    try:
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", str(base_tree), args.baseline],
            check=True,
            capture_output=True,
            text=True,
        )
        if current_is_rev:
            worktrees.append(tmp / "current")
            subprocess.run(
                [
                    "git",
                    "-C",
                    str(REPO),
                    "worktree",
                    "add",
                    "--detach",
                    str(worktrees[1]),
                    args.current,
                ],
                check=True,
                capture_output=True,
                text=True,
            )
            current_tree = worktrees[1]
        else:
            current_tree = snapshot_current(current_root, tmp / "current")
        trees = {"baseline": base_tree, "current": current_tree}
        caches: dict[str, Path] = {}
        cold_rounds = max(args.rounds if args.cold_rounds is None else args.cold_rounds, 1)
        for r in range(max(args.rounds, 1)):
            order = ["baseline", "current"] if r % 2 == 0 else ["current", "baseline"]
            got: dict[str, dict] = {name: {} for name in order}
            for name in order:
                if r >= cold_rounds:  # warm and throughput only, on the last cold cache
                    continue
                caches[name] = tmp / f"cache-{name}-{r}"
                caches[name].mkdir()
                print(f"round {r + 1}: {name}, cold cache ...", flush=True)
                got[name]["cold"] = cold = child(trees[name], caches[name], "cold", args)
                print(
                    f"  first simulate {cold['first_simulate']:.2f} s, first batch "
                    f"{cold['first_batch']:.2f} s, process {cold['process']:.1f} s; cache files "
                    f"{cold['entries_before']} before -> "
                    f"{cold['entries_after_first_calls']} after; "
                    f"load {cold['load_start']:.2f}",
                    flush=True,
                )
                if cold["entries_before"] != 0:
                    print("  WARNING: the cold cache folder was not empty", flush=True)
            for name in order:
                print(f"round {r + 1}: {name}, warm cache ...", flush=True)
                got[name]["warm"] = warm = child(trees[name], caches[name], "warm", args)
                print(
                    f"  first simulate {warm['first_simulate'] * 1e3:.0f} ms, first batch "
                    f"{warm['first_batch'] * 1e3:.0f} ms, process {warm['process']:.2f} s; "
                    f"load {warm['load_start']:.2f}"
                    + (
                        "; WARNING: new cache entries"
                        if warm["entries_after_first_calls"] != warm["entries_before"]
                        else ""
                    ),
                    flush=True,
                )
            for name in order:
                print(f"round {r + 1}: {name}, throughput (warm cache) ...", flush=True)
                got[name]["tput"] = warm = child(trees[name], caches[name], "throughput", args)
                grew = warm["entries_after"] != warm["entries_before_timing"]
                print(
                    f"  PD run "
                    f"{warm['run_pd'] * 1e3:.1f} ms, ISMC {warm['run_ismc'] * 1e3:.1f} ms, "
                    f"designed RC {warm['run_rc-designed'] * 1e3:.1f} ms; batch "
                    f"{warm['batch_rate'] / 1e6:.2f} M vehicle-steps/s; load "
                    f"{warm['load_start']:.2f} -> {warm['load_after']:.2f}"
                    + ("; WARNING: new cache entries (something recompiled)" if grew else ""),
                    flush=True,
                )
            for name in order:
                rounds[name].append(got[name])
    finally:
        for tree in worktrees:
            subprocess.run(
                ["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)],
                capture_output=True,
                check=False,
            )
        shutil.rmtree(tmp, ignore_errors=True)

    flat = {name: flatten(rs) for name, rs in rounds.items()}
    loads = [
        v
        for rs in flat.values()
        for d in rs
        for k, v in d.items()
        if k.endswith(("load_start", "load_after"))
    ]
    print(
        f"\nbest over {len(flat['current'])} rounds ({cold_rounds} with a cold process); "
        "ratio = current / baseline (times: < 1 is faster; rates: > 1 is faster); 1-min load "
        "average "
        f"{min(loads):.2f} to {max(loads):.2f}\n"
    )
    width = max(len(label) for _, label, _ in ROWS)
    print(f"| {'metric':<{width}} | baseline | current | ratio |")
    print(f"|{'-' * (width + 2)}|---|---|---|")
    table = []
    for key, label, kind in ROWS:
        b, c = best(flat["baseline"], key, kind), best(flat["current"], key, kind)
        table.append({"metric": label, "baseline": b, "current": c, "ratio": c / b, "kind": kind})
        print(f"| {label:<{width}} | {fmt(b, kind)} | {fmt(c, kind)} | {c / b:.3f} |")
    print("\nthe runs timed (first round): status, IAE; the batch: total IAE of its runs")
    for name in flat:
        d = flat[name][0]
        runs = ", ".join(
            f"{c} {d[f'tput:run_{c}_status']} {d[f'tput:run_{c}_iae']:.12g}" for c in CONTROLLERS
        )
        print(f"  {name}: {runs}; batch {d['tput:batch_iae_sum']:.12g}")
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "benchmark": "bench_versions",
                    "command": "python " + " ".join(sys.argv),
                    "machine": info,
                    "baseline": f"{args.baseline} ({rev})",
                    "current": current_desc,
                    "rounds": rounds,
                    "table": table,
                    "figures": [
                        {"name": f"{row['metric']}: {col}", "value": v, "unit": u, "note": ""}
                        for row in table
                        for col, v, u in (
                            ("baseline", *scaled(row["baseline"], row["kind"])),
                            ("current", *scaled(row["current"], row["kind"])),
                            ("current / baseline", row["ratio"], "x"),
                        )
                    ],
                    "notes": [
                        f"baseline {args.baseline} ({rev}), current {current_desc}; best of "
                        f"{len(flat['current'])} rounds; 1-min load {min(loads):.2f} to "
                        f"{max(loads):.2f}"
                    ],
                    "load_range": [min(loads), max(loads)],
                },
                indent=2,
            )
            + "\n"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
