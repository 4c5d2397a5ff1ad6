// Poses and rotations of the core (pose.h): 6-vectors, rotation vectors, RPY, averages.
#include "bindings.h"
#include "numpy_rows.h"

#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_core/pose.h>

#include <pybind11/eigen.h>
#include <pybind11/stl.h>

namespace py = pybind11;
namespace tc = turntable_calibration;

namespace turntable_calibration_py {

void bind_pose(py::module_& m) {
  m.def("toPose6",
        [](const Eigen::Matrix4d& T) {
          const tc::Pose6 p = tc::toPose6(toIsometry(T, "toPose6"));
          return Eigen::Matrix<double, 6, 1>(p.data());
        },
        py::arg("T"), "4x4 transform -> (rotation vector (rad), translation), 6 numbers.");
  m.def("fromPose6",
        [](const Eigen::Matrix<double, 6, 1>& p) -> Eigen::Matrix4d { return tc::fromPose6(p.data()).matrix(); },
        py::arg("pose6"), "(rotation vector, translation) -> 4x4 transform.");
  m.def("rotationVector", [](const Eigen::Matrix3d& R) -> Eigen::Vector3d { return tc::rotationVector(R); },
        py::arg("R"), "Rotation vector (axis * angle, rad) of a 3x3 rotation matrix.");
  m.def("rotationMatrix",
        [](const Eigen::Vector3d& rvec) -> Eigen::Matrix3d {
          double p[6] = {rvec[0], rvec[1], rvec[2], 0.0, 0.0, 0.0};
          return tc::fromPose6(p).linear();
        },
        py::arg("rvec"), "3x3 rotation matrix of a rotation vector (rad).");
  m.def("poseFromRpy",
        [](const Eigen::Vector3d& t, double roll, double pitch, double yaw) -> Eigen::Matrix4d {
          return tc::poseFromRpy(t, roll, pitch, yaw).matrix();
        },
        py::arg("t"), py::arg("roll"), py::arg("pitch"), py::arg("yaw"),
        "T = Trans(t) . RotZ(yaw) . RotY(pitch) . RotX(roll), angles in radians: roll about X is "
        "applied first, then pitch about Y, then yaw about Z, all about the fixed axes (the ROS / "
        "URDF rpy convention). Returns the 4x4 transform.");
  m.def("rpyFromRotation",
        [](const Eigen::Matrix3d& R) -> Eigen::Vector3d { return tc::rpyFromRotation(R); }, py::arg("R"),
        "(roll, pitch, yaw) in radians of R = RotZ(yaw) . RotY(pitch) . RotX(roll), the inverse of "
        "poseFromRpy's rotation; pitch in [-pi/2, pi/2].");
  m.def("quaternionFromRotation",
        [](const Eigen::Matrix3d& R) -> Eigen::Vector4d {
          Eigen::Quaterniond q(R);
          q.normalize();
          if (q.w() < 0.0) q.coeffs() *= -1.0;
          return q.coeffs();  // Eigen's order: x, y, z, w
        },
        py::arg("R"), "Unit quaternion (x, y, z, w) of a rotation matrix (Eigen), w >= 0 (the tf / "
        "geometry_msgs order).");
  m.def("rotationFromQuaternion",
        [](const Eigen::Vector4d& xyzw) -> Eigen::Matrix3d {
          if (!(xyzw.norm() > 0.0)) throw tc::InvalidInput("rotationFromQuaternion: a zero or NaN quaternion");
          return Eigen::Quaterniond(xyzw[3], xyzw[0], xyzw[1], xyzw[2]).normalized().toRotationMatrix();
        },
        py::arg("q"), "3x3 rotation matrix of a quaternion (x, y, z, w), normalised first.");
  m.def("averagePoses",
        [](const std::vector<Eigen::Matrix4d>& Ts) -> Eigen::Matrix4d {
          std::vector<Eigen::Isometry3d> v;
          for (const auto& T : Ts) v.push_back(toIsometry(T, "averagePoses"));
          return tc::averagePoses(v).matrix();
        },
        py::arg("poses"), "Mean of 4x4 transforms (chordal L2 mean of rotations, mean of translations).");
  m.def("relativePoseJacobian",
        [](const Eigen::Matrix<double, 6, 1>& a, const Eigen::Matrix<double, 6, 1>& b) {
          tc::Pose6 pa, pb;
          for (int i = 0; i < 6; ++i) {
            pa[i] = a[i];
            pb[i] = b[i];
          }
          return Eigen::Matrix<double, 6, 12>(tc::relativePoseJacobian(pa, pb));
        },
        py::arg("a"), py::arg("b"),
        "6x12 Jacobian of T_a^-1 . T_b (left rotation vector in a's frame, then translation) with "
        "respect to the two pose-6 vectors (a, b).");
  m.def("transformPoints",
        [](const Eigen::Matrix4d& T, const py::object& points) {
          const Eigen::Isometry3d I = toIsometry(T, "transformPoints");
          const Rows in = asRows(points, 3, "transformPoints(points)");
          DoubleArray out = outRows(in, {3});
          for (py::ssize_t i = 0; i < in.n; ++i)
            Eigen::Map<Eigen::Vector3d>(out.mutable_data() + 3 * i) =
                I * Eigen::Map<const Eigen::Vector3d>(in.row(i));
          return out;
        },
        py::arg("T"), py::arg("points"), "Applies a 4x4 transform to points (N, 3): T . X.");
  m.def("inversePose",
        [](const Eigen::Matrix4d& T) -> Eigen::Matrix4d { return toIsometry(T, "inversePose").inverse().matrix(); },
        py::arg("T"), "Inverse of a rigid 4x4 transform.");
}

}  // namespace turntable_calibration_py
