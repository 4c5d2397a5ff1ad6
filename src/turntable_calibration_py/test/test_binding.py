"""Unit tests of the binding (installed module: `source install/setup.bash` first; no sys.path
patching). Each check compares the core, through the binding, with an independent oracle named as
such: OpenCV (projectPoints, undistortPoints, Rodrigues) or a few lines of explicit matrices."""
import math

import cv2
import numpy as np
import pytest

import turntable_calibration_py as tcp

# The sim world's 3.6 mm lens (strong barrel) and the paper's k3 = -0.09 that folds back.
LENS = dict(width=1920, height=1080, fx=1255.3, fy=1254.6, cx=962.4, cy=538.1,
            dist=[-0.41, 0.24, 3e-4, -2e-4, -0.05])


def camera(**over):
    kw = dict(LENS)
    kw.update(over)
    return tcp.CameraIntrinsics(**kw)


def points_in_view(n=200, seed=3):
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.4, 3.0, n)
    return np.stack([rng.uniform(-0.6, 0.6, n) * z, rng.uniform(-0.35, 0.35, n) * z, z], axis=1)


# --- independent oracles ----------------------------------------------------------------------

def oracle_project_plumb_bob(K, dist, X_C):
    """OpenCV's projectPoints (its own plumb_bob code) with identity extrinsics."""
    uv, J = cv2.projectPoints(np.asarray(X_C, float).reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                              np.asarray(K, float), np.asarray(dist, float))
    return uv.reshape(-1, 2), J


def oracle_undistort_plumb_bob(K, dist, uv):
    """OpenCV's iterative undistortPoints, run to convergence."""
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)
    xy = cv2.undistortPointsIter(np.asarray(uv, float).reshape(-1, 1, 2), np.asarray(K, float),
                                 np.asarray(dist, float), None, None, crit)
    return xy.reshape(-1, 2)


def oracle_rot(axis, a):
    c, s = math.cos(a), math.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def oracle_platform_pose(outer, inner, g=0.0, d=0.0, so=0.0, si=0.0):
    """DESIGN.md §2 written out: RotY(b') . [RotZ(g) | (0, 0, d)] . RotX(a')."""
    Ry, E, Rx = np.eye(4), np.eye(4), np.eye(4)
    Ry[:3, :3] = oracle_rot("y", outer * (1 + so))
    E[:3, :3] = oracle_rot("z", g)
    E[2, 3] = d
    Rx[:3, :3] = oracle_rot("x", inner * (1 + si))
    return Ry @ E @ Rx


# --- camera model -----------------------------------------------------------------------------

def test_project_matches_opencv():
    cam = camera()
    X = points_in_view()
    uv, valid = cam.project(X)
    assert uv.shape == (len(X), 2) and valid.dtype == bool and valid.all()
    ref, _ = oracle_project_plumb_bob(cam.K, cam.dist, X)
    np.testing.assert_allclose(uv, ref, atol=1e-8)


def test_project_single_point_and_behind_camera():
    cam = camera()
    uv, ok = cam.project([0.1, -0.05, 1.0])
    assert uv.shape == (2,) and ok is True
    uv, ok = cam.project(np.array([[0.1, 0.0, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 2.0]]))
    assert ok.tolist() == [False, False, True]
    assert np.isnan(uv[:2]).all() and np.allclose(uv[2], [cam.cx, cam.cy])


def test_bad_shapes_and_inputs_are_named():
    cam = camera()
    with pytest.raises(ValueError, match=r"project\(points\).*\(N, 3\)"):
        cam.project(np.zeros((4, 2)))
    with pytest.raises(tcp.InvalidInput, match="skew"):
        tcp.CameraIntrinsics.fromK([[1000, 3, 500], [0, 1000, 400], [0, 0, 1]], [0, 0, 0, 0, 0], 10, 10)
    with pytest.raises(tcp.InvalidInput, match="field of view"):
        tcp.CameraIntrinsics.fromFieldOfView(640, 480, 4.0)
    assert issubclass(tcp.InvalidInput, tcp.CalibrationError)


def test_unproject_matches_opencv_and_round_trips_to_the_corners():
    cam = camera()
    assert cam.isDistortionMonotonicInImage()
    u, v = np.meshgrid(np.linspace(0, cam.width - 1, 25), np.linspace(0, cam.height - 1, 15))
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    rays, ok = cam.unproject(uv)
    assert ok.all() and np.allclose(rays[:, 2], 1.0)
    back, _ = cam.project(rays)
    assert np.abs(back - uv).max() < 1e-6
    ref = oracle_undistort_plumb_bob(cam.K, cam.dist, uv)
    np.testing.assert_allclose(rays[:, :2], ref, atol=1e-7)


def test_unproject_flags_pixels_beyond_the_fold():
    cam = camera(dist=[-0.41, 0.24, 3e-4, -2e-4, -0.09])
    assert not cam.isDistortionMonotonicInImage()
    assert abs(cam.foldBackRadiusPixels() - 966.0) < 20.0
    corners = np.array([[0.0, 0.0], [1919.0, 1079.0], [0.0, 1079.0], [1919.0, 0.0]])
    rays, ok = cam.unproject(corners)
    assert not ok.any() and np.isfinite(rays).all()
    ray, ok = cam.unproject([cam.cx + 700.0, cam.cy])
    assert ok and math.hypot(ray[0], ray[1]) < cam.monotonicRadius()


def test_jacobians_match_opencv():
    cam = camera()
    X = points_in_view(20)
    uv, valid, J_X, J_p = cam.projectJacobians(X)
    assert valid.all() and J_X.shape == (20, 2, 3) and J_p.shape == (20, 2, 9)
    ref_uv, J = oracle_project_plumb_bob(cam.K, cam.dist, X)
    J = J.reshape(20, 2, -1)
    np.testing.assert_allclose(uv, ref_uv, atol=1e-8)
    # OpenCV's columns: rvec (3), tvec (3), fx fy cx cy, k1 k2 p1 p2 k3. With identity extrinsics
    # d(uv)/d(tvec) is d(uv)/d(X_C).
    np.testing.assert_allclose(J_X, J[:, :, 3:6], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(J_p, J[:, :, 6:15], rtol=1e-6, atol=1e-6)
    assert tcp.parameterNames() == ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]


def test_single_f_jacobian_is_the_sum_of_the_two_focal_columns():
    cam = camera(fy=LENS["fx"])
    _, _, _, J9 = cam.projectJacobians(points_in_view(5))
    _, _, _, J8 = cam.projectJacobians(points_in_view(5), "plumb_bob_single_f")
    assert J8.shape == (5, 2, 8)
    np.testing.assert_allclose(J8[:, :, 0], J9[:, :, 0] + J9[:, :, 1], atol=1e-9)
    np.testing.assert_allclose(J8[:, :, 1:], J9[:, :, 2:], atol=1e-9)


def test_constructors():
    c = tcp.CameraIntrinsics.fromDataSheet(1920, 1080, 3.6, 0.003)
    assert c.fx == pytest.approx(1200.0) and c.cx == 959.5 and c.cy == 539.5
    c = tcp.CameraIntrinsics.fromFieldOfView(640, 480, math.radians(90))
    assert c.fx == pytest.approx(320.0)
    c = tcp.CameraIntrinsics.fromK(camera().K, LENS["dist"][:4], 1920, 1080)
    assert list(c.dist) == LENS["dist"][:4] + [0.0] and c.fy == LENS["fy"] and c.width == 1920


# --- kinematics -------------------------------------------------------------------------------

def test_platform_pose_matches_the_design_formula():
    m = tcp.TurntableErrorModel(non_orthogonality=2e-4, axis_offset=3e-4, outer_scale=1e-4, inner_scale=-5e-5)
    assert list(m.toArray()) == [2e-4, 3e-4, 1e-4, -5e-5]
    for outer, inner in [(0.0, 0.0), (0.3, -0.2), (-1.2, 0.7)]:
        np.testing.assert_allclose(tcp.platformPose(outer, inner),
                                   oracle_platform_pose(outer, inner), atol=1e-15)
        np.testing.assert_allclose(tcp.platformPose(outer, inner, m),
                                   oracle_platform_pose(outer, inner, 2e-4, 3e-4, 1e-4, -5e-5), atol=1e-15)
    Ts = tcp.platformPose(np.array([0.1, 0.2]), np.array([-0.3, 0.4]), m)
    assert Ts.shape == (2, 4, 4)
    np.testing.assert_allclose(Ts[1], oracle_platform_pose(0.2, 0.4, 2e-4, 3e-4, 1e-4, -5e-5), atol=1e-15)


def test_base_to_platform_is_the_inverse_pose():
    m = tcp.TurntableErrorModel(non_orthogonality=1e-3, axis_offset=2e-3)
    X_B = points_in_view(10)
    X_P = tcp.baseToPlatform(X_B, 0.4, -0.25, m)
    T = oracle_platform_pose(0.4, -0.25, 1e-3, 2e-3)
    np.testing.assert_allclose(X_P, (X_B - T[:3, 3]) @ T[:3, :3], atol=1e-14)


# --- poses ------------------------------------------------------------------------------------

def test_pose6_and_rotation_vector_match_rodrigues():
    rvec, t = np.array([0.2, -0.5, 0.9]), np.array([0.1, 0.2, -0.3])
    T = tcp.fromPose6(np.concatenate([rvec, t]))
    np.testing.assert_allclose(T[:3, :3], cv2.Rodrigues(rvec)[0], atol=1e-14)
    np.testing.assert_allclose(T[:3, 3], t)
    np.testing.assert_allclose(tcp.toPose6(T), np.concatenate([rvec, t]), atol=1e-14)
    np.testing.assert_allclose(tcp.rotationVector(T[:3, :3]), rvec, atol=1e-14)
    np.testing.assert_allclose(tcp.rotationMatrix(rvec), T[:3, :3], atol=1e-15)
    np.testing.assert_allclose(tcp.inversePose(T) @ T, np.eye(4), atol=1e-15)
    np.testing.assert_allclose(tcp.transformPoints(T, [[1.0, 2.0, 3.0]]),
                               [T[:3, :3] @ [1.0, 2.0, 3.0] + t], atol=1e-15)
    with pytest.raises(tcp.InvalidInput, match="last row"):
        tcp.toPose6(np.ones((4, 4)))


def test_pose_from_rpy_order_is_z_y_x():
    t = [0.1, -0.2, 0.3]
    T = tcp.poseFromRpy(t, 0.1, -0.4, 0.7)
    np.testing.assert_allclose(T[:3, :3], oracle_rot("z", 0.7) @ oracle_rot("y", -0.4) @ oracle_rot("x", 0.1),
                               atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], t)
    np.testing.assert_allclose(tcp.rpyFromRotation(T[:3, :3]), [0.1, -0.4, 0.7], atol=1e-14)


def test_average_poses():
    A = tcp.poseFromRpy([0, 0, 0], 0.0, 0.0, 0.1)
    B = tcp.poseFromRpy([0, 0, 2.0], 0.0, 0.0, 0.3)
    M = tcp.averagePoses([A, B])
    np.testing.assert_allclose(M, tcp.poseFromRpy([0, 0, 1.0], 0.0, 0.0, 0.2), atol=1e-12)


def test_relative_pose_jacobian_shape_and_translation_block():
    a = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    b = np.array([0.0, 0.0, 0.0, 1.0, 2.0, 3.0])
    J = tcp.relativePoseJacobian(a, b)
    assert J.shape == (6, 12)
    # T_a^-1 T_b translation = R_a^T (t_b - t_a): d/dt_b = R_a^T.
    np.testing.assert_allclose(J[3:, 9:], cv2.Rodrigues(a[:3])[0].T, atol=1e-6)


def oracle_quaternion_matrix(x, y, z, w):
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_quaternions():
    for rvec in ([0.2, -0.5, 0.9], [0.0, 0.0, 0.0], [3.0, 0.1, 0.0], [0.0, -3.1, 0.0]):
        R = cv2.Rodrigues(np.array(rvec))[0]
        q = tcp.quaternionFromRotation(R)
        assert q[3] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-15
        np.testing.assert_allclose(oracle_quaternion_matrix(*q), R, atol=1e-15)
        np.testing.assert_allclose(tcp.rotationFromQuaternion(2.0 * q), R, atol=1e-15)
    with pytest.raises(tcp.InvalidInput):
        tcp.rotationFromQuaternion([0.0, 0.0, 0.0, 0.0])


def test_k3_corner_shift_is_the_k3_term_at_the_farthest_corner():
    cam = camera()
    corners = np.array([[0.0, 0.0], [cam.width - 1.0, 0.0], [0.0, cam.height - 1.0],
                        [cam.width - 1.0, cam.height - 1.0]])
    r = np.linalg.norm(oracle_undistort_plumb_bob(cam.K, cam.dist, corners), axis=1)
    expected = abs(cam.dist[4]) * np.max(r) ** 7 * max(cam.fx, cam.fy)
    assert expected > 1.0  # the lens of camera() has a k3 that matters at the corners
    assert cam.k3CornerShiftPixels() == pytest.approx(expected, rel=1e-6)
    no_k3 = camera(dist=[cam.dist[0], cam.dist[1], cam.dist[2], cam.dist[3], 0.0])
    assert no_k3.k3CornerShiftPixels() == 0.0


def test_standstill_is_the_cores_definition():
    """The binding judges like the core (standstill.h): samples after the exposure are not
    evidence, angles refuse a move, a dithering velocity alone does not."""
    c = tcp.StandstillCriterion()
    arcsec = math.pi / (180 * 3600)
    assert c.threshold(0.1) == pytest.approx(c.noise_sigmas * c.encoder_noise + c.max_velocity * 0.1)
    rest = [(0.01 * k, 0.1, -0.2, 3e-3 * (-1) ** k, 0.0) for k in range(101)]  # dither 3x max_velocity
    move = [(1.0 + 0.01 * k, 0.1 + 0.005 * k, -0.2, 0.5, 0.0) for k in range(1, 50)]
    v = tcp.judgeStandstill(c, rest + move, 0.98, 0.0)
    assert v.still and v.samples >= 10 and v.outer == pytest.approx(0.1) and v.spread == 0.0
    v = tcp.judgeStandstill(c, rest + move, 1.0, 0.1)
    assert not v.still and v.refused_by == tcp.StandstillEvidence.angles and "evidence: angles" in v.reason
    assert v.spread > 1000 * arcsec
    c.before = -1.0
    with pytest.raises(tcp.InvalidInput, match="before"):
        c.validate()


# --- the other lens models (issue 16) ---------------------------------------------------------

RATIONAL = dict(width=1920, height=1080, fx=1150.2, fy=1149.6, cx=957.1, cy=541.3,
                dist=[-0.28, 0.07, 2e-4, -1e-4, -0.002, 0.12, 0.01, 0.0], distortion_model="rational_polynomial")
FISHEYE = dict(width=1280, height=800, fx=560.3, fy=559.8, cx=641.2, cy=398.6,
               dist=[-0.013, 0.0042, -0.0011, 0.0002], distortion_model="equidistant")


def oracle_project_fisheye(K, dist, X_C):
    """OpenCV's cv2.fisheye.projectPoints (its own Kannala-Brandt code), identity extrinsics."""
    uv, _ = cv2.fisheye.projectPoints(np.asarray(X_C, float).reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                      np.asarray(K, float), np.asarray(dist, float))
    return uv.reshape(-1, 2)


def test_rational_and_equidistant_project_as_opencv():
    X = points_in_view(300, seed=5)
    rat = tcp.CameraIntrinsics(**RATIONAL)
    assert rat.distortion_model == "rational_polynomial" and len(rat.dist) == 8
    uv, ok = rat.project(X)
    assert ok.all()
    np.testing.assert_allclose(uv, oracle_project_plumb_bob(rat.K, rat.dist, X)[0], atol=1e-6)
    fe = tcp.CameraIntrinsics(**FISHEYE)
    # Wide rays too: up to ~75 degrees off the axis.
    Xw = np.concatenate([X, [[3.5, 0.1, 1.0], [-2.9, -1.8, 1.0], [0.0, 3.0, 1.0]]])
    uv, ok = fe.project(Xw)
    assert ok.all()
    np.testing.assert_allclose(uv, oracle_project_fisheye(fe.K, fe.dist, Xw), atol=1e-6)


def test_equidistant_unproject_inverts_to_the_image_corners_and_covers_150_degrees():
    fe = tcp.CameraIntrinsics(**FISHEYE)
    border = np.array([[0, 0], [1279, 0], [0, 799], [1279, 799], [640, 0], [0, 400]], float)
    rays, ok = fe.unproject(border)
    assert ok.all()
    np.testing.assert_allclose(fe.project(rays)[0], border, atol=1e-6)
    assert fe.diagonalFieldOfViewDeg() >= 150.0
    assert fe.isDistortionMonotonicInImage()


def test_lens_model_jacobians_and_parameters_by_model_name():
    for kw, model, n in ((RATIONAL, "rational_polynomial", 12), (FISHEYE, "equidistant", 8)):
        cam = tcp.CameraIntrinsics(**kw)
        assert len(tcp.parameterNames(model)) == n and len(cam.parameters(model)) == n
        X = points_in_view(5, seed=9)
        _, ok, _, Jp = cam.projectJacobians(X, model)
        assert ok.all() and Jp.shape == (5, 2, n)
        with pytest.raises(Exception, match="cannot be read as model"):
            cam.parameters("plumb_bob")


def test_wrong_number_of_coefficients_is_refused_naming_the_model():
    with pytest.raises(Exception, match="equidistant distortion has 4 coefficients"):
        tcp.CameraIntrinsics(width=640, height=480, fx=300, fy=300, cx=320, cy=240, dist=[0.1, 0.0, 0.0],
                             distortion_model="equidistant")
    with pytest.raises(Exception, match="unknown distortion model 'fisheye'"):
        tcp.CameraIntrinsics(width=640, height=480, fx=300, fy=300, cx=320, cy=240, distortion_model="fisheye")


def test_motion_model_is_the_cores_closed_form():
    # oracle: the textbook trapezoid (beyond vmax**2 / amax) and triangle
    assert tcp.trapezoidMoveSeconds(30.0, 10.0, 20.0) == pytest.approx(30.0 / 10.0 + 10.0 / 20.0)
    assert tcp.trapezoidMoveSeconds(-3.0, 10.0, 20.0) == pytest.approx(2.0 * math.sqrt(3.0 / 20.0))
    assert tcp.trapezoidMoveSeconds(0.0, 10.0, 20.0) == 0.0
    with pytest.raises(tcp.InvalidInput):
        tcp.trapezoidMoveSeconds(1.0, 0.0, 20.0)
    o, r = tcp.ringing(0.3, 2e-5, 3.0, 0.4)
    assert o == pytest.approx(2e-5 * math.exp(-0.3 / 0.4) * math.sin(2 * math.pi * 3.0 * 0.3))
    h = 1e-7
    assert r == pytest.approx((tcp.ringing(0.3 + h, 2e-5, 3.0, 0.4)[0] - tcp.ringing(0.3 - h, 2e-5, 3.0, 0.4)[0]) / (2 * h),
                              rel=1e-5)
    assert tcp.ringing(-1.0, 2e-5, 3.0, 0.4) == (0.0, 0.0)
