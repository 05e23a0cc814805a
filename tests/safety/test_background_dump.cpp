// The safety monitor's background learned from a fakenect dump folder of the empty workcell
// (pbd::scene::learn_background_from_dump, the safety_monitor's `background_dump`): a dump written by DumpWriter
// of the workcell without people and without the arm gives a background with which the arm alone never stops
// itself and a person is seen, as with the frames learned after activation; bad dumps are refused naming the file
// (missing folder / INDEX.txt / listed file, wrong resolution, the arm in view, no depth frame, a blank sensor, a
// header too large to allocate), and seeded damaged dumps are refused or read, never a crash. DDS-free.
#include "fixture.hpp"

#include <pbd/scene/background_dump.hpp>
#include <pbd/scene/dump.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace pbd;
using namespace pbd::safety;
using namespace pbd::safety::test;

namespace {

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("pbd_bgdump_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string str(const std::string& sub = "") const { return sub.empty() ? path.string() : (path / sub).string(); }
};

/// The workcell with a table, rendered into a dump: `arm` visible or not, no people.
scene::Scene furnished() {
  scene::Scene s = workcell();
  s.boxes.push_back({{-1.5, 1.8, 0}, {-0.7, 2.6, 0.9}});
  return s;
}

void write_dump(const std::string& dir, scene::Scene s, bool arm, int frames, std::uint64_t seed) {
  s.people.clear();
  s.robot.visible = arm;
  scene::Renderer r(s.sensor);
  scene::DumpWriter w(dir);
  std::vector<std::uint16_t> img(kDepthPixels);
  for (int k = 0; k < frames; ++k) {
    r.render(s, k / 30.0, seed, static_cast<std::uint64_t>(k + 1), img.data());
    w.add_depth(img.data(), 1.0 + k / 30.0, static_cast<std::uint32_t>(k * 333333));
  }
  w.finish();
}

std::string refusal(SafetyMonitor& m, const std::string& dir) {
  try {
    scene::learn_background_from_dump(m, dir);
  } catch (const std::invalid_argument& e) {
    EXPECT_FALSE(m.background_ready()) << "a refused dump left a background";
    return e.what();
  }
  return "";
}

}  // namespace

TEST(BackgroundDump, TheEmptyWorkcellGivesABackgroundTheArmNeverTriggersAndAPersonDoes) {
  TempDir d("good");
  scene::Scene s = furnished();
  write_dump(d.str("empty"), s, false, 10, 3);
  MonitorConfig cfg = monitor_config(s);
  SafetyMonitor m(cfg);
  const scene::BackgroundDumpReport rep = scene::learn_background_from_dump(m, d.str("empty"));
  ASSERT_TRUE(m.background_ready());
  EXPECT_EQ(rep.frames, 10);
  EXPECT_GT(rep.coverage, 0.95);
  EXPECT_LE(rep.max_base_points, 5) << "the floor under the base counted as the base";
  EXPECT_EQ(m.background_arm_fraction(), 0.0);
  {   // a longer dump is read up to max_frames only (bounded memory)
    SafetyMonitor m4(cfg);
    scene::BackgroundDumpOptions o;
    o.max_frames = 4;
    EXPECT_EQ(scene::learn_background_from_dump(m4, d.str("empty"), o).frames, 4);
  }

  // the arm alone, at random poses and moving: never a person
  std::mt19937_64 rng(17);
  scene::Renderer r(s.sensor);
  std::vector<std::uint16_t> img(kDepthPixels);
  double t = 1.0;
  std::uint64_t seq = 0;
  for (int k = 0; k < 12; ++k) {
    s.robot.q = random_pose(rng);
    r.render(s, t, 5, ++seq, img.data());
    DepthImageView v;
    v.data = img.data();
    v.seq = seq;
    v.stamp_ns = ns(t);
    RobotState rs;
    rs.q = s.robot.q;
    rs.stamp_ns = ns(t);
    rs.valid = true;
    const SafetyResult res = m.process(v, rs, ns(t));
    EXPECT_EQ(res.occupied_cells, 0) << "pose " << k << ": " << res.reason_text;
    EXPECT_GT(res.arm_pixels, 100) << "pose " << k << ": the arm was not seen as the arm";
    t += kPeriod;
  }
  // a person next to the arm: seen, at about the true distance
  scene::Person p;
  p.path = {{0.9, 0.3, 0}};
  s.people = {p};
  r.render(s, t, 5, ++seq, img.data());
  DepthImageView v;
  v.data = img.data();
  v.seq = seq;
  v.stamp_ns = ns(t);
  RobotState rs;
  rs.q = s.robot.q;
  rs.stamp_ns = ns(t);
  rs.valid = true;
  const SafetyResult res = m.process(v, rs, ns(t));
  EXPECT_GT(res.occupied_cells, 10) << res.reason_text;
  const double truth = true_distance(s, t, 0);
  EXPECT_LE(res.min_distance - res.sensor_uncertainty, truth + 1e-3) << res.reason_text;
  EXPECT_LT(res.min_distance, truth + 0.15) << res.reason_text;
}

TEST(BackgroundDump, BadDumpsAreRefusedNamingTheFile) {
  TempDir d("bad");
  const scene::Scene s = furnished();
  SafetyMonitor m(monitor_config(s));
  // no folder
  std::string e = refusal(m, d.str("nowhere"));
  EXPECT_NE(e.find(d.str("nowhere") + "/INDEX.txt"), std::string::npos) << e;
  // the arm in view: the first file named
  write_dump(d.str("arm"), s, true, 3, 3);
  e = refusal(m, d.str("arm"));
  EXPECT_NE(e.find("arm/" + scene::depth_file_name(1.0, 0)), std::string::npos) << e;
  EXPECT_NE(e.find("shows the robot"), std::string::npos) << e;
  EXPECT_NE(e.find("--background"), std::string::npos) << e;
  // a listed file missing
  write_dump(d.str("missing"), s, false, 3, 3);
  const std::string second = scene::depth_file_name(1.0 + 1 / 30.0, 333333);
  fs::remove(d.path / "missing" / second);
  e = refusal(m, d.str("missing"));
  EXPECT_NE(e.find("missing/" + second), std::string::npos) << e;
  // the wrong resolution
  {
    scene::DumpWriter w(d.str("small"), 320, 240);
    std::vector<std::uint16_t> img(320 * 240, 700);
    w.add_depth(img.data(), 1.0, 0);
  }
  e = refusal(m, d.str("small"));
  EXPECT_NE(e.find("small/" + scene::depth_file_name(1.0, 0)), std::string::npos) << e;
  EXPECT_NE(e.find("320x240"), std::string::npos) << e;
  EXPECT_NE(e.find("640x480"), std::string::npos) << e;
  // no depth frame
  fs::create_directories(d.path / "none");
  std::ofstream(d.path / "none" / "INDEX.txt") << "a-1.000000-0.ppm\n";
  e = refusal(m, d.str("none"));
  EXPECT_NE(e.find("none/INDEX.txt lists no depth frame"), std::string::npos) << e;
  // a blank (covered) sensor: no readings
  {
    scene::DumpWriter w(d.str("blank"));
    std::vector<std::uint16_t> img(kDepthPixels, safety::kNoReading);
    w.add_depth(img.data(), 1.0, 0);
  }
  e = refusal(m, d.str("blank"));
  EXPECT_NE(e.find("blank"), std::string::npos) << e;
  EXPECT_NE(e.find("0.0 % of the pixels"), std::string::npos) << e;
  // a header too large to allocate
  fs::create_directories(d.path / "huge");
  std::ofstream(d.path / "huge" / "INDEX.txt") << "d-1.000000-0.pgm\n";
  std::ofstream(d.path / "huge" / "d-1.000000-0.pgm") << "P5 100000 100000 65535\n";
  e = refusal(m, d.str("huge"));
  EXPECT_NE(e.find("huge/d-1.000000-0.pgm"), std::string::npos) << e;
  EXPECT_NE(e.find("100000x100000"), std::string::npos) << e;
  // and a good one still learns afterwards
  write_dump(d.str("good"), s, false, 2, 3);
  EXPECT_NO_THROW(scene::learn_background_from_dump(m, d.str("good")));
  EXPECT_TRUE(m.background_ready());
}

// Seeded damage to a one-frame dump (bytes of INDEX.txt and of the file's header and body overwritten, files cut):
// each is learned or refused with std::invalid_argument, never a crash or another exception.
TEST(BackgroundDump, DamagedDumpsAreLearnedOrRefusedNeverACrash) {
  TempDir d("fuzz");
  const scene::Scene s = furnished();
  write_dump(d.str("base"), s, false, 1, 3);
  const std::string frame = scene::depth_file_name(1.0, 0);
  std::ifstream fi(d.path / "base" / frame, std::ios::binary);
  const std::string body((std::istreambuf_iterator<char>(fi)), std::istreambuf_iterator<char>());
  std::ifstream ii(d.path / "base" / "INDEX.txt", std::ios::binary);
  const std::string index((std::istreambuf_iterator<char>(ii)), std::istreambuf_iterator<char>());
  SafetyMonitor m(monitor_config(s));
  std::mt19937_64 rng(2026);
  const int cases = std::getenv("PBD_FUZZ_DUMPS") ? std::atoi(std::getenv("PBD_FUZZ_DUMPS")) : 60;
  int refused = 0, learned = 0;
  for (int k = 0; k < cases; ++k) {
    std::string b = body, ix = index;
    const int kind = static_cast<int>(rng() % 4);
    if (kind == 0) {   // header bytes
      for (int j = 0; j < 3; ++j) b[rng() % 24] = static_cast<char>(rng());
    } else if (kind == 1) {   // cut
      b.resize(rng() % b.size());
    } else if (kind == 2) {   // INDEX.txt
      for (int j = 0; j < 2; ++j) ix[rng() % ix.size()] = static_cast<char>(rng());
    } else {   // body bytes: readings anywhere, 2047 and above, the base region
      for (int j = 0; j < 2000; ++j) b[24 + rng() % (b.size() - 24)] = static_cast<char>(rng());
    }
    const fs::path dir = d.path / ("c" + std::to_string(k));
    fs::create_directories(dir);
    std::ofstream(dir / frame, std::ios::binary) << b;
    std::ofstream(dir / "INDEX.txt", std::ios::binary) << ix;
    try {
      scene::learn_background_from_dump(m, dir.string());
      ++learned;
    } catch (const std::invalid_argument& e) {
      ++refused;
      EXPECT_NE(std::string(e.what()).find(dir.string()), std::string::npos) << e.what();
    }
    fs::remove_all(dir);
  }
  std::printf("%d damaged dumps: %d learned, %d refused naming the folder\n", cases, learned, refused);
  EXPECT_GT(refused, 0);
  EXPECT_GT(learned, 0);
}
