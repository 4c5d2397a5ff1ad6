// The console progress rule of the core (progress.h): the Python tools (the sequencer, the report)
// print their progress by the same rule as the C++ tools (turntable_calibration_py.progress).
#include "bindings.h"

#include <turntable_calibration_core/progress.h>

namespace py = pybind11;
namespace tc = turntable_calibration;

namespace turntable_calibration_py {

void bind_progress(py::module_& m) {
  py::class_<tc::ProgressThrottle>(m, "ProgressThrottle", R"doc(
When a progress update is printed (progress.h): on a terminal (redrawn in place) at most every
0.2 s; elsewhere the first update of a stage, then at most one per 5 s and only after 10 % more
progress, and the last one (done >= total) always, once.)doc")
      .def(py::init<bool>(), py::arg("terminal"))
      .def("due", &tc::ProgressThrottle::due, py::arg("done"), py::arg("total"), py::arg("seconds"),
           "Whether the update `done` of `total`, `seconds` after the stage began, is printed (remembered when it is).")
      .def_property_readonly("terminal", &tc::ProgressThrottle::terminal)
      .def_readonly_static("TERMINAL_PERIOD_S", &tc::ProgressThrottle::kTerminalPeriodS)
      .def_readonly_static("LOG_PERIOD_S", &tc::ProgressThrottle::kLogPeriodS)
      .def_readonly_static("LOG_STEP", &tc::ProgressThrottle::kLogStep);
}

}  // namespace turntable_calibration_py
