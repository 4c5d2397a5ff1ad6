// The visibility rule of a board in a camera and the centred pose (the core's visibility.h), and
// the board they need (board.h).
#include "bindings.h"

#include <turntable_calibration_core/board.h>
#include <turntable_calibration_core/camera_model.h>
#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_core/kinematics.h>
#include <turntable_calibration_core/visibility.h>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <sstream>

#include "numpy_rows.h"

namespace py = pybind11;
namespace tc = turntable_calibration;

namespace turntable_calibration_py {

namespace {

py::array_t<double> pixelsArray(const std::vector<Eigen::Vector2d>& px) {
  py::array_t<double> a({static_cast<py::ssize_t>(px.size()), py::ssize_t(2)});
  auto w = a.mutable_unchecked<2>();
  for (size_t i = 0; i < px.size(); ++i) {
    w(i, 0) = px[i].x();
    w(i, 1) = px[i].y();
  }
  return a;
}

py::tuple angles(const tc::TurntableAngles& a) { return py::make_tuple(a.outer, a.inner); }

}  // namespace

void bind_visibility(py::module_& m) {
  py::register_exception<tc::NoCentredPose>(m, "NoCentredPose", m.attr("CalibrationError").ptr());

  py::class_<tc::BoardSpec>(m, "BoardSpec", R"doc(
A board (board.h; BoardSpec.charuco and BoardSpec.aprilgrid make the other types). The
checkerboard: cols x rows INNER corners, corner (row r, col c) at
(c * square_size, r * square_size, 0) in the board frame, id = r * cols + c; the printed side
faces the board frame's -z.)doc")
      .def(py::init([](int cols, int rows, double square_size) {
             tc::BoardSpec b;
             b.cols = cols;
             b.rows = rows;
             b.square_size = square_size;
             return b;
           }),
           py::arg("cols") = 9, py::arg("rows") = 6, py::arg("square_size") = 0.05)
      .def_static("charuco",
                  [](int squares_x, int squares_y, double square_size, double marker_size, const std::string& dictionary,
                     bool legacy_layout, int first_marker_id) {
                    return tc::BoardSpec::charuco(squares_x, squares_y, square_size, marker_size, dictionary,
                                                  legacy_layout ? tc::CharucoLayout::kOpenCVLegacy
                                                                : tc::CharucoLayout::kOpenCV,
                                                  first_marker_id);
                  },
                  py::arg("squares_x"), py::arg("squares_y"), py::arg("square_size"), py::arg("marker_size"),
                  py::arg("dictionary"), py::arg("legacy_layout") = false, py::arg("first_marker_id") = 0,
                  "A ChArUco board (board.h): corners (squares_x-1) x (squares_y-1), OpenCV's ids.")
      .def_static("aprilgrid", &tc::BoardSpec::aprilgrid, py::arg("tag_cols"), py::arg("tag_rows"),
                  py::arg("tag_size"), py::arg("tag_spacing"),
                  "Kalibr's AprilGrid (board.h): corners 2*tag_cols x 2*tag_rows, Kalibr's ids.")
      .def_property_readonly("type", [](const tc::BoardSpec& b) { return tc::boardTypeName(b.type); })
      .def("partialViews", &tc::BoardSpec::partialViews, "True when a view of part of the board can be used.")
      .def("describe", &tc::BoardSpec::describe)
      .def_readwrite("cols", &tc::BoardSpec::cols)
      .def_readwrite("rows", &tc::BoardSpec::rows)
      .def_readwrite("square_size", &tc::BoardSpec::square_size)
      .def("numCorners", &tc::BoardSpec::numCorners)
      .def("cornerPositions",
           [](const tc::BoardSpec& b) {
             py::array_t<double> a({static_cast<py::ssize_t>(b.numCorners()), py::ssize_t(3)});
             auto w = a.mutable_unchecked<2>();
             for (int id = 0; id < b.numCorners(); ++id)
               for (int k = 0; k < 3; ++k) w(id, k) = b.cornerPosition(id)[k];
             return a;
           },
           "Inner corners in the board frame, (N, 3), row-major ids.")
      .def("validate", &tc::BoardSpec::validate, py::arg("where") = "board",
           "Raises BoardSizeError for a board the detector cannot order.")
      .def("__repr__", [](const tc::BoardSpec& b) {
        std::ostringstream s;
        if (b.type != tc::BoardType::kCheckerboard) return "BoardSpec(" + b.describe() + ")";
        s << "BoardSpec(cols=" << b.cols << ", rows=" << b.rows << ", square_size=" << b.square_size << ")";
        return s.str();
      });

  py::class_<tc::VisibilityOptions>(m, "VisibilityOptions", R"doc(
Options of the visibility rule: corners at least margin_px inside the image (negative: beyond the
pixel centres; -0.5 = the pixel area), the whole board or at least min_corners, in front of the
camera by min_depth (m).)doc")
      .def(py::init([](double margin_px, bool require_full_board, int min_corners, double min_depth) {
             tc::VisibilityOptions o;
             o.margin_px = margin_px;
             o.require_full_board = require_full_board;
             o.min_corners = min_corners;
             o.min_depth = min_depth;
             return o;
           }),
           py::arg("margin_px") = 0.0, py::arg("require_full_board") = true, py::arg("min_corners") = 4,
           py::arg("min_depth") = 1e-3)
      .def_readwrite("margin_px", &tc::VisibilityOptions::margin_px)
      .def_readwrite("require_full_board", &tc::VisibilityOptions::require_full_board)
      .def_readwrite("min_corners", &tc::VisibilityOptions::min_corners)
      .def_readwrite("min_depth", &tc::VisibilityOptions::min_depth);

  py::class_<tc::BoardView>(m, "BoardView", "What a camera sees of a board (visibility.h).")
      .def_readonly("visible", &tc::BoardView::visible)
      .def_readonly("corner_ids", &tc::BoardView::corner_ids)
      .def_property_readonly("pixels", [](const tc::BoardView& v) { return pixelsArray(v.pixels); },
                             "(N, 2) pixels of the visible corners (the camera's full model)")
      .def_readonly("num_behind", &tc::BoardView::num_behind)
      .def_readonly("num_fold_back", &tc::BoardView::num_fold_back)
      .def_readonly("num_outside", &tc::BoardView::num_outside)
      .def_readonly("reason", &tc::BoardView::reason)
      .def("__bool__", [](const tc::BoardView& v) { return v.visible; })
      .def("__repr__", [](const tc::BoardView& v) {
        return "BoardView(visible=" + std::string(v.visible ? "True" : "False") + ", corners=" +
               std::to_string(v.corner_ids.size()) + (v.reason.empty() ? "" : ", reason='" + v.reason + "'") + ")";
      });

  m.def("boardView",
        [](const tc::CameraIntrinsics& K, const Eigen::Matrix4d& T_platform_camera, const tc::BoardSpec& board,
           const Eigen::Matrix4d& T_base_board, double outer, double inner, const tc::TurntableErrorModel& e,
           const tc::VisibilityOptions& o) {
          return tc::boardView(K, toIsometry(T_platform_camera, "boardView(T_platform_camera)"), board,
                               toIsometry(T_base_board, "boardView(T_base_board)"), outer, inner, e, o);
        },
        py::arg("intrinsics"), py::arg("T_platform_camera"), py::arg("board"), py::arg("T_base_board"),
        py::arg("outer"), py::arg("inner"), py::arg("turntable") = tc::TurntableErrorModel(),
        py::arg("options") = tc::VisibilityOptions(),
        "THE visibility rule at a turntable pose (rad): the corners in front of the camera, outside the "
        "distortion's fold-back region, inside the image by the margin, the camera on the printed side.");
  m.def("boardView",
        [](const tc::CameraIntrinsics& K, const tc::BoardSpec& board, const Eigen::Matrix4d& T_camera_board,
           const tc::VisibilityOptions& o) {
          return tc::boardView(K, board, toIsometry(T_camera_board, "boardView(T_camera_board)"), o);
        },
        py::arg("intrinsics"), py::arg("board"), py::arg("T_camera_board"),
        py::arg("options") = tc::VisibilityOptions(), "The same rule with the board's pose in the camera given.");
  m.def("cameraFromBoard",
        [](const Eigen::Matrix4d& T_platform_camera, const Eigen::Matrix4d& T_base_board, double outer, double inner,
           const tc::TurntableErrorModel& e) -> Eigen::Matrix4d {
          return tc::cameraFromBoard(toIsometry(T_platform_camera, "cameraFromBoard(T_platform_camera)"),
                                     toIsometry(T_base_board, "cameraFromBoard(T_base_board)"), outer, inner, e)
              .matrix();
        },
        py::arg("T_platform_camera"), py::arg("T_base_board"), py::arg("outer"), py::arg("inner"),
        py::arg("turntable") = tc::TurntableErrorModel(),
        "T_camera_board = T_P_C^-1 . T_B_P(outer, inner)^-1 . T_B_W (4x4).");
  m.def("boardCentre", &tc::boardCentre, py::arg("board"), "Centre of the inner corners, board frame.");
  m.def("centredPose",
        [](const Eigen::Matrix4d& T_platform_camera, const Eigen::Matrix4d& T_base_board, const Eigen::Vector3d& X_W,
           const tc::TurntableErrorModel& e) {
          return angles(tc::centredPose(toIsometry(T_platform_camera, "centredPose(T_platform_camera)"),
                                        toIsometry(T_base_board, "centredPose(T_base_board)"), X_W, e));
        },
        py::arg("T_platform_camera"), py::arg("T_base_board"), py::arg("point"),
        py::arg("turntable") = tc::TurntableErrorModel(),
        "(outer, inner) in rad that put the board point on the camera's optical axis (it then images at "
        "the principal point). Raises NoCentredPose.");
  m.def("centredOuter",
        [](const Eigen::Matrix4d& T_platform_camera, const Eigen::Matrix4d& T_base_board, const Eigen::Vector3d& X_W,
           double inner, const tc::TurntableErrorModel& e) {
          return tc::centredOuter(toIsometry(T_platform_camera, "centredOuter(T_platform_camera)"),
                                  toIsometry(T_base_board, "centredOuter(T_base_board)"), X_W, inner, e);
        },
        py::arg("T_platform_camera"), py::arg("T_base_board"), py::arg("point"), py::arg("inner"),
        py::arg("turntable") = tc::TurntableErrorModel(),
        "With the inner angle held, the outer angle that puts the point onto the principal point's column.");
  m.def("nearestLatticePose",
        [](const std::pair<double, double>& centred, double step, const Eigen::Matrix4d& T_platform_camera,
           const Eigen::Matrix4d& T_base_board, const Eigen::Vector3d& X_W, const tc::TurntableErrorModel& e) {
          return angles(tc::nearestLatticePose({centred.first, centred.second}, step,
                                               toIsometry(T_platform_camera, "nearestLatticePose(T_platform_camera)"),
                                               toIsometry(T_base_board, "nearestLatticePose(T_base_board)"), X_W, e));
        },
        py::arg("centred"), py::arg("step"), py::arg("T_platform_camera"), py::arg("T_base_board"), py::arg("point"),
        py::arg("turntable") = tc::TurntableErrorModel(),
        "The (i * step, j * step) lattice pose around `centred` that brings the point nearest the optical axis.");
}

}  // namespace turntable_calibration_py
