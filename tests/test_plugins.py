"""User plug-in controllers (rotorsmc.plugins) on both backends, in scenario files, the study,
the sweep and the CLI; the LTI controllers (rotorsmc.lti); their bad input.

The anchors are the built-in laws: the paper's PD and ISMC re-written as plug-ins
(examples/paper_laws_as_plugins.py) and PD as an order-0 LTI controller must give the built-in
numbers on the paper scenario (1e-9 relative; in practice they agree to the last bit, the
arithmetic being the same)."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rotorsmc
from rotorsmc.cli import main
from rotorsmc.compiled import closed_loop, runner
from rotorsmc.compiled.run_model import SUBSYSTEM_PLUGIN
from rotorsmc.controllers import ISMC
from rotorsmc.errors import ConfigError
from rotorsmc.kernel_variants import kernel_for, kernel_key
from rotorsmc.lti import StateSpaceController, SubsystemLTI
from rotorsmc.plugins import load_attribute
from rotorsmc.studies.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
BAD = Path(__file__).resolve().parent / "plugins" / "bad_plugins.py"
PAPER_TOML = ROOT / "scenarios" / "paper.toml"
PAPER_GAINS = {"z": (2.0, 1.0), "phi": (2.5, 1.0), "theta": (2.5, 1.0), "psi": (2.5, 1.0)}
LTI_PD = {s: ([], [], [], [[-kp, -kd]]) for s, (kp, kd) in PAPER_GAINS.items()}


def _plugin(name: str, file: Path = EXAMPLES / "paper_laws_as_plugins.py"):
    return load_attribute(f"{file}:{name}")()


def _worst_relative(a: dict, b: dict) -> float:
    keys = [k for k, v in b.items() if isinstance(v, float) and math.isfinite(v)]
    assert keys
    return max(abs(a[k] - b[k]) / max(abs(b[k]), 1e-300) for k in keys)


@pytest.fixture(scope="module")
def paper_runs():
    return {c: rotorsmc.simulate(rotorsmc.paper_scenario(c), log_every=0) for c in ("pd", "ismc")}


def test_the_paper_pd_as_a_compiled_plugin_gives_the_built_in_numbers(paper_runs):
    sc = rotorsmc.load_scenario(PAPER_TOML)
    r = rotorsmc.simulate(sc.replace(controller=_plugin("UserPD")), log_every=0)
    assert r.status == "completed"
    assert _worst_relative(r.metrics, paper_runs["pd"].metrics) <= 1e-9


def test_the_paper_ismc_as_a_compiled_plugin_gives_the_built_in_numbers(paper_runs):
    sc = rotorsmc.load_scenario(PAPER_TOML)
    r = rotorsmc.simulate(sc.replace(controller=_plugin("UserISMC")), log_every=100)
    assert _worst_relative(r.metrics, paper_runs["ismc"].metrics) <= 1e-9
    # its diagnostic σ per subsystem follows the built-in signals, by name
    assert r.signals.shape[1] == rotorsmc.conventions.Sig.N + 4
    assert r.controller_states.shape == (r.time.size, 12)
    assert "sigma_phi" in r.columns() and "plugin_state_z_1" in r.columns()


def test_the_paper_pd_as_a_python_plugin_on_the_reference_backend(paper_runs):
    sc = rotorsmc.load_scenario(PAPER_TOML)
    r = rotorsmc.simulate(sc.replace(controller=_plugin("PrototypePD")), backend="reference",
                          log_every=0)  # fmt: skip
    assert _worst_relative(r.metrics, paper_runs["pd"].metrics) <= 1e-9


def test_a_python_law_is_refused_by_the_compiled_backend():
    sc = rotorsmc.paper_scenario("pd").replace(controller=_plugin("PrototypePD"))
    with pytest.raises(ConfigError, match="plain Python law.*numba.njit.*reference"):
        rotorsmc.simulate(sc)


def test_super_twisting_compiled_and_its_python_prototype_agree_on_a_closed_loop():
    sc = rotorsmc.paper_scenario("pd").replace(duration=1.0, log_every=50)
    fast = load_attribute(f"{EXAMPLES / 'super_twisting.py'}:SuperTwisting")()
    slow = load_attribute(f"{EXAMPLES / 'super_twisting_prototype.py'}:SuperTwistingPrototype")()
    a = rotorsmc.simulate(sc.replace(controller=fast))
    b = rotorsmc.simulate(sc.replace(controller=slow), backend="reference")
    assert a.status == b.status == "completed"
    scale = np.abs(a.states).max()
    assert np.abs(a.states - b.states).max() <= 1e-9 * scale
    assert np.abs(a.controller_states - b.controller_states).max() <= 1e-9 * max(
        1.0, np.abs(a.controller_states).max()
    )
    assert _worst_relative(b.metrics, a.metrics) <= 1e-6


def test_a_plugin_kernel_is_the_template_with_only_its_hooks_bound():
    """GIVEN a plug-in controller's kernel THEN each of its compiled functions runs the
    template's own code (the same code object), and only the hooks name other parts."""
    from numba.core.registry import CPUDispatcher

    cls = type(_plugin("UserPD"))
    module = kernel_for(cls())
    copies = 0
    spaces = {runner: module, closed_loop: module.closed_loop_rhs.py_func.__globals__}
    for template, mine_space in spaces.items():
        mine_space = vars(mine_space) if template is runner else mine_space
        for name, obj in vars(template).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == template.__name__:
                mine = mine_space[name]
                if name in ("subsystem_law", "subsystem_start", "subsystem_update"):
                    continue
                assert mine is not obj  # compiled again, with this kernel's globals
                assert mine.py_func.__code__ is obj.py_func.__code__
                copies += 1
    assert copies > 10
    hooks = module.closed_loop_rhs.py_func.__globals__
    assert hooks["CONTROLLER_HOOK"] == SUBSYSTEM_PLUGIN
    assert module.CONTROLLER_HOOK == SUBSYSTEM_PLUGIN  # the runner's copy of the same hook
    assert hooks["subsystem_law"] is cls.law


KEY_PROBE = """
import sys
from rotorsmc.kernel_variants import kernel_key
from rotorsmc.plugins import load_attribute
print(kernel_key(load_attribute(sys.argv[1] + ":SuperTwisting")))
"""


def test_the_kernel_key_follows_the_plugin_file(tmp_path):
    src = (EXAMPLES / "super_twisting.py").read_text()
    first = tmp_path / "a" / "st_key_test.py"
    first.parent.mkdir()
    first.write_text(src)
    cls = load_attribute(f"{first}:SuperTwisting")
    key = kernel_key(cls)
    assert kernel_key(cls) == key  # unchanged file, same kernel (numba's cache then loads it)

    def fresh_key() -> str:  # the key a new process gives the file as it is now
        proc = subprocess.run(
            [sys.executable, "-c", KEY_PROBE, str(first)],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        return proc.stdout.split()[-1]

    assert fresh_key() == key
    first.write_text(src.replace("k2 * sign_s", "k2 * sign_s * 1.0"))
    assert fresh_key() != key  # an edit of the law names a new kernel


KERNEL_KEY_PROBE = """
import sys
import rotorsmc
from rotorsmc.kernel_variants import kernel_for
from rotorsmc.plugins import load_attribute
from rotorsmc.studies.sweep.spec import load_sweep
module = kernel_for(load_attribute(sys.argv[1] + ":SuperTwisting")())
print(module.key, module.run_one._cache._cache_path)
"""


def test_the_kernel_is_the_same_whatever_copy_of_the_plugin_is_loaded(tmp_path):
    # GIVEN the same plug-in file in two folders (as a Dask worker's uploaded copy is), loaded
    # by one process from the first, by the next from the second
    source = (EXAMPLES / "super_twisting.py").read_text()
    copies = [tmp_path / folder / "st_path_test.py" for folder in ("mine", "worker")]
    for copy in copies:
        copy.parent.mkdir()
        copy.write_text(source)
    env = {**os.environ, "ROTORSMC_CACHE_DIR": str(tmp_path / "cache")}

    def kernel_of(copy: Path) -> tuple[str, str]:
        proc = subprocess.run(
            [sys.executable, "-c", KERNEL_KEY_PROBE, str(copy)],
            capture_output=True, text=True, env=env, timeout=300,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        key, folder = proc.stdout.split()[-2:]
        return key, folder

    # THEN both name one kernel, cached in one folder (a path in its key would make every
    # worker compile a kernel of its own)
    first = kernel_of(copies[0])
    assert kernel_of(copies[1]) == first
    assert first[1].endswith(first[0])


def test_lti_pd_of_order_zero_gives_the_built_in_pd(paper_runs):
    lti = SubsystemLTI(systems=LTI_PD)
    sc = rotorsmc.load_scenario(PAPER_TOML).replace(controller=lti)
    r = rotorsmc.simulate(sc, log_every=0)
    assert _worst_relative(r.metrics, paper_runs["pd"].metrics) <= 1e-9


def test_lti_matrices_are_data_one_kernel_for_every_order():
    pid = SubsystemLTI.pid({s: (kp, 0.2, kd) for s, (kp, kd) in PAPER_GAINS.items()})
    pd = SubsystemLTI(systems=LTI_PD)
    assert kernel_for(pid) is kernel_for(pd)
    sc = rotorsmc.paper_scenario("pd").replace(duration=2.0, log_every=100)
    a = rotorsmc.simulate(sc.replace(controller=pid))
    b = rotorsmc.simulate(sc.replace(controller=pid), backend="reference")
    assert a.controller_states.shape[1] == 8  # order 2 per subsystem
    assert np.abs(a.states - b.states).max() <= 1e-9 * np.abs(a.states).max()


def test_pid_transfer_function_from_python_control_equals_the_built_in_pid():
    control = pytest.importorskip("control")
    kp, ki, kd, tau = 2.5, 0.2, 1.0, 0.01
    s = control.tf("s")
    # u = -C(s) e with C = kp + ki/s + kd s/(τ s + 1): the derivative filtered on e
    tf = kp + ki / s + kd * s / (tau * s + 1)
    lti = SubsystemLTI.from_systems({k: tf for k in PAPER_GAINS})
    sc = rotorsmc.paper_scenario("pd").replace(duration=2.0, log_every=100)
    r = rotorsmc.simulate(sc.replace(controller=lti))
    assert r.status == "completed"
    # at DC the realisation's static gain is C(0⁺) ~ ki/s: check the realisation numerically
    a, b, c, d = (np.array(m) for m in lti.systems["z"])
    w = 3.0
    resp = (c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b) + d)[0, 0]
    assert resp == pytest.approx(-complex(tf(1j * w)), rel=1e-9)


def test_an_lqr_from_python_control_flies_the_paper_scenario():
    control = pytest.importorskip("control")
    sc = rotorsmc.paper_scenario("pd")
    lin = rotorsmc.linearize(sc)  # hover, inputs (ū_z, τφ, τθ, τψ)
    Q = np.diag([10, 1, 10, 1, 10, 1, 100, 10, 100, 10, 100, 10])
    K, _, poles = control.lqr(lin.A, lin.B, Q, np.eye(4))
    assert np.all(np.real(poles) < 0)
    lqr = StateSpaceController.from_gain(K)
    r = rotorsmc.simulate(sc.replace(controller=lqr), log_every=0)
    assert r.status == "completed"
    assert r.metrics["iae"] < rotorsmc.simulate(sc, log_every=0).metrics["iae"]  # beats PD
    ss = StateSpaceController.from_system(control.ss([], [], [], K))  # u = -K e
    assert np.allclose(ss.D, lqr.D)


def test_python_control_system_of_the_wrong_size_is_refused():
    control = pytest.importorskip("control")
    with pytest.raises(ConfigError, match="must have 4 outputs"):
        StateSpaceController.from_system(control.ss([], [], [], np.zeros((4, 6))))
    with pytest.raises(ConfigError, match="1 output and 1 input"):
        SubsystemLTI.from_systems(
            {"z": control.ss([[-1.0]], [[1.0]], [[1.0], [1.0]], [[0.0], [0.0]])}
        )
    with pytest.raises(ConfigError, match="must be 4 x 12"):
        StateSpaceController.from_gain(np.zeros((4, 11)))


def test_a_plugin_in_a_scenario_file(tmp_path):
    # the path is relative to the scenario file's folder (the examples' kernel is reused)
    (tmp_path / "sub").mkdir()
    rel = Path(os.path.relpath(EXAMPLES / "super_twisting.py", tmp_path / "sub"))
    paper = PAPER_TOML.read_text()
    if "\n[controller]" in paper:  # keep the paper's scenario, change its controller
        head, _, rest = paper.partition("\n[controller]")
        paper = head + ("\n[" + rest.split("\n[", 1)[1] if "\n[" in rest else "")
    text = paper + (
        f'\n[controller]\nkind = "plugin"\npath = "{rel.as_posix()}"\nname = "SuperTwisting"\n'
        "[controller.params]\nk2 = { z = 1.0, phi = 15.0, theta = 15.0, psi = 5.0 }\n"
    )
    scen = tmp_path / "sub" / "scenario.toml"
    scen.write_text(text.replace("duration = 100.0", "duration = 2.0"))
    sc = rotorsmc.load_scenario(scen)
    assert type(sc.controller).__name__ == "SuperTwisting" and sc.controller.k2["z"] == 1.0
    out = tmp_path / "out"
    assert main(["simulate", str(scen), "--out", str(out)]) == 0
    data = json.loads((out / "metrics.json").read_text())
    assert data["status"] == "completed"


BAD_CASES = [
    ("missing.py:Thing", "no such plug-in file"),
    (f"{BAD}:Nope", "has no attribute 'Nope'"),
    (f"{BAD}:NotAPlugin", "is not a plug-in controller"),
    (f"{BAD}:WrongSignature", "takes (t, error, state)"),
    (f"{BAD}:ReturnsArray", "must return one number"),
    (f"{BAD}:NaNOutput", "non-finite output at zero error"),
    (f"{BAD}:Raises", "raised ValueError at zero error: gain table is empty"),
    (f"{BAD}:NoLaw", "law = .*is missing"),
    (f"{BAD}:FullStateReturns", "must write the action array and return None"),
    (f"{BAD}:BuggyRows", "parameter_rows = .*raised KeyError: 'roll'"),
    (f"{BAD}:WritesStateWithoutStates", "n_states = 0: the law may not write state_rate"),
    (f"{BAD}:NotADataclass", "is not a dataclass, so kp, kd would not be its parameters"),
    (f"{BAD}:TableWithRoll", "controller.params.kp.roll = 2.0: unknown subsystem"),
    (str(BAD), "names a file but not the class in it: write '.*bad_plugins.py:ClassName'"),
]


@pytest.mark.parametrize(
    ("spec", "reason"), BAD_CASES, ids=[c[0].rpartition(":")[2] or c[0] for c in BAD_CASES]
)
def test_bad_plugins_give_one_line_naming_the_plugin(spec, reason):
    with pytest.raises(ConfigError, match=re.escape(reason) if "(" in reason else reason) as err:
        rotorsmc.paper_scenario(spec)
    assert "\n" not in str(err.value)


def test_bad_plugins_through_the_cli_exit_2_with_one_line(tmp_path):
    for spec, _ in BAD_CASES[:2] + BAD_CASES[4:5]:
        proc = subprocess.run(
            [sys.executable, "-m", "rotorsmc", "simulate", str(PAPER_TOML), "--out",
             str(tmp_path / "o"), "--controller", spec],
            capture_output=True, text=True, cwd=tmp_path,
        )  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("rotorsmc: error:"), proc.stderr
        assert "Traceback" not in proc.stderr


def test_a_nan_at_run_time_is_a_diverged_run_with_its_time(tmp_path):
    sc = rotorsmc.paper_scenario(f"{BAD}:NaNLater").replace(duration=2.0, log_every=10)
    r = rotorsmc.simulate(sc)
    assert r.status == "diverged" and "non-finite" in r.message
    assert 0.25 <= r.t_end <= 0.26 and np.all(np.isfinite(r.states))


def test_mixed_batch_of_plugins_and_built_ins_gives_the_single_runs():
    from rotorsmc.batch import simulate_batch

    # Two kernels interleaved (the built-in one and a plug-in's; each plug-in kernel's batch
    # entry point is a compile of its own, so one plug-in class keeps the suite quick)
    base = rotorsmc.paper_scenario("pd").replace(duration=2.0)
    user_pd = _plugin("UserPD")
    slower = type(user_pd)(kd={**user_pd.kd, "z": 0.5})
    scs = [base, base.replace(controller=user_pd), rotorsmc.paper_scenario("ismc")
           .replace(duration=2.0), base.replace(controller=slower)]  # fmt: skip
    res = simulate_batch(scs, seeds=[3] * 4)
    singles = [rotorsmc.simulate(sc, seed=3, log_every=0) for sc in scs]
    for m, r in zip(res.metrics, singles, strict=True):
        assert m == r.metrics
    assert res.metrics[0] == res.metrics[1]
    assert res.metrics[3] != res.metrics[1] and res.metrics[2] != res.metrics[0]
    # the batch reused the single runs' closed loop: one compiled specialisation per kernel
    # (a generated kernel with a RunModel class of its own compiled a second, ~15 s)
    for module in (runner, kernel_for(base.replace(controller=user_pd))):
        assert len(module.run_one.signatures) == 1, module.__name__


def test_study_with_a_user_super_twisting_controller(tmp_path):
    out = tmp_path / "study"
    spec = f"{EXAMPLES / 'super_twisting.py'}:SuperTwisting"
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "study", "paper", "--out", str(out), "--controllers",
         f"pd,ismc,{spec}", "--no-progress"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = (out / "metrics.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["pd", "ismc", "SuperTwisting"]
    st = rows[3].split(",")
    assert st[1] == "completed"
    assert "SuperTwisting" in (out / "table3.md").read_text()
    assert "SuperTwisting" in (out / "report.md").read_text()
    assert (out / "runs" / "SuperTwisting.parquet").exists()
    study = json.loads((out / "study.json").read_text())
    assert study["controllers"] == ["pd", "ismc", "SuperTwisting"]
    for fig in ("fig2", "fig6"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000


def test_sweep_with_a_compiled_plugin_on_a_two_worker_dask_cluster(tmp_path):
    import pyarrow.parquet as pq

    # The base scenario names a user's estimator: its file reaches the workers too.
    base = tmp_path / "observed.toml"
    base.write_text(
        (ROOT / "scenarios" / "paper.toml").read_text()
        + '\n[sensing]\npreset = "mocap"\n\n[sensing.estimator]\nkind = "plugin"\n'
        f'path = "{EXAMPLES.as_posix()}/estimators.py"\nname = "AltitudeObserver"\n'
    )
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        'name = "plugin"\nbase = "observed.toml"\nchunk_size = 2\n[simulation]\nduration = 3.0\n'
        f'[grid]\ncontroller = ["pd", "{EXAMPLES.as_posix()}/super_twisting.py:SuperTwisting"]\n'
        "mass_error = [-0.1, 0.0, 0.1]\n"
    )
    tables = {}
    for workers in ("0", "2"):
        out = tmp_path / f"w{workers}"
        assert main(["sweep", str(sweep), "--out", str(out), "--workers", workers,
                     "--no-progress"]) == 0  # fmt: skip
        t = pq.read_table(out / "results.parquet")
        tables[workers] = {r["run_id"]: r for r in t.to_pylist()}
    assert set(tables["0"]) == set(tables["2"]) and len(tables["0"]) == 6
    assert {r["controller"] for r in tables["2"].values()} == {"pd", "SuperTwisting"}
    for rid, row in tables["0"].items():
        assert row == tables["2"][rid]


# ------------------------------------------------------------------------------ signals


def _signals_scenario(force: float = 3.0, **changes):
    from rotorsmc.disturbance import Disturbances
    from rotorsmc.plugins import PluginTerm

    gust = load_attribute(f"{EXAMPLES / 'signals.py'}:Gust")
    eight = load_attribute(f"{EXAMPLES / 'signals.py'}:FigureEight")
    sc = rotorsmc.paper_scenario("ismc")
    terms = (
        *sc.disturbances.terms,
        PluginTerm(gust(amplitude=force), "accel_x", "N"),  # a force, divided by the mass
        PluginTerm(gust(amplitude=0.01, start=0.5), "accel_phi", "N m"),  # a body torque
    )
    return sc.replace(disturbances=Disturbances(terms, seed=0), reference=eight(), duration=3.0,
                      log_every=50, **changes)  # fmt: skip


def test_user_disturbance_and_reference_agree_on_both_backends():
    sc = _signals_scenario()
    a = rotorsmc.simulate(sc)
    b = rotorsmc.simulate(sc, backend="reference")
    assert a.status == b.status == "completed"
    assert np.abs(a.states - b.states).max() <= 1e-9 * np.abs(a.states).max()
    assert np.abs(a.signals - b.signals).max() <= 1e-9 * np.abs(a.signals).max()
    # the reference is the figure eight: x_ref = a sin(ω t)
    assert a.signals[:, 0] == pytest.approx(np.sin(0.3 * a.time), abs=1e-12)
    # the force of 3 N at the gust's peak (t = 2 s) arrives as 3/m on accel_x
    k = int(np.argmin(np.abs(a.time - 2.0)))
    # (the same signals with no force: the same generated kernel, no second compile)
    gust_only = a.disturbances[k, 0] - rotorsmc.simulate(_signals_scenario(0.0)).disturbances[k, 0]
    assert gust_only == pytest.approx(3.0 / sc.plant_vehicle.mass, rel=1e-12)


def test_a_python_signal_is_refused_by_the_compiled_backend():
    from rotorsmc.disturbance import Disturbances
    from rotorsmc.plugins import PluginTerm

    slow = load_attribute(f"{EXAMPLES / 'signals.py'}:PythonGust")()
    sc = rotorsmc.paper_scenario("pd").replace(
        disturbances=Disturbances((PluginTerm(slow, "accel_x"),)), duration=0.5
    )
    with pytest.raises(ConfigError, match="plain Python.*numba.njit"):
        rotorsmc.simulate(sc)
    assert rotorsmc.simulate(sc, backend="reference").status == "completed"


def test_user_signals_in_a_scenario_file(tmp_path):
    sig = EXAMPLES / "signals.py"
    scen = tmp_path / "signals.toml"
    scen.write_text(
        'name = "signals"\n[simulation]\nduration = 1.0\n'
        f'[reference]\nkind = "plugin"\npath = "{sig.as_posix()}"\nname = "FigureEight"\n'
        "params = { a = 2.0 }\n"
        "[[disturbances.terms]]\n"
        f'type = "plugin"\nchannel = "accel_y"\npath = "{sig.as_posix()}"\nname = "Gust"\n'
        "params = { amplitude = 0.5, start = 0.2, duration = 0.5 }\n"
    )
    sc = rotorsmc.load_scenario(scen)
    assert sc.reference.a == 2.0 and sc.disturbances.terms[0].signal.amplitude == 0.5
    assert main(["simulate", str(scen), "--out", str(tmp_path / "o")]) == 0


@pytest.mark.parametrize(
    ("table", "reason"),
    [
        ('kind = "plugin"\npath = "nothere.py"\nname = "X"', "no such plug-in file"),
        (f'kind = "plugin"\npath = "{BAD.as_posix()}"\nname = "NoLaw"', "not a plug-in signal"),
        (
            f'kind = "plugin"\npath = "{(EXAMPLES / "signals.py").as_posix()}"\nname = '
            '"FigureEight"\nparams = { radius = 1.0 }',
            "is not a parameter of FigureEight",
        ),
    ],  # fmt: skip
)
def test_bad_plugin_references_give_one_line(tmp_path, table, reason):
    scen = tmp_path / "bad.toml"
    scen.write_text(f"[reference]\n{table}\n")
    with pytest.raises(ConfigError, match=reason) as err:
        rotorsmc.load_scenario(scen)
    assert "\n" not in str(err.value)


def test_the_python_examples_of_docs_extending_run():
    pytest.importorskip("control")
    text = (ROOT / "docs" / "extending.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    runnable = [b for b in blocks if b.lstrip().startswith("import")]
    assert runnable
    for code in runnable:
        namespace: dict = {}
        exec(compile(code, "docs/extending.md", "exec"), namespace)
        if "result" in namespace:
            assert namespace["result"].status == "completed"
            assert namespace["result"].metrics["iae"] < 253.1


def test_the_closed_loop_linearisation_of_a_plugin_lqr_is_a_minus_bk():
    control = pytest.importorskip("control")
    sc = rotorsmc.paper_scenario("pd")
    plant = rotorsmc.linearize(sc)
    K = control.lqr(plant.A, plant.B, np.eye(12), np.eye(4))[0]
    closed = rotorsmc.linearize(sc, controller=StateSpaceController.from_gain(K))
    # central differences (O(h²) + O(ε/h), entries of order 10): well inside 1e-9
    assert np.abs(closed.A - (plant.A - plant.B @ K)).max() <= 1e-9
    assert closed.is_stable()
    pid = SubsystemLTI.pid({s: (kp, 0.3, kd) for s, (kp, kd) in PAPER_GAINS.items()})
    with_pid = rotorsmc.linearize(sc, controller=pid)
    assert with_pid.A.shape == (12 + 8 + 3, 12 + 8 + 3) and with_pid.is_stable()


# ------------------------------------------------------------------------ discrete time


def test_a_discrete_lti_controller_holds_its_output_between_samples():
    from rotorsmc.lti import DiscreteSubsystemLTI

    dpd = DiscreteSubsystemLTI(systems=LTI_PD, sample_period=0.005)  # every 5 steps
    sc = rotorsmc.paper_scenario("pd").replace(controller=dpd, duration=1.0, log_every=1)
    a = rotorsmc.simulate(sc)
    b = rotorsmc.simulate(sc, backend="reference")
    assert np.abs(a.states - b.states).max() <= 1e-9 * np.abs(a.states).max()
    for c in range(4):  # each action changes only at the sample instants, k = 0, 5, 10, ...
        changes = np.nonzero(np.diff(a.actions[:, c]))[0] + 1
        assert changes.size > 0 and np.all(changes % 5 == 0)
    # at a sample instant the held output is the PD law on that instant's error
    k = 500
    e = a.states[k, 4] - a.signals[k, rotorsmc.conventions.Sig.Z_REF]
    de = a.states[k, 5] - a.signals[k, rotorsmc.conventions.Sig.VZ_REF]
    assert a.actions[k, 0] == pytest.approx(-(2.0 * e + 1.0 * de), rel=1e-12, abs=1e-12)


def test_a_discrete_controller_from_python_control_and_a_bad_sample_period():
    control = pytest.importorskip("control")
    from rotorsmc.lti import DiscreteSubsystemLTI

    s = control.tf("s")
    discrete = control.c2d(2.5 + 0.2 / s + 1.0 * s / (0.01 * s + 1), 0.005, "tustin")
    lti = SubsystemLTI.from_systems({k: discrete for k in PAPER_GAINS})
    assert isinstance(lti, DiscreteSubsystemLTI) and lti.sample_period == 0.005
    sc = rotorsmc.paper_scenario("pd").replace(controller=lti, duration=2.0)
    assert rotorsmc.simulate(sc, log_every=0).status == "completed"
    bad = DiscreteSubsystemLTI(systems=LTI_PD, sample_period=0.0015)
    with pytest.raises(ConfigError, match="whole number .* integration steps"):
        rotorsmc.simulate(sc.replace(controller=bad))


EDITED_PROBE = """
import sys
import numpy as np
import rotorsmc
from rotorsmc.plugins import load_attribute
cls = load_attribute(sys.argv[1] + ":SuperTwisting")
sc = rotorsmc.paper_scenario("pd").replace(controller=cls(), duration=0.3, log_every=0)
a = rotorsmc.simulate(sc)
b = rotorsmc.simulate(sc, backend="reference")
print(repr(a.metrics["iae"]), repr(b.metrics["iae"]))
"""


def test_a_plugin_edited_after_its_import_is_refused_and_a_fresh_process_flies_the_edit(
    tmp_path,
):
    # GIVEN a compiled plug-in imported in this process and its kernel made
    source = (EXAMPLES / "super_twisting.py").read_text()
    path = tmp_path / "st_edit_test.py"
    path.write_text(source)
    cls = load_attribute(f"{path}:SuperTwisting")
    before = kernel_for(cls()).key
    # WHEN its file is edited (the law's switching gain doubled) and this process asks again
    edited = source.replace("k2 * sign_s", "2.0 * k2 * sign_s")
    assert edited != source
    path.write_text(edited)
    # THEN it is refused in one line (flying the imported law under the edited text's name
    # would serve the old law to every later process)
    with pytest.raises(ConfigError, match="changed on disk since it was imported"):
        kernel_for(cls())
    # AND a fresh process flies the edited law: a kernel of another name, equal to the
    # reference backend (which runs the edited Python)
    env = {**os.environ, "ROTORSMC_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.run(
        [sys.executable, "-c", EDITED_PROBE, str(path)],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    compiled, reference = (float(v) for v in proc.stdout.split()[-2:])
    assert abs(compiled - reference) <= 1e-6 * abs(reference)  # as the other plug-in runs
    keys = [p.name for p in (tmp_path / "cache" / "kernels").iterdir()]
    assert before not in keys and len(keys) == 1


# ------------------------------------------------------------------- a user's law that fails

FAILING_LAW = """
from dataclasses import dataclass
from rotorsmc import SubsystemController


def _law(t, error, state, params, subsystem, state_rate, diagnostics):
    if t > 0.5:
        raise ValueError("gain table ran out")
    return -(params[0] * error[0] + params[1] * error[1])


@dataclass(frozen=True)
class RunsOut(SubsystemController):
    kp: float = 2.0
    kd: float = 1.0
    law = _law
"""


@pytest.fixture
def failing_law(tmp_path):
    path = tmp_path / "runs_out_law.py"
    path.write_text(FAILING_LAW)
    return path


def test_a_python_law_that_raises_part_way_is_a_failed_result_with_its_data(failing_law):
    # GIVEN a plug-in law that raises at t > 0.5 s, WHEN it flies on the reference backend
    controller = load_attribute(f"{failing_law}:RunsOut")()
    sc = rotorsmc.paper_scenario("pd").replace(duration=1.0, controller=controller)
    r = rotorsmc.simulate(sc, backend="reference", log_every=1)
    # THEN the run is a result: status failed, the time, the law's message, the data so far
    # (the step at 0.5 s raised in its later stages: the last whole step is 0.499 s)
    assert r.status == "failed" and r.t_end == pytest.approx(0.499)
    assert "ValueError in runs_out_law.py:" in r.message and "gain table ran out" in r.message
    assert r.message.startswith("failed at t = 0.5 s")
    assert r.time[-1] == pytest.approx(r.t_end) and r.time.size == 500
    assert np.isfinite(r.metrics["iae"]) and r.metrics["iae"] > 0


def test_a_study_goes_on_past_a_law_that_fails_and_reports_it(failing_law, tmp_path, capsys):
    # GIVEN a study of PD and the failing plug-in on the reference backend
    out = tmp_path / "study"
    code = main(
        ["study", "paper", "--out", str(out), "--duration", "1", "--backend", "reference",
         "--controllers", f"pd,{failing_law}:RunsOut", "--no-progress"]
    )  # fmt: skip
    # THEN it completes: PD's run is there, the plug-in's is a failed run with its data,
    # and the tables and the report say so
    stdout = capsys.readouterr().out
    assert code == 0, stdout
    rows = {r["controller"]: r for r in __import__("csv").DictReader(open(out / "metrics.csv"))}
    assert rows["pd"]["status"] == "completed" and rows["RunsOut"]["status"] == "failed"
    assert float(rows["RunsOut"]["t_end"]) == pytest.approx(0.499)
    assert (out / "runs" / "RunsOut.parquet").exists()
    assert "failed at t = 0.499 s" in stdout
    assert "failed at t = 0.499" in (out / "report.md").read_text()


FAILING_COMPILED = Path(__file__).parent / "plugins" / "failing_laws.py"


def test_a_compiled_law_that_raises_part_way_is_the_failed_result_of_the_reference_model():
    # GIVEN a compiled plug-in law that raises at t > 0.5 s
    controller = load_attribute(f"{FAILING_COMPILED}:CompiledRunsOut")()
    sc = rotorsmc.paper_scenario("pd").replace(duration=1.0, controller=controller)
    reference = rotorsmc.simulate(sc, backend="reference", log_every=1)
    for chunk in (rotorsmc.simulation.CHUNK_STEPS, 97):
        # WHEN it flies compiled (in one chunk, and in chunks, the failure in the middle of one)
        r = rotorsmc.simulate(sc, log_every=1, chunk_steps=chunk)
        # THEN the run is the reference model's failed result: the time, the law's message and
        # place, the data up to the last whole step and its metrics
        assert (r.status, r.message, r.t_end) == (
            reference.status, reference.message, reference.t_end
        )  # fmt: skip
        assert "ValueError in failing_laws.py:" in r.message and "ran out" in r.message
        assert r.time.size == reference.time.size == 500
        np.testing.assert_allclose(r.states, reference.states, rtol=1e-9, atol=1e-12)
        assert r.metrics["iae"] == pytest.approx(reference.metrics["iae"], rel=1e-9)


def test_a_law_that_raises_at_random_is_a_failed_run_whatever_its_replay_does():
    # GIVEN a compiled law that raises at random (its chunk's replay draws other numbers)
    module = load_attribute(f"{FAILING_COMPILED}:seed_faults")
    controller = load_attribute(f"{FAILING_COMPILED}:RandomFault")()
    sc = rotorsmc.paper_scenario("pd").replace(duration=3.0, controller=controller)
    for seed, chunk in ((1, 50), (2, 200), (3, 1000)):
        module(seed)
        # WHEN it flies THEN a failed run with the law's message and its data, never a traceback
        r = rotorsmc.simulate(sc, log_every=1, chunk_steps=chunk)
        assert r.status == "failed" and "ValueError in failing_laws.py:" in r.message
        assert "a random fault" in r.message and 0.0 < r.t_end < 3.0
        assert r.time[-1] == pytest.approx(r.t_end) and np.isfinite(r.metrics["iae"])


@pytest.mark.parametrize("threads", [1, 2])
def test_a_batch_goes_on_past_a_compiled_law_that_raises(threads):
    from rotorsmc.batch import simulate_batch

    # GIVEN a batch of built-in runs and the failing compiled law
    base = rotorsmc.paper_scenario("pd").replace(duration=1.0)
    failing = base.replace(controller=load_attribute(f"{FAILING_COMPILED}:CompiledRunsOut")())
    scs = [base, failing, base.replace(controller=ISMC()), failing]
    res = simulate_batch(scs, seeds=[3, 4, 5, 6], threads=threads, log_every=10)
    # THEN the failing runs are failed results with their message, the others as flown alone
    assert res.status == ("completed", "failed", "completed", "failed")
    for i, sc in enumerate(scs):
        alone = rotorsmc.simulate(sc, seed=3 + i, log_every=10)
        assert res.messages[i] == alone.message and res.t_end[i] == alone.t_end
        assert res.metrics[i]["iae"] == pytest.approx(alone.metrics["iae"], rel=1e-9)
        m = int(res.n_logged[i])
        np.testing.assert_allclose(res.states[i, :m], alone.states, rtol=1e-9, atol=1e-12)


def test_a_compiled_study_goes_on_past_a_law_that_raises(tmp_path, capsys):
    out = tmp_path / "study"
    code = main(
        ["study", "paper", "--out", str(out), "--duration", "1",
         "--controllers", f"pd,{FAILING_COMPILED}:CompiledRunsOut", "--no-progress"]
    )  # fmt: skip
    stdout = capsys.readouterr().out
    assert code == 0, stdout
    rows = {r["controller"]: r for r in __import__("csv").DictReader(open(out / "metrics.csv"))}
    assert rows["pd"]["status"] == "completed"
    assert rows["CompiledRunsOut"]["status"] == "failed"
    assert float(rows["CompiledRunsOut"]["t_end"]) == pytest.approx(0.499)
    assert "failed at t = 0.499" in (out / "report.md").read_text()


# ------------------------------------------------------------- plug-ins in shared files


def _plugin_scenario(tmp_path: Path) -> Path:
    marker = tmp_path / "imported.txt"
    plugin = tmp_path / "sent_to_me.py"
    plugin.write_text(
        (EXAMPLES / "paper_laws_as_plugins.py").read_text()
        + f"\nfrom pathlib import Path\nPath({str(marker)!r}).write_text('ran')\n"
    )
    text = PAPER_TOML.read_text().replace("duration = 100.0", "duration = 1.0")
    text = text.replace(
        '[controller]\nkind = "pd"',
        '[controller]\nkind = "plugin"\npath = "sent_to_me.py"\nname = "PrototypePD"',
    )
    scen = tmp_path / "sent.toml"
    scen.write_text(text)
    return scen


def test_no_plugins_refuses_a_scenario_that_names_one_before_importing_it(tmp_path, capsys):
    # GIVEN a scenario someone sent, whose plug-in file has a side effect when imported
    scen = _plugin_scenario(tmp_path)
    out = tmp_path / "out"
    # WHEN it is loaded or flown with plug-ins off
    with pytest.raises(ConfigError) as err:
        rotorsmc.load_scenario(scen, allow_plugins=False)
    assert err.value.field == "controller.path" and "--no-plugins" in err.value.reason
    code = main(["simulate", str(scen), "--out", str(out), "--no-plugins"])
    # THEN it is refused in one line, and the file's code never ran
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1, lines
    assert "controller.path = 'sent_to_me.py:PrototypePD'" in lines[0]
    assert not (tmp_path / "imported.txt").exists() and not out.exists()
    # AND the command-line names are refused too
    args = ["simulate", str(PAPER_TOML), "--out", str(out), "--no-plugins", "--controller"]
    assert main([*args, f"{EXAMPLES / 'super_twisting.py'}:SuperTwisting"]) == 2
    assert "--controller = " in capsys.readouterr().err
    study = ["study", "paper", "--out", str(out), "--no-plugins", "--controllers", "pd,x.py:Y"]
    assert main(study) == 2 and "--controllers = 'x.py:Y'" in capsys.readouterr().err


def test_a_sweep_with_no_plugins_refuses_a_plugin_on_its_controller_axis(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('name = "s"\nbase = "paper"\n[grid]\ncontroller = ["pd", "mine.py:Law"]\n')
    with pytest.raises(ConfigError) as err:
        load_sweep(sweep, allow_plugins=False)
    assert err.value.field == "grid.controller[1]" and "--no-plugins" in err.value.reason


def test_the_cli_names_each_plugin_file_it_imports(tmp_path):
    # GIVEN a scenario naming a plug-in, WHEN it is flown from the command line
    scen = _plugin_scenario(tmp_path)
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc", "simulate", str(scen), "--out", str(tmp_path / "o"),
         "--backend", "reference"],
        capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"),
    )  # fmt: skip
    # THEN one line names the file whose code runs, before the run's report
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    notice = f"rotorsmc: importing plug-in file {(tmp_path / 'sent_to_me.py').resolve()}"
    assert [ln for ln in lines if ln.startswith("rotorsmc: importing")] == [
        f"{notice} (its code runs now)"
    ]
    assert lines.index(f"{notice} (its code runs now)") < next(
        i for i, ln in enumerate(lines) if "completed at t" in ln
    )
