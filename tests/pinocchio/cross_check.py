#!/usr/bin/env python3
"""Cross-check of `iorac dynamics` against Pinocchio (pip package `pin`).

On random URDF trees with revolute, continuous, prismatic and fixed joints, rigid bodies,
point masses and massless links (and on the repository's exoskeleton, arm and whole-body
human descriptions) it compares, state by state:

* M(q), g(q), C(q, qdot) (Pinocchio's computeCoriolisMatrix against iorac's Christoffel
  factorisation; the body-Jacobian factorisation is reported, not required to match),
* the Slotine-Li torque tau = M a + C v + g for v != qdot (iorac's O(n) recursion against
  Pinocchio's matrices, and against two Pinocchio rnea calls combined by polarisation,
  the baseline of bench/pinocchio/compare.py),
* the regressor at v = qdot column by column (Pinocchio's computeJointTorqueRegressor; one
  block of ten per joint, in the same parameter order (m, mx, my, mz, Ixx, Ixy, Iyy, Ixz,
  Iyz, Izz) as iorac's bodies), the parameters, and the per-link columns of merged links
  against Pinocchio's joint columns times the map of the link placement,

each to 1e-10 relative: to the largest entry of the quantity, or to its natural scale where
it vanishes (|M| |qdot| for C, 9.81 |M| for g, the sum of the terms' scales for tau).
Exits non-zero on a mismatch.

Usage: cross_check.py IORAC_BINARY [--trees N] [--seed S] [--out DIR]
"""

import argparse
import json
import math
import os
import random
import subprocess
import sys
import tempfile

import numpy as np
import pinocchio as pin

TOLERANCE = 1e-10
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIXED_DESCRIPTIONS = [
    "models/upper_limb/upper_limb_exo.urdf",
    "crates/iorac-dynamics/tests/data/arm3.urdf",
    "crates/iorac-dynamics/tests/data/human_body.urdf",
    "crates/iorac-dynamics/tests/data/ur5_like.urdf",
]


def vec3(rng, r):
    return [rng.uniform(-r, r) for _ in range(3)]


def fmt(v):
    return " ".join(repr(float(x)) for x in v)


def random_tree(rng, n):
    """URDF text of a random tree of n links below the root 'base'."""
    out = ['<?xml version="1.0"?>', '<robot name="random_tree">', '<link name="base"/>']
    joints = []
    kinds = []
    for i in range(1, n + 1):
        parent = "base" if i == 1 else rng.choice(["base"] + [f"l{k}" for k in range(1, i)])
        kind = rng.choices(["revolute", "continuous", "prismatic", "fixed"], [3, 1, 2, 2])[0]
        kinds.append(kind)
        if rng.random() < 0.3:
            axis = rng.choice([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]])
        else:
            axis = vec3(rng, 1.0)
            while math.sqrt(sum(a * a for a in axis)) < 0.1:
                axis = vec3(rng, 1.0)
        limit = ""
        if kind == "revolute":
            limit = '<limit lower="-2" upper="2" effort="50" velocity="3"/>'
        elif kind == "prismatic":
            limit = '<limit lower="-0.3" upper="0.3" effort="200" velocity="1"/>'
        joints.append(
            f'<joint name="j{i}" type="{kind}"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{fmt(vec3(rng, 0.4))}" rpy="{fmt(vec3(rng, 3.0))}"/>'
            f'<axis xyz="{fmt(axis)}"/>{limit}</joint>')
    for i in range(1, n + 1):
        choice = rng.choices(["body", "point", "massless"], [5, 1, 2])[0]
        # every moving joint should move some rigid body: give moving leaves a body
        if kinds[i - 1] != "fixed" and choice != "body":
            has_child = any(f'<parent link="l{i}"/>' in j for j in joints)
            if not has_child:
                choice = "body"
        if choice == "massless":
            out.append(f'<link name="l{i}"/>')
        elif choice == "point":
            out.append(
                f'<link name="l{i}"><inertial><origin xyz="{fmt(vec3(rng, 0.2))}"/>'
                f'<mass value="{rng.uniform(1e-3, 0.5)!r}"/><inertia ixx="0" ixy="0" ixz="0" '
                'iyy="0" iyz="0" izz="0"/></inertial></link>')
        else:
            moments = sorted(rng.uniform(0.005, 0.3) for _ in range(3))
            moments[2] = min(moments[2], moments[0] + moments[1])
            out.append(
                f'<link name="l{i}"><inertial><origin xyz="{fmt(vec3(rng, 0.2))}" '
                f'rpy="{fmt(vec3(rng, 3.0))}"/><mass value="{rng.uniform(0.2, 4.0)!r}"/>'
                f'<inertia ixx="{moments[0]!r}" ixy="0" ixz="0" iyy="{moments[1]!r}" iyz="0" '
                f'izz="{moments[2]!r}"/></inertial></link>')
    return "\n".join(out + joints + ["</robot>"]) + "\n"


def run_iorac(binary, urdf, states, factorisation):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(states, f)
        path = f.name
    try:
        result = subprocess.run(
            [binary, "dynamics", "--urdf", urdf, "--states", path, "--factorisation",
             factorisation], capture_output=True, text=True)
    finally:
        os.unlink(path)
    if result.returncode != 0:
        raise RuntimeError(f"iorac dynamics failed on {urdf}: {result.stderr.strip()}")
    return json.loads(result.stdout)


def largest(x):
    x = np.asarray(x, float)
    return float(np.max(np.abs(x))) if x.size else 0.0


def relative_error(a, b, floor=0.0):
    """max |a - b| over the largest entry of b, or over `floor` (the quantity's natural
    scale) where b vanishes, e.g. C of a single joint is zero up to round-off."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(largest(b), floor, 1e-300)
    return float(np.max(np.abs(a - b)) / scale) if a.size else 0.0


def parameter_map(placement):
    """10x10 map A with pi_parent = A pi for a body at `placement` (linear, built from
    differences so that columns with zero mass are representable)."""
    base = np.array([1.0, 0, 0, 0, 1.0, 0, 1.0, 0, 0, 1.0])
    moved = lambda p: placement.act(pin.Inertia.FromDynamicParameters(p)).toDynamicParameters()
    a0 = moved(base)
    return np.column_stack([moved(base + e) - a0 for e in np.eye(10)])


class Checker:
    def __init__(self):
        self.worst = {}
        self.failures = []

    def check(self, what, a, b, where, required=True, floor=0.0):
        err = relative_error(a, b, floor)
        self.worst[what] = max(self.worst.get(what, 0.0), err)
        if required and not err <= TOLERANCE:
            self.failures.append(f"{where}: {what}: relative error {err:.3e}")


def compare(binary, urdf, rng, checker, nstates=3):
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    names = list(model.names[1:])
    # iorac's joint order from a zero state of the right length
    nv = model.nv
    zero = {"q": [0.0] * nv, "qdot": [0.0] * nv}
    header = run_iorac(binary, urdf, [zero], "christoffel")
    order = header["joint_names"]
    if sorted(order) != sorted(names):
        checker.failures.append(f"{urdf}: joints differ: {order} vs {names}")
        return
    jid = [model.getJointId(n) for n in order]
    # iorac coordinate k -> Pinocchio velocity index
    perm = [model.joints[j].idx_v for j in jid]

    def pin_q(theta):
        q = pin.neutral(model)
        for k, j in enumerate(jid):
            joint = model.joints[j]
            if joint.nq == 2:  # continuous: (cos, sin)
                q[joint.idx_q] = math.cos(theta[k])
                q[joint.idx_q + 1] = math.sin(theta[k])
            else:
                q[joint.idx_q] = theta[k]
        return q

    def to_pin(x):
        v = np.zeros(nv)
        for k, i in enumerate(perm):
            v[i] = x[k]
        return v

    states = []
    for _ in range(nstates):
        q, qd, v, a = ([rng.uniform(-1.5, 1.5) for _ in range(nv)] for _ in range(4))
        states.append({"q": q, "qdot": qd, "v": v, "a": a})
        states.append({"q": q, "qdot": qd, "v": qd, "a": a})
    chr_report = run_iorac(binary, urdf, states, "christoffel")
    bj_report = run_iorac(binary, urdf, states, "body_jacobian")
    # parameters of each body = Pinocchio's joint inertias
    pi_iorac = np.array(chr_report["parameters"])
    pi_pin = np.concatenate([model.inertias[j].toDynamicParameters() for j in jid])
    checker.check("parameters", pi_iorac, pi_pin, urdf)
    merged = chr_report["merged_links"]
    for s, (sc, sb) in enumerate(zip(chr_report["states"], bj_report["states"])):
        where = f"{urdf} state {s}"
        q = pin_q(sc["q"])
        qd, va, acc = to_pin(sc["qdot"]), to_pin(sc["v"]), to_pin(sc["a"])
        P = np.ix_(perm, perm)
        M = np.asarray(pin.crba(model, data, q)).reshape(nv, nv)
        M = np.triu(M) + np.triu(M, 1).T
        M = M[P]
        # computeCoriolisMatrix writes only the entries of joints on a common branch and
        # leaves the others (zero) untouched: start from a zero matrix
        data.C[:, :] = 0.0
        C = np.asarray(pin.computeCoriolisMatrix(model, data, q, qd)).reshape(nv, nv)[P]
        g = pin.computeGeneralizedGravity(model, data, q)[perm]
        # natural scales: |M| for M, |M| g for g, |M| |qdot| for C
        m_scale = largest(M)
        g_scale = 9.81 * m_scale
        c_scale = m_scale * largest(sc["qdot"])
        checker.check("M", sc["M"], M, where)
        checker.check("g", sc["gravity"], g, where, floor=g_scale)
        checker.check("C (christoffel)", sc["C"], C, where, floor=c_scale)
        checker.check("C (body_jacobian, not required)", sb["C"], C, where, required=False,
                      floor=c_scale)
        v_k, a_k = np.array(sc["v"]), np.array(sc["a"])
        tau = M @ a_k + C @ v_k + g
        tau_scale = m_scale * largest(a_k) + c_scale * largest(v_k) + g_scale
        checker.check("Slotine-Li tau", sc["tau"], tau, where, floor=tau_scale)
        # the same torque from two rnea calls (the polarisation of the Christoffel form,
        # C(q, qdot) v = (C(q, qdot + v)(qdot + v) - C(q, qdot - v)(qdot - v)) / 4): the
        # Pinocchio baseline of bench/pinocchio/compare.py's slotine_li row
        sum_velocity = (qd + va) / (2.0 * math.sqrt(2.0))
        difference_velocity = (qd - va) / 2.0
        tau_2rnea = 2.0 * np.array(pin.rnea(model, data, q, sum_velocity, acc))
        tau_2rnea -= np.array(pin.rnea(model, data, q, difference_velocity, acc))
        checker.check("Slotine-Li tau (two rnea, polarisation)", sc["tau"], tau_2rnea[perm],
                      where, floor=tau_scale)
        if sc["v"] == sc["qdot"]:
            Y = np.asarray(pin.computeJointTorqueRegressor(model, data, q, qd, acc))
            Y = Y.reshape(nv, -1)
            cols = np.concatenate([np.arange(10 * (j - 1), 10 * j) for j in jid])
            Y = Y[np.ix_(perm, cols)]
            checker.check("regressor at v = qdot", sc["regressor"], Y, where)
            checker.check("regressor at v = qdot (body_jacobian)", sb["regressor"], Y, where)
            if merged:
                # per-link columns of merged links: the joint's columns times the map of the
                # link's placement in the joint frame (Pinocchio's frame of the link)
                Yl = np.array(sc["link_regressor"])
                nb = len(jid)
                for k, link in enumerate(merged):
                    frame = model.frames[model.getFrameId(link["link"])]
                    col = 10 * (nb + k)
                    if link["body"] is None:
                        expected = np.zeros((nv, 10))
                    else:
                        body = order.index(
                            next(n for n in order if model.getJointId(n) == frame.parentJoint))
                        expected = Y[:, 10 * body:10 * body + 10] @ parameter_map(frame.placement)
                    checker.check("per-link regressor of merged links", Yl[:, col:col + 10],
                                  expected, f"{where} link {link['link']}", floor=largest(Y))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("binary")
    parser.add_argument("--trees", type=int, default=40)
    parser.add_argument("--seed", type=int, default=8)
    parser.add_argument("--out", default=None, help="keep the random URDFs in this folder")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    checker = Checker()
    workdir = args.out or tempfile.mkdtemp(prefix="iorac-pinocchio-")
    os.makedirs(workdir, exist_ok=True)
    paths = [os.path.join(ROOT, p) for p in FIXED_DESCRIPTIONS]
    for t in range(args.trees):
        path = os.path.join(workdir, f"tree{t:03d}.urdf")
        with open(path, "w") as f:
            f.write(random_tree(rng, rng.randint(2, 12)))
        paths.append(path)
    for path in paths:
        compare(args.binary, path, rng, checker)
    print(f"pinocchio {pin.__version__}: {len(paths)} descriptions "
          f"({len(FIXED_DESCRIPTIONS)} fixed, {args.trees} random trees, seed {args.seed})")
    for what, err in sorted(checker.worst.items()):
        print(f"  worst relative error {what}: {err:.2e}")
    if checker.failures:
        print(f"{len(checker.failures)} mismatches above {TOLERANCE:g}:")
        for f in checker.failures[:20]:
            print("  " + f)
        print(f"0 passed, 1 failed")
        sys.exit(1)
    print(f"cross-check: all quantities agree to {TOLERANCE:g} relative")


if __name__ == "__main__":
    main()
