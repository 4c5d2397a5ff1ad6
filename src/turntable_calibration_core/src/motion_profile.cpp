#include "turntable_calibration_core/motion_profile.h"

#include "turntable_calibration_core/exceptions.h"

#include <cmath>

namespace turntable_calibration {

namespace {
void checkLimits(double vmax, double amax) {
  if (!(vmax > 0.0) || !(amax > 0.0) || !std::isfinite(vmax) || !std::isfinite(amax))
    throw InvalidInput("motion profile: the velocity and acceleration limits must be finite and > 0");
}
}  // namespace

double trapezoidMoveSeconds(double distance, double vmax, double amax) {
  return TrapezoidMove(0.0, 0.0, distance, vmax, amax).duration;
}

TrapezoidMove::TrapezoidMove(double start_, double from_, double to_, double vmax_, double amax_)
    : start(start_), from(from_), to(to_), vmax(vmax_), amax(amax_) {
  checkLimits(vmax, amax);
  const double d = std::abs(to - from);
  if (!(d > 0.0)) return;
  if (d < vmax * vmax / amax) {  // triangular: never reaches vmax
    accel_s = std::sqrt(d / amax);
    cruise_s = 0.0;
    peak_velocity = amax * accel_s;
  } else {
    accel_s = vmax / amax;
    cruise_s = (d - vmax * accel_s) / vmax;
    peak_velocity = vmax;
  }
  duration = 2.0 * accel_s + cruise_s;
}

void TrapezoidMove::state(double t, double* position, double* velocity) const {
  const double s = to >= from ? 1.0 : -1.0;
  const double u = t - start;
  if (duration <= 0.0 || u >= duration) {
    *position = to;
    *velocity = 0.0;
    return;
  }
  if (u <= 0.0) {
    *position = from;
    *velocity = 0.0;
    return;
  }
  double x, v;
  if (u < accel_s) {
    x = 0.5 * amax * u * u;
    v = amax * u;
  } else if (u < accel_s + cruise_s) {
    x = 0.5 * amax * accel_s * accel_s + peak_velocity * (u - accel_s);
    v = peak_velocity;
  } else {
    const double r = duration - u;
    x = std::abs(to - from) - 0.5 * amax * r * r;
    v = amax * r;
  }
  *position = from + s * x;
  *velocity = s * v;
}

void Ringing::at(double u, double* offset, double* rate) const {
  *offset = *rate = 0.0;
  if (!(u > 0.0) || amplitude == 0.0) return;
  const double omega = 2.0 * M_PI * frequency_hz;
  const double e = std::exp(-u / time_constant_s);
  *offset = amplitude * e * std::sin(omega * u);
  *rate = amplitude * e * (omega * std::cos(omega * u) - std::sin(omega * u) / time_constant_s);
}

}  // namespace turntable_calibration
