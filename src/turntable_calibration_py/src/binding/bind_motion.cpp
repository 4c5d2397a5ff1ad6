// The turntable's motion model of the core (motion_profile.h): the move time of the planners and the
// ringing of the simulated driver are the C++ tools' (make_sim_bag) own.
#include "bindings.h"

#include <turntable_calibration_core/motion_profile.h>

#include <utility>

namespace py = pybind11;
namespace tc = turntable_calibration;

namespace turntable_calibration_py {

void bind_motion(py::module_& m) {
  m.def("trapezoidMoveSeconds", &tc::trapezoidMoveSeconds, py::arg("distance"), py::arg("vmax"), py::arg("amax"),
        "Duration (s) of a rest-to-rest trapezoidal move over |distance| (triangular when shorter than "
        "vmax**2 / amax), any unit of angle. InvalidInput unless vmax, amax > 0.");
  m.def(
      "ringing",
      [](double u, double amplitude, double frequency_hz, double time_constant_s) {
        double offset, rate;
        tc::Ringing{amplitude, frequency_hz, time_constant_s}.at(u, &offset, &rate);
        return std::make_pair(offset, rate);
      },
      py::arg("u"), py::arg("amplitude"), py::arg("frequency_hz"), py::arg("time_constant_s"),
      "(offset, rate) of the damped ringing amplitude*exp(-u/tau)*sin(2*pi*f*u), u seconds after a move's "
      "end (0, 0 for u <= 0).");
}

}  // namespace turntable_calibration_py
