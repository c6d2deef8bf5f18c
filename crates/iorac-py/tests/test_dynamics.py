"""Model dynamics from Python equal `iorac dynamics` (the CLI prints every f64 in shortest
round-trip form, so the comparison is exact), on a URDF tree, a TOML model and a closed
chain; shapes, batches, frames and errors."""

import json
import subprocess

import numpy as np
import pytest

import iorac

ARM3 = "crates/iorac-cli/tests/data/arm3.urdf"
STATES = "crates/iorac-cli/tests/data/states.json"


def cli_dynamics(iorac_bin, root, args, states, tmp_path):
    path = tmp_path / "states.json"
    path.write_text(json.dumps(states))
    out = subprocess.run([iorac_bin, "dynamics", *args, "--states", str(path)], cwd=root,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def random_states(n, count, seed, with_va=True):
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(count):
        s = {"q": rng.uniform(-1.5, 1.5, n).tolist(), "qdot": rng.uniform(-1, 1, n).tolist()}
        if with_va:
            s["v"] = rng.uniform(-1, 1, n).tolist()
            s["a"] = rng.uniform(-1, 1, n).tolist()
        states.append(s)
    return states


@pytest.mark.parametrize("factorisation", ["christoffel", "body_jacobian"])
def test_urdf_dynamics_equal_the_cli(root, iorac_bin, tmp_path, factorisation):
    model = iorac.Model.from_urdf(root / ARM3)
    states = random_states(model.nq, 5, 1)
    report = cli_dynamics(iorac_bin, root, ["--urdf", ARM3, "--factorisation", factorisation],
                          states, tmp_path)
    assert model.joint_names == report["joint_names"]
    assert model.parameter_names == report["parameter_names"]
    assert np.array_equal(model.parameters, report["parameters"])
    assert np.array_equal(model.damping, report["damping"])
    assert [list(m) for m in model.merged_links] == [
        [m["link"], m["joint"], m["body"]] for m in report["merged_links"]]
    q = np.array([s["q"] for s in states])
    qd = np.array([s["qdot"] for s in states])
    v = np.array([s["v"] for s in states])
    a = np.array([s["a"] for s in states])
    batch = model.dynamics(q, qd, v, a, factorisation=factorisation)
    for k, s in enumerate(report["states"]):
        assert np.array_equal(batch["M"][k], s["M"])
        assert np.array_equal(batch["C"][k], s["C"])
        assert np.array_equal(batch["C_qdot"][k], s["C_qdot"])
        assert np.array_equal(batch["gravity"][k], s["gravity"])
        assert np.array_equal(batch["tau"][k], s["tau"])
        assert np.array_equal(batch["regressor"][k], s["regressor"])
        # the single-state methods give the same numbers
        assert np.array_equal(model.inertia_matrix(q[k]), s["M"])
        assert np.array_equal(model.coriolis_matrix(q[k], qd[k], factorisation), s["C"])
        assert np.array_equal(model.generalized_gravity(q[k]), s["gravity"])
        assert np.array_equal(
            model.slotine_li_torque(q[k], qd[k], v[k], a[k], factorisation), s["tau"])
        assert np.array_equal(model.regressor(q[k], qd[k], v[k], a[k], factorisation),
                              s["regressor"])
    # Y pi = tau (Eq. 16)
    tau = np.einsum("kij,j->ki", batch["regressor"], model.parameters)
    assert np.allclose(tau, batch["tau"], rtol=0, atol=1e-12)


def test_states_file_defaults_equal_the_cli(root, iorac_bin):
    out = subprocess.run([iorac_bin, "dynamics", "--urdf", ARM3, "--states", STATES], cwd=root,
                         capture_output=True, text=True, check=True)
    report = json.loads(out.stdout)
    model = iorac.Model.load(root / ARM3)
    for s in report["states"]:
        q, qd = np.array(s["q"]), np.array(s["qdot"])
        if s["v"] == s["qdot"] and not any(s["a"]):
            # v = qdot, a = 0 are the defaults
            assert np.array_equal(model.slotine_li_torque(q, qd), s["tau"])
            assert np.array_equal(model.regressor(q, qd), s["regressor"])
        assert np.array_equal(model.inverse_dynamics(q, qd, np.array(s["a"])),
                              model.slotine_li_torque(q, qd, qd, np.array(s["a"])))


def test_toml_model_with_uncertain_bodies_equals_the_cli(root, iorac_bin, tmp_path):
    path = "models/arm4d/controller_body2.toml"
    model = iorac.Model.from_toml(root / path)
    states = random_states(model.nq, 3, 2)
    report = cli_dynamics(iorac_bin, root, ["--model", path], states, tmp_path)
    assert model.joint_names == report["joint_names"]
    d = model.dynamics(np.array([s["q"] for s in states]), np.array([s["qdot"] for s in states]),
                       np.array([s["v"] for s in states]), np.array([s["a"] for s in states]))
    for k, s in enumerate(report["states"]):
        for key, name in [("M", "M"), ("C", "C"), ("gravity", "gravity"), ("tau", "tau"),
                          ("regressor", "regressor")]:
            assert np.array_equal(d[key][k], s[name]), key


def test_closed_chain_reduction_equals_the_cli(root, iorac_bin, tmp_path):
    path = "models/fourbar/fourbar.toml"
    model = iorac.Model.from_toml(root / path)
    assert model.is_closed_chain
    assert len(model.independent_joints) >= 1
    # a consistent state from the scenario's plant (Newton on the closure)
    scenario = iorac.Scenario(root / "scenarios/examples/fourbar.toml")
    plant = scenario.plant()
    q_c = [0.3] * len(model.independent_joints)
    q, qd = plant.consistent_state(q_c, [0.2] * len(q_c))
    report = cli_dynamics(iorac_bin, root, ["--model", path],
                          [{"q": q.tolist(), "qdot": qd.tolist()}], tmp_path)
    assert report["independent_joints"] == model.independent_joints
    s = report["states"][0]
    r = model.reduced_dynamics(q, qd)
    assert np.array_equal(r["T"], s["T"])
    assert np.array_equal(r["Tdot"], s["Tdot"])
    assert np.array_equal(r["M_r"], s["M_r"])
    assert np.array_equal(r["C_r_qdot_r"], s["C_r_qdot_r"])
    assert np.array_equal(r["h_r"], s["h_r"])
    assert np.array_equal(r["constraint_residual"], s["constraint_residual"])
    assert np.array_equal(r["constraint_jacobian"], s["constraint_jacobian"])
    assert np.array_equal(r["reduced_joint_torque_map"], s["reduced_joint_torque_map"])
    assert np.array_equal(model.tangent_basis(q), s["T"])
    # M_r = T^T M T
    T = r["T"]
    assert np.allclose(r["M_r"], T.T @ model.inertia_matrix(q) @ T, rtol=0, atol=1e-12)
    assert np.max(np.abs(r["constraint_jacobian"] @ qd)) < 1e-9


def test_frame_jacobian_is_the_derivative_of_the_frame_pose(root):
    model = iorac.Model.from_urdf(root / ARM3)
    frame = model.frame_names[-1]
    q = np.array([0.4, -1.1, 0.7])
    J = model.frame_jacobian(q, frame)
    assert J.shape == (6, 3)
    h = 1e-6
    for c in range(3):
        dq = np.zeros(3)
        dq[c] = h
        plus, minus = model.frame_pose(q + dq, frame), model.frame_pose(q - dq, frame)
        linear = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
        dR = (plus[:3, :3] - minus[:3, :3]) / (2 * h) @ model.frame_pose(q, frame)[:3, :3].T
        angular = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        assert np.allclose(J[:3, c], linear, atol=1e-8)
        assert np.allclose(J[3:, c], angular, atol=1e-8)
    pose = model.frame_pose(q, frame)
    assert pose.shape == (4, 4) and np.allclose(pose[3], [0, 0, 0, 1])
    assert np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)
    batch = model.frame_pose(np.stack([q, q]), frame)
    assert batch.shape == (2, 4, 4) and np.array_equal(batch[1], pose)


def test_forward_dynamics_inverts_inverse_dynamics(root):
    model = iorac.Model.from_urdf(root / ARM3)
    q, qd, qdd = np.array([0.4, -1.1, 0.7]), np.array([0.3, -0.8, 1.2]), np.array([1.0, -2.0, 0.5])
    tau = model.inverse_dynamics(q, qd, qdd) + model.damping * qd
    assert np.allclose(model.forward_dynamics(q, qd, tau), qdd, atol=1e-10)


def test_urdf_string_lists_and_shapes(root):
    model = iorac.Model.from_urdf_string((root / ARM3).read_text(), source="arm3")
    M = model.inertia_matrix([0.4, -1.1, 0.7])  # a list converts
    assert M.shape == (3, 3) and np.allclose(M, M.T)
    assert model.inertia_matrix(np.zeros((7, 3))).shape == (7, 3, 3)
    assert model.regressor(np.zeros(3), np.zeros(3)).shape == (3, len(model.parameter_names))
    assert model.joint_limits.shape == (3, 4)
    assert "nq=3" in repr(model)


def test_errors_carry_the_library_messages(root, tmp_path):
    with pytest.raises(iorac.IoracError, match="no/such.urdf"):
        iorac.Model.from_urdf("no/such.urdf")
    with pytest.raises(iorac.IoracError, match="mimic"):
        iorac.Model.from_urdf(root / "crates/iorac-cli/tests/data/mimic.urdf")
    model = iorac.Model.from_urdf(root / ARM3)
    with pytest.raises(ValueError, match=r"q has shape \[2\], expected \(3,\) or \(N, 3\)"):
        model.inertia_matrix([0.0, 0.0])
    with pytest.raises(ValueError, match="unknown factorisation"):
        model.coriolis_matrix(np.zeros(3), np.zeros(3), "euler")
    with pytest.raises(iorac.IoracError, match="not finite|NaN|finite"):
        model.inertia_matrix([np.nan, 0.0, 0.0])
    with pytest.raises(iorac.IoracError, match="nowhere"):
        model.frame_pose(np.zeros(3), "nowhere")
    with pytest.raises(iorac.IoracError, match="tree"):
        model.reduced_dynamics(np.zeros(3), np.zeros(3))


def test_plant_view_equals_the_cli(root, iorac_bin, tmp_path):
    path = "models/arm4d/controller_body2.toml"
    view = iorac.PlantView.from_model_file(root / path)
    states = random_states(view.nq, 3, 4, with_va=False)
    rng = np.random.default_rng(5)
    for s in states:
        s["zeta"] = rng.uniform(-1, 1, view.nq).tolist()
        s["zeta_dot"] = rng.uniform(-1, 1, view.nq).tolist()
    report = cli_dynamics(iorac_bin, root, ["--model", path], states, tmp_path)
    assert view.parameter_names == report["uncertain_parameter_names"]
    p = rng.uniform(-1, 1, view.np)
    for s, r in zip(states, report["states"]):
        known = view.evaluate(s["q"], s["qdot"], s["zeta"], s["zeta_dot"])
        assert np.array_equal(known["J_p"], r["J_p"])
        assert np.array_equal(known["feedforward"], r["u_f"])
        with_p = view.evaluate(s["q"], s["qdot"], s["zeta"], s["zeta_dot"], p)
        assert np.allclose(with_p["feedforward"], r["u_f"] + np.array(r["J_p"]).T @ p,
                           rtol=0, atol=1e-12)
    # the scenario's controller uses the same view: its feed-forward at p_hat0
    scenario = iorac.Scenario(root / "scenarios/fig2.toml")
    from_scenario = iorac.PlantView.from_scenario(scenario)
    assert from_scenario.parameter_names == scenario.parameter_names
    controller = scenario.controller()
    q, qd = np.array([0.5, -1.0, -0.7, 1.0]), np.array([0.1, 0.2, -0.3, 0.4])
    r, rdot, rddot = scenario.reference(0.1)
    out = controller.step(0.1, q, qd, r, rdot, rddot)
    view_out = from_scenario.evaluate(q, qd, out.zeta, out.zeta_dot, scenario.p_hat0, t=0.1)
    assert np.array_equal(view_out["feedforward"], out.feedforward)
    assert np.array_equal(view_out["J_p"], out.jp)
