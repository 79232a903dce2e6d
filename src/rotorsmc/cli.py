"""The ``rotorsmc`` command line: simulate, design, study, sweep, verify, audit.

Every command's handler is here (argparse in, exit code out); the work is done by the library
(:func:`rotorsmc.simulate`, :mod:`rotorsmc.design.pipeline`, :mod:`rotorsmc.studies`), imported when
the command runs, so that no command loads what only another one needs (cvxpy, Dask, pyarrow).

Every error the library raises on purpose (:class:`rotorsmc.errors.RotorsmcError`) becomes one
line on stderr and exit code 2; a run that diverges writes its results and exits with 3.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from pathlib import Path

from .compile_status import compile_kernels, notice_if_compiling
from .errors import ConfigError, RotorsmcError

EXIT_ERROR = 2
SENSING_PRESET_NAMES = ("ideal", "mocap", "imu-gnss")
"""rotorsmc.sensing.SENSING_PRESETS' names, written out: the parser does not import numpy."""
STUDY_NAMES = ("paper", "robustness")
STUDY_OPTIONS = {
    "paper": (
        "controllers",
        "scenario",
        "disturbance_reading",
        "seed",
        "actuators",
        "sensing",
        "backend",
    ),
    "robustness": ("replicates", "only", "workers", "scheduler"),
}
"""The options of ``rotorsmc study`` that only one study takes (the others take both)."""
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130
"""128 + SIGINT; SIGTERM gives 143 and SIGHUP 129 (128 + the signal, the shell's rule)."""


class _Stops:
    """SIGTERM (``timeout``, Slurm, systemd, ``docker stop``) and SIGHUP (a closed terminal)
    handled as Ctrl-C: each is passed to whatever handles SIGINT at that moment (the runner's
    flag between chunks, the commit's hold, else KeyboardInterrupt), so the same rule keeps
    what is complete and removes the temporaries; the exit code is 128 + the signal."""

    SIGNALS = ("SIGTERM", "SIGHUP")

    def __init__(self) -> None:
        self.received: int | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> _Stops:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            for name in self.SIGNALS:
                sig = getattr(signal, name, None)
                if sig is not None and signal.getsignal(sig) is signal.SIG_DFL:
                    self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        import signal

        if self.received is None:
            self.received = signum
        handler = signal.getsignal(signal.SIGINT)
        if callable(handler):
            handler(signal.SIGINT, frame)
        else:
            raise KeyboardInterrupt

    def __exit__(self, *exc) -> None:
        import signal

        for sig, previous in self._previous.items():
            signal.signal(sig, previous)

    @property
    def exit_code(self) -> int:
        return EXIT_INTERRUPTED if self.received is None else 128 + int(self.received)

    @property
    def text(self) -> str:
        import signal

        if self.received is None:
            return "interrupted"
        return f"interrupted by {signal.Signals(self.received).name}"


_STOPS = _Stops()
"""The stop signals of this command (one per process: the CLI's entry point sets them)."""


NO_PLUGINS_HELP = (
    "refuse a scenario, sweep or option that names a plug-in file (its code would run on "
    "loading): for files someone sent you"
)


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def _int_text(text: str) -> int:
    """An integer; its range is checked by the library (one line naming the option)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


class _SimulatedTime:
    """Progress of a long run in simulated seconds on stderr (a terminal only)."""

    def __init__(self, total_steps: int) -> None:
        self.bar = None
        if sys.stderr.isatty() and total_steps > 5_000_000:
            from tqdm import tqdm

            self.bar = tqdm(total=0, unit=" s simulated", file=sys.stderr, leave=False)

    def __call__(self, done: float, total: float) -> None:
        if self.bar is not None:
            self.bar.total = round(total)
            self.bar.n = round(done)
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(
        prog="rotorsmc",
        description="Robust flight control of multirotors: simulate, design, reproduce, sweep.",
    )
    p.add_argument("--version", action="version", version=f"rotorsmc {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="simulate one scenario")
    s.add_argument("scenario", help="scenario TOML file (e.g. scenarios/paper.toml)")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--no-plugins", action="store_true", help=NO_PLUGINS_HELP)
    s.add_argument(
        "--controller",
        help="pd | ismc | rc | rc-paper | rc-designed | a plug-in FILE.py:CLASS",
    )
    s.add_argument("--seed", type=_positive_int, help="disturbance seed (overrides the file)")
    s.add_argument("--log-every", type=_positive_int, help="log every n-th step")
    s.add_argument("--duration", type=float, help="simulated time, s (overrides the file)")
    s.add_argument(
        "--sensing",
        choices=SENSING_PRESET_NAMES,
        help="what the controllers see: a sensing preset (overrides the file's [sensing])",
    )
    s.add_argument(
        "--backend",
        choices=["compiled", "reference"],
        default="compiled",
        help="compiled kernel (default) or the readable reference model (same numbers, slow)",
    )
    s.add_argument(
        "--log-budget",
        type=_positive_float,
        default=1.0,
        help="GB the in-memory log may take (default 1); a longer log streams to the file",
    )

    d = sub.add_parser("design", help="attractive-ellipsoid design of the RC for a scenario")
    d.add_argument("scenario", nargs="?", help="scenario TOML (default: the paper's)")
    d.add_argument("--out", required=True, help="output folder")

    st = sub.add_parser(
        "study",
        help="rerun a study: the paper's Section V, or its comparison under realistic sensing",
    )
    st.add_argument(
        "name",
        choices=STUDY_NAMES,
        help="paper: Section V; robustness: the sensing noise, latency and control rate sweeps",
    )
    st.add_argument("--out", required=True, help="output folder")
    st.add_argument(
        "--controllers",
        help="comma-separated, default pd,ismc,rc-paper,rc-designed; plug-ins as FILE.py:CLASS",
    )
    st.add_argument(
        "--scenario", help="scenario file to fly instead of the paper's (e.g. an audit's best.toml)"
    )
    st.add_argument("--duration", type=float, help="simulated time, s (default 100)")
    st.add_argument(
        "--replicates",
        type=_int_text,
        help="robustness: seeds per controller and level (default the sweeps' 20)",
    )
    st.add_argument(
        "--only",
        metavar="NAME[,NAME]",
        help="robustness: some of the sweeps sensing_noise,latency,control_rate (default all)",
    )
    st.add_argument(
        "--workers", type=_positive_int, help="robustness: local Dask workers (0: in-process)"
    )
    st.add_argument("--scheduler", help="robustness: address of an existing Dask scheduler")
    st.add_argument(
        "--disturbance-reading",
        choices=["zoh", "per_step", "band_limited"],
        help="reading of the random torque disturbance (docs/paper-notes.md, R6)",
    )
    st.add_argument("--seed", type=_positive_int, help="disturbance seed")
    st.add_argument(
        "--actuators",
        choices=["ideal", "realistic", "rotor-failure"],
        help="ideal wrench (paper), hexa-X rotors with limits and motor lag, or "
        "those rotors with rotor 1 lost at 50 s",
    )
    st.add_argument(
        "--sensing",
        choices=SENSING_PRESET_NAMES,
        help="what the controllers see (docs/sensing.md); not ideal: Table 3 and the claims "
        "beside the same runs under ideal sensing",
    )
    st.add_argument("--no-progress", action="store_true", help="no progress display")
    st.add_argument("--no-plugins", action="store_true", help=NO_PLUGINS_HELP)
    st.add_argument(
        "--backend",
        choices=["compiled", "reference"],
        help="compiled kernel (default) or the readable reference model (~250 x slower)",
    )

    au = sub.add_parser(
        "audit", help="search the readings of the paper's unstated choices for its Table 3"
    )
    au.add_argument("name", choices=["paper"], help="which audit")
    au.add_argument("--out", required=True, help="output folder (a rerun resumes it)")
    au.add_argument("--budget", type=_int_text, help="candidate readings to evaluate (default 400)")
    au.add_argument("--seeds", type=_int_text, help="seeds per reading (default 10)")
    au.add_argument("--workers", type=_positive_int, help="local Dask workers (0: in-process)")
    au.add_argument("--scheduler", help="address of an existing Dask scheduler")
    au.add_argument("--space", help="TOML file whose [choices] table narrows the explored space")
    au.add_argument(
        "--choices",
        action="append",
        default=[],
        metavar="NAME=LO:HI|NAME=A,B|NAME=VALUE",
        help="narrow or fix one choice (repeatable; after --space)",
    )
    au.add_argument("--duration", type=float, help="simulated time, s (default 100)")
    au.add_argument("--no-progress", action="store_true", help="no progress display")

    ve = sub.add_parser(
        "verify", help="check an RC's certificate on a flight and over a Monte Carlo"
    )
    ve.add_argument("scenario", help="scenario TOML file (e.g. scenarios/paper.toml)")
    ve.add_argument("--out", required=True, help="output folder (a rerun resumes its parts)")
    ve.add_argument(
        "--controller", help="controller preset (rc-designed, rc-paper; default: the file's)"
    )
    ve.add_argument("--seeds", type=_int_text, help="Monte Carlo seeds per scale (default 20)")
    ve.add_argument("--scales", help="comma-separated disturbance scales (default 0.5,1,2,4)")
    ve.add_argument("--workers", type=_positive_int, help="local Dask workers (0: in-process)")
    ve.add_argument("--scheduler", help="address of an existing Dask scheduler")
    ve.add_argument("--duration", type=float, help="simulated time, s (overrides the file)")
    ve.add_argument("--log-every", type=_int_text, help="log every n-th step (default: file's)")
    ve.add_argument(
        "--backend",
        choices=["compiled", "reference"],
        default="compiled",
        help="simulation backend of the nominal flight",
    )
    ve.add_argument("--no-plugins", action="store_true", help=NO_PLUGINS_HELP)

    sw = sub.add_parser("sweep", help="Monte Carlo / parameter sweep from a sweep TOML")
    sw.add_argument("sweep", help="sweep TOML file (e.g. sweeps/perturbation.toml)")
    sw.add_argument("--out", required=True, help="output folder")
    sw.add_argument("--workers", type=_positive_int, help="local Dask workers (0: in-process)")
    sw.add_argument("--scheduler", help="address of an existing Dask scheduler")
    sw.add_argument("--no-progress", action="store_true", help="no progress display")
    sw.add_argument("--no-plugins", action="store_true", help=NO_PLUGINS_HELP)

    ca = sub.add_parser("cache", help="the compiled kernels on disk: where, how big, which stale")
    ca.add_argument(
        "action", nargs="?", default="info", choices=("info", "clear"), help="(default: info)"
    )
    ca.add_argument("--stale", action="store_true", help="clear: only the stale kernels")
    return p


def _cache(args: argparse.Namespace) -> int:
    """``rotorsmc cache [info|clear [--stale]]``: the compiled kernels in rotorsmc's cache
    folder (one per composition of parts a run used), their size, and which are stale (made
    from sources or plug-in files that have changed since: nothing can load them again)."""
    from .kernel_variants import cache_dir, cache_entries, clear

    if args.action == "clear":
        removed = clear(stale_only=args.stale)
        size = sum(e.size_bytes for e in removed)
        what = "stale kernels" if args.stale else "kernels"
        print(f"removed {len(removed)} {what} ({size / 1e6:.1f} MB) from {cache_dir()}")
        return 0
    entries = cache_entries()
    total = sum(e.size_bytes for e in entries)
    stale = [e for e in entries if e.stale]
    print(f"kernels: {cache_dir()}")
    print(
        f"{len(entries)} kernels, {total / 1e6:.1f} MB; {len(stale)} stale "
        f"({sum(e.size_bytes for e in stale) / 1e6:.1f} MB)"
    )
    for e in entries:
        c = e.composition
        parts = ", ".join(
            f"{k} {'+'.join(map(str, v)) if isinstance(v, list) else v}"
            for k, v in c.items()
            if v not in ([], False)
        )
        used = time.strftime("%Y-%m-%d %H:%M", time.localtime(e.last_used))
        flag = f"  STALE: {e.why}" if e.stale else ""
        print(f"  {e.key}  {e.size_bytes / 1e6:6.1f} MB  used {used}  {parts}{flag}")
    if stale:
        print("rotorsmc cache clear --stale removes the stale ones")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    """``rotorsmc simulate SCENARIO.toml --out DIR``: ``metrics.json``, ``timeseries.parquet``
    and ``quicklook.png``, built beside DIR and swapped into place when written
    (:func:`rotorsmc.io.atomic_directory`; other files already in DIR are kept). An
    interrupted run (Ctrl-C, SIGTERM, SIGHUP) is a result: the run up to there, marked
    interrupted (exit 128 + the signal), without quick look. It goes to DIR unless DIR holds a
    complete result, which is never replaced by a partial one: then it goes to ``DIR.partial``
    beside it, and one line says so. Anything else that stops the command leaves DIR as it
    was."""
    from .io import atomic_directory, write_json
    from .plots import quicklook
    from .scenario import load_scenario
    from .simulation import DRAW_WINDOW_STEPS, log_bytes, simulate

    scenario = (
        load_scenario(args.scenario, allow_plugins=False)
        if args.no_plugins
        else load_scenario(args.scenario)
    )
    if args.duration is not None:
        scenario = scenario.replace(duration=args.duration)
    if args.sensing is not None:
        from .sensing import sensing_preset

        scenario = scenario.replace(sensing=sensing_preset(args.sensing, scenario.sensing.seed))
    label = scenario.controller.name
    if args.controller and args.no_plugins:
        _refuse_plugin_names("--controller", [args.controller])
    if args.controller:
        scenario = scenario.with_controller(args.controller)
        label = args.controller
    out = Path(args.out)
    # Random draws that would not fit in memory: refused before any work (a run lays them
    # out after its log budget is checked; here they are checked first, with their estimate).
    # (A compiled run draws its random holds window by window as it advances.)
    windows = DRAW_WINDOW_STEPS if args.backend == "compiled" else None
    scenario.disturbances.check_allocation(scenario.duration, scenario.step, windows)
    _warn_about_tables(scenario)
    log_every = scenario.log_every if args.log_every is None else args.log_every
    budget = int(args.log_budget * 1e9)
    need = log_bytes(scenario.n_steps, log_every)
    # The compiled backend streams the log to its file as the run advances: memory stays
    # bounded, and an interrupted run has its file written up to the interruption.
    stream = args.backend == "compiled" and log_every > 0
    files = ("metrics.json", "timeseries.parquet", "quicklook.png")
    earlier_complete = _complete_simulate_result(out)
    partial_out = None
    try:
        with atomic_directory(out, owned=files) as work:
            if stream:
                import shutil

                free = shutil.disk_usage(work).free
                if need > free:
                    raise ConfigError(
                        "simulation.log_every",
                        log_every,
                        f"a {scenario.duration:g} s run logged every {log_every} steps writes up "
                        f"to {need / 1e9:.3g} GB, more than the {free / 1e9:.3g} GB free under "
                        "--out; log less often (--log-every) or shorten the run (--duration)",
                    )
            if args.backend == "compiled":
                from .simulation import check_compilable

                check_compilable(scenario)  # bad input first: its one line, then no notice
            if args.backend == "compiled" and notice_if_compiling(scenarios=[scenario]):
                compile_kernels(scenarios=[scenario])  # before the progress display starts
            progress = _SimulatedTime(scenario.n_steps)
            try:
                with _quiet_numpy():  # a diverging run's overflows: its status says it
                    result = simulate(
                        scenario,
                        seed=args.seed,
                        log_every=args.log_every,
                        backend=args.backend,
                        log_budget=budget,
                        stream_to=work / "timeseries.parquet" if stream else None,
                        progress=progress,
                    )
            finally:
                progress.close()
            summary = result.summary()
            summary["controller"] = label
            write_json(work / "metrics.json", summary)
            written = [files[0]]
            if result.time.size:
                if result.log_file is None:
                    result.save(work / "timeseries.parquet")
                written.append(files[1])
                if result.status != "interrupted":  # an interrupted command returns at once
                    with _quiet_numpy():
                        quicklook(result, work / "quicklook.png", label=label)
                    written.append(files[2])
            if result.status == "interrupted" and earlier_complete:
                # A complete earlier result is never replaced by a partial one: the partial
                # run goes beside it, and out stays as it was.
                partial_out = out.with_name(out.name + ".partial")
                with atomic_directory(partial_out, owned=files) as pwork:
                    for name in written:
                        os.replace(work / name, pwork / name)
                raise _KeepEarlier
    except _KeepEarlier:
        pass
    if partial_out is not None:
        out = partial_out
    written = [out / name for name in written]
    if not result.time.size and log_every == 0:
        print("  metrics only (log_every = 0): no time series or quick look written")
    m = result.metrics
    print(f"{scenario.name} / {label}: {result.message}")
    print(f"  IAE {m['iae']:.4f}  ITAE {m['itae']:.4f}  ISE {m['ise']:.4f}  ITSE {m['itse']:.4f}")
    print(
        f"  energy (applied inputs) {m['energy_inputs']:.4f}  "
        f"energy (control actions) {m['energy_actions']:.4f}"
    )
    print(f"  wrote {', '.join(str(w) for w in written)}")
    if result.status == "interrupted":
        kept = (
            f"; the complete earlier result in {Path(args.out)} is kept, this run's partial "
            f"one is in {partial_out}"
            if partial_out is not None
            else ""
        )
        print(f"rotorsmc: {_STOPS.text}{kept}", file=sys.stderr)
        return _STOPS.exit_code
    return EXIT_DIVERGED if result.status != "completed" else 0


def _refuse_plugin_names(option: str, names) -> None:
    """With --no-plugins: refuse a plug-in named on the command line (``FILE.py:CLASS``)."""
    from .scenario import refuse_plugins

    for name in names:
        name = name.strip()
        if ":" in name or name.endswith(".py"):
            raise refuse_plugins(option, name)


def _warn_about_tables(scenario) -> None:
    """One line on stderr per recorded table whose time span is far from the run's duration
    (:func:`rotorsmc.tabulated.span_warning`: a time column in ms read as seconds, say)."""
    from .disturbance import Tabulated
    from .reference import TabulatedReference
    from .tabulated import span_warning

    tables = []
    if isinstance(scenario.reference, TabulatedReference):
        tables.append(("reference.file", scenario.reference))
    for i, term in enumerate(scenario.disturbances.terms):
        if isinstance(term, Tabulated):
            tables.append((f"disturbances.terms[{i}].file", term))
    for name, table in tables:
        line = span_warning(table.times, scenario.duration, name, table.file)
        if line is not None:
            print(f"rotorsmc: warning: {line}", file=sys.stderr)


@contextlib.contextmanager
def _quiet_numpy():
    """No RuntimeWarning lines from numpy while a run that may diverge is flown or drawn:
    the overflow of a diverging state is the run's status (one line), not a warning each."""
    import warnings

    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


class _KeepEarlier(Exception):
    """Leaves --out as it was (atomic_directory drops its new folder): the partial result
    was written beside it."""


def _complete_simulate_result(out: Path) -> bool:
    """Whether ``out`` holds a complete ``simulate`` result (its metrics.json says a status
    other than interrupted: completed, diverged or failed are results of a whole run)."""
    import json

    try:
        status = json.loads((out / "metrics.json").read_text()).get("status")
    except (OSError, ValueError, AttributeError):
        return False
    return isinstance(status, str) and status != "interrupted"


def _design(args: argparse.Namespace) -> int:
    """``rotorsmc design [SCENARIO.toml] --out DIR``: write ``DIR/design.json``, print a table.

    Returns 0. Bad input raises :class:`~rotorsmc.errors.ConfigError`; an infeasible LMI
    raises :class:`~rotorsmc.errors.DesignError` with the solver status (one line, exit 2).
    DIR is built beside it and swapped into place once written
    (:func:`rotorsmc.io.atomic_directory`; other files already in DIR are kept): a design
    that fails or is interrupted leaves DIR as it was.
    """
    from .design.pipeline import design_rc, load_design_input
    from .design.report import format_report
    from .io import atomic_directory, write_json
    from .studies.verify.flight import design_flight_check
    from .studies.verify.report import flight_lines

    scenario, options = load_design_input(args.scenario)
    with atomic_directory(Path(args.out), owned=("design.json",)) as work:
        design = design_rc(scenario, options)
        notice_if_compiling(scenarios=[scenario.replace(controller=design.controller)])
        report = design.with_closed_loop_check(scenario).report()
        flight, report["flight_check"] = design_flight_check(scenario, design)
        write_json(work / "design.json", report)
    path = Path(args.out) / "design.json"
    print(format_report(report))
    print(
        f"flight check of the certificate on '{scenario.name}' ({flight.result.message}; "
        "docs/verify.md):"
    )
    for line in flight_lines(flight):
        print(line)
    print(f"wrote {path}")
    return 0


def _study(args: argparse.Namespace) -> int:
    """``rotorsmc study NAME --out DIR [...]``: run the study, print its runs and claims.

    Returns 0 once every file is written; a diverged controller is a result, reported in the
    files and on stdout, not a failure of the study. DIR is built beside it and swapped into
    place when complete (:func:`~rotorsmc.studies.paper.run.run_study`): a study that
    fails or is interrupted leaves DIR as it was.
    """
    from .studies.paper.report import status_text
    from .studies.paper.run import run_study
    from .studies.paper.setup import (
        actuator_text,
        random_torque_reading,
        resolve_controllers,
        study_scenario,
    )

    if args.name not in STUDY_NAMES:
        raise ConfigError("study", args.name, f"unknown study; valid: {list(STUDY_NAMES)}")
    for other, options in STUDY_OPTIONS.items():
        for dest in options:
            if other != args.name and getattr(args, dest, None) is not None:
                option = "--" + dest.replace("_", "-")
                reason = f"is an option of `study {other}`, not of `study {args.name}`"
                raise ConfigError(option, getattr(args, dest), reason)
    if args.name == "robustness":
        return _study_robustness(args)
    if args.no_plugins:
        from .scenario import load_scenario

        _refuse_plugin_names("--controllers", (args.controllers or "").split(","))
        if getattr(args, "scenario", None):
            load_scenario(args.scenario, allow_plugins=False)
    resolve_controllers(args.controllers)  # bad input first: its one line, then no notice
    study_scenario(
        scenario_path=getattr(args, "scenario", None),
        duration=args.duration,
        disturbance_reading=args.disturbance_reading,
        seed=args.seed,
        actuators=getattr(args, "actuators", "ideal") or "ideal",
        sensing=getattr(args, "sensing", None),
    )
    res = run_study(
        Path(args.out),
        controllers=resolve_controllers(args.controllers),
        scenario_path=getattr(args, "scenario", None),
        duration=args.duration,
        disturbance_reading=args.disturbance_reading,
        seed=args.seed,
        actuators=getattr(args, "actuators", "ideal") or "ideal",
        progress=not args.no_progress,
        backend=getattr(args, "backend", None) or "compiled",
        sensing=getattr(args, "sensing", None),
    )
    sc = res.scenario
    print(
        f"paper study: {sc.duration:g} s, random torque "
        f"'{random_torque_reading(sc.disturbances)}', seed {sc.disturbances.seed}, "
        f"actuators {actuator_text(sc)}, sensing {sc.sensing.label}"
    )
    for label, r in res.results.items():
        m = r.metrics
        print(
            f"  {label:<12} {status_text(r):<26} IAE {m['iae']:10.4f}  ITAE {m['itae']:11.4f}"
            f"  E_T inputs {m['energy_inputs']:12.4f}  actions {m['energy_actions']:11.4f}"
        )
    for c in res.claims:
        print(f"  [{c.verdict}] {c.statement}")
    print(
        f"  wrote {len(res.files)} files under {res.out} in {res.wall_time_s:.1f} s "
        f"(report: {res.files['report_html']})"
    )
    return 0


def _study_robustness(args: argparse.Namespace) -> int:
    """``rotorsmc study robustness --out DIR [--only NAMES] [--replicates N] [--duration S]
    [--workers N | --scheduler ADDRESS]``: the three sensing sweeps into ``DIR/<sweep>/``
    (each resumable) and ``DIR/report.md``, ``DIR/robustness.json``
    (:func:`~rotorsmc.studies.robustness.run.run_robustness`). Returns 0 once written: a
    controller that diverges is a finding of the report, not a failure of the study."""
    from .studies.robustness.run import run_robustness
    from .studies.robustness.setup import RobustnessOptions

    options = RobustnessOptions(
        sweeps=args.only, replicates=args.replicates, duration=args.duration
    )
    res = run_robustness(
        args.out,
        options,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    print(
        f"robustness study: {res.n_runs} runs in {res.out} ({res.n_skipped} already done, "
        f"{res.n_executed} run now) in {res.wall_s:.1f} s"
    )
    for name, s in res.document["sweeps"].items():
        levels = ", ".join(s["levels"])
        print(f"  {name}: {s['runs']} runs, {s['diverged']} diverged; {s['axis']} {levels}")
        for c in s["claims"]:
            held = [x for x in s["levels"] if c["verdicts"][x] == "holds"]
            print(f"    {c['statement']}: holds at {', '.join(held) or 'no level'}")
    print(f"  wrote {', '.join(str(f) for f in res.files)}")
    return 0


def _scales(text: str | None):
    """``--scales`` as numbers (their range is checked by the library, naming the option)."""
    from .studies.verify.monte_carlo import DEFAULT_SCALES

    if text is None:
        return DEFAULT_SCALES
    values = []
    for item in text.split(","):
        try:
            values.append(float(item))
        except ValueError:
            raise ConfigError("--scales", item.strip(), "must be numbers >= 0") from None
    return tuple(values)


def _verify(args: argparse.Namespace) -> int:
    """``rotorsmc verify SCENARIO --out DIR [--controller C] [--seeds K] [--scales ...]
    [--workers N] [--scheduler ADDRESS]``: the certificate's verdict on the flight and over a
    Monte Carlo (:func:`~rotorsmc.studies.verify.run.run_verify`). Returns 0 once written: a
    diverged flight is checked up to its divergence and a broken bound is a finding, both
    reported, not a failure of the command."""
    from .studies.verify.monte_carlo import DEFAULT_SEEDS
    from .studies.verify.report import flight_lines
    from .studies.verify.run import run_verify

    if args.no_plugins and args.controller:
        _refuse_plugin_names("--controller", [args.controller])
    res = run_verify(
        args.scenario,
        args.out,
        controller=args.controller,
        seeds=DEFAULT_SEEDS if args.seeds is None else args.seeds,
        scales=_scales(args.scales),
        workers=args.workers,
        scheduler=args.scheduler,
        duration=args.duration,
        log_every=args.log_every,
        backend=args.backend,
        allow_plugins=not args.no_plugins,
    )
    v = res.verification
    r = v.result
    print(
        f"verify {res.scenario.name}, {res.controller}: {r.message} (flight "
        f"{v.flight_s * 1e3:.1f} ms, check {v.check_s * 1e3:.1f} ms)"
    )
    for line in flight_lines(v):
        print(line)
    if res.summary:
        mc = res.summary
        print(
            f"  Monte Carlo: {mc['runs']} flights ({mc['executed']} now, {mc['reused']} found "
            f"done, {mc['backend']})"
        )
        for sc, e in mc["summary"]["scales"].items():
            held = e["assumption_held_all"]
            broken = e["bound_broken_any"]
            print(
                f"    scale {sc}: assumption held in every subsystem "
                f"{'-' if held is None else f'{100 * held:.0f} %'} of flights, a bound broken "
                f"in {'-' if broken is None else f'{100 * broken:.0f} %'}"
            )
    print(f"  wrote {', '.join(str(f) for f in res.files)}")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    """``rotorsmc sweep SWEEP.toml --out DIR [--workers N] [--scheduler ADDRESS]``.

    The finished chunks go to ``DIR/parts`` as they come (a rerun skips them); the results,
    summary and plots are built beside DIR and swapped into place
    (:func:`~rotorsmc.studies.sweep.run.run_sweep`).
    """
    from .studies.sweep.run import run_sweep
    from .studies.sweep.spec import load_sweep
    from .studies.sweep.summary import format_stat, summary_rows

    spec = load_sweep(args.sweep, allow_plugins=not args.no_plugins)
    _warn_about_tables(spec.base)
    result = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    spec = result.spec
    rate = f", {result.runs_per_minute:.0f} runs/min" if result.n_executed else ""
    print(
        f"{spec.name}: {result.n_runs} runs in {result.out} ({result.n_skipped} already done, "
        f"{result.n_executed} run now on {result.backend} in {result.wall_s:.1f} s{rate})"
    )
    m0 = spec.summary_metrics[0]
    for row in summary_rows(spec, result.table, None, m0):
        print(
            f"  {row['controller']:<12} diverged {row['diverged']:>4}/{row['runs']:<4} "
            f"{m0} median {format_stat(row['median'])} "
            f"[{format_stat(row['q1'])}, {format_stat(row['q3'])}]"
        )
    print(f"  wrote {', '.join(str(f) for f in result.files)}")
    return 0


def _audit(args: argparse.Namespace) -> int:
    """``rotorsmc audit paper --out DIR [--budget N] [--seeds K] [--workers N] [--scheduler A]
    [--space FILE] [--choices NAME=...]``: the reproduction audit
    (:func:`~rotorsmc.studies.audit.run.run_audit`). Finished runs go to ``DIR/parts`` as
    they come (a rerun skips them); the audit's files are built beside DIR and swapped in."""
    from .studies.audit.run import DEFAULT_BUDGET, DEFAULT_SEEDS, AuditOptions, run_audit
    from .studies.audit.score import CELLS, CLAIM_KEYS
    from .studies.audit.space import load_space_file, make_space, parse_choice_items

    if args.name != "paper":
        raise ConfigError("audit", args.name, "unknown audit; valid: ['paper']")
    overrides = load_space_file(args.space) if args.space else {}
    overrides.update(parse_choice_items(args.choices))
    options = AuditOptions(
        budget=DEFAULT_BUDGET if args.budget is None else args.budget,
        seeds=DEFAULT_SEEDS if args.seeds is None else args.seeds,
        duration=args.duration,
        space=make_space(overrides),
    )
    res = run_audit(
        args.out,
        options,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    b = res.best
    print(
        f"audit paper: {len(res.candidates)} readings x {options.seeds} seeds in {res.out} "
        f"({res.runs_executed} runs now, {res.runs_reused} found done, on {res.backend}, "
        f"{res.wall_s:.1f} s)"
    )
    if b.completed:
        print(f"  best score {b.score:.4f}, worst cell factor {b.worst_factor:.3g}")
        target = options.target_cells
        print(
            "  ratios ours/paper: "
            + ", ".join(f"{c} {k} {b.cells[(c, k)] / target[(c, k)]:.3g}" for c, k in CELLS)
        )
        claims = b.claims["inputs"]
        for key, text in CLAIM_KEYS.items():
            verdict = {True: "holds", False: "does not hold", None: "not evaluated"}[claims[key]]
            print(f"  [{verdict}] {text} (energy on the applied inputs)")
    else:
        print(f"  every reading failed; the best has {b.n_diverged} of {b.n_runs} runs diverged")
    print(f"  {'reproduced' if res.reproduced else 'not reproduced'}: see {res.files['audit_md']}")
    print(f"  wrote {', '.join(str(f) for f in res.files.values())}")
    return 0


def _os_error_text(exc: OSError, args: argparse.Namespace) -> str:
    """One line for a file-system error, naming ``--out`` when the path is under it."""
    path = exc.filename or ""
    reason = exc.strerror or str(exc)
    out = getattr(args, "out", None)
    if out and path:
        try:
            inside = Path(path).resolve().is_relative_to(Path(out).resolve())
        except (OSError, ValueError):
            inside = False
        if inside or Path(out).resolve().is_relative_to(Path(path).resolve()):
            return f"--out = {out!r}: cannot write {path}: {reason}"
    return f"{path}: {reason}" if path else reason


COMMANDS = {
    "simulate": _simulate,
    "design": _design,
    "study": _study,
    "sweep": _sweep,
    "verify": _verify,
    "audit": _audit,
    "cache": _cache,
}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rotorsmc`` console script."""
    global _STOPS
    import logging

    args = _parser().parse_args(argv)
    _STOPS = _Stops()
    # One line per plug-in file imported: a scenario or sweep that names one runs its code.
    notices = logging.StreamHandler(sys.stdout)
    notices.setFormatter(logging.Formatter("rotorsmc: %(message)s (its code runs now)"))
    plugins_log = logging.getLogger("rotorsmc.plugins")
    level = plugins_log.level
    plugins_log.addHandler(notices)
    plugins_log.setLevel(logging.INFO)
    try:
        with _STOPS:
            return _run(args)
    finally:
        plugins_log.removeHandler(notices)
        plugins_log.setLevel(level)


def _run(args: argparse.Namespace) -> int:
    try:
        return COMMANDS[args.command](args)
    except RotorsmcError as exc:
        print(f"rotorsmc: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"rotorsmc: {_STOPS.text}{_kept_text(args)}", file=sys.stderr)
        return _STOPS.exit_code
    except OSError as exc:
        print(f"rotorsmc: error: {_os_error_text(exc, args)}", file=sys.stderr)
        return EXIT_ERROR
    except Exception as exc:
        # Ctrl-C inside a C extension's import (matplotlib's Agg backend, say) surfaces as an
        # ImportError caused by the KeyboardInterrupt: an interruption all the same.
        if _caused_by_interrupt(exc):
            print(f"rotorsmc: {_STOPS.text}{_kept_text(args)}", file=sys.stderr)
            return _STOPS.exit_code
        raise


def _kept_text(args: argparse.Namespace) -> str:
    """What an interrupted command left in --out (docs/outputs: the rule for reruns)."""
    out = getattr(args, "out", None)
    if out is None:
        return ""
    if args.command in ("sweep", "audit") and (Path(out) / "parts").is_dir():
        return f"; the finished runs are in {Path(out) / 'parts'}, a rerun does the rest"
    if args.command == "study" and args.name == "robustness" and any(Path(out).glob("*/parts")):
        return (
            f"; the finished runs are in {Path(out) / '<sweep>' / 'parts'}, a rerun does the rest"
        )
    return ""


def _caused_by_interrupt(exc: BaseException) -> bool:
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
