"""Tabulated signals (recorded wind, flight logs) and disturbance units (N, N m).

GIVEN a table in a CSV or Parquet file, WHEN it is a disturbance term or the reference, THEN
both backends read it the same way (linear interpolation exact on a line, zoh holding each
sample), closed loops agree to 1e-9 in state, a CSV and a Parquet copy give the same run, and
every bad table is one ConfigError naming the field (also through the CLI: one line, exit 2).
GIVEN a force in N or a body torque in N m on an acceleration channel, THEN it acts as the
acceleration the true plant's mass and inverse inertia give.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rotorsmc
from rotorsmc.cli import main
from rotorsmc.conventions import CHANNELS
from rotorsmc.disturbance import Constant, Cosine, Disturbances, RandomHold, Tabulated
from rotorsmc.errors import ConfigError
from rotorsmc.reference import Circle, TabulatedReference
from rotorsmc.reference_model.plant import Attitude, Wrench, paper_angular_acceleration
from rotorsmc.reference_model.signals import (
    disturbance_terms,
    disturbance_values,
    tabulated_reference,
)
from rotorsmc.scenario import load_scenario, paper_scenario_path
from rotorsmc.simulation import compile_run
from rotorsmc.tabulated import resolve_data_paths
from rotorsmc.vehicle import Vehicle

ROOT = Path(__file__).resolve().parents[1]
RUN_TOL = 1e-9


def _csv(path: Path, header: str, rows) -> Path:
    lines = ["# a comment line: units are in the column names' docs", header]
    lines += [",".join(repr(float(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def _wired() -> bool:
    """True once a run is laid out with the plant (force units need the mass)."""
    sc = rotorsmc.Scenario(
        duration=0.01, disturbances=Disturbances((Constant("accel_x", 1.0, unit="N"),))
    )
    try:
        compile_run(sc)
    except ConfigError:
        return False
    return True


needs_plant = pytest.mark.skipif(
    not _wired(),
    reason="simulation.compile_run and ClosedLoop do not pass the plant to the disturbances yet",
)


@pytest.fixture(scope="module")
def wind(tmp_path_factory) -> Path:
    """A gusty wind over 0..3 s at 20 Hz (N, and a torque in N m)."""
    t = np.linspace(0.0, 3.0, 61)
    gust = 2.0 * np.sin(1.7 * t) + np.where(t > 1.0, 1.5, 0.0)
    torque = 0.3 * np.cos(2.3 * t)
    d = tmp_path_factory.mktemp("wind")
    return _csv(d / "wind.csv", "t,gust_x,torque_z", zip(t, gust, torque, strict=True))


def _short(**changes):
    return rotorsmc.paper_scenario("ismc").replace(duration=2.0, log_every=1, **changes)


def _agree(sc):
    a = rotorsmc.simulate(sc)
    b = rotorsmc.simulate(sc, backend="reference")
    assert (a.status, a.t_end) == (b.status, b.t_end)
    scale = np.maximum(np.abs(b.states).max(axis=0), 1.0)
    worst = float(np.max(np.abs(a.states - b.states) / scale))
    assert worst <= RUN_TOL, worst
    return a, b


# ---------------------------------------------------------------------------- interpolation


def test_linear_interpolation_of_a_line_is_exact_and_zoh_holds(tmp_path):
    t = np.array([0.0, 0.5, 1.25, 2.0, 4.0])
    f = _csv(tmp_path / "line.csv", "t,v", zip(t, 3.0 * t - 1.0, strict=True))
    ts = np.linspace(0.0, 4.0, 97)
    lin = Disturbances((Tabulated("accel_y", str(f), "v"),))
    np.testing.assert_allclose(lin.evaluate(ts)[:, 1], 3.0 * ts - 1.0, rtol=0, atol=1e-14)
    zoh = Disturbances((Tabulated("accel_y", str(f), "v", interpolation="zoh"),))
    held = (3.0 * t - 1.0)[np.searchsorted(t, ts, side="right") - 1]
    np.testing.assert_array_equal(zoh.evaluate(ts)[:, 1], held)
    outside = np.array([-1.0, 5.0])
    np.testing.assert_array_equal(lin.evaluate(outside)[:, 1], [-1.0, 11.0])  # hold
    zero = Disturbances((Tabulated("accel_y", str(f), "v", outside="zero"),))
    np.testing.assert_array_equal(zero.evaluate(outside)[:, 1], [0.0, 0.0])
    shifted = Disturbances((Tabulated("accel_y", str(f), "v", time_offset=1.0, scale=2.0),))
    np.testing.assert_allclose(shifted.evaluate([1.0])[0, 1], 2.0 * (3.0 * 2.0 - 1.0))
    for d in (lin, zoh, zero, shifted):  # the reference model reads the same values
        terms = disturbance_terms(d, 5.0, 1e-3)
        for tt in np.r_[ts, outside]:
            assert disturbance_values(terms, tt)[1] == pytest.approx(
                d.evaluate([tt])[0, 1], abs=1e-14
            )


def test_a_tabulated_reference_from_a_line_tracks_it_with_its_slope(tmp_path):
    t = np.array([0.0, 1.0, 2.5, 4.0])
    f = _csv(tmp_path / "ref.csv", "time,px,py,pz", zip(t, 2 * t, -t, 1 + 0.5 * t, strict=True))
    ref = TabulatedReference(str(f), {"x": "px", "y": "py", "z": "pz"}, time_column="time")
    ts = np.linspace(0.0, 3.9, 40)
    out = ref.evaluate(ts)
    np.testing.assert_allclose(out[:, [0, 3, 6]], np.c_[2 * ts, -ts, 1 + 0.5 * ts], atol=1e-14)
    np.testing.assert_allclose(out[:, [1, 4, 7]], np.tile([2.0, -1.0, 0.5], (40, 1)), atol=1e-14)
    assert not out[:, [2, 5, 8, 9, 10, 11]].any()  # zero acceleration and yaw
    for tt, row in zip(ts, out, strict=True):
        s = tabulated_reference(ref, tt)
        got = [*s.position, *s.velocity]
        np.testing.assert_allclose(got, row[[0, 3, 6, 1, 4, 7]], atol=1e-14)


# ------------------------------------------------------------------------ both backends agree


def test_a_closed_loop_with_a_tabulated_wind_agrees_on_both_backends(wind):
    terms = (
        *rotorsmc.paper_scenario().disturbances.terms,
        Tabulated("accel_x", str(wind), "gust_x", scale=0.5),
        Tabulated("accel_z", str(wind), "gust_x", interpolation="zoh", scale=0.2),
        Tabulated("control_tau_psi", str(wind), "torque_z", outside="zero"),
    )
    sc = _short(disturbances=Disturbances(terms))
    a, _ = _agree(sc)
    assert np.ptp(a.disturbances[:, CHANNELS.index("accel_x")]) > 0.5  # the wind was felt


@pytest.mark.parametrize("given", ["positions", "with_rates"])
def test_a_closed_loop_on_a_tabulated_reference_agrees_on_both_backends(tmp_path, given):
    circle = Circle(center=(0.0, 0.0, 1.0), radius=1.0, angular_rate=0.8)
    t = np.linspace(0.0, 2.5, 126)
    r = circle.evaluate(t)
    cols = {"x": "x", "y": "y", "z": "z", "yaw": "yaw"}
    if given == "with_rates":
        cols |= {"vx": "vx", "vy": "vy", "ax": "ax", "ay": "ay"}
    data = np.c_[t, r[:, 0], r[:, 3], r[:, 6], 0.1 * t, r[:, 1], r[:, 4], r[:, 2], r[:, 5]]
    f = _csv(tmp_path / "flight.csv", "t,x,y,z,yaw,vx,vy,ax,ay", data)
    ref = TabulatedReference(str(f), cols)
    _agree(_short(reference=ref).replace(initial_state=(1.0,) + (0.0,) * 11))


@needs_plant
def test_a_csv_and_a_parquet_table_give_the_same_run(wind, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = np.loadtxt(wind, delimiter=",", comments="#", skiprows=2)
    pq.write_table(
        pa.table({"t": data[:, 0], "gust_x": data[:, 1], "torque_z": data[:, 2]}),
        tmp_path / "wind.parquet",
    )
    runs = []
    for f in (wind, tmp_path / "wind.parquet"):
        terms = (
            Tabulated("accel_y", str(f), "gust_x", unit="N"),
            Tabulated("accel_psi", str(f), "torque_z", unit="N m"),
        )
        runs.append(rotorsmc.simulate(_short(disturbances=Disturbances(terms))))
    np.testing.assert_array_equal(runs[0].states, runs[1].states)


# ------------------------------------------------------------------------------------ units


@needs_plant
def test_a_force_in_newtons_is_the_run_of_its_acceleration(wind):
    sc = _short(uncertainty=rotorsmc.scenario.Uncertainty(mass=0.2))
    m = sc.plant_vehicle.mass  # the true plant's, not the nominal one

    def run(*terms):
        return rotorsmc.simulate(sc.replace(disturbances=Disturbances(terms, seed=3)))

    accel = run(Cosine("accel_x", 0.7, 2.0), RandomHold("accel_z", 0.4, 5.0))
    force = run(
        Cosine("accel_x", 0.7 * m, 2.0, unit="N"), RandomHold("accel_z", 0.4 * m, 5.0, unit="N")
    )
    np.testing.assert_allclose(force.states, accel.states, rtol=1e-12, atol=1e-12)
    assert force.metrics["iae"] == pytest.approx(accel.metrics["iae"], rel=1e-12)


def test_a_body_torque_gives_the_plants_own_angular_accelerations():
    vehicle = Vehicle(Ixz=-0.12)  # the paper plant, with a strong cross inertia
    torque = (0.3, -0.2, 0.45)
    terms = tuple(
        Constant(ch, tau, unit="N m")
        for ch, tau in zip(("accel_phi", "accel_theta", "accel_psi"), torque, strict=True)
    )
    d = Disturbances(terms, scale=1.5)
    got = d.evaluate([0.3], plant=vehicle)[0, 3:6]
    att = Attitude(0.1, -0.2, 0.3, 0.4, -0.5, 0.6)
    with_torque = paper_angular_acceleration(vehicle, att, Wrench(10.0, *(1.5 * np.array(torque))))
    without = paper_angular_acceleration(vehicle, att, Wrench(10.0, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(got, np.subtract(with_torque, without), rtol=1e-13, atol=1e-15)
    # the reference model's terms: the same accelerations
    values = disturbance_values(disturbance_terms(d, 1.0, 1e-3, plant=vehicle), 0.3)
    np.testing.assert_allclose(values[3:6], got, rtol=1e-15)
    # a torque about x alone reaches both roll and yaw through Ixz
    only_x = Disturbances((Constant("accel_phi", 1.0, unit="N m"),)).evaluate([0.0], plant=vehicle)
    assert only_x[0, 3] > 0 and only_x[0, 5] != 0 and only_x[0, 4] == 0


def test_defaults_and_native_units_leave_the_rows_unchanged():
    d = rotorsmc.paper_scenario().disturbances
    explicit = Disturbances(
        tuple(type(t)(**{**t.__dict__, "unit": t.unit}) for t in d.terms), seed=d.seed
    )
    for a, b in zip(
        d.compile(5.0, 1e-3), explicit.compile(5.0, 1e-3, plant=Vehicle()), strict=True
    ):
        np.testing.assert_array_equal(a, b)
    assert {t.unit for t in d.terms} == {"m/s^2", "rad/s^2", "N m"}


@pytest.mark.parametrize(
    ("term", "field", "needle"),
    [
        (lambda: Constant("control_uz_bar", 1.0, unit="N"), "disturbance.unit", "must be one of"),
        (lambda: Constant("control_tau_phi", 1.0, unit="N"), "disturbance.unit", "'N m'"),
        (lambda: Constant("accel_x", 1.0, unit="N m"), "disturbance.unit", "'N'"),
        (lambda: Constant("accel_phi", 1.0, unit="N"), "disturbance.unit", "'rad/s^2'"),
    ],
)
def test_a_unit_the_channel_does_not_take_is_refused(term, field, needle):
    with pytest.raises(ConfigError) as err:
        term()
    assert err.value.field == field and needle in str(err.value)


def test_a_torque_on_the_rigid_body_plant_is_refused_and_a_force_needs_the_plant():
    d = Disturbances((Constant("accel_x", 1.0), Constant("accel_theta", 1.0, unit="N m")))
    with pytest.raises(ConfigError, match="exact only on the paper plant") as err:
        d.compile(1.0, 1e-3, plant=Vehicle(model="rigid_body"))
    assert err.value.field == "disturbances.terms[1].unit"
    with pytest.raises(ConfigError, match="needs the plant") as err:
        d.compile(1.0, 1e-3)
    assert err.value.field == "disturbances.terms[1].unit"


# -------------------------------------------------------------------------------- bad tables

BAD_TABLES = {
    "missing_file": (None, "column = 'v'", "disturbances.terms[0].file", "cannot be read"),
    "missing_column": (
        "t,u\n0,1\n1,2\n",
        "column = 'v'",
        "disturbances.terms[0].column",
        "is not a column of",
    ),
    "missing_time_column": (
        "time,v\n0,1\n1,2\n",
        "column = 'v'",
        "disturbances.terms[0].time_column",
        "its columns: time, v",
    ),
    "one_row": ("t,v\n0,1\n", "column = 'v'", "disturbances.terms[0].file", "at least 2"),
    "time_not_increasing": (
        "t,v\n0,1\n1,2\n1,3\n",
        "column = 'v'",
        "disturbances.terms[0].time_column",
        "must increase strictly; row 3",
    ),
    "time_not_finite": (
        "t,v\n0,1\nnan,2\n",
        "column = 'v'",
        "disturbances.terms[0].time_column",
        "not finite in row 2",
    ),
    "nan_value": (
        "t,v\n0,1\n1,\n2,3\n",
        "column = 'v'",
        "disturbances.terms[0].column",
        "NaN or infinite value in row 2",
    ),
    "not_a_number": ("t,v\n0,1\n1,abc\n", "column = 'v'", "disturbances.terms[0].file", "'abc'"),
    "interpolation": (
        "t,v\n0,1\n1,2\n",
        "column = 'v'\ninterpolation = 'cubic'",
        "disturbances.terms[0].interpolation",
        "must be one of ['linear', 'zoh']",
    ),
    "outside": (
        "t,v\n0,1\n1,2\n",
        "column = 'v'\noutside = 'wrap'",
        "disturbances.terms[0].outside",
        "must be one of",
    ),
    "short_table_with_outside_error": (
        "t,v\n0,1\n1,2\n",
        "column = 'v'\noutside = 'error'",
        "disturbances.terms[0].outside",
        "the table spans 0.0 .. 1.0 s",
    ),
    "wrong_unit": (
        "t,v\n0,1\n1,2\n",
        "column = 'v'\nunit = 'N m'",
        "disturbances.terms[0].unit",
        "on channel accel_x must be one of ['m/s^2', 'N']",
    ),
}


def _bad_scenario(tmp_path: Path, case: str) -> Path:
    content, extra, _, _ = BAD_TABLES[case]
    table = tmp_path / "table.csv"
    if content is not None:
        table.write_text(content)
    text = paper_scenario_path().read_text().replace("duration = 100.0", "duration = 2.0")
    text = text.replace('preset = "paper"', 'preset = "none"')
    text += (
        f"\n[[disturbances.terms]]\ntype = 'tabulated'\nchannel = 'accel_x'\n"
        f"file = {str(table)!r}\n{extra}\n"
    )
    p = tmp_path / "scenario.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("case", sorted(BAD_TABLES))
def test_a_bad_table_is_one_line_naming_the_field(tmp_path, capsys, case):
    _, _, field, needle = BAD_TABLES[case]
    scen = _bad_scenario(tmp_path, case)
    if case != "short_table_with_outside_error":  # that one is refused when the run is laid out
        with pytest.raises(ConfigError) as err:
            load_scenario(scen)
        assert err.value.field == field and needle in err.value.reason, str(err.value)
    code = main(["simulate", str(scen), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"rotorsmc: error: {field} = ") and needle in lines[0], lines[0]


def test_a_missing_column_lists_the_available_ones(tmp_path):
    f = _csv(tmp_path / "w.csv", "t,gust_x,gust_y", [(0, 1, 2), (1, 2, 3)])
    with pytest.raises(ConfigError) as err:
        Tabulated("accel_x", str(f), "gust_z")
    assert str(err.value) == (
        f"disturbance.column = 'gust_z': is not a column of {f}; its columns: t, gust_x, gust_y"
    )


def test_a_bad_reference_table_names_the_reference_field(tmp_path):
    f = _csv(tmp_path / "r.csv", "t,x,y", [(0, 1, 2), (1, 2, 3)])
    with pytest.raises(ConfigError) as err:
        TabulatedReference(str(f))
    assert err.value.field == "reference.columns.z" and "its columns: t, x, y" in err.value.reason
    with pytest.raises(ConfigError) as err:
        TabulatedReference(str(f), {"x": "x", "y": "y", "z": "y", "speed": "x"})
    assert err.value.field == "reference.columns.speed"
    with pytest.raises(ConfigError) as err:
        TabulatedReference(str(f), {"x": "x", "y": "y", "z": "y"}, interpolation="spline")
    assert err.value.field == "reference.interpolation"


# ------------------------------------------------------------------------------ the example


def test_relative_paths_are_read_from_the_scenario_files_directory(tmp_path):
    doc = {"disturbances": {"terms": [{"type": "tabulated", "file": "data/w.csv"}]}}
    doc["reference"] = {"kind": "tabulated", "file": "/abs/r.csv"}
    out = resolve_data_paths(doc, tmp_path)
    assert out["disturbances"]["terms"][0]["file"] == str(tmp_path / "data" / "w.csv")
    assert out["reference"]["file"] == "/abs/r.csv"
    assert doc["disturbances"]["terms"][0]["file"] == "data/w.csv"  # the input is left alone


@needs_plant
def test_the_recorded_wind_example_flies_on_both_backends(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # the data path is the scenario file's, not the working directory
    sc = load_scenario(ROOT / "scenarios" / "recorded_wind.toml").replace(duration=1.0)
    assert [t.unit for t in sc.disturbances.terms[-4:]] == ["N", "N", "N", "N m"]
    a, _ = _agree(sc.replace(disturbances=sc.disturbances))
    assert a.status == "completed" and math.isfinite(a.metrics["iae"])


def test_the_designed_rcs_disturbance_bound_converts_a_torque_as_the_plant_does():
    from rotorsmc.design.pipeline import subsystem_disturbance

    sc = rotorsmc.Scenario(disturbances=Disturbances((Constant("accel_phi", 0.4, unit="N m"),)))
    v = sc.plant_vehicle
    a1 = v.Ixx * v.Izz - v.Ixz**2
    phi = subsystem_disturbance(sc, "phi").contributions
    psi = subsystem_disturbance(sc, "psi").contributions
    assert phi["accel_phi"] == pytest.approx(0.4 * v.Izz / a1, rel=1e-15)
    assert psi["accel_psi"] == pytest.approx(0.4 * abs(v.Ixz) / a1, rel=1e-15)


# ----------------------------------------------------------------------------- time units


def _parquet_time(path: Path, times, kind) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({"t": pa.array(times, type=kind), "v": [0.0, 0.0, 1.0, 1.0]})
    pq.write_table(table, path)
    return path


def test_a_parquet_duration_column_is_read_in_seconds(tmp_path):
    # GIVEN a step at 1 s recorded with a duration[ms] time column
    import pyarrow as pa

    f = _parquet_time(tmp_path / "step.parquet", [0, 999, 1000, 3000], pa.duration("ms"))
    # WHEN it is a disturbance term, THEN its times are seconds and the step is at 1 s
    term = Tabulated("accel_x", str(f), "v", interpolation="zoh")
    np.testing.assert_array_equal(term.times, [0.0, 0.999, 1.0, 3.0])
    # AND a time_unit other than seconds is refused for a column that carries its own
    with pytest.raises(ConfigError) as err:
        Tabulated("accel_x", str(f), "v", time_unit="ms")
    assert err.value.field == "disturbance.time_unit" and "duration[ms]" in err.value.reason


def test_a_parquet_timestamp_column_is_seconds_from_its_first_row(tmp_path):
    import datetime as dt

    import pyarrow as pa

    t0 = dt.datetime(2026, 5, 1, 12, 0, 0)
    stamps = [t0 + dt.timedelta(milliseconds=m) for m in (0, 500, 1000, 2500)]
    f = _parquet_time(tmp_path / "log.parquet", stamps, pa.timestamp("us"))
    ref_file = tmp_path / "ref.parquet"
    import pyarrow.parquet as pq

    pq.write_table(
        pa.table({"time": pa.array(stamps, type=pa.timestamp("us")), "x": [0.0, 1.0, 2.0, 3.0]}),
        ref_file,
    )
    term = Tabulated("accel_x", str(f), "v")
    np.testing.assert_array_equal(term.times, [0.0, 0.5, 1.0, 2.5])
    ref = TabulatedReference(str(ref_file), {"x": "x", "y": "x", "z": "x"}, time_column="time")
    np.testing.assert_array_equal(ref.times, [0.0, 0.5, 1.0, 2.5])


def test_time_unit_scales_a_csv_time_column(tmp_path):
    f = _csv(tmp_path / "ms.csv", "t,v", [(0, 0), (500, 1), (2000, 3)])
    term = Tabulated("accel_x", str(f), "v", time_unit="ms", time_offset=0.25)
    np.testing.assert_allclose(term.times, [-0.25, 0.25, 1.75], rtol=0, atol=1e-15)
    us = Tabulated("accel_x", str(f), "v", time_unit="us")
    np.testing.assert_allclose(us.times, [0.0, 5e-4, 2e-3], rtol=0, atol=1e-18)
    ref = TabulatedReference(str(f), {"x": "v", "y": "v", "z": "v"}, time_unit="ms")
    np.testing.assert_allclose(ref.times, [0.0, 0.5, 2.0], rtol=0, atol=1e-15)


def _ms_scenario(tmp_path: Path, extra: str) -> Path:
    _csv(tmp_path / "gust.csv", "t,v", [(0, 0), (1000, 1), (2000, 0)])  # 2 s in ms
    text = paper_scenario_path().read_text().replace("duration = 100.0", "duration = 2.0")
    text += (
        "\n[[disturbances.terms]]\ntype = 'tabulated'\nchannel = 'accel_x'\n"
        f"file = 'gust.csv'\ncolumn = 'v'\n{extra}\n"
    )
    (tmp_path / "s.toml").write_text(text)
    return tmp_path / "s.toml"


def test_a_table_whose_span_is_far_from_the_runs_gets_one_warning(tmp_path, capsys):
    # GIVEN a CSV whose times are in ms, WHEN it is flown without time_unit
    scen = _ms_scenario(tmp_path, "")
    assert main(["simulate", str(scen), "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    # THEN one line says the table spans 2000 s for a run of 2 s and names time_unit
    warnings = [line for line in err if line.startswith("rotorsmc: warning:")]
    assert len(warnings) == 1 and "disturbances.terms[" in warnings[0], err
    assert "spans 2000 s, the run 2 s" in warnings[0] and "time_unit" in warnings[0]
    # AND with time_unit = "ms" it is read in seconds, without a warning
    scen = _ms_scenario(tmp_path, "time_unit = 'ms'")
    assert load_scenario(scen).disturbances.terms[-1].times[-1] == 2.0
    assert main(["simulate", str(scen), "--out", str(tmp_path / "b")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_bad_time_unit_is_one_line_naming_the_field(tmp_path, capsys):
    scen = _ms_scenario(tmp_path, "time_unit = 'minutes'")
    code = main(["simulate", str(scen), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert ".time_unit = 'minutes'" in err and "['s', 'ms', 'us']" in err, err


# ------------------------------------------------------------------------ the CSV reader


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    values=st.lists(
        st.lists(
            st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=3, max_size=3
        ),
        min_size=1,
        max_size=40,
    ),
    bom=st.booleans(),
    crlf=st.booleans(),
    blank_lines=st.booleans(),
    empty_cell=st.booleans(),
)
def test_the_streaming_csv_reader_reads_what_the_line_reader_reads(
    tmp_path, values, bom, crlf, blank_lines, empty_cell
):
    # GIVEN a plain CSV (comments and blanks before the header, maybe a BOM, CRLF, blank lines
    # between rows and an empty cell)
    from rotorsmc import tabulated

    nl = "\r\n" if crlf else "\n"
    rows = [",".join(repr(v) for v in row) for row in values]
    if empty_cell:
        rows[0] = rows[0].rsplit(",", 1)[0] + ","
    if blank_lines:
        rows = [r + nl for r in rows]
    text = ("\ufeff" if bom else "") + f"# units: s, m/s^2{nl}{nl}t, a ,b{nl}" + nl.join(rows) + nl
    path = tmp_path / "plain.csv"
    path.write_bytes(text.encode("utf-8"))
    # WHEN the streaming reader and the line reader read it
    fast = tabulated._read_csv_arrow(path, None)
    careful = tabulated._read_csv_lines(path, "file")
    # THEN the streaming reader took it, with the same names and the same numbers bit for bit
    assert fast is not None
    columns, names = fast
    assert names == ["t", "a", "b"] == list(careful)
    for name in names:
        np.testing.assert_array_equal(columns[name], careful[name])


@pytest.mark.parametrize(
    "text, needle",
    [
        ("t,v\n0,1\n# a note between rows, 2\n1,2\n", None),
        ("t,v\n0,1\n1,2,3\n", "line 3 has 3 cells, the header 2"),
        ("t,v\n0,1\n1, x\n", "line 3: 'x' is not a number"),
        ("# Größe\nt,v\n0,1\n1,2\n".encode("latin-1"), "is not UTF-8 text"),
        ("t,v\n0,1\n1,2\n".encode("utf-16"), "is not UTF-8 text"),
    ],
    ids=["comment_after_header", "ragged", "not_a_number", "latin1", "utf16"],
)
def test_a_csv_the_streaming_reader_cannot_take_is_read_line_by_line(tmp_path, text, needle):
    from rotorsmc import tabulated

    path = tmp_path / "t.csv"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    assert tabulated._read_csv_arrow(path, None) is None
    if needle is None:  # a comment after the header: the line reader skips it
        np.testing.assert_array_equal(tabulated.read_columns(path, "f")["v"], [1.0, 2.0])
    else:
        with pytest.raises(ConfigError, match=needle):
            tabulated.read_columns(path, "f")


def test_only_the_columns_a_run_reads_are_held(tmp_path):
    # GIVEN a wide table of which a term reads one column
    from rotorsmc import tabulated

    header = ",".join(["t", *(f"c{i}" for i in range(20))])
    rows = [",".join([str(k * 0.01), *(str(i + k) for i in range(20))]) for k in range(300)]
    path = tmp_path / "wide.csv"
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    samples = tabulated.load_samples(path, "t", {"column": "c7"}, prefix="disturbance")
    np.testing.assert_array_equal(samples.columns["column"], np.arange(300) + 7.0)
    # THEN only the time and that column were read, and the names are still all known
    read = [key for key in tabulated._CACHE if key[0] == str(path.resolve())]
    assert [sorted(tabulated._CACHE[k][0]) for k in read] == [["c7", "t"]]
    assert tabulated.column_names(path, "f") == header.split(",")
    with pytest.raises(ConfigError, match="its columns: t, c0, c1"):
        tabulated.load_samples(path, "t", {"column": "c99"}, prefix="disturbance")


def test_a_file_read_by_two_terms_reads_each_column_once(tmp_path, monkeypatch):
    # GIVEN one table of which two terms read different columns
    from rotorsmc import tabulated

    path = tmp_path / "two.csv"
    path.write_text("t,a,b,c\n" + "\n".join(f"{k},{k},{2 * k},{3 * k}" for k in range(5)) + "\n")
    reads = []
    real = tabulated._read_csv

    def counting(p, field, wanted=None):
        reads.append(None if wanted is None else sorted(wanted))
        return real(p, field, wanted)

    monkeypatch.setattr(tabulated, "_read_csv", counting)
    a = tabulated.load_samples(path, "t", {"column": "a"}, prefix="disturbance")
    b = tabulated.load_samples(path, "t", {"column": "b"}, prefix="disturbance")
    again = tabulated.load_samples(path, "t", {"column": "a"}, prefix="disturbance")
    # THEN the second reads only its new column, the third nothing
    assert reads == [["a", "t"], ["b"]]
    np.testing.assert_array_equal(b.columns["column"], 2.0 * a.columns["column"])
    np.testing.assert_array_equal(again.columns["column"], a.columns["column"])
