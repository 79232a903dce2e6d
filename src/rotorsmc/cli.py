"""The ``rotorsmc`` command line: simulate, design, study, sweep.

Every error the library raises on purpose (:class:`rotorsmc.errors.RotorsmcError`) becomes one
line on stderr and exit code 2; a run that diverges writes its results and exits with 3.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import RotorsmcError

EXIT_ERROR = 2
EXIT_DIVERGED = 3


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rotorsmc",
        description="Robust flight control of multirotors: simulate, design, reproduce, sweep.",
    )
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="simulate one scenario")
    s.add_argument("scenario", help="scenario TOML file (e.g. scenarios/paper.toml)")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--controller", help="pd | ismc | rc | rc-paper | rc-designed")
    s.add_argument("--seed", type=_positive_int, help="disturbance seed (overrides the file)")
    s.add_argument("--log-every", type=_positive_int, help="log every n-th step")
    s.add_argument("--duration", type=float, help="simulated time, s (overrides the file)")

    d = sub.add_parser("design", help="attractive-ellipsoid design of the RC for a scenario")
    d.add_argument("scenario", nargs="?", help="scenario TOML (default: the paper's)")
    d.add_argument("--out", required=True, help="output folder")

    st = sub.add_parser("study", help="rerun a study (the paper's Section V)")
    st.add_argument("name", choices=["paper"], help="which study")
    st.add_argument("--out", required=True, help="output folder")
    st.add_argument("--controllers", help="comma-separated, default pd,ismc,rc-paper,rc-designed")
    st.add_argument("--duration", type=float, help="simulated time, s (default 100)")
    st.add_argument(
        "--disturbance-reading",
        choices=["zoh", "per_step", "band_limited"],
        help="reading of the random torque disturbance (SPEC section 7)",
    )
    st.add_argument("--seed", type=_positive_int, help="disturbance seed")
    st.add_argument(
        "--actuators",
        choices=["ideal", "realistic", "rotor-failure"],
        default="ideal",
        help="ideal wrench (paper), hexa-X rotors with limits and motor lag, or "
        "those rotors with rotor 1 lost at 50 s",
    )
    st.add_argument("--no-progress", action="store_true", help="no progress display")

    sw = sub.add_parser("sweep", help="Monte Carlo / parameter sweep from a sweep TOML")
    sw.add_argument("sweep", help="sweep TOML file (e.g. sweeps/perturbation.toml)")
    sw.add_argument("--out", required=True, help="output folder")
    sw.add_argument("--workers", type=_positive_int, help="local Dask workers (0: in-process)")
    sw.add_argument("--scheduler", help="address of an existing Dask scheduler")
    sw.add_argument("--no-progress", action="store_true", help="no progress display")
    return p


def _simulate(args: argparse.Namespace) -> int:
    from .io import write_json
    from .plots import quicklook
    from .scenario import load_scenario
    from .simulation import simulate

    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = scenario.replace(duration=args.duration)
    label = scenario.controller.name
    if args.controller:
        scenario = scenario.with_controller(args.controller)
        label = args.controller
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = simulate(scenario, seed=args.seed, log_every=args.log_every)
    summary = result.summary()
    summary["controller"] = label
    write_json(out / "metrics.json", summary)
    if result.time.size:
        result.save(out / "timeseries.parquet")
        quicklook(result, out / "quicklook.png", label=label)
    m = result.metrics
    print(f"{scenario.name} / {label}: {result.message}")
    print(f"  IAE {m['iae']:.4f}  ITAE {m['itae']:.4f}  ISE {m['ise']:.4f}  ITSE {m['itse']:.4f}")
    print(
        f"  energy (applied inputs) {m['energy_inputs']:.4f}  "
        f"energy (control actions) {m['energy_actions']:.4f}"
    )
    print(f"  wrote {out / 'metrics.json'}, {out / 'timeseries.parquet'}, {out / 'quicklook.png'}")
    return EXIT_DIVERGED if result.status != "completed" else 0


def _design(args: argparse.Namespace) -> int:
    from .presets import run_design_command

    return run_design_command(args.scenario, Path(args.out))


def _study(args: argparse.Namespace) -> int:
    from .study import run_study_command

    return run_study_command(args)


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import run_sweep_command

    return run_sweep_command(args)


COMMANDS = {"simulate": _simulate, "design": _design, "study": _study, "sweep": _sweep}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rotorsmc`` console script."""
    args = _parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except RotorsmcError as exc:
        print(f"rotorsmc: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("rotorsmc: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"rotorsmc: error: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
