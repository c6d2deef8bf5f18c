"""M, C, g and the regressor from Python agree with Pinocchio 4.1 (pip package `pin`) on
random chains of revolute, continuous, prismatic and fixed joints with rigid bodies, point
masses and massless links, to 1e-10 relative (scales as tests/pinocchio/cross_check.py:
the largest entry, or the natural scale where the quantity vanishes)."""

import importlib.util
import math
import random

import numpy as np
import pytest

import iorac
from conftest import ROOT

pin = pytest.importorskip("pinocchio")

TOLERANCE = 1e-10
_spec = importlib.util.spec_from_file_location(
    "cross_check", ROOT / "tests" / "pinocchio" / "cross_check.py")
cross_check = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cross_check)


def relative_error(a, b, floor=0.0):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(float(np.max(np.abs(b))) if b.size else 0.0, floor, 1e-300)
    return float(np.max(np.abs(a - b)) / scale) if a.size else 0.0


def test_pinocchio_version():
    major, minor = (int(x) for x in pin.__version__.split(".")[:2])
    assert (major, minor) == (4, 1), pin.__version__


@pytest.mark.parametrize("seed", range(12))
def test_random_chain_agrees_with_pinocchio(tmp_path, seed):
    rng = random.Random(1000 + seed)
    urdf = tmp_path / "chain.urdf"
    urdf.write_text(cross_check.random_tree(rng, rng.randint(2, 8)))
    model = iorac.Model.from_urdf(urdf)
    pmodel = pin.buildModelFromUrdf(str(urdf))
    pdata = pmodel.createData()
    nv = pmodel.nv
    assert model.nq == nv
    order = model.joint_names
    jid = [pmodel.getJointId(n) for n in order]
    perm = [pmodel.joints[j].idx_v for j in jid]
    P = np.ix_(perm, perm)
    cols = np.concatenate([np.arange(10 * (j - 1), 10 * j) for j in jid])
    pi_pin = np.concatenate([pmodel.inertias[j].toDynamicParameters() for j in jid])
    assert relative_error(model.parameters, pi_pin) <= TOLERANCE

    def pin_q(theta):
        q = pin.neutral(pmodel)
        for k, j in enumerate(jid):
            joint = pmodel.joints[j]
            if joint.nq == 2:  # continuous: (cos, sin)
                q[joint.idx_q], q[joint.idx_q + 1] = math.cos(theta[k]), math.sin(theta[k])
            else:
                q[joint.idx_q] = theta[k]
        return q

    def to_pin(x):
        v = np.zeros(nv)
        v[perm] = x
        return v

    states = np.array([[rng.uniform(-1.5, 1.5) for _ in range(nv)] for _ in range(9)])
    q, qd, a = states[0:3], states[3:6], states[6:9]
    ours = model.dynamics(q, qd, qd, a)
    for k in range(3):
        pq = pin_q(q[k])
        M = np.asarray(pin.crba(pmodel, pdata, pq)).reshape(nv, nv)
        M = (np.triu(M) + np.triu(M, 1).T)[P]
        pdata.C[:, :] = 0.0  # computeCoriolisMatrix leaves entries off common branches
        C = np.asarray(pin.computeCoriolisMatrix(pmodel, pdata, pq, to_pin(qd[k]))).reshape(nv, nv)[P]
        g = pin.computeGeneralizedGravity(pmodel, pdata, pq)[perm]
        Y = np.asarray(pin.computeJointTorqueRegressor(pmodel, pdata, pq, to_pin(qd[k]),
                                                       to_pin(a[k]))).reshape(nv, -1)
        Y = Y[np.ix_(perm, cols)]
        m_scale = float(np.max(np.abs(M)))
        assert relative_error(ours["M"][k], M) <= TOLERANCE
        assert relative_error(ours["C"][k], C, floor=m_scale * np.max(np.abs(qd[k]))) <= TOLERANCE
        assert relative_error(ours["gravity"][k], g, floor=9.81 * m_scale) <= TOLERANCE
        assert relative_error(ours["regressor"][k], Y) <= TOLERANCE
        # the single-state methods agree with the batch
        assert np.array_equal(model.inertia_matrix(q[k]), ours["M"][k])
        assert np.array_equal(model.regressor(q[k], qd[k], qd[k], a[k]), ours["regressor"][k])
