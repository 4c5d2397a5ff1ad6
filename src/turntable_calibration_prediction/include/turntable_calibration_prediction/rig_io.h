// The JSON (or YAML) request of predict_uncertainty and its JSON answer (README.md: schema).
#pragma once

#include "turntable_calibration_prediction/predictor.h"

#include <yaml-cpp/yaml.h>

#include <string>

namespace turntable_calibration_prediction {

struct Request {
  std::string mode = "predict";   // predict | select | simulate | verify
  std::string method = "core";    // predict: core | information | both
  RigDescription rig;             // the nominal rig (simulate: the truth)
  std::vector<PlannedPose> poses; // the grid (select: the candidates)
  SelectionRequest select;
  bool verify = true;             // select: re-predict the chosen grid with the core
  SimulationRequest simulation;
  VerificationPlanRequest verification;  // verify: the re-verification plan (poses: the candidates)
};

/// Parses a request; throws turntable_calibration::InvalidInput naming the key.
Request parseRequest(const YAML::Node& doc);
Request loadRequest(const std::string& path);
/// Parses a request from JSON or YAML text (`source` names it in error messages).
Request parseRequestText(const std::string& text, const std::string& source = "request");

/// Runs a request (predict, select or simulate) and returns its JSON answer: the one entry point of
/// the predict_uncertainty CLI and of the Python binding (turntable_calibration_py.predictUncertainty).
/// Throws turntable_calibration::InvalidInput for a bad request, other core errors otherwise.
std::string answerRequest(const Request& q);

std::string toJson(const Prediction& p, const RigDescription& rig);
std::string toJson(const Selection& s, const InformationModel& m, const std::vector<PlannedPose>& candidates,
                    const RigDescription& rig, const Prediction* verified);
std::string toJson(const std::vector<SimulationRun>& runs, const RigDescription& rig);
std::string toJson(const VerificationPlan& v);

}  // namespace turntable_calibration_prediction
