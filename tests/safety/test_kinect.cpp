// The libfreenect path: a synthetic dump written with pbd::scene replays through the real libfreenect
// code path (KinectSource over the asynchronous API) with libfreenect's fakenect library loaded in place
// of the USB one (`fakenect DIR program`: FAKENECT_PATH=DIR, LD_LIBRARY_PATH=<libdir>/fakenect first);
// every frame arrives bit for bit, in order, with its timestamp, and the end of the replay is reported,
// never papered over with invented frames. Without a Kinect the real library reports the device absent.
#include <gtest/gtest.h>

#if PBD_HAVE_FREENECT
#include <pbd/kinect/source.hpp>
#include <pbd/scene/dump.hpp>
#include <pbd/scene/scene.hpp>

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  pclose(p);
  return out;
}

std::uint64_t fnv(const std::vector<std::uint16_t>& d) {
  std::uint64_t h = 1469598103934665603ULL;
  for (std::uint16_t v : d) h = (h ^ v) * 1099511628211ULL;
  return h;
}

}  // namespace

TEST(Kinect, AFakenectDumpReplaysThroughTheRealLibfreenectPath) {
  if (!std::filesystem::exists(PBD_FAKENECT_LIBDIR "/libfreenect.so.0.5"))
    GTEST_SKIP() << "fakenect's library is not installed (apt-get install libfreenect-bin): " PBD_FAKENECT_LIBDIR;
  const std::string dir = (std::filesystem::temp_directory_path() / ("pbd_fakenect_" + std::to_string(getpid()))).string();
  std::filesystem::remove_all(dir);
  pbd::scene::Scene s;
  s.sensor.camera_to_base = pbd::scene::look_at({2.6, 1.8, 2.5}, {-0.3, -0.1, 0.5});
  s.sensor.max_range = 8;
  pbd::scene::Person p;
  p.path = {{2.0, -1.0, 0}, {0.6, 0.4, 0}};
  p.speed = 1.6;
  s.people = {p};
  pbd::scene::Renderer r(s.sensor);
  constexpr int kFrames = 12;
  std::vector<std::string> expected;
  {
    pbd::scene::DumpWriter w(dir);
    for (int k = 0; k < kFrames; ++k) {
      const auto img = r.render(s, k / 30.0, 21, k);
      w.add_depth(img.data(), 1000.0 + k / 30.0, 2000000u * k + 17);
      char line[96];
      std::snprintf(line, sizeof line, "frame %d ts %u hash %016llx", k + 1, 2000000u * k + 17, static_cast<unsigned long long>(fnv(img)));
      expected.push_back(line);
    }
  }
  // Exactly what a user does: fakenect DIR program. Without the script, its two variables.
  const std::string launcher = std::string(PBD_FAKENECT).empty() || !std::filesystem::exists(PBD_FAKENECT)
                                   ? "env FAKENECT_PATH=" + dir + " LD_LIBRARY_PATH=" PBD_FAKENECT_LIBDIR " "
                                   : std::string(PBD_FAKENECT) + " " + dir + " ";
  const std::string out = run(launcher + PBD_KINECT_PROBE " --seconds 10 2>&1");
  std::istringstream in(out);
  std::string line;
  std::vector<std::string> got;
  std::string status;
  while (std::getline(in, line)) {
    if (line.rfind("frame ", 0) == 0) got.push_back(line.substr(0, line.find(" valid")));
    if (line.rfind("status ", 0) == 0) status = line;
  }
  ASSERT_EQ(got.size(), expected.size()) << out;
  for (int k = 0; k < kFrames; ++k) EXPECT_EQ(got[k], expected[k]);
  // The replay's end is a status, and no frame was invented after it.
  EXPECT_EQ(status.rfind("status ended frames 12", 0), 0u) << out;
  std::filesystem::remove_all(dir);
}

TEST(Kinect, APauseInTheRecordingIsReportedAsNoFramesAndStreamingResumes) {
  if (!std::filesystem::exists(PBD_FAKENECT_LIBDIR "/libfreenect.so.0.5"))
    GTEST_SKIP() << "fakenect's library is not installed (apt-get install libfreenect-bin): " PBD_FAKENECT_LIBDIR;
  const std::string dir = (std::filesystem::temp_directory_path() / ("pbd_fakenect_pause_" + std::to_string(getpid()))).string();
  std::filesystem::remove_all(dir);
  pbd::scene::Scene s;
  s.sensor.camera_to_base = pbd::scene::look_at({2.6, 1.8, 2.5}, {-0.3, -0.1, 0.5});
  pbd::scene::Renderer r(s.sensor);
  const auto img = r.render(s, 0, 1, 0);
  {
    pbd::scene::DumpWriter w(dir);
    for (int k = 0; k < 6; ++k) w.add_depth(img.data(), 10.0 + k / 30.0 + (k >= 3 ? 0.5 : 0.0), 1000u * k);   // 0.5 s gap after frame 3
  }
  const std::string out = run("env FAKENECT_PATH=" + dir + " LD_LIBRARY_PATH=" PBD_FAKENECT_LIBDIR " " PBD_KINECT_PROBE " --seconds 10 2>&1");
  EXPECT_NE(out.find("status-change no frames after 3 frames"), std::string::npos) << out;
  EXPECT_NE(out.find("status-change streaming after 4 frames"), std::string::npos) << out;
  EXPECT_NE(out.find("status ended frames 6"), std::string::npos) << out;
  std::filesystem::remove_all(dir);
}

TEST(Kinect, WithoutADeviceTheRealLibraryReportsItAbsentAndDeliversNothing) {
  const std::string out = run("env -u FAKENECT_PATH " PBD_KINECT_PROBE " --seconds 1 2>&1");
  if (out.find("start streaming") != std::string::npos || out.find("start no frames") != std::string::npos)
    GTEST_SKIP() << "a Kinect is connected to this machine: " << out;
  EXPECT_NE(out.find("start device absent"), std::string::npos) << out;
  EXPECT_NE(out.find("status device absent frames 0"), std::string::npos) << out;
  EXPECT_EQ(out.find("frame "), std::string::npos) << out;
  // In process too: the status says why, and no callback runs.
  pbd::kinect::KinectSource src;
  int calls = 0;
  EXPECT_EQ(src.start([&](const pbd::kinect::DepthFrame&) { ++calls; }), pbd::kinect::Status::DeviceAbsent);
  EXPECT_NE(src.status_text().find("device absent"), std::string::npos) << src.status_text();
  src.stop();
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(src.frames(), 0u);
}

TEST(Kinect, BadOptionsThrowNamingTheField) {
  pbd::kinect::SourceOptions o;
  o.frame_timeout = 0;
  try {
    pbd::kinect::KinectSource s(o);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("kinect.frame_timeout"), std::string::npos);
  }
}

#else
TEST(Kinect, AFakenectDumpReplaysThroughTheRealLibfreenectPath) {
  GTEST_SKIP() << "libfreenect is not installed (apt-get install libfreenect-dev libfreenect-bin; tools/setup does it): "
                  "the Kinect source was not built";
}
#endif
