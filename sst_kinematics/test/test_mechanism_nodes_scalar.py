"""The nodes' scalar 3-RRR path against the batched library (a second implementation of the same equations)."""

import numpy as np
import pytest
from sst_kinematics.mechanism import RRRMechanism
from sst_kinematics.nodes.rrr_scalar import ScalarRRR
from sst_kinematics.rotations import matrix_to_quaternion, rotvec_to_matrix
from sst_kinematics.rrr_design import RRRDesign

MECHS = [RRRMechanism(), RRRMechanism(RRRDesign.from_degrees(80, 95, 50, 60), "+-+"),
         RRRMechanism(RRRDesign.from_degrees(60, 60, 45, 45), "-+-")]


@pytest.mark.parametrize("mech", MECHS, ids=["agile", "mixed", "short"])
def test_scalar_ik_kci_violation_match_the_library(mech):
    R = rotvec_to_matrix(np.random.default_rng(5).normal(scale=0.9, size=(300, 3)))
    kin = ScalarRRR(mech)
    ik, kci = mech.ik(R), mech.kci(R)
    n_open = 0
    for k in range(len(R)):
        s = kin.solve_quaternion(matrix_to_quaternion(R[k]))
        assert s.reachable == bool(ik.reachable[k])
        assert np.array_equal(np.isnan(s.theta), np.isnan(ik.q[k]))
        ok = ~np.isnan(ik.q[k])
        assert np.max(np.abs(np.angle(np.exp(1j * (np.array(s.theta)[ok] - ik.q[k][ok])))), initial=0.0) < 1e-12
        assert np.allclose(s.violation, ik.violation[k], atol=1e-12)
        assert s.kci == pytest.approx(float(kci[k]), abs=1e-9)
        n_open += not s.reachable
    if mech.design.alpha1 < np.radians(70):
        assert n_open > 10  # the short-link design really exercises open legs


def test_scalar_kci_near_a_leg_singularity_is_small_and_accurate():
    mech = MECHS[2]
    kin = ScalarRRR(mech)
    # walk toward the workspace boundary (leg 2 opening) and compare the KCI on the way
    for a in np.linspace(1.5, 1.98, 12):
        R = rotvec_to_matrix([a, 0.0, 0.0])
        s = kin.solve_quaternion(matrix_to_quaternion(R))
        if s.reachable:
            assert s.kci == pytest.approx(float(mech.kci(R)), rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("mech", MECHS, ids=["agile", "mixed", "short"])
def test_scalar_fk_recovers_the_pose_from_a_warm_start(mech):
    rng = np.random.default_rng(6)
    kin = ScalarRRR(mech)
    for rv in rng.normal(scale=0.4, size=(20, 3)):
        R = rotvec_to_matrix(rv)
        ik = mech.ik(R)
        if not ik.reachable or mech.kci(R) < 0.1:
            continue
        start = matrix_to_quaternion(rotvec_to_matrix(rng.normal(scale=0.03, size=3)) @ R)
        fk = kin.fk(ik.q, start)
        assert fk.converged
        qt = matrix_to_quaternion(R)
        assert min(np.linalg.norm(np.array(fk.quaternion) - qt), np.linalg.norm(np.array(fk.quaternion) + qt)) < 1e-10
    with pytest.raises(ValueError):
        kin.fk([0.1, float("nan"), 0.2], (0.0, 0.0, 0.0, 1.0))
    assert not kin.fk(mech.ik(rotvec_to_matrix([0.3, 0.2, 0.1])).q, (0.0, 0.0, 0.0, 1.0), max_iter=1).converged
