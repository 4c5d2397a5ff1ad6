// The uncertainty predictor (turntable_calibration_prediction: predict, the information model,
// selectGrid, simulate, the verification plan) in-process: the request and answer of the
// predict_uncertainty CLI, run by the same code (answerRequest), without a subprocess or temporary files.
#include "bindings.h"

#include <turntable_calibration_prediction/rig_io.h>

#include <string>

namespace py = pybind11;

namespace turntable_calibration_py {

void bind_prediction(py::module_& m) {
  m.def("predictUncertainty",
        [](const std::string& request) {
          py::gil_scoped_release unlocked;  // a select over thousands of candidates takes seconds
          namespace tp = turntable_calibration_prediction;
          return tp::answerRequest(tp::parseRequestText(request));
        },
        py::arg("request"),
        "Runs a predictor request (JSON or YAML text; schema in turntable_calibration_prediction/README.md: "
        "modes predict, select, simulate, verify) and returns the JSON answer, exactly as `rosrun "
        "turntable_calibration_prediction predict_uncertainty` writes it. A bad request raises InvalidInput "
        "naming the key.");
}

}  // namespace turntable_calibration_py
