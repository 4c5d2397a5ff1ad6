// Turntable kinematics of the core (kinematics.h): the error model, T_B_P and the base->platform map.
#include "bindings.h"
#include "numpy_rows.h"

#include <turntable_calibration_core/kinematics.h>

#include <pybind11/eigen.h>

#include <sstream>

namespace py = pybind11;
namespace tc = turntable_calibration;

namespace turntable_calibration_py {

void bind_kinematics(py::module_& m) {
  using EM = tc::TurntableErrorModel;
  py::class_<EM>(m, "TurntableErrorModel", R"doc(
The turntable's imperfection (DESIGN.md §2): T_B_P = RotY(outer') . E . RotX(inner'),
E = [RotZ(non_orthogonality) | (0, 0, axis_offset)], outer' = outer (1 + outer_scale),
inner' = inner (1 + inner_scale). Units: rad, m, dimensionless. All zero = ideal table.)doc")
      .def(py::init([](double g, double d, double so, double si) {
             EM e;
             e.non_orthogonality = g;
             e.axis_offset = d;
             e.outer_scale = so;
             e.inner_scale = si;
             return e;
           }),
           py::arg("non_orthogonality") = 0.0, py::arg("axis_offset") = 0.0,
           py::arg("outer_scale") = 0.0, py::arg("inner_scale") = 0.0)
      .def_readwrite("non_orthogonality", &EM::non_orthogonality)
      .def_readwrite("axis_offset", &EM::axis_offset)
      .def_readwrite("outer_scale", &EM::outer_scale)
      .def_readwrite("inner_scale", &EM::inner_scale)
      .def_readonly_static("kNumParams", &EM::kNumParams)
      .def("toArray",
           [](const EM& e) {
             Eigen::Vector4d p;
             e.toArray(p.data());
             return p;
           },
           "[non_orthogonality, axis_offset, outer_scale, inner_scale], the solver's block order")
      .def_static("fromArray", [](const Eigen::Vector4d& p) { return EM::fromArray(p.data()); },
                  py::arg("p"))
      .def("__repr__", [](const EM& e) {
        std::ostringstream s;
        s.precision(17);
        s << "TurntableErrorModel(non_orthogonality=" << e.non_orthogonality
          << ", axis_offset=" << e.axis_offset << ", outer_scale=" << e.outer_scale
          << ", inner_scale=" << e.inner_scale << ")";
        return s.str();
      });

  m.def("platformPose",
        [](double outer, double inner, const EM& e) -> Eigen::Matrix4d {
          return tc::platformPose(outer, inner, e).matrix();
        },
        py::arg("outer"), py::arg("inner"), py::arg("model") = EM(),
        "T_base_platform (4x4) at the joint angles (rad): RotY(outer) . E . RotX(inner) with the "
        "error model (default: the ideal table RotY(outer) . RotX(inner)).");
  m.def("platformPose",
        [](const DoubleArray& outer, const DoubleArray& inner, const EM& e) {
          if (outer.ndim() != 1 || inner.ndim() != 1 || outer.shape(0) != inner.shape(0))
            throw py::value_error("platformPose(outer, inner): two 1-D arrays of the same length");
          const py::ssize_t n = outer.shape(0);
          DoubleArray out({n, py::ssize_t(4), py::ssize_t(4)});
          double* o = out.mutable_data();
          for (py::ssize_t i = 0; i < n; ++i) {
            const Eigen::Matrix4d T = tc::platformPose(outer.data()[i], inner.data()[i], e).matrix();
            Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(o + 16 * i) = T;
          }
          return out;
        },
        py::arg("outer"), py::arg("inner"), py::arg("model") = EM(),
        "Vectorised: N angles each -> (N, 4, 4).");
  m.def("baseToPlatform",
        [](const py::object& points, double outer, double inner, const EM& e) {
          const Rows in = asRows(points, 3, "baseToPlatform(points)");
          DoubleArray out = outRows(in, {3});
          double p[4];
          e.toArray(p);
          for (py::ssize_t i = 0; i < in.n; ++i)
            tc::baseToPlatform(p, outer, inner, in.row(i), out.mutable_data() + 3 * i);
          return out;
        },
        py::arg("points"), py::arg("outer"), py::arg("inner"), py::arg("model") = EM(),
        "Points in turntable_base (N, 3) -> the same points in turntable_platform: "
        "X_P = T_B_P(outer, inner)^-1 . X_B (the solver's templated map).");
}

}  // namespace turntable_calibration_py
