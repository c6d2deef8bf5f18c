"""Scenarios, the controller, the simulated plant and runs from Python equal the Rust
runner and `iorac run` (timeseries.csv holds every f64 in shortest round-trip form, so the
comparison is exact)."""

import csv
import json
import subprocess

import numpy as np
import pytest

import iorac
from conftest import short_scenario


@pytest.fixture(scope="module")
def fig2_short(root, tmp_path_factory):
    return short_scenario(root, tmp_path_factory.mktemp("fig2"), "scenarios/fig2.toml", 6.0)


def python_loop(scenario):
    """The schedule of `iorac run`: samples t_n = (n - 1) h, the controller at n = k, 2k,
    ..., its command held, zero during the first step; returns per-sample q and p_hat
    (before the update of the instant) and the last output."""
    timing = scenario.timing
    controller, plant = scenario.controller(), scenario.plant()
    u = np.zeros(len(scenario.motor_names))
    qs, p_hats, out = [], [], None
    h = timing["sim_step_s"]
    for k in range(1, timing["samples"] + 1):
        t = (k - 1) / timing["sim_rate_hz"]
        r, rdot, rddot = scenario.reference(t)
        qs.append(plant.q)
        p_hats.append(controller.p_hat)
        if k % timing["control_every"] == 0:
            out = controller.step(t, plant.q, plant.qdot, r, rdot, rddot)
            u = out.u
        if k == timing["samples"]:
            break
        plant.step(u + scenario.disturbance(t), h)
    return np.array(qs), np.array(p_hats), out


def test_python_loop_equals_the_rust_runner(fig2_short):
    scenario = iorac.Scenario(fig2_short)
    result = iorac.run(scenario)
    qs, p_hats, out = python_loop(scenario)
    names = scenario.joint_names
    for j, name in enumerate(names):
        assert np.array_equal(qs[:, j], result[f"iorac.q.{name}"]), name
    for i, name in enumerate(scenario.parameter_names):
        assert np.array_equal(p_hats[:, i], result[f"iorac.p_hat.{name}"]), name
    assert np.array_equal(out.p_hat, result.final_estimates["iorac"])
    # the estimate moved, and the tracking error is what xi says
    assert np.max(np.abs(out.p_hat - scenario.p_hat0)) > 1e-3
    assert np.allclose(out.xi, out.eps_dot + 4.0 * out.eps)  # K1 = 4 I in fig2
    assert out.jp.shape == (7, 4)
    assert np.allclose(out.u_c, out.feedforward + out.u_b)


def test_run_equals_iorac_run(root, iorac_bin, fig2_short, tmp_path):
    subprocess.run([iorac_bin, "run", str(fig2_short), "--out", str(tmp_path), "--quiet"],
                   check=True, capture_output=True)
    with open(tmp_path / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    result = iorac.run(fig2_short)
    assert list(result.keys()) == header
    for c, name in enumerate(header):
        assert np.array_equal(result[name], values[:, c]), name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert np.array_equal(result.final_estimates["iorac"], summary["final_estimates"][0]["p_hat"])
    frame = result.to_dataframe()
    assert frame.index.name == "t" and frame.shape == (len(result), len(header) - 1)
    assert set(result.run("iorac")) >= {"q.q1", "u.q1", "p_hat.body2.m"}


def test_run_threads_and_variants(root, tmp_path):
    fig4 = short_scenario(root, tmp_path, "scenarios/fig4.toml", 2.0)
    one = iorac.run(fig4, jobs=1)
    two = iorac.run(iorac.Scenario(fig4), jobs=2)
    assert one.runs == ["smc", "pd", "iorac"] and two.runs == one.runs
    for name in one.keys():
        assert np.array_equal(one[name], two[name]), name
    scenario = iorac.Scenario(fig4)
    pd = scenario.controller("pd")
    assert pd.variant == "pd" and scenario.controller(2).variant == "iorac"
    with pytest.raises(ValueError, match="no feedback variant 'x'"):
        scenario.controller("x")


def test_scenario_from_text_and_from_dict_equal_the_file(root, fig2_short):
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    text = fig2_short.read_text()
    from_file = iorac.Scenario(fig2_short)
    from_text = iorac.Scenario.from_toml(text, base_dir=fig2_short.parent)
    from_dict = iorac.scenario_from_dict(tomllib.loads(text), base_dir=fig2_short.parent)
    x = np.array([0.5, -1.0, -0.7, 1.0])
    outs = []
    for s in (from_file, from_text, from_dict):
        assert s.parameter_names == from_file.parameter_names
        c = s.controller()
        r = s.reference(0.5)
        outs.append(c.step(0.5, x, 0.1 * x, *r).u)
    assert np.array_equal(outs[0], outs[1]) and np.array_equal(outs[0], outs[2])
    tables = tomllib.loads(text)
    tables["controller"]["c1"] = 1.0
    with pytest.raises(iorac.IoracError, match="c1"):
        iorac.scenario_from_dict(tables, base_dir=fig2_short.parent)


def test_closed_chain_controller_and_plant(root):
    scenario = iorac.Scenario(root / "scenarios/examples/fourbar.toml")
    controller, plant = scenario.controller(), scenario.plant()
    r = scenario.reference(0.0)
    out = controller.step(0.0, plant.q, plant.qdot, *r)
    assert out.u.shape == (len(scenario.motor_names),)
    assert out.xi.shape == (len(scenario.controlled_names),)
    assert np.all(np.isfinite(out.u))
    x = np.concatenate([plant.q, plant.qdot])
    xdot = plant.derivative(x, out.u)
    assert np.array_equal(xdot[: len(plant.q)], plant.qdot)
    plant.step(out.u)
    assert plant.t == pytest.approx(plant.step_s)


def test_controller_and_plant_errors(root):
    with pytest.raises(iorac.IoracError, match="no/such.toml.*cannot read"):
        iorac.Scenario("no/such.toml")
    with pytest.raises(iorac.IoracError, match="line 3: unknown field `sim_rate`"):
        iorac.Scenario.from_toml('name = "x"\n[timing]\nsim_rate = 1\n')
    controller = iorac.Controller(root / "scenarios/fig2.toml")
    z = np.zeros(4)
    with pytest.raises(ValueError, match="q has shape"):
        controller.step(0.0, np.zeros(3), z, z, z, z)
    with pytest.raises(iorac.IoracError, match="not finite"):
        controller.step(0.0, np.array([np.nan, 0, 0, 0]), z, z, z, z)
    out = controller.step(0.0, [0.1, 0, 0, 0], z.tolist(), z, z, z)  # lists convert
    assert np.all(np.isfinite(out.u))
    plant = iorac.Plant(root / "scenarios/fig2.toml")
    with pytest.raises(ValueError, match="motor"):
        plant.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        plant.set_state(np.full(4, np.inf), z)
