// The exports of a result folder beside calibration.yaml: camchain.yaml (Kalibr pinhole-radtan)
// and residuals.yaml (per image and per corner, for the report). The ROS camera_info files
// (camN.yaml) are written by turntable_calibration's results_io through camera_calibration_parsers.
#pragma once

#include "turntable_calibration_io/observations_file.h"

#include <turntable_calibration_core/calibration.h>

#include <map>
#include <string>

namespace turntable_calibration {

/// Kalibr camchain: camN in result order, T_cn_cnm1 maps points from camera n-1 into camera n.
/// `image_topics` per camera name (absent: /<name>/image_raw).
std::string camchainYaml(const CalibrationResult& result, const std::map<std::string, std::string>& image_topics);

/// residuals.yaml: images [{image, camera, placement, stamp, outer, inner, rms_px, max_px,
/// outlier}], corners [[observation, corner_id, u, v, du, dv, outlier]].
std::string residualsYaml(const PreparedData& data, const CalibrationResult& result);

}  // namespace turntable_calibration
