// A TEST-ONLY continuous sweep of the paper's rig (synthetic_rig.h): each camera's grid swept in
// rows at constant angular speed, serpentine (every other row backwards), on the outer axis (rows
// at several inner angles) and on the inner axis (columns at several outer angles), images at a
// fixed rate. The cameras may have a clock offset δ (camera clock minus turntable clock) and a
// rolling shutter (line delay ℓ per image row). Each image is paired as the pairing at speed pairs
// it (pairing.mode moving): the angles at its stamp's exposure midpoint on the camera clock, i.e.
// θ(t + δ) for an exposure whose row 0 is at turntable time t, with the rates there; its corners
// are the true projections, each at the angles of its own row's exposure, θ(t + v·ℓ).
//
// Angle noise: either independent per image (`angle_noise_rad`, the observation's outer_sigma /
// inner_sigma set to it), or, with `joint_state_rate_hz` > 0, the joint states' encoder noise
// (`angle_noise_rad` per sample at that rate) propagated through the pairing's local fit over
// `window_s` by the pairing itself (exposure_interpolation.h's interpolateExposure, exposures of
// zero length): consecutive images then share most of their samples and their angle errors are
// correlated, as the pairing's are.
#pragma once

#include "synthetic_rig.h"
#include "turntable_calibration_core/exposure_interpolation.h"

#include <random>

namespace turntable_calibration {
namespace testing {

struct SweepOptions {
  double speed = 2.0 * kDeg;          // rad/s
  double half_span = 6.0 * kDeg;      // each row from centre − half_span to centre + half_span
  std::vector<double> offsets = {-4.5 * kDeg, -1.5 * kDeg, 1.5 * kDeg, 4.5 * kDeg};  // the rows' other angle
  bool inner_rows = true;             // also sweep the inner axis (columns)
  double rate_hz = 5.0;               // images per second per camera
  double corner_noise_px = 0.1;
  double angle_noise_rad = 1.0 * kArcsec;
  // > 0: the angle noise is the joint states' (see above), at this rate, fitted over window_s.
  double joint_state_rate_hz = 0.0;
  double window_s = 0.2;
  std::vector<double> time_offset_s;   // per camera (empty: 0)
  std::vector<double> line_delay_us;   // per camera (empty: 0)
};

/// The observations of `rig` along the sweep; `seed` draws the noise.
inline std::vector<Observation> sweepObservations(const SyntheticRig& rig, const SweepOptions& s, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Observation> out;
  std::vector<int> ids(rig.board.numCorners());
  for (int i = 0; i < rig.board.numCorners(); ++i) ids[i] = i;
  double clock = 100.0;  // turntable time of the rows, one after the other
  for (size_t c = 0; c < rig.intrinsics.size(); ++c) {
    const double delta = c < s.time_offset_s.size() ? s.time_offset_s[c] : 0.0;
    const double line = (c < s.line_delay_us.size() ? s.line_delay_us[c] : 0.0) * 1e-6;
    int row_index = 0;
    for (int axis = 0; axis < (s.inner_rows ? 2 : 1); ++axis) {
      for (double off : s.offsets) {
        const double dir = (row_index++ % 2 == 0) ? 1.0 : -1.0;
        const double duration = 2.0 * s.half_span / s.speed;
        // θ(t) along the row: (outer, inner) at turntable time t into the row.
        auto angles = [&](double t) {
          const double along = -dir * s.half_span + dir * s.speed * t;
          return axis == 0 ? Eigen::Vector2d(rig.centres[c].first + along, rig.centres[c].second + off)
                           : Eigen::Vector2d(rig.centres[c].first + off, rig.centres[c].second + along);
        };
        const Eigen::Vector2d rate = axis == 0 ? Eigen::Vector2d(dir * s.speed, 0.0) : Eigen::Vector2d(0.0, dir * s.speed);
        // The joint states of this row (turntable clock), with their noise, for the windowed pairing.
        std::vector<EncoderSample> js;
        if (s.joint_state_rate_hz > 0) {
          for (double t = -1.0; t <= duration + 1.0; t += 1.0 / s.joint_state_rate_hz) {
            EncoderSample e;
            e.t = clock + t;  // the turntable clock: every sample of the sweep its own stamp
            const Eigen::Vector2d a = angles(t);
            e.outer = a[0] + s.angle_noise_rad * g(rng);
            e.inner = a[1] + s.angle_noise_rad * g(rng);
            js.push_back(e);
          }
        }
        InterpolationCriterion crit;
        crit.window = s.window_s;
        crit.encoder_noise = s.angle_noise_rad;
        crit.max_acceleration = 1e3;  // the samples run on past the row's ends at the same speed
        const int n = static_cast<int>(std::floor(duration * s.rate_hz));
        for (int k = 0; k < n; ++k) {
          const double t = (k + 0.5) / s.rate_hz;  // turntable time of row 0's exposure midpoint
          Observation o;
          o.camera = static_cast<int>(c);
          o.placement = 0;
          o.stamp = clock + t + delta;  // camera clock (the midpoint; the offset of the start is immaterial)
          o.image_id = "cam" + std::to_string(c) + "@" + std::to_string(out.size());
          const Eigen::Vector2d paired = angles(t + delta);
          o.outer = paired[0];
          o.inner = paired[1];
          o.outer_rate = rate[0];
          o.inner_rate = rate[1];
          if (s.joint_state_rate_hz > 0) {
            // Paired as the pairing at speed pairs it (exposure_interpolation.h), from the noisy samples.
            const ExposureAngles p = interpolateExposure(crit, js, clock + t + delta, 0.0);
            if (!p.ok) continue;
            o.outer = p.outer;
            o.inner = p.inner;
            o.outer_rate = p.outer_rate;
            o.inner_rate = p.inner_rate;
            o.outer_sigma = p.outer_sigma;
            o.inner_sigma = p.inner_sigma;
            o.angle_sample_stamps = p.sample_times;
            o.angle_sample_weights = p.sample_weights;
            o.angle_sample_sigma = s.angle_noise_rad;
          } else if (s.angle_noise_rad > 0) {
            o.outer += s.angle_noise_rad * g(rng);
            o.inner += s.angle_noise_rad * g(rng);
            o.outer_sigma = o.inner_sigma = s.angle_noise_rad;
          }
          // The true corners, each at the angles of its row's exposure (two fixed-point steps:
          // the row moves by far less than a pixel between them).
          const Eigen::Vector2d a0 = angles(t);
          auto uv = projectBoardCorners(rig.intrinsics[c], rig.T_P_C[c], rig.T_B_W, rig.turntable, a0[0], a0[1],
                                        rig.board, ids);
          if (line != 0.0)
            for (int it = 0; it < 3; ++it)
              for (int q = 0; q < rig.board.numCorners(); ++q) {
                if (!uv[q].allFinite()) continue;
                const Eigen::Vector2d a = angles(t + uv[q].y() * line);
                uv[q] = projectBoardCorners(rig.intrinsics[c], rig.T_P_C[c], rig.T_B_W, rig.turntable, a[0], a[1],
                                            rig.board, {q})[0];
              }
          for (int q = 0; q < rig.board.numCorners(); ++q) {
            if (!uv[q].allFinite() || uv[q].x() < 0 || uv[q].y() < 0 || uv[q].x() > rig.intrinsics[c].width - 1 ||
                uv[q].y() > rig.intrinsics[c].height - 1)
              continue;
            o.corners.push_back(uv[q] + s.corner_noise_px * Eigen::Vector2d(g(rng), g(rng)));
            o.corner_ids.push_back(q);
          }
          if (o.corners.size() >= 4) out.push_back(o);
        }
        clock += duration + 2.0;
      }
    }
  }
  return out;
}

}  // namespace testing
}  // namespace turntable_calibration
