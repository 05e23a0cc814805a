// The perturbation schedule: every kind read with its fields; bad schedules refused naming the file, line and key.
#include <pbd/perturb/schedule.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <typeinfo>
#include <filesystem>
#include <fstream>

using namespace pbd::perturb;

namespace {
std::string error_of(const std::string& text) {
  try {
    parse_schedule(text, "s.yaml");
  } catch (const ScheduleError& e) {
    return e.what();
  }
  return "(no error)";
}
}  // namespace

TEST(Schedule, EveryKindIsReadWithItsFields) {
  const Schedule s = parse_schedule(R"(name: all
events:
  - { name: p, execution: 1, kind: push, at: { progress: 0.5 }, displacement: [0, 0.01, 0.02], max_deviation_m: 0.05 }
  - { name: f, kind: force, at: { time_s: 0.3 }, velocity: [0.1, 0, 0], duration_s: 0.2 }
  - { name: j, kind: target_jump, at: { progress: 0.4 }, offset: [0.03, 0, -0.01] }
  - { name: d, kind: delay, at: { time_s: 0.1 }, topic: robot/state, delay_s: 0.15, duration_s: 1, expect: stop_until_started, restart_after_s: 2 }
  - { name: x, kind: jitter, at: { time_s: 0 }, topic: robot/state, jitter_s: 0.04, duration_s: 3, seed: 9 }
  - { name: r, kind: drop, at: { time_s: 0 }, topic: a/b, probability: 0.2, duration_s: 3, seed: 20 }
  - { name: s, kind: stall, at: { time_s: 0 }, topic: robot/state, duration_s: 0.3 }
)",
                                    "all.yaml");
  EXPECT_EQ(s.name, "all");
  ASSERT_EQ(s.events.size(), 7u);
  EXPECT_EQ(s.events[0].kind, Kind::Push);
  ASSERT_TRUE(s.events[0].execution.has_value());
  EXPECT_EQ(*s.events[0].execution, 1u);
  EXPECT_DOUBLE_EQ(*s.events[0].at_progress, 0.5);
  EXPECT_DOUBLE_EQ(s.events[0].displacement[2], 0.02);
  EXPECT_DOUBLE_EQ(*s.events[0].max_deviation_m, 0.05);
  EXPECT_EQ(s.events[0].line, 3);
  EXPECT_EQ(s.events[1].kind, Kind::Force);
  EXPECT_FALSE(s.events[1].execution.has_value());
  EXPECT_DOUBLE_EQ(*s.events[1].at_time_s, 0.3);
  EXPECT_DOUBLE_EQ(s.events[1].velocity[0], 0.1);
  EXPECT_DOUBLE_EQ(s.events[1].duration_s, 0.2);
  EXPECT_DOUBLE_EQ(s.events[2].offset[2], -0.01);
  EXPECT_EQ(s.events[3].expect, Expect::StopUntilStarted);
  EXPECT_DOUBLE_EQ(s.events[3].restart_after_s, 2.0);
  EXPECT_DOUBLE_EQ(s.events[3].delay_s, 0.15);
  EXPECT_EQ(s.events[4].kind, Kind::Jitter);
  EXPECT_EQ(s.events[4].seed, 9u);
  EXPECT_DOUBLE_EQ(s.events[4].delay_s, 0.0);
  EXPECT_DOUBLE_EQ(s.events[5].probability, 0.2);
  EXPECT_EQ(s.events[6].kind, Kind::Stall);
  EXPECT_EQ(s.topics(), (std::vector<std::string>{"a/b", "robot/state"}));
  EXPECT_EQ(s.for_execution(0).size(), 6u);   // all but the push of execution 1
  EXPECT_EQ(s.for_execution(1).size(), 7u);
}

TEST(Schedule, APersonEntryTakesOnlyItsDuration) {
  const Schedule s = parse_schedule(R"(events:
  - { name: person_walk_in, execution: 1, kind: person, at: { time_s: 0 }, duration_s: 3.8 }
  - { name: person_reach, kind: person, at: { progress: 0.2 } }
)",
                                    "p.yaml");
  ASSERT_EQ(s.events.size(), 2u);
  EXPECT_EQ(s.events[0].kind, Kind::Person);
  EXPECT_STREQ(to_string(Kind::Person), "person");
  EXPECT_FALSE(is_temporal(Kind::Person));
  EXPECT_DOUBLE_EQ(s.events[0].duration_s, 3.8);
  EXPECT_DOUBLE_EQ(s.events[1].duration_s, 0.0);
  EXPECT_TRUE(s.topics().empty());   // nothing relayed
  EXPECT_NE(error_of("events:\n  - { name: a, kind: person, at: { time_s: 0 }, topic: robot/state }\n")
                .find("s.yaml:2: events[0].topic: not a field of kind person"),
            std::string::npos)
      << error_of("events:\n  - { name: a, kind: person, at: { time_s: 0 }, topic: robot/state }\n");
  EXPECT_NE(error_of("events:\n  - { name: a, kind: person, at: { time_s: 0 }, duration_s: -1 }\n").find("duration_s"),
            std::string::npos);
  EXPECT_NE(error_of("events:\n  - { name: a, kind: persn, at: { time_s: 0 } }\n").find("person"), std::string::npos);
}

TEST(Schedule, BadSchedulesNameTheFileLineAndKey) {
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: shove, at: { time_s: 1 } }\n"),
            "s.yaml:2: events[0].kind: unknown kind 'shove' (known: push, force, target_jump, delay, jitter, drop, stall, person)");
  EXPECT_NE(error_of("events:\n  - name: a\n    kind: push\n    at: { time_s: 1 }\n    displacement: [0, 0, 0]\n    delay_s: 1\n")
                .find("s.yaml:6: events[0].delay_s: not a field of kind push"),
            std::string::npos);
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: push, displacement: [0, 0, 0] }\n"),
            "s.yaml:2: events[0].at: required for kind push");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: push, at: { progress: 1 }, displacement: [0, 0, 0] }\n"),
            "s.yaml:2: events[0].at.progress: must be below 1 (1 is the target)");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: delay, at: { time_s: 0 }, topic: t, delay_s: 0, duration_s: 1 }\n"),
            "s.yaml:2: events[0].delay_s: value 0 is outside (0, 5]");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: drop, at: { time_s: 0 }, topic: t, probability: 1.5, duration_s: 1 }\n"),
            "s.yaml:2: events[0].probability: value 1.5 is outside (0, 1]");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: push, at: { time_s: 0 }, displacement: [0, 0] }\n"),
            "s.yaml:2: events[0].displacement: expected 3 values [x, y, z]");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: stall, at: { time_s: 0 }, duration_s: 1 }\n"),
            "s.yaml:2: events[0].topic: required for kind stall");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: stall, at: { time_s: 0 }, topic: t, duration_s: x }\n"),
            "s.yaml:2: events[0].duration_s: expected a number, got 'x'");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: push, at: { time_s: 0 }, displacement: [0, 0, 0] }\n"
                     "  - { name: a, kind: push, at: { time_s: 1 }, displacement: [0, 0, 0] }\n"),
            "s.yaml:3: events[1].name: duplicate name 'a'");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: push, at: { time_s: 0 }, displacement: [0, 0, 0], expect: stop }\n"),
            "s.yaml:2: events[0].expect: unknown 'stop' (known: ride_through, stop_until_started)");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: push, at: { time_s: 0 }, displacement: [0, 0, 0], restart_after_s: 1 }\n"),
            "s.yaml:2: events[0].restart_after_s: only with expect: stop_until_started");
  EXPECT_EQ(error_of("events:\n  - { name: a, kind: push, at: { time_s: 0 }, execution: 1.5, displacement: [0, 0, 0] }\n"),
            "s.yaml:2: events[0].execution: expected a whole number");
  EXPECT_EQ(error_of("name: x\nevent: []\n"), "s.yaml:2: event: unknown key (known: name, events)");
  EXPECT_EQ(error_of("events: []\n"), "s.yaml:1: events: a non-empty list of perturbations is required");
  EXPECT_NE(error_of("events:\n  - { name: a\n").find("s.yaml:"), std::string::npos);   // YAML syntax: file and line
  EXPECT_EQ(error_of("- 1\n"), "s.yaml:1: a schedule is a map with `events` (and optionally `name`)");
}

TEST(Schedule, FilesAreReadAndAMissingOneIsNamed) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() / "pbd_perturb_schedule_test.yaml";
  std::ofstream(p) << "events:\n  - { name: a, kind: push, at: { time_s: 0 }, displacement: [0, 0, 0.01] }\n";
  EXPECT_EQ(load_schedule(p.string()).events.size(), 1u);
  EXPECT_EQ(load_schedule(p.string()).file, p.string());
  std::filesystem::remove(p);
  try {
    load_schedule(p.string());
    FAIL() << "no error";
  } catch (const ScheduleError& e) {
    EXPECT_EQ(std::string(e.what()), p.string() + ": cannot read the schedule file");
  }
}

TEST(Schedule, TheShippedRecoverySetIsValid) {
  const Schedule s = load_schedule(std::string(PBD_SOURCE_DIR) + "/config/perturbations/recovery.yaml");
  EXPECT_GE(s.events.size(), 9u);
  EXPECT_EQ(s.topics(), std::vector<std::string>{"robot/state"});
  const Schedule p = load_schedule(std::string(PBD_SOURCE_DIR) + "/config/perturbations/recovery_person.yaml");
  ASSERT_EQ(p.events.size(), 2u);
  EXPECT_EQ(p.events[0].name, "person_walk_in");
  EXPECT_EQ(p.events[1].name, "person_reach");
  for (const Event& e : p.events) EXPECT_EQ(e.kind, Kind::Person);
}

// Damaged schedules (seeded byte mutations, truncations and line swaps of the shipped set) are parsed or refused with
// a ScheduleError naming the file; nothing else escapes and nothing crashes. The count comes from PBD_FUZZ_SCHEDULES.
TEST(Schedule, DamagedSchedulesAreRefusedNeverCrash) {
  std::ifstream f(std::string(PBD_SOURCE_DIR) + "/config/perturbations/recovery.yaml");
  const std::string good((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(good.empty());
  const char* env = std::getenv("PBD_FUZZ_SCHEDULES");
  const int n = env ? std::atoi(env) : 3000;
  std::mt19937_64 rng(12345);
  const std::string alphabet = "{}[]:,-#'\" \n\t0123456789.eE+xyz_abc";
  int parsed = 0, refused = 0;
  for (int it = 0; it < n; ++it) {
    std::string s = good;
    const int edits = 1 + static_cast<int>(rng() % 6);
    for (int e = 0; e < edits && !s.empty(); ++e) {
      const size_t pos = rng() % s.size();
      switch (rng() % 4) {
        case 0: s[pos] = alphabet[rng() % alphabet.size()]; break;                 // replace
        case 1: s.insert(pos, 1, alphabet[rng() % alphabet.size()]); break;      // insert
        case 2: s.erase(pos, 1 + rng() % 8); break;                               // delete
        case 3: s.resize(pos); break;                                             // truncate
      }
    }
    try {
      parse_schedule(s, "fuzz.yaml");
      ++parsed;
    } catch (const ScheduleError& e) {
      ++refused;
      ASSERT_EQ(std::string(e.what()).rfind("fuzz.yaml", 0), 0u) << e.what();
    } catch (const std::exception& e) {
      FAIL() << "iteration " << it << ": " << typeid(e).name() << ": " << e.what() << "\n---\n" << s;
    }
  }
  EXPECT_EQ(parsed + refused, n);
  EXPECT_GT(refused, n / 2);
  std::printf("%d damaged schedules: %d parsed, %d refused\n", n, parsed, refused);
}
