// Synthetic scenes: geometry of the rendered depth, determinism per seed, noise and invalid pixels as the
// facts page describes them, people walking at known speeds, and the fakenect dump format.
#include <pbd/scene/dump.hpp>
#include <pbd/scene/scene.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <unistd.h>

using namespace pbd;
using namespace pbd::scene;

namespace {

Scene simple() {
  Scene s;
  s.room.min = {-3, -3, 0};
  s.room.max = {3, 3, 3};
  s.sensor.camera_to_base = look_at({2.6, 1.8, 2.5}, {-0.3, -0.1, 0.5});
  s.sensor.max_range = 8;
  return s;
}

std::string temp_dir(const std::string& name) {
  const std::string d = (std::filesystem::temp_directory_path() / ("pbd_scene_" + name + "_" + std::to_string(getpid()))).string();
  std::filesystem::remove_all(d);
  return d;
}

}  // namespace

TEST(Scene, TheFloorSeenByANoiseFreeCameraIsWhereGeometrySaysItIs) {
  Scene s;
  s.room.min = {-4, -4, 0};
  s.room.max = {4, 4, 3};
  s.robot.visible = false;
  s.sensor.camera_to_base = look_at({0, 0, 2}, {0, 0.001, 0});   // looking straight down from 2 m
  s.sensor.noise_coefficient = 0;
  s.sensor.dropout = 0;
  Renderer r(s.sensor);
  std::vector<std::uint16_t> raw(safety::kDepthPixels);
  std::vector<float> z(safety::kDepthPixels);
  r.render(s, 0, 1, 0, raw.data(), z.data());
  for (int i = 0; i < safety::kDepthPixels; i += 997) {
    ASSERT_NEAR(z[i], 2.0, 1e-3);   // depth along the optical axis, not the range (axis tilted 0.5 mrad)
    ASSERT_NEAR(raw[i], safety::metres_to_raw(2.0), 1);
  }
}

TEST(Scene, APersonAtAKnownDistanceAppearsAtThatDepth) {
  Scene s = simple();
  s.robot.visible = false;
  s.sensor.camera_to_base = look_at({2.5, 0, 1.2}, {0, 0, 1.2});   // horizontal, looking along -x
  s.sensor.noise_coefficient = 0;
  s.sensor.dropout = 0;
  Person p;
  p.path = {{0.5, 0, 0}};
  s.people = {p};
  Renderer r(s.sensor);
  std::vector<std::uint16_t> raw(safety::kDepthPixels);
  std::vector<float> z(safety::kDepthPixels);
  r.render(s, 0, 1, 0, raw.data(), z.data());
  // The torso's front at the image centre row: camera x 2.5, torso axis x 0.5, radius 0.16.
  const int u = static_cast<int>(std::lround(s.sensor.intrinsics.cx)), v = static_cast<int>(std::lround(s.sensor.intrinsics.cy));
  EXPECT_NEAR(z[v * 640 + u], 2.0 - 0.16, 2e-3);
}

TEST(Scene, FramesAreDeterministicPerSeedAndNoiseHasTheFactsPageSigma) {
  Scene s = simple();
  s.sensor.camera_to_base = look_at({0, 0, 2.5}, {0, 0.001, 0});
  s.robot.visible = false;
  s.sensor.dropout = 0;
  s.sensor.shadows = false;
  Renderer r(s.sensor);
  const auto a = r.render(s, 0, 42, 7), b = r.render(s, 0, 42, 7), c = r.render(s, 0, 43, 7), d = r.render(s, 0, 42, 8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_NE(a, d);
  // The floor at 2.5 m: sigma = 1.4e-3 * 2.5^2 = 8.75 mm (quantization of ~19 mm per raw step adds ~5.5 mm rms).
  double sum = 0, sq = 0;
  int n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double z = safety::raw_to_metres(a[i]);
    if (z <= 0) continue;
    sum += z - 2.5;
    sq += (z - 2.5) * (z - 2.5);
    ++n;
  }
  const double mean = sum / n, rms = std::sqrt(sq / n - mean * mean);
  const double step = 0.0030711016 * 2.5 * 2.5;
  const double expected = std::sqrt(std::pow(1.4e-3 * 2.5 * 2.5, 2) + step * step / 12);
  EXPECT_NEAR(rms, expected, 0.15 * expected);
  EXPECT_NEAR(mean, 0, 3e-3);
}

TEST(Scene, InvalidPixelsComeFromRangeShadowsAndDropouts) {
  Scene s = simple();
  s.robot.visible = false;
  s.sensor.camera_to_base = look_at({2.5, 0, 1.2}, {0, 0, 1.2});
  s.sensor.noise_coefficient = 0;
  s.sensor.dropout = 0;
  Person p;
  p.path = {{0.5, 0, 0}};
  s.people = {p};
  Renderer r(s.sensor);
  std::vector<std::uint16_t> raw(safety::kDepthPixels);
  std::vector<float> z(safety::kDepthPixels);
  r.render(s, 0, 1, 0, raw.data(), z.data());
  // Projector shadow: just left of the torso's left silhouette edge, about fx b (1/zn - 1/zf) px wide.
  const int v = 243;
  int edge = -1;
  for (int u = 1; u < 640; ++u)
    if (z[v * 640 + u] < 2.5f && z[v * 640 + u - 1] > 4.0f) {
      edge = u;
      break;
    }
  ASSERT_GT(edge, 10);
  const double zn = z[v * 640 + edge], zf = z[v * 640 + edge - 3];
  const int width = static_cast<int>(std::ceil(594.21 * 0.075 * (1 / zn - 1 / zf)));
  for (int k = 1; k <= width - 1; ++k) EXPECT_EQ(raw[v * 640 + edge - k], safety::kNoReading) << k;
  EXPECT_NE(raw[v * 640 + edge - width - 2], safety::kNoReading);
  EXPECT_NE(raw[v * 640 + edge], safety::kNoReading);
  // Out of range: nearer than 0.5 m.
  Person close;
  close.path = {{2.1, 0, 0}};
  s.people = {close};
  r.render(s, 0, 1, 0, raw.data(), z.data());
  EXPECT_EQ(raw[242 * 640 + 340], safety::kNoReading);
  // Dropouts at the configured rate.
  s.people.clear();
  s.sensor.dropout = 0.01;
  Renderer r2(s.sensor);
  const auto img = r2.render(s, 0, 5, 0);
  int invalid = 0, in_range = 0;
  r2.render(s, 0, 5, 0, raw.data(), z.data());
  for (int i = 0; i < safety::kDepthPixels; ++i)
    if (z[i] >= 0.5f && z[i] <= 8.0f) {
      ++in_range;
      if (img[i] == safety::kNoReading) ++invalid;
    }
  EXPECT_NEAR(static_cast<double>(invalid) / in_range, 0.01, 0.002);
}

TEST(Scene, PeopleWalkTheirPathsAtTheirSpeed) {
  Person p;
  p.path = {{0, 0, 0}, {3, 0, 0}, {3, 4, 0}};
  p.speed = 1.6;
  p.start_time = 1.0;
  EXPECT_EQ(person_position(p, 0.5), (ur::Vec3{0, 0, 0}));
  const ur::Vec3 a = person_position(p, 2.0);
  EXPECT_NEAR(a[0], 1.6, 1e-12);
  const ur::Vec3 b = person_position(p, 1.0 + 4.0 / 1.6);
  EXPECT_NEAR(b[0], 3.0, 1e-12);
  EXPECT_NEAR(b[1], 1.0, 1e-12);
  EXPECT_EQ(person_position(p, 100), (ur::Vec3{3, 4, 0}));
  const ur::Vec3 v = person_velocity(p, 3.0);
  EXPECT_NEAR(std::hypot(v[0], v[1]), 1.6, 1e-12);
  const auto parts = person_capsules(p, 2.0);
  double top = 0;
  for (const auto& c : parts) top = std::max({top, c.a[2] + c.radius, c.b[2] + c.radius});
  EXPECT_NEAR(top, 1.73, 0.02);
  p.reaching = true;
  p.reach_target = {1.6, -2.0, 1.4};
  const auto reach = person_capsules(p, 2.0);
  EXPECT_LT(reach[5].b[1], parts[5].b[1] - 0.3);   // the right hand moved toward the target
}

TEST(Dump, WritesTheFakenectFormatAndReadsItBack) {
  const std::string dir = temp_dir("dump");
  Scene s = simple();
  Person p;
  p.path = {{2.0, -1.0, 0}, {0.5, 0.5, 0}};
  s.people = {p};
  Renderer r(s.sensor);
  std::vector<std::vector<std::uint16_t>> frames;
  {
    DumpWriter w(dir);
    for (int k = 0; k < 3; ++k) {
      frames.push_back(r.render(s, k / 30.0, 11, k));
      const std::string name = w.add_depth(frames.back().data(), 1000.0 + k / 30.0, 2000000u * k);
      EXPECT_EQ(name, depth_file_name(1000.0 + k / 30.0, 2000000u * k));
    }
  }
  // Exact bytes: header, then little-endian uint16.
  std::ifstream idx(dir + "/INDEX.txt");
  std::string first;
  std::getline(idx, first);
  EXPECT_EQ(first, "d-1000.000000-0.pgm");
  std::ifstream f(dir + "/" + first, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string header = "P5 640 480 65535\n";
  ASSERT_EQ(bytes.size(), header.size() + 640 * 480 * 2);
  EXPECT_EQ(bytes.substr(0, header.size()), header);
  const std::size_t i = 1234;
  EXPECT_EQ(static_cast<unsigned char>(bytes[header.size() + 2 * i]), frames[0][i] & 0xFF);
  EXPECT_EQ(static_cast<unsigned char>(bytes[header.size() + 2 * i + 1]), frames[0][i] >> 8);
  // fakenect parses names with "%c-%lf-%u-%*s".
  char type = 0;
  double wall = 0;
  unsigned ts = 0;
  ASSERT_EQ(std::sscanf("d-1000.066667-4000000.pgm", "%c-%lf-%u-%*s", &type, &wall, &ts), 3);
  EXPECT_EQ(type, 'd');
  EXPECT_EQ(ts, 4000000u);
  const auto back = read_fakenect_dump(dir);
  ASSERT_EQ(back.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(back[k].depth, frames[k]);
    EXPECT_EQ(back[k].timestamp, 2000000u * k);
    EXPECT_NEAR(back[k].walltime, 1000.0 + k / 30.0, 1e-6);
  }
  // Corrupt header and short data are reported with the file.
  {
    std::ofstream bad(dir + "/" + first, std::ios::binary | std::ios::trunc);
    bad << "P5 640 480 255\n";
  }
  try {
    read_fakenect_dump(dir);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(first), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_fakenect_dump(dir + "/missing"), std::runtime_error);
  std::filesystem::remove_all(dir);
}
