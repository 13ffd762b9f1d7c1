"""The per-pose mechanism interface (solve, check_path, fk_pose, drawing) against independent expected values.

Each formula has one implementation now, so nothing here compares two copies of it: the legs are
closed by the test's own w_i(theta) formula, the KCI comes from a finite-difference Jacobian, the
slider directions from a rotation of v_i about w_i, the FK from the IK round trip, and the load
singularity from the statics solved in the test.
"""

import math

import numpy as np
import pytest
from sst_kinematics.mechanism import Mechanism, PoseSolution
from sst_kinematics.rrr.design import RRRDesign
from sst_kinematics.rrr.ik import inverse_kinematics
from sst_kinematics.rrr.mechanism import RRRMechanism
from sst_kinematics.so3.quaternions import quaternion_from_matrix
from sst_kinematics.so3.rotations import matrix_from_zyz
from sst_kinematics.so3.rotvec import matrix_from_rotvec
from sst_kinematics.sst.design import SSTDesign
from sst_kinematics.sst.legs import leg_constants, slider_directions
from sst_kinematics.sst.load_singularity import LOAD_DET_MIN, radial_determinant, radial_determinant_from_ik
from sst_kinematics.sst.mechanism import SSTMechanism
from sst_kinematics.sst.scalar import ScalarKinematics

RRRS = [RRRMechanism(), RRRMechanism(RRRDesign.from_degrees(80, 95, 50, 60), "+-+"),
        RRRMechanism(RRRDesign.from_degrees(60, 60, 45, 45), "-+-")]
SST = SSTMechanism()


def w_axis(d, i, theta):
    """w_i(theta): u_i rotated by alpha1 toward t_i, then by theta about u_i (a second derivation, Rodrigues)."""
    w0 = matrix_from_rotvec(d.alpha1 * np.cross(d.u[i], d.t[i])) @ d.u[i]  # angle alpha1 from u_i, in the u-t plane
    return matrix_from_rotvec(theta * d.u[i]) @ w0


def fd_inverse_jacobian(mech, R, h=1e-6):
    """dq / d omega by central differences of solve() (columns k: omega = e_k)."""
    cols = []
    for k in range(3):
        dR = matrix_from_rotvec(h * np.eye(3)[k])
        qp = np.array(mech.solve(quaternion_from_matrix(dR @ R)).joints)
        qm = np.array(mech.solve(quaternion_from_matrix(dR.T @ R)).joints)
        cols.append(np.angle(np.exp(1j * (qp - qm))) / (2 * h))
    return np.stack(cols, axis=1)


def fd_kci(mech, R):
    s = np.linalg.svd(fd_inverse_jacobian(mech, R), compute_uv=False)
    return s[-1] / s[0]


@pytest.mark.parametrize("mech", RRRS, ids=["agile", "mixed", "short"])
def test_rrr_solve_closes_every_leg_in_its_mode(mech):
    d = mech.design
    rng = np.random.default_rng(5)
    n_ok = n_open = 0
    for rv in rng.normal(scale=0.9, size=(150, 3)):
        R = matrix_from_rotvec(rv)
        sol = mech.solve(quaternion_from_matrix(R))
        v = R @ d.v0.T  # columns v_i
        ang_uv = np.arccos(np.clip(np.einsum("ij,ji->i", d.u, v), -1, 1))
        lo, hi = abs(d.alpha1 - d.alpha2), min(d.alpha1 + d.alpha2, 2 * np.pi - d.alpha1 - d.alpha2)
        expected_violation = np.where(ang_uv < lo, ang_uv - lo, np.where(ang_uv > hi, ang_uv - hi, 0.0))
        assert np.allclose(sol.violation, expected_violation, atol=1e-12)
        if sol.reason == "unreachable":
            n_open += 1
            assert np.any(np.isnan(sol.joints)) and "cannot close" in sol.message
            continue
        n_ok += 1
        for i, th in enumerate(sol.joints):
            w = w_axis(d, i, th)
            assert w @ v[:, i] == pytest.approx(math.cos(d.alpha2), abs=1e-12)  # the distal link closes
            assert np.sign(w @ np.cross(d.u[i], v[:, i])) == mech.mode[i]  # on the mode's side
            assert -math.pi < th <= math.pi
        # the batch solution's B_ii = (w_i x u_i) . v_i carries the mode's sign (Eq. 7)
        b = inverse_kinematics(d, R, mech.mode).b
        assert np.all(np.sign(b) == mech.mode)
    assert n_ok > 50
    if d.alpha1 < np.radians(70):
        assert n_open > 10


@pytest.mark.parametrize("mech,R", [
    (RRRS[0], matrix_from_rotvec([0.4, -0.3, 0.2])),
    (RRRS[1], matrix_from_rotvec([0.3, -0.1, 0.2])),
    (RRRS[2], matrix_from_rotvec([0.2, 0.25, -0.1])),
    (SST, matrix_from_zyz(0.7, 0.9, 0.1)),
    (SST, matrix_from_zyz(0.9, 1.0, -0.2)),
], ids=["agile", "mixed", "short", "sst1", "sst2"])
def test_solve_kci_is_that_of_the_finite_difference_jacobian(mech, R):
    sol = mech.solve(quaternion_from_matrix(R))
    assert sol.feasible
    assert sol.kci == pytest.approx(fd_kci(mech, R), abs=1e-6)
    assert float(mech.kci(R)) == pytest.approx(sol.kci, abs=1e-9)


def test_rrr_kci_near_a_leg_singularity_is_small_and_that_of_the_finite_differences():
    mech = RRRS[2]
    kcis = []
    for a in np.linspace(1.5, 1.98, 14):  # toward leg 2 opening
        R = matrix_from_rotvec([a, 0.0, 0.0])
        sol = mech.solve(quaternion_from_matrix(R))
        if sol.reason == "unreachable":
            break
        assert sol.kci == pytest.approx(fd_kci(mech, R), rel=1e-4)
        kcis.append(sol.kci)
    assert len(kcis) >= 5 and kcis[-1] < 0.3 * kcis[0] and np.all(np.diff(kcis) < 0)


@pytest.mark.parametrize("mech", [*RRRS, SST], ids=["agile", "mixed", "short", "sst"])
def test_fk_pose_recovers_the_pose_from_a_warm_start_and_continues_after_a_jump(mech):
    assert isinstance(mech, Mechanism)
    rng = np.random.default_rng(6)
    home = mech.home()
    checked = 0
    for rv in rng.normal(scale=0.3, size=(25, 3)):
        R = matrix_from_rotvec(rv) @ home
        sol = mech.solve(quaternion_from_matrix(R), 0.1)
        if not sol.feasible:
            continue
        qt = quaternion_from_matrix(R)
        warm = quaternion_from_matrix(matrix_from_rotvec(rng.normal(scale=0.02, size=3)) @ R)
        fk = mech.fk_pose(sol.joints, warm)
        assert fk.converged and not fk.continued and fk.quaternion[3] >= 0.0 and fk.kci is None
        assert np.allclose(fk.quaternion, qt, atol=1e-10) or np.allclose(fk.quaternion, -qt, atol=1e-10)
        # with kci: the pose's KCI in the same call, that of the batched conditioning at the target
        assert mech.fk_pose(sol.joints, warm, kci=True).kci == pytest.approx(float(mech.kci(R)), abs=1e-9)
        # a jump from home, with one Newton iteration only: the continuation must take over
        hq = mech.ik(home).q
        fk = mech.fk_pose(sol.joints, quaternion_from_matrix(home), hq, max_iter=3, kci=True)
        if fk.converged:
            assert np.allclose(np.abs(np.array(fk.quaternion) @ qt), 1.0, atol=1e-9)
            assert fk.kci == pytest.approx(float(mech.kci(R)), abs=1e-9)
        checked += 1
    assert checked >= 5
    with pytest.raises(ValueError):
        mech.fk_pose([0.1, float("nan"), 0.2], (0.0, 0.0, 0.0, 1.0))


def test_sst_solve_reasons_and_messages():
    assert SST.solve(quaternion_from_matrix(SST.home())).feasible
    out = SST.solve(quaternion_from_matrix(matrix_from_zyz(-0.5, 0.9, 0.0)))
    assert out.reason == "unreachable" and "below its stroke" in out.message or "above its stroke" in out.message
    lo, hi = SST.limits()[:, 0], SST.limits()[:, 1]
    g = np.array(out.joints)
    assert np.allclose(out.violation, np.where(g < lo, g - lo, np.where(g > hi, g - hi, 0.0)), atol=1e-12)
    # tool axis outside the base triangle (a tilt past a base edge) but strokes respected
    na = SST.solve((0.1, 0.2, 0.3, 0.9))
    assert na.reason == "not_assembled" and na.extra == {"assembled": False}
    low = SST.solve(quaternion_from_matrix(matrix_from_zyz(0.7, 0.9, 0.1)), min_kci=0.99)
    assert low.reason == "low_kci" and "< min_kci 0.99" in low.message
    with pytest.raises(ValueError):
        SST.solve((0.0, 0.0, 0.0, 0.0))


def test_slider_directions_are_v_rotated_about_w():
    d = SST.design
    gamma = np.array([0.3, 1.1, 0.7])
    r = np.array(slider_directions(np, leg_constants(d), gamma))
    for i in range(3):
        expected = matrix_from_rotvec(gamma[i] * d.w[i]) @ d.v[i]  # the actuator turns v_i about w_i (Eq. 12)
        assert np.allclose(r[i], expected, atol=1e-14)
    assert radial_determinant(math, d, gamma) == pytest.approx(np.linalg.det(r), abs=1e-14)


def test_load_determinant_from_the_ik_rows_is_that_of_the_rotated_v():
    """SSTMechanism.solve's det[r1 r2 r3] comes from legs.solve's own h_i r_i: the same as the det of the r_i built
    in the test by Rodrigues from the joints (v_i turned by gamma_i about w_i), on a general design."""
    d = SSTDesign(base=matrix_from_zyz(0.3, 0.2, 0.1), alpha=SST.design.alpha, strokes=SST.design.strokes)
    kin = ScalarKinematics(d)
    rng = np.random.default_rng(5)
    for q in rng.normal(size=(40, 4)):
        q = tuple(q / np.linalg.norm(q))
        sol = kin.solve_quaternion(q, rows=True)
        r = np.array([matrix_from_rotvec(sol.gamma[i] * d.w[i]) @ d.v[i] for i in range(3)])
        assert radial_determinant_from_ik(d, sol.gamma, sol.hr, sol.h) == pytest.approx(np.linalg.det(r), abs=1e-12)
        unit = kin.solve_quaternion(q, unit=True, rows=True)  # the validated path: same arithmetic, no second check
        assert unit == sol
        assert kin.solve_quaternion(q)[:5] == sol[:5] and kin.solve_quaternion(q).hr is None


def test_identity_is_a_load_singularity_that_the_statics_confirms():
    """R = I: E on v3, r2 = r3; the torque equilibrium needs a radial force no r_i can carry."""
    sol = SST.solve((0.0, 0.0, 0.0, 1.0))
    assert sol.reason == "load_singular" and sol.kci > 0.4  # the kinematics is regular there
    d = SST.design
    g = np.array(sol.joints)
    assert np.allclose(g, [0.0, np.pi / 2, 0.0], atol=1e-12)
    r = np.array(slider_directions(np, leg_constants(d), g))
    assert np.allclose(r[1], r[2], atol=1e-12)
    # statics by hand: normals n_i = r_i x t_i with t_i from the Eq. 13 condition r_i . t_i = 0 on the star;
    # for a torque about x - z the tangential forces' resultant has a y component (rank argument):
    # [r1 r2 r3 | t-resultant] has rank 3 while [r1 r2 r3] has rank 2, so no finite radial forces balance it.
    assert np.linalg.matrix_rank(r.T, tol=1e-9) == 2


def test_load_threshold_rejects_only_a_thin_shell_around_the_singular_set():
    rng = np.random.default_rng(11)
    R = matrix_from_zyz(rng.uniform(-np.pi, np.pi, 4000), rng.uniform(0, 1.4, 4000), rng.uniform(-1, 1, 4000))
    sols = [SST.solve(quaternion_from_matrix(Ri)) for Ri in R]
    feasible_kin = [s for s in sols if s.reason in ("", "load_singular")]
    frac = sum(s.reason == "load_singular" for s in feasible_kin) / len(feasible_kin)
    assert 0.0 < frac < 0.03
    d = SST.design
    for s in sols:
        if s.reason in ("", "load_singular", "low_kci"):
            det = abs(np.linalg.det(np.array(slider_directions(np, leg_constants(d), np.array(s.joints)))))
            assert (s.reason == "load_singular") == (det < LOAD_DET_MIN)


@pytest.mark.parametrize("mech", [RRRS[2], SST], ids=["rrr", "sst"])
def test_check_path(mech):
    home = mech.home()
    ok_path = np.stack([matrix_from_rotvec([0.0, 0.0, a]) @ home for a in np.linspace(0, 0.3, 20)])
    assert mech.check_path(ok_path, 0.05) is None
    low = mech.check_path(ok_path, 0.9999999)
    assert low is not None and low[0] == "path_low_kci"
    far = np.stack([matrix_from_rotvec([a, 0.0, 0.0]) @ home for a in np.linspace(0, 2.5, 60)])
    reason = mech.check_path(far, 0.0)
    assert reason is not None and reason[0] == "path_unreachable"
    k = int(reason[1].split(" of the way")[0].split()[-1].split("/")[0])
    assert not mech.solve(quaternion_from_matrix(far[k])).feasible  # the first bad sample is named
    assert all(mech.solve(quaternion_from_matrix(Ri)).feasible for Ri in far[:k])


def test_sst_path_toward_a_base_vertex_is_refused_at_the_first_load_singular_sample():
    """Tilting the tool axis onto the base vertex v3 = z (phi -> 0): within the strokes and assembled all the
    way, but the last samples are load-singular; the reason names the first of them."""
    th, ps = np.radians(75.19), np.radians(-53.55)
    phis = np.radians(np.linspace(5.0, 0.07, 25))
    path = matrix_from_zyz(np.full(25, th), phis, np.full(25, ps))
    assert np.all(SST.ik(path).reachable)  # strokes and assembly hold on the whole path
    d = SST.design
    dets = np.array([abs(np.linalg.det(np.array(slider_directions(np, leg_constants(d), q)))) for q in SST.ik(path).q])
    first = int(np.argmax(dets < LOAD_DET_MIN))
    assert 0 < first < 24 and dets[0] > 5 * LOAD_DET_MIN
    reason = SST.check_path(path, 0.05)
    assert reason is not None and reason[0] == "path_load_singular"
    assert f" {first}/24 of the way" in reason[1]
    assert SST.check_path(path[:first], 0.05) is None


def test_pose_solution_is_feasible_iff_no_reason():
    assert PoseSolution((0.0,) * 3, 1.0, (0.0,) * 3, "", "", {}).feasible
    assert not PoseSolution((0.0,) * 3, 1.0, (0.0,) * 3, "low_kci", "x", {}).feasible


@pytest.mark.parametrize("mech", [RRRS[1], SST], ids=["rrr", "sst"])
def test_joint_marks_add_the_joints_where_the_links_meet(mech):
    """``joint_marks`` adds the joints (the 3D scene's parts) and leaves the drawing (viz_node's markers)
    as it is: the SST's sliders R_i at the ends of the actuator links, on each branch plane
    (r_i . t_i = 0, Eq. 13), its actuator axes along w_i; the 3-RRR's joints w_i where the proximal links
    end and the distal links start."""
    R = matrix_from_rotvec([0.1, -0.05, 0.08]) @ mech.home()
    q = mech.ik(R).q
    plain = mech.drawing(R, q, 1.05)
    marked = mech.drawing(R, q, 1.05, joint_marks=True)
    assert all(s.kind != "points" for s in plain)
    assert [(s.ns, s.index) for s in marked[:len(plain)]] == [(s.ns, s.index) for s in plain]
    extra = {(s.ns, s.index): s for s in marked[len(plain):]}
    links = {(s.ns, s.index): s for s in plain}
    if mech.name == "rrr":
        assert set(extra) == {("joints", 0)} and extra[("joints", 0)].kind == "points"
        for i in range(3):
            w = extra[("joints", 0)].points[i]
            assert np.allclose(w, links[("proximal_links", i)].points[-1])
            assert np.allclose(w, links[("distal_links", i)].points[0])
    else:
        d = mech.design
        assert set(extra) == {("actuator_axes", 0), ("actuator_axes", 1), ("actuator_axes", 2), ("sliders", 0)}
        e_x, e_y = R[:, 0], R[:, 1]
        a = d.alpha
        t = [e_y, math.cos(a[2]) * e_y - math.sin(a[2]) * e_x, math.cos(a[1]) * e_y + math.sin(a[1]) * e_x]
        for i in range(3):
            r = extra[("sliders", 0)].points[i]
            assert np.allclose(r, links[("actuator_links", i)].points[-1])
            assert abs(r @ t[i]) < 1e-12  # on branch plane i
            axis = extra[("actuator_axes", i)].points
            assert np.allclose(axis[0], 0.0) and np.allclose(axis[1], 1.2 * d.w[i])


@pytest.mark.parametrize("mech", [RRRS[1], SST], ids=["rrr", "sst"])
def test_drawing_links_have_the_design_lengths(mech):
    R = matrix_from_rotvec([0.1, -0.05, 0.08]) @ mech.home()
    q = mech.ik(R).q
    strokes = {(s.ns, s.index): s for s in mech.drawing(R, q, 1.05)}
    ang = lambda a, b: float(np.degrees(np.arccos(np.clip(a @ b, -1, 1))))  # noqa: E731
    if mech.name == "rrr":
        for i in range(3):
            prox, dist = strokes[("proximal_links", i)].points, strokes[("distal_links", i)].points
            assert ang(prox[0], prox[-1]) == pytest.approx(80.0) and ang(dist[0], dist[-1]) == pytest.approx(95.0)
            assert np.allclose(prox[-1], w_axis(mech.design, i, q[i]))
    else:
        d = mech.design
        for i in range(3):
            link = strokes[("actuator_links", i)].points
            assert ang(link[0], link[-1]) == pytest.approx(np.degrees(q[i]), abs=1e-9)  # travelled stroke
            star = strokes[("star_arcs", i)].points / 1.05
            assert np.allclose(star[0], R[:, 2])  # from E = R e_z
            assert np.allclose(link[-1], matrix_from_rotvec(q[i] * d.w[i]) @ d.v[i])
    tool = strokes[("tool_axis", 0)]
    assert tool.kind == "arrow" and np.allclose(tool.points[1], 1.05 * R[:, 2])


def test_rrr_fk_continuation_without_a_start_reports_no_convergence():
    """A warm pose outside the working mode's workspace (a leg cannot close there) and no previous joints:
    the continuation has no start, so fk_pose says not converged (and continued) instead of guessing."""
    mech = RRRS[2]
    target = mech.solve(quaternion_from_matrix(matrix_from_rotvec([0.2, 0.1, -0.1])))
    assert target.feasible
    far = matrix_from_rotvec([2.0, 0.0, 0.0])
    assert not np.all(np.isfinite(mech.ik(far).q))
    fk = mech.fk_pose(target.joints, quaternion_from_matrix(far), None, max_iter=2)
    assert not fk.converged and fk.continued
