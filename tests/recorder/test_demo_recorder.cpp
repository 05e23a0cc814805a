// Tests of pbd::recorder::DemoRecorder: manual, teach-button and motion segmentation, every refusal by index with
// its reason, dataset files in the project's CSV format (read back with pbd::seds), discard, save, restart.
#include "pbd/recorder/demo_recorder.hpp"

#include <pbd/seds/io.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>
#include <vector>

using namespace pbd::recorder;
namespace fs = std::filesystem;

namespace {

// Folders made by the tests, removed when the executable ends.
struct Cleanup {
  std::vector<fs::path> dirs;
  ~Cleanup() {
    std::error_code ec;
    for (const fs::path& d : dirs) fs::remove_all(d, ec);
  }
};
Cleanup& cleanup() {
  static Cleanup c;
  return c;
}

fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("pbd_recorder_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  cleanup().dirs.push_back(p);
  return p;
}

// A simulated teacher at 500 Hz: still, minimum-jerk moves between points, still again.
struct Teacher {
  double t = 100.0;                       // controller clock [s]
  double dt = 0.002;
  std::array<double, 3> p{0.4, -0.2, 0.3};
  bool freedrive = true;
  uint32_t bits = 0;
  double noise = 1e-5;                    // position noise σ [m]
  std::mt19937 rng{7};

  StateSample sample() {
    std::normal_distribution<double> n(0.0, noise);
    StateSample s;
    s.time_s = t;
    s.stamp_ns = static_cast<int64_t>(t * 1e9) + 1'700'000'000'000'000'000LL;
    for (int i = 0; i < 3; ++i) s.tcp_pose[i] = p[i] + (noise > 0 ? n(rng) : 0.0);
    s.tcp_pose[3] = 0.0;
    s.tcp_pose[4] = 3.1;
    s.tcp_pose[5] = 0.1 * p[0];
    for (int i = 0; i < 6; ++i) s.q[i] = 0.1 * i + p[i % 3];
    s.freedrive = freedrive;
    s.robot_status_bits = bits;
    return s;
  }
  template <class F>
  void still(double seconds, F&& feed) {
    const int n = static_cast<int>(std::lround(seconds / dt));
    for (int k = 0; k < n; ++k) {
      feed(sample());
      t += dt;
    }
  }
  template <class F>
  void move(const std::array<double, 3>& to, double seconds, F&& feed) {
    const std::array<double, 3> from = p;
    const int n = static_cast<int>(std::lround(seconds / dt));
    for (int k = 1; k <= n; ++k) {
      const double s = static_cast<double>(k) / n;
      const double h = s * s * s * (10 - 15 * s + 6 * s * s);
      for (int i = 0; i < 3; ++i) p[i] = from[i] + h * (to[i] - from[i]);
      feed(sample());
      t += dt;
    }
  }
};

RecorderConfig base_config(const fs::path& dir) {
  RecorderConfig c;
  c.dataset = "angle";
  c.robot_id = "ur10";
  c.dataset_dir = dir.string();
  return c;
}

}  // namespace

TEST(Recorder, ManualTakeIsSavedInTheProjectCsvFormatAndReadsBack) {
  const fs::path dir = temp_dir("manual");
  DemoRecorder rec(base_config(dir));
  Teacher teacher;
  teacher.noise = 0;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  std::vector<StateSample> fed;
  auto feed_keep = [&](const StateSample& s) {
    if (rec.recording()) fed.push_back(s);
    rec.feed(s);
  };
  teacher.still(0.2, feed);
  ASSERT_TRUE(rec.control({Action::Start, "", -1}).ok);
  EXPECT_TRUE(rec.recording());
  EXPECT_EQ(rec.current_index(), 0);
  teacher.move({0.6, 0.0, 0.2}, 1.0, feed_keep);
  const ControlResult stop = rec.control({Action::Stop, "", -1});
  ASSERT_TRUE(stop.ok) << stop.message;
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  const Outcome& o = out[0];
  EXPECT_EQ(o.kind, OutcomeKind::Saved) << o.detail;
  EXPECT_EQ(o.index, 0);
  EXPECT_EQ(o.dataset, "angle");
  EXPECT_TRUE(o.write_error.empty()) << o.write_error;
  ASSERT_EQ(o.demo.length(), fed.size());
  EXPECT_EQ(o.demo.robot_id, "ur10");
  EXPECT_EQ(o.demo.start_stamp_ns, fed.front().stamp_ns);
  EXPECT_EQ(o.demo.time_s.front(), 0.0);
  EXPECT_NEAR(o.demo.time_s.back(), fed.back().time_s - fed.front().time_s, 1e-12);
  ASSERT_EQ(o.files.size(), 3u);

  // the positions file is a dataset folder `pbd train` reads as is; every double comes back bit for bit
  const pbd::seds::DemoSet pos = pbd::seds::read_folder((dir / "angle").string());
  ASSERT_EQ(pos.demos.size(), 1u);
  ASSERT_EQ(pos.dim(), 3);
  ASSERT_EQ(pos.demos[0].pos.cols(), static_cast<Eigen::Index>(fed.size()));
  for (size_t j = 0; j < fed.size(); j += 97)
    for (int i = 0; i < 3; ++i) EXPECT_EQ(pos.demos[0].pos(i, static_cast<Eigen::Index>(j)), fed[j].tcp_pose[i]);
  EXPECT_EQ(pos.demos[0].t, o.demo.time_s);
  const pbd::seds::DemoSet q = pbd::seds::read_csv((dir / "angle" / "joints" / "demo_0000.csv").string());
  ASSERT_EQ(q.dim(), 6);
  EXPECT_EQ(q.demos[0].pos(5, 10), fed[10].q[5]);
  const pbd::seds::DemoSet r = pbd::seds::read_csv((dir / "angle" / "orientation" / "demo_0000.csv").string());
  ASSERT_EQ(r.dim(), 3);
  EXPECT_EQ(r.demos[0].pos(2, 20), fed[20].tcp_pose[5]);

  // the next take gets the next index
  ASSERT_TRUE(rec.control({Action::Start, "", -1}).ok);
  EXPECT_EQ(rec.current_index(), 1);
}

TEST(Recorder, RefusesTooShortByIndexAndReusesTheIndex) {
  const fs::path dir = temp_dir("short");
  DemoRecorder rec(base_config(dir));
  Teacher teacher;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  ASSERT_TRUE(rec.control({Action::Start, "", -1}).ok);
  teacher.still(0.01, feed);   // 5 samples
  rec.control({Action::Stop, "", -1});
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, OutcomeKind::Refused);
  EXPECT_EQ(out[0].reason, Refusal::TooShort);
  EXPECT_EQ(out[0].index, 0);
  EXPECT_NE(out[0].detail.find("demo 0 of angle refused: too short"), std::string::npos) << out[0].detail;
  EXPECT_NE(out[0].detail.find("min_samples 10"), std::string::npos) << out[0].detail;
  EXPECT_FALSE(fs::exists(dir / "angle" / "demo_0000.csv"));
  // 100 samples but 0.2 s < min_duration_s
  ASSERT_TRUE(rec.control({Action::Start, "", -1}).ok);
  EXPECT_EQ(rec.current_index(), 0);
  teacher.still(0.2, feed);
  rec.control({Action::Stop, "", -1});
  out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].reason, Refusal::TooShort);
  EXPECT_NE(out[0].detail.find("min_duration_s 0.5"), std::string::npos) << out[0].detail;
}

TEST(Recorder, RefusesAGapInTheStateStream) {
  DemoRecorder rec(base_config(temp_dir("gap")));
  Teacher teacher;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  rec.control({Action::Start, "", -1});
  teacher.move({0.5, 0.0, 0.3}, 0.5, feed);   // 250 samples
  teacher.t += 0.1;                           // 50 samples lost
  teacher.move({0.6, 0.1, 0.3}, 0.5, feed);
  rec.control({Action::Stop, "", -1});
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].reason, Refusal::Gap) << out[0].detail;
  EXPECT_NE(out[0].detail.find("before sample 250"), std::string::npos) << out[0].detail;
  EXPECT_NE(out[0].detail.find("0.102 s > max_gap_s 0.05"), std::string::npos) << out[0].detail;
}

TEST(Recorder, RefusesSamplesOutsideFreedriveUnlessAllowed) {
  for (bool allow : {false, true}) {
    RecorderConfig c = base_config(temp_dir(allow ? "fd1" : "fd0"));
    c.allow_outside_freedrive = allow;
    DemoRecorder rec(c);
    Teacher teacher;
    auto feed = [&](const StateSample& s) { rec.feed(s); };
    rec.control({Action::Start, "", -1});
    teacher.move({0.5, 0.0, 0.3}, 0.5, feed);
    teacher.freedrive = false;
    teacher.move({0.6, 0.1, 0.3}, 0.5, feed);
    rec.control({Action::Stop, "", -1});
    auto out = rec.take_outcomes();
    ASSERT_EQ(out.size(), 1u);
    if (allow) {
      EXPECT_EQ(out[0].kind, OutcomeKind::Saved) << out[0].detail;
    } else {
      EXPECT_EQ(out[0].reason, Refusal::OutsideFreedrive);
      EXPECT_NE(out[0].detail.find("250 of 500 samples outside freedrive, the first at sample 250"), std::string::npos)
          << out[0].detail;
    }
  }
}

TEST(Recorder, TeachButtonCountsAsFreedrive) {
  DemoRecorder rec(base_config(temp_dir("bitfd")));
  Teacher teacher;
  teacher.freedrive = false;
  teacher.bits = 1u << 2;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  rec.control({Action::Start, "", -1});
  teacher.move({0.5, 0.0, 0.3}, 1.0, feed);
  rec.control({Action::Stop, "", -1});
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, OutcomeKind::Saved) << out[0].detail;
}

TEST(Recorder, RefusesNonFiniteValuesNamingFieldAndSample) {
  DemoRecorder rec(base_config(temp_dir("nan")));
  Teacher teacher;
  int k = 0;
  auto feed = [&](StateSample s) {
    if (rec.recording() && k++ == 50) s.q[2] = std::nan("");
    rec.feed(s);
  };
  rec.control({Action::Start, "", -1});
  teacher.move({0.5, 0.0, 0.3}, 1.0, feed);
  rec.control({Action::Stop, "", -1});
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].reason, Refusal::NonFinite);
  EXPECT_NE(out[0].detail.find("q[2] = nan at sample 50"), std::string::npos) << out[0].detail;
}

TEST(Recorder, ProtectiveStopEndsTheTakeAndRefusesIt) {
  DemoRecorder rec(base_config(temp_dir("pstop")));
  Teacher teacher;
  bool stop = false;
  auto feed = [&](StateSample s) {
    s.protective_stop = stop;
    const FeedResult r = rec.feed(s);
    if (stop) {
      EXPECT_FALSE(r.recording);
    }
  };
  rec.control({Action::Start, "", -1});
  teacher.move({0.5, 0.0, 0.3}, 1.0, feed);
  stop = true;
  teacher.still(0.01, feed);
  EXPECT_FALSE(rec.recording());
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].reason, Refusal::ProtectiveStop) << out[0].detail;
  EXPECT_EQ(out[0].index, 0);
}

TEST(Recorder, RefusesTimeGoingBackwards) {
  DemoRecorder rec(base_config(temp_dir("time")));
  Teacher teacher;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  rec.control({Action::Start, "", -1});
  teacher.move({0.5, 0.0, 0.3}, 0.5, feed);
  teacher.t -= 0.01;
  teacher.move({0.6, 0.0, 0.3}, 0.5, feed);
  rec.control({Action::Stop, "", -1});
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].reason, Refusal::TimeNotIncreasing) << out[0].detail;
  EXPECT_NE(out[0].detail.find("sample 250"), std::string::npos) << out[0].detail;
}

TEST(Recorder, TeachButtonSegmentsWithDebounce) {
  RecorderConfig c = base_config(temp_dir("button"));
  c.segmentation = Segmentation::TeachButton;
  DemoRecorder rec(c);
  Teacher teacher;
  teacher.noise = 0;
  int started = 0, finished = 0;
  std::vector<StateSample> pressed;
  auto feed = [&](const StateSample& s) {
    if (s.robot_status_bits & 4u) pressed.push_back(s);
    const FeedResult r = rec.feed(s);
    started += r.started;
    finished += r.finished;
  };
  teacher.still(0.3, feed);
  teacher.bits = 4;              // a 10 ms blip (< 50 ms debounce) does not start a take
  teacher.still(0.01, feed);
  teacher.bits = 0;
  teacher.still(0.2, feed);
  EXPECT_EQ(started, 0);
  EXPECT_TRUE(rec.take_outcomes().empty());
  pressed.clear();

  teacher.bits = 4;              // held for the take; a 10 ms release in the middle does not split it
  teacher.move({0.5, 0.0, 0.3}, 0.6, feed);
  teacher.bits = 0;
  teacher.move({0.55, 0.0, 0.3}, 0.01, feed);
  teacher.bits = 4;
  teacher.move({0.6, 0.1, 0.3}, 0.6, feed);
  const StateSample last_pressed = pressed.back();
  teacher.bits = 0;
  teacher.still(0.3, feed);
  EXPECT_EQ(started, 1);
  EXPECT_EQ(finished, 1);
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, OutcomeKind::Saved) << out[0].detail;
  // from the first pressed sample to the last pressed one (the glitch's 5 samples included)
  EXPECT_EQ(out[0].demo.start_stamp_ns, pressed.front().stamp_ns);
  EXPECT_EQ(out[0].demo.length(), pressed.size() + 5);
  EXPECT_EQ(out[0].demo.positions[3 * (out[0].demo.length() - 1)], last_pressed.tcp_pose[0]);

  // the next press makes the next demonstration
  teacher.bits = 4;
  teacher.move({0.5, 0.0, 0.3}, 1.0, feed);
  teacher.bits = 0;
  teacher.still(0.2, feed);
  out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].index, 1);
}

TEST(Recorder, MotionOnsetAndStillnessSegmentWithHysteresisAndSkipReturnMoves) {
  const fs::path dir = temp_dir("motion");
  RecorderConfig c = base_config(dir);
  c.segmentation = Segmentation::Motion;
  DemoRecorder rec(c);
  Teacher teacher;   // 10 µm position noise
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  const std::array<double, 3> start{0.4, -0.2, 0.3}, goal{0.7, 0.1, 0.2};
  teacher.still(1.0, feed);
  EXPECT_FALSE(rec.recording()) << rec.filtered_speed();
  for (int demo = 0; demo < 2; ++demo) {
    teacher.move(goal, 1.5, feed);
    EXPECT_TRUE(rec.recording());
    teacher.still(1.0, feed);
    EXPECT_FALSE(rec.recording());
    teacher.move(start, 1.5, feed);   // back to the start: a return move
    teacher.still(1.0, feed);
  }
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].kind, OutcomeKind::Saved) << out[0].detail;
  EXPECT_EQ(out[1].reason, Refusal::ReturnMove) << out[1].detail;
  EXPECT_EQ(out[2].kind, OutcomeKind::Saved) << out[2].detail;
  EXPECT_EQ(out[2].index, 1);
  EXPECT_EQ(out[3].reason, Refusal::ReturnMove);
  for (int k : {0, 2}) {
    const Demonstration& d = out[k].demo;
    // starts near the start (the onset speed 0.02 m/s is reached within a few mm) and ends at the goal
    double d0 = 0, d1 = 0;
    for (int i = 0; i < 3; ++i) {
      d0 += std::pow(d.positions[i] - start[i], 2);
      d1 += std::pow(d.positions[3 * (d.length() - 1) + i] - goal[i], 2);
    }
    EXPECT_LT(std::sqrt(d0), 0.005);
    EXPECT_LT(std::sqrt(d1), 0.002);
    // the still tail is cut at its first sample: well under still_time_s of stillness is kept
    EXPECT_LT(d.time_s.back(), 1.5 + 0.1);
    EXPECT_GT(d.time_s.back(), 1.2);
  }
  EXPECT_EQ(pbd::seds::read_folder((dir / "angle").string()).demos.size(), 2u);
}

TEST(Recorder, MotionOutsideFreedriveStartsNothing) {
  RecorderConfig c = base_config(temp_dir("motion_nofd"));
  c.segmentation = Segmentation::Motion;
  DemoRecorder rec(c);
  Teacher teacher;
  teacher.freedrive = false;   // e.g. the executor moving the arm
  auto feed = [&](const StateSample& s) { rec.feed(s); EXPECT_FALSE(rec.recording()); };
  teacher.move({0.7, 0.1, 0.2}, 1.5, feed);
  teacher.still(1.0, feed);
  EXPECT_TRUE(rec.take_outcomes().empty());
}

TEST(Recorder, ShortMotionBelowOnsetTimeStartsNothing) {
  RecorderConfig c = base_config(temp_dir("jerk"));
  c.segmentation = Segmentation::Motion;
  c.onset_time_s = 0.3;
  DemoRecorder rec(c);
  Teacher teacher;
  int started = 0;
  auto feed = [&](const StateSample& s) { started += rec.feed(s).started; };
  teacher.still(0.5, feed);
  teacher.move({0.41, -0.2, 0.3}, 0.2, feed);   // a bump of 1 cm in 0.2 s
  teacher.still(1.0, feed);
  EXPECT_EQ(started, 0);
  EXPECT_TRUE(rec.take_outcomes().empty());
}

TEST(Recorder, DiscardWhileRecordingAndAfterSave) {
  const fs::path dir = temp_dir("discard");
  DemoRecorder rec(base_config(dir));
  Teacher teacher;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  rec.control({Action::Start, "", -1});
  teacher.move({0.5, 0.0, 0.3}, 1.0, feed);
  ASSERT_TRUE(rec.control({Action::Discard, "", -1}).ok);
  EXPECT_FALSE(rec.recording());
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, OutcomeKind::Discarded);
  EXPECT_FALSE(out[0].was_saved);

  for (int k = 0; k < 2; ++k) {
    rec.control({Action::Start, "", -1});
    teacher.move({0.5 + 0.1 * k, 0.0, 0.3}, 1.0, feed);
    rec.control({Action::Stop, "", -1});
  }
  out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].index, 1);
  ASSERT_TRUE(rec.control({Action::Discard, "", -1}).ok);
  out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, OutcomeKind::Discarded);
  EXPECT_TRUE(out[0].was_saved);
  EXPECT_EQ(out[0].index, 1);
  EXPECT_FALSE(fs::exists(dir / "angle" / "demo_0001.csv"));
  EXPECT_TRUE(fs::exists(dir / "angle" / "discarded" / "demo_0001.csv"));
  EXPECT_TRUE(fs::exists(dir / "angle" / "discarded" / "joints" / "demo_0001.csv"));
  EXPECT_EQ(pbd::seds::read_folder((dir / "angle").string()).demos.size(), 1u);
  EXPECT_FALSE(rec.control({Action::Discard, "", -1}).ok);   // one discard per saved demonstration
  EXPECT_EQ(rec.next_free_index("angle"), 1);
}

TEST(Recorder, WithoutAutoSaveTakesWaitForSave) {
  const fs::path dir = temp_dir("nosave");
  RecorderConfig c = base_config(dir);
  c.auto_save = false;
  DemoRecorder rec(c);
  Teacher teacher;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  for (int k = 0; k < 3; ++k) {
    rec.control({Action::Start, "", -1});
    teacher.move({0.5 + 0.1 * k, 0.0, 0.3}, 1.0, feed);
    rec.control({Action::Stop, "", -1});
  }
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 3u);
  for (const Outcome& o : out) EXPECT_EQ(o.kind, OutcomeKind::Accepted);
  EXPECT_EQ(rec.pending(), 3u);
  EXPECT_FALSE(fs::exists(dir / "angle"));
  ASSERT_TRUE(rec.control({Action::Discard, "", -1}).ok);   // drops demo 2
  ASSERT_TRUE(rec.control({Action::Save, "", -1}).ok);
  out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].kind, OutcomeKind::Discarded);
  EXPECT_EQ(out[0].index, 2);
  EXPECT_EQ(out[1].kind, OutcomeKind::Saved);
  EXPECT_EQ(out[2].kind, OutcomeKind::Saved);
  EXPECT_EQ(pbd::seds::read_folder((dir / "angle").string()).demos.size(), 2u);
  EXPECT_FALSE(rec.control({Action::Save, "", -1}).ok);
}

TEST(Recorder, ARestartedRecorderContinuesTheIndices) {
  const fs::path dir = temp_dir("restart");
  Teacher teacher;
  for (int run = 0; run < 2; ++run) {
    DemoRecorder rec(base_config(dir));
    auto feed = [&](const StateSample& s) { rec.feed(s); };
    rec.control({Action::Start, "", -1});
    EXPECT_EQ(rec.current_index(), run);
    teacher.move({0.5 + 0.1 * run, 0.0, 0.3}, 1.0, feed);
    rec.control({Action::Stop, "", -1});
    ASSERT_EQ(rec.take_outcomes().at(0).kind, OutcomeKind::Saved);
  }
  EXPECT_TRUE(fs::exists(dir / "angle" / "demo_0001.csv"));
  EXPECT_EQ(pbd::seds::read_folder((dir / "angle").string()).demos.size(), 2u);
}

TEST(Recorder, AnExplicitIndexAndDatasetAreUsed) {
  const fs::path dir = temp_dir("explicit");
  DemoRecorder rec(base_config(dir));
  Teacher teacher;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  ASSERT_TRUE(rec.control({Action::Start, "sshape", 7}).ok);
  EXPECT_FALSE(rec.control({Action::Start, "sshape", 8}).ok);   // already recording
  teacher.move({0.5, 0.0, 0.3}, 1.0, feed);
  rec.control({Action::Stop, "", -1});
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].dataset, "sshape");
  EXPECT_EQ(out[0].index, 7);
  EXPECT_TRUE(fs::exists(dir / "sshape" / "demo_0007.csv"));
  EXPECT_EQ(rec.next_free_index("sshape"), 8);
  EXPECT_FALSE(rec.control({Action::Start, "../x", -1}).ok);
}

TEST(Recorder, ConfigErrorsNameFieldValueAndLimit) {
  auto message = [](RecorderConfig c) {
    try {
      DemoRecorder r(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  RecorderConfig c;
  c.onset_speed = 0.001;
  EXPECT_EQ(message(c), "recorder parameter onset_speed = 0.001: must be > still_speed 0.005 (hysteresis)");
  c = {};
  c.max_gap_s = 0;
  EXPECT_EQ(message(c), "recorder parameter max_gap_s = 0: must be > 0");
  c = {};
  c.min_samples = 2;
  EXPECT_EQ(message(c), "recorder parameter min_samples = 2: must be >= 3");
  c = {};
  c.dataset = "";
  EXPECT_NE(message(c).find("dataset"), std::string::npos);
  EXPECT_EQ(parse_segmentation("motion"), Segmentation::Motion);
  EXPECT_EQ(parse_action("discard"), Action::Discard);
  EXPECT_THROW(parse_action("pause"), std::invalid_argument);
  EXPECT_THROW(parse_segmentation("auto"), std::invalid_argument);
}

TEST(Recorder, AnUnwritableFolderStillGivesTheDemonstration) {
  const fs::path dir = temp_dir("unwritable");
  const fs::path file = dir / "not_a_folder";
  { std::ofstream(file.string()) << "x"; }
  RecorderConfig c = base_config(file);   // dataset_dir is a regular file
  DemoRecorder rec(c);
  Teacher teacher;
  auto feed = [&](const StateSample& s) { rec.feed(s); };
  rec.control({Action::Start, "", -1});
  teacher.move({0.5, 0.0, 0.3}, 1.0, feed);
  rec.control({Action::Stop, "", -1});
  auto out = rec.take_outcomes();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, OutcomeKind::Saved);
  EXPECT_FALSE(out[0].write_error.empty());
  EXPECT_EQ(out[0].demo.length(), 500u);
}

// The segmentation parameters shared by demo_recorder and vision_demo_capture (one mapping, one declaration block):
// every field reaches the RecorderConfig, the rest of the base configuration is kept, a bad segmentation is named.
TEST(Recorder, SegmentationParamsMapOntoTheConfigAndKeepTheRest) {
  SegmentationParams p;
  const RecorderConfig defaults;
  const RecorderConfig d = recorder_config(p);   // the defaults are RecorderConfig's
  EXPECT_EQ(d.dataset, defaults.dataset);
  EXPECT_EQ(d.segmentation, defaults.segmentation);
  EXPECT_EQ(d.max_gap_s, defaults.max_gap_s);
  EXPECT_EQ(d.onset_speed, defaults.onset_speed);
  EXPECT_EQ(d.still_speed, defaults.still_speed);
  EXPECT_EQ(d.still_time_s, defaults.still_time_s);
  EXPECT_EQ(d.speed_filter_s, defaults.speed_filter_s);
  EXPECT_EQ(d.return_distance, defaults.return_distance);
  EXPECT_EQ(d.max_duration_s, defaults.max_duration_s);
  EXPECT_NO_THROW(validate(d));

  p.dataset = "ds";
  p.dataset_dir = "/tmp/x";
  p.segmentation = "motion";
  p.auto_save = false;
  p.min_samples = 17;
  p.min_duration_s = 0.7;
  p.max_duration_s = 9.0;
  p.max_gap_s = 0.3;
  p.onset_speed = 0.09;
  p.onset_time_s = 0.2;
  p.still_speed = 0.04;
  p.still_time_s = 0.6;
  p.speed_filter_s = 0.15;
  p.return_distance = 0.2;
  RecorderConfig base;
  base.robot_id = "arm7";
  base.expected_rate_hz = 30;
  base.allow_outside_freedrive = true;
  base.teach_button_bit = 5;
  const RecorderConfig c = recorder_config(p, base);
  EXPECT_EQ(c.dataset, "ds");
  EXPECT_EQ(c.dataset_dir, "/tmp/x");
  EXPECT_EQ(c.segmentation, Segmentation::Motion);
  EXPECT_FALSE(c.auto_save);
  EXPECT_EQ(c.min_samples, 17);
  EXPECT_EQ(c.min_duration_s, 0.7);
  EXPECT_EQ(c.max_duration_s, 9.0);
  EXPECT_EQ(c.max_gap_s, 0.3);
  EXPECT_EQ(c.onset_speed, 0.09);
  EXPECT_EQ(c.onset_time_s, 0.2);
  EXPECT_EQ(c.still_speed, 0.04);
  EXPECT_EQ(c.still_time_s, 0.6);
  EXPECT_EQ(c.speed_filter_s, 0.15);
  EXPECT_EQ(c.return_distance, 0.2);
  EXPECT_EQ(c.robot_id, "arm7");
  EXPECT_EQ(c.expected_rate_hz, 30);
  EXPECT_TRUE(c.allow_outside_freedrive);
  EXPECT_EQ(c.teach_button_bit, 5);

  p.segmentation = "by_magic";
  try {
    (void)recorder_config(p);
    FAIL() << "an unknown segmentation was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("by_magic"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("segmentation"), std::string::npos) << e.what();
  }
}
