// pbd::safety — Kinect v1 depth images: units, conversion, intrinsics, noise model.
//
// A depth image is 640x480 uint16, row-major. Two encodings (DepthUnit):
//  - RawDisparity: libfreenect's FREENECT_DEPTH_11BIT (what fakenect replays and kinect/depth carries):
//    z [m] = 1 / (d * -0.0030711016 + 3.3309495161); kNoReading (2047) = no reading. Values at or above
//    kRawDisparityLimit (1084, where the formula's denominator reaches 0) are no reading too.
//  - Millimetres: FREENECT_DEPTH_MM: z [mm]; 0 = no reading.
// Camera frame: optical convention (x right, y down, z forward along the optical axis); z is the depth
// along the optical axis, not the range along the ray.
#pragma once

#include <cstdint>

namespace pbd::safety {

inline constexpr int kDepthWidth = 640;                          ///< [px]
inline constexpr int kDepthHeight = 480;                         ///< [px]
inline constexpr int kDepthPixels = kDepthWidth * kDepthHeight;
inline constexpr std::uint16_t kNoReading = 2047;                ///< raw disparity "no reading" (msg::DEPTH_NO_READING)
inline constexpr std::uint16_t kRawDisparityLimit = 1084;        ///< raw values >= this have no finite depth
inline constexpr double kRawScale = -0.0030711016;               ///< z = 1 / (d * kRawScale + kRawOffset)
inline constexpr double kRawOffset = 3.3309495161;
inline constexpr double kNoiseCoefficient = 1.4e-3;              ///< depth noise sigma ~ 1.4e-3 z^2 [m]

enum class DepthUnit { RawDisparity, Millimetres };

/// Pinhole intrinsics of the depth camera [px]; defaults: the commonly used Kinect v1 calibration.
struct Intrinsics {
  double fx = 594.21;
  double fy = 591.04;
  double cx = 339.5;
  double cy = 242.7;
};

/// Raw 11-bit disparity -> depth [m]; 0 for no reading.
double raw_to_metres(std::uint16_t raw) noexcept;
/// Depth [m] -> the nearest raw disparity; kNoReading when z has no raw code (z <= 0.31 m or not finite).
std::uint16_t metres_to_raw(double z) noexcept;
/// A depth value in `unit` -> metres (0 = no reading).
double to_metres(std::uint16_t value, DepthUnit unit) noexcept;
/// The threshold code for depth z in `unit`: a valid value v has depth < z exactly when v < code_threshold(z)
/// (up to the code's resolution). Clamped to the valid code range.
std::uint16_t code_threshold(double z, DepthUnit unit) noexcept;

/// Kinect depth noise: one standard deviation at depth z [m] (1.4e-3 z^2).
double depth_noise_sigma(double z) noexcept;
/// Depth resolution at z [m]: one raw disparity step (|kRawScale| z^2), or 1 mm in millimetre mode.
double depth_resolution(double z, DepthUnit unit) noexcept;

/// A non-owning view of one depth image (what an adapter hands over from a DepthFrame sample).
struct DepthImageView {
  const std::uint16_t* data = nullptr;   ///< width*height values, row-major
  int width = kDepthWidth;
  int height = kDepthHeight;
  DepthUnit unit = DepthUnit::RawDisparity;
  std::uint64_t seq = 0;                 ///< frame counter (strictly increasing for fresh frames)
  std::int64_t stamp_ns = 0;             ///< when the frame was received [ns, the monitor's clock]
};

}  // namespace pbd::safety
