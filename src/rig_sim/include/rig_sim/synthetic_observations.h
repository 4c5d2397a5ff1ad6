// Noisy synthetic observations: the one generator of the suite (DESIGN.md, "One owner per
// concept": the sim world file and synthetic observations live in rig_sim). Used by the sweep
// planner's simulate() and rig_sim's placements_benchmark. (The core's own gtests keep a
// test-only generator: they cannot depend on rig_sim, which depends on the core.)
//
// An observation starts exact: the true projections of the board corners at the TRUE joint
// angles, from whoever holds the truth (the sim world here: exactSimObservation; the planner's
// rig description: turntable_calibration_prediction's exactObservation). The noise is then drawn image after image,
// in the observations' order, from one std::mt19937 seeded by the caller (NoisyObservations): for
// every corner v += corner_px·N(0,1), then u += corner_px·N(0,1); then the reported encoder angles
// outer += encoder_rad·N(0,1), then inner += encoder_rad·N(0,1) (the corners stay those of the
// true angles: the encoders' error is in what they report).
#pragma once

#include "rig_sim/sim_world.h"
#include "turntable_calibration_core/calibration.h"

#include <random>
#include <utility>
#include <vector>

namespace rig_sim {

struct ObservationNoise {
  double corner_px = 0.0;    // 1-sigma of each corner coordinate, px
  double encoder_rad = 0.0;  // 1-sigma of each reported encoder angle, rad
};

/// The noise of a sequence of observations from one seed.
class NoisyObservations {
 public:
  NoisyObservations(const ObservationNoise& noise, unsigned seed) : noise_(noise), rng_(seed) {}
  /// Adds the noise to one exact observation (the order above) and returns it.
  turntable_calibration::Observation operator()(turntable_calibration::Observation exact);
  /// Adds the noise to every observation, in order.
  std::vector<turntable_calibration::Observation> operator()(std::vector<turntable_calibration::Observation> exact);

 private:
  ObservationNoise noise_;
  std::mt19937 rng_;
  std::normal_distribution<double> g_{0.0, 1.0};
};

/// The exact observation of placement `placement` (index into world.placements()) by camera
/// `camera` (index into world.cameras()) at the true joint angles (rad): the corners inside the
/// image (CornerProjection::in_image), ids row·cols + col as the core's BoardSpec numbers them.
/// observation.camera and .placement are the given indices; image_id and stamp are left empty.
turntable_calibration::Observation exactSimObservation(const SimWorld& world, int camera, int placement, double outer,
                                                       double inner);

/// The lattice pose (steps of `step`, rad) nearest the pose that centres the board of placement
/// `placement` in camera `camera` (the core's centredPose, then its nearestLatticePose by angle off
/// the optical axis), as lattice indices (outer / step, inner / step): where the studies' grids
/// around a camera start.
std::pair<int, int> centredLatticeIndices(const SimWorld& world, int camera, int placement, double step);

}  // namespace rig_sim
