// The standstill definition of the core (standstill.h): the turntable driver's settle criterion
// (Python) judges its recent samples with the same code that pairs images with angles.
#include "bindings.h"

#include <turntable_calibration_core/standstill.h>

#include <pybind11/stl.h>

#include <array>
#include <vector>

namespace py = pybind11;
namespace tc = turntable_calibration;

namespace turntable_calibration_py {

namespace {
std::vector<tc::EncoderSample> toSamples(const std::vector<std::array<double, 5>>& rows) {
  std::vector<tc::EncoderSample> out;
  out.reserve(rows.size());
  for (const auto& r : rows) out.push_back({r[0], r[1], r[2], r[3], r[4]});
  return out;
}
}  // namespace

void bind_standstill(py::module_& m) {
  using C = tc::StandstillCriterion;
  py::class_<C>(m, "StandstillCriterion", R"doc(
"The turntable stands still at an exposure" (core standstill.h). The evidence window of an exposure
starting at t and lasting e s is [t - before, t + e]; per axis the angle range over it must not exceed
noise_sigmas * encoder_noise + max_velocity * |window|; the reported velocity refuses only when fewer
than min_samples samples are in the window. Units: s, rad, rad/s.)doc")
      .def(py::init<>())
      .def_readwrite("before", &C::before)
      .def_readwrite("encoder_noise", &C::encoder_noise)
      .def_readwrite("noise_sigmas", &C::noise_sigmas)
      .def_readwrite("max_velocity", &C::max_velocity)
      .def_readwrite("min_samples", &C::min_samples)
      .def("threshold", &C::threshold, py::arg("duration"),
           "largest per-axis angle range (rad) over a window of `duration` s that still means standstill")
      .def("validate", &C::validate, "raises InvalidInput naming a bad parameter");

  py::enum_<tc::StandstillEvidence>(m, "StandstillEvidence")
      .value("none", tc::StandstillEvidence::kNone)
      .value("angles", tc::StandstillEvidence::kAngles)
      .value("velocity", tc::StandstillEvidence::kVelocity);

  using V = tc::StandstillVerdict;
  py::class_<V>(m, "StandstillVerdict")
      .def_readonly("still", &V::still)
      .def_readonly("refused_by", &V::refused_by)
      .def_readonly("window_start", &V::window_start)
      .def_readonly("window_end", &V::window_end)
      .def_readonly("samples", &V::samples)
      .def_readonly("spread", &V::spread)
      .def_readonly("threshold", &V::threshold)
      .def_readonly("velocity", &V::velocity)
      .def_readonly("outer", &V::outer)
      .def_readonly("inner", &V::inner)
      .def_readonly("outer_sigma", &V::outer_sigma)
      .def_readonly("inner_sigma", &V::inner_sigma)
      .def_readonly("reason", &V::reason);

  m.def("judgeStandstill",
        [](const C& c, const std::vector<std::array<double, 5>>& samples, double t, double exposure) {
          return tc::judgeStandstill(c, toSamples(samples), t, exposure);
        },
        py::arg("criterion"), py::arg("samples"), py::arg("t"), py::arg("exposure") = 0.0,
        "Judges the exposure [t, t + exposure] from time-ordered samples (t, outer, inner, v_outer, v_inner).");
}

}  // namespace turntable_calibration_py
