// turntable_calibration_py._core: the pybind11 module. Each concept binds itself in its own file.
#include "bindings.h"

#include <turntable_calibration_core/exceptions.h>

namespace py = pybind11;
namespace tc = turntable_calibration;

namespace turntable_calibration_py {

void bind_exceptions(py::module_& m) {
  // Registered base first: pybind11 tries the translators newest first, so a derived class wins.
  auto base = py::register_exception<tc::CalibrationError>(m, "CalibrationError", PyExc_RuntimeError);
  auto invalid = py::register_exception<tc::InvalidInput>(m, "InvalidInput", base.ptr());
  py::register_exception<tc::BoardSizeError>(m, "BoardSizeError", invalid.ptr());
  py::register_exception<tc::InsufficientData>(m, "InsufficientData", base.ptr());
  py::register_exception<tc::UnobservableParameter>(m, "UnobservableParameter", base.ptr());
  py::register_exception<tc::SolverFailure>(m, "SolverFailure", base.ptr());
  py::register_exception<tc::FileFormatError>(m, "FileFormatError", base.ptr());
}

}  // namespace turntable_calibration_py

PYBIND11_MODULE(_core, m) {
  m.doc() = "Binding of turntable_calibration_core (import it as turntable_calibration_py).";
  using namespace turntable_calibration_py;
  bind_exceptions(m);
  bind_camera(m);
  bind_kinematics(m);
  bind_pose(m);
  bind_visibility(m);
  bind_prediction(m);
  bind_standstill(m);
  bind_progress(m);
  bind_motion(m);
}
