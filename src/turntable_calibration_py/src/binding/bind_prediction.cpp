// The uncertainty predictor (sweep_planner: predict, the information model, selectGrid, simulate)
// in-process: the request and answer of the predict_uncertainty CLI, run by the same code
// (sweep_planner::answerRequest), without a subprocess or temporary files.
#include "bindings.h"

#include <sweep_planner/rig_io.h>

#include <string>

namespace py = pybind11;

namespace turntable_calibration_py {

void bind_prediction(py::module_& m) {
  m.def("predictUncertainty",
        [](const std::string& request) {
          py::gil_scoped_release unlocked;  // a select over thousands of candidates takes seconds
          return sweep_planner::answerRequest(sweep_planner::parseRequestText(request));
        },
        py::arg("request"),
        "Runs a predictor request (JSON or YAML text; schema in sweep_planner/README.md: modes predict, "
        "select, simulate) and returns the JSON answer, exactly as `rosrun sweep_planner "
        "predict_uncertainty` writes it. A bad request raises InvalidInput naming the key.");
}

}  // namespace turntable_calibration_py
