#include "pbd/safety/depth.hpp"

#include <cmath>

namespace pbd::safety {

double raw_to_metres(std::uint16_t raw) noexcept {
  if (raw >= kRawDisparityLimit) return 0;
  const double den = raw * kRawScale + kRawOffset;
  return den > 0 ? 1.0 / den : 0;
}

std::uint16_t metres_to_raw(double z) noexcept {
  if (!(z > 0) || !std::isfinite(z)) return kNoReading;
  const double d = std::round((1.0 / z - kRawOffset) / kRawScale);
  if (d < 0 || d >= kRawDisparityLimit) return kNoReading;
  return static_cast<std::uint16_t>(d);
}

double to_metres(std::uint16_t value, DepthUnit unit) noexcept {
  if (unit == DepthUnit::RawDisparity) return raw_to_metres(value);
  return value == 0 ? 0 : value * 1e-3;
}

std::uint16_t code_threshold(double z, DepthUnit unit) noexcept {
  if (unit == DepthUnit::RawDisparity) {
    if (!(z > 0)) return 0;
    const double d = std::ceil((1.0 / z - kRawOffset) / kRawScale);
    if (d <= 0) return 0;
    if (d >= kRawDisparityLimit) return kRawDisparityLimit;
    return static_cast<std::uint16_t>(d);
  }
  if (!(z > 0)) return 0;
  const double mm = std::ceil(z * 1000.0);
  return mm >= 65535 ? 65535 : static_cast<std::uint16_t>(mm);
}

double depth_noise_sigma(double z) noexcept { return kNoiseCoefficient * z * z; }

double depth_resolution(double z, DepthUnit unit) noexcept {
  return unit == DepthUnit::RawDisparity ? -kRawScale * z * z : 1e-3;
}

}  // namespace pbd::safety
