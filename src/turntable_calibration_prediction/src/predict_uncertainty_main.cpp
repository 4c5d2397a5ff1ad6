// predict_uncertainty REQUEST.json [ANSWER.json]
//
// Reads a request (JSON or YAML; README.md has the schema) and writes the answer as JSON to
// ANSWER.json or stdout. Modes: predict (the 1-sigma a grid would give), select (the grid that
// reaches a target with the fewest poses, or the best within a budget), simulate (noisy sweeps
// against a truth). Exit codes: 0 done, 2 bad request, 1 other failure.
#include "turntable_calibration_prediction/rig_io.h"

#include "turntable_calibration_core/exceptions.h"

#include <turntable_calibration_core/command_line.h>

#include <boost/program_options.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>

int main(int argc, char** argv) {
  using namespace turntable_calibration_prediction;
  namespace po = boost::program_options;
  std::string request_path, answer_path;
  po::options_description opts(
      "usage: predict_uncertainty REQUEST.json [ANSWER.json]\n"
      "Answers a request (JSON or YAML; README.md has the schema) as JSON in ANSWER.json or on stdout.\n"
      "Modes: predict, select, simulate. Exit codes: 0 done, 2 bad request or arguments, 1 other failure.\n\noptions");
  opts.add_options()
      ("request", po::value<std::string>(&request_path), "the request file (also the first positional argument)")
      ("answer", po::value<std::string>(&answer_path), "where the answer goes (also the second; default: stdout)")
      ("help,h", "this help");
  po::positional_options_description pos;
  pos.add("request", 1).add("answer", 1);
  turntable_calibration::parseCommandLine("predict_uncertainty", opts, argc, argv, &pos);
  if (request_path.empty()) {
    std::cerr << "predict_uncertainty: a request file is required\n" << opts << "\n";
    return 2;
  }
  std::string out;
  try {
    out = answerRequest(loadRequest(request_path));  // the same code as the Python binding's
  } catch (const turntable_calibration::InvalidInput& e) {
    std::cerr << "predict_uncertainty: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "predict_uncertainty: " << e.what() << "\n";
    return 1;
  }
  if (!answer_path.empty()) {
    const std::string tmp = answer_path + ".tmp";
    {
      std::ofstream f(tmp);
      f << out << "\n";
      if (!f) {
        std::cerr << "predict_uncertainty: cannot write " << answer_path << "\n";
        return 1;
      }
    }
    std::rename(tmp.c_str(), answer_path.c_str());
  } else {
    std::cout << out << std::endl;
  }
  return 0;
}
