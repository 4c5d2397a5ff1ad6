// predict_uncertainty REQUEST.json [ANSWER.json]
//
// Reads a request (JSON or YAML; README.md has the schema) and writes the answer as JSON to
// ANSWER.json or stdout. Modes: predict (the 1-sigma a grid would give), select (the grid that
// reaches a target with the fewest poses, or the best within a budget), simulate (noisy sweeps
// against a truth). Exit codes: 0 done, 2 bad request, 1 other failure.
#include "sweep_planner/rig_io.h"

#include "turntable_calibration_core/exceptions.h"

#include <fstream>
#include <iostream>

int main(int argc, char** argv) {
  using namespace sweep_planner;
  if (argc < 2 || argc > 3 || std::string(argv[1]) == "--help") {
    std::cerr << "usage: predict_uncertainty REQUEST.json [ANSWER.json]\n";
    return 2;
  }
  std::string out;
  try {
    out = answerRequest(loadRequest(argv[1]));  // the same code as the Python binding's
  } catch (const turntable_calibration::InvalidInput& e) {
    std::cerr << "predict_uncertainty: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "predict_uncertainty: " << e.what() << "\n";
    return 1;
  }
  if (argc == 3) {
    const std::string tmp = std::string(argv[2]) + ".tmp";
    {
      std::ofstream f(tmp);
      f << out << "\n";
      if (!f) {
        std::cerr << "predict_uncertainty: cannot write " << argv[2] << "\n";
        return 1;
      }
    }
    std::rename(tmp.c_str(), argv[2]);
  } else {
    std::cout << out << std::endl;
  }
  return 0;
}
