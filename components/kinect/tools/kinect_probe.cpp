// pbd_kinect_probe — runs a KinectSource and prints one line per frame and the final status; the
// fakenect replay test runs it under `fakenect DIR pbd_kinect_probe ...` (the real libfreenect code path
// with fakenect's library loaded in place of the USB one).
//   pbd_kinect_probe [--seconds S] [--max-frames N]
#include <pbd/kinect/source.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

int main(int argc, char** argv) {
  double seconds = 5;
  unsigned long max_frames = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--seconds")) seconds = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--max-frames")) max_frames = std::strtoul(argv[i + 1], nullptr, 10);
  }
  pbd::kinect::KinectSource src;
  const auto st = src.start([&](const pbd::kinect::DepthFrame& f) {
    std::uint64_t h = 1469598103934665603ULL;   // FNV-1a of the values
    int valid = 0;
    for (int i = 0; i < f.width * f.height; ++i) {
      h = (h ^ f.depth[i]) * 1099511628211ULL;
      if (f.depth[i] < 2047) ++valid;
    }
    std::printf("frame %llu ts %u hash %016llx valid %d stamp %lld\n", static_cast<unsigned long long>(f.seq), f.device_timestamp,
                static_cast<unsigned long long>(h), valid, static_cast<long long>(f.stamp_ns));
    std::fflush(stdout);
  });
  std::printf("start %s\n", pbd::kinect::status_name(st));
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  auto shown = st;
  while (std::chrono::steady_clock::now() < end) {
    const auto s = src.status();
    if (s != shown) {
      std::printf("status-change %s after %llu frames\n", pbd::kinect::status_name(s), static_cast<unsigned long long>(src.frames()));
      std::fflush(stdout);
      shown = s;
    }
    if (s == pbd::kinect::Status::Ended || s == pbd::kinect::Status::DeviceAbsent) break;
    if (max_frames && src.frames() >= max_frames) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto s = src.status();
  std::printf("status %s frames %llu: %s\n", pbd::kinect::status_name(s), static_cast<unsigned long long>(src.frames()),
              src.status_text().c_str());
  src.stop();
  return 0;
}
