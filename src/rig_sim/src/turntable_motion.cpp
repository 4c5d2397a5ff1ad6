#include "rig_sim/turntable_motion.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>

namespace rig_sim {

TurntableMotion::TurntableMotion(double ring_amplitude, double ring_frequency, double ring_tau)
    : ring_amp_(ring_amplitude), ring_frequency_(ring_frequency), tau_(ring_tau) {}

double TurntableMotion::moveTo(double t, double outer, double inner, double vmax_outer, double vmax_inner,
                               double acc) {
  if (!(vmax_outer > 0) || !(vmax_inner > 0) || !(acc > 0))
    throw std::invalid_argument("TurntableMotion::moveTo: the speed limits and the acceleration must be positive");
  if (!moves_.empty() && t < moves_.back().t_start)
    throw std::invalid_argument("TurntableMotion::moveTo: a move starts before the previous one");
  Move m;
  m.t_start = t;
  const double target[2] = {outer, inner}, vmax[2] = {vmax_outer, vmax_inner};
  double longest = 0;
  for (int k = 0; k < 2; ++k) {
    m.axis[k] = turntable_calibration::TrapezoidMove(t, here_[k], target[k], vmax[k], acc);
    longest = std::max(longest, m.axis[k].duration);
    const double d = target[k] - here_[k];
    m.ring_amp[k] = std::abs(d) > 1e-9 ? (d > 0 ? ring_amp_ : -ring_amp_) : 0.0;
    here_[k] = target[k];
  }
  m.t_end = t + longest;
  moves_.push_back(m);
  return m.t_end;
}

void TurntableMotion::state(double t, double q[2], double dq[2]) const {
  q[0] = q[1] = 0;
  dq[0] = dq[1] = 0;
  if (moves_.empty()) return;
  // The last move started at or before t.
  auto it = std::upper_bound(moves_.begin(), moves_.end(), t, [](double x, const Move& m) { return x < m.t_start; });
  if (it == moves_.begin()) {
    q[0] = moves_.front().axis[0].from;
    q[1] = moves_.front().axis[1].from;
    return;
  }
  const Move& m = *std::prev(it);
  for (int k = 0; k < 2; ++k) m.axis[k].state(t, &q[k], &dq[k]);
  // Ringing of this move's and the previous move's ends (older ones have died out).
  for (auto r = std::prev(it);; --r) {
    for (int k = 0; k < 2; ++k) {
      const double u = t - r->axis[k].end();
      if (r->ring_amp[k] == 0.0 || u <= 0 || u > 20 * tau_) continue;
      double offset, rate;
      turntable_calibration::Ringing{r->ring_amp[k], ring_frequency_, tau_}.at(u, &offset, &rate);
      q[k] += offset;
      dq[k] += rate;
    }
    if (r == moves_.begin() || std::prev(it) - r >= 1) break;
  }
}

JointAngles TurntableMotion::at(double t) const {
  double q[2], dq[2];
  state(t, q, dq);
  return {q[0], q[1]};
}

JointPath TurntableMotion::framePath(double t) const {
  return [this, t](double s) { return at(t + s); };
}

}  // namespace rig_sim
