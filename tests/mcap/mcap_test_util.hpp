// Shared helpers of the pbd::mcap tests: a seeded sample recording, file helpers, message comparison.
#pragma once

#include <pbd/mcap/mcap.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

namespace pbd::mcap::test {

struct Msg {
  std::string topic;
  uint32_t seq = 0;
  uint64_t log_time = 0, publish_time = 0;
  std::vector<uint8_t> data;
  bool operator==(const Msg& o) const {
    return topic == o.topic && seq == o.seq && log_time == o.log_time && publish_time == o.publish_time && data == o.data;
  }
  bool operator<(const Msg& o) const {
    return std::tie(log_time, topic, seq, publish_time, data) < std::tie(o.log_time, o.topic, o.seq, o.publish_time, o.data);
  }
};

inline Msg to_msg(const MessageView& m) {
  return Msg{m.channel ? m.channel->topic : "?", m.sequence, m.log_time, m.publish_time,
             std::vector<uint8_t>(m.data, m.data + m.size)};
}

inline void store_u64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = uint8_t(v >> (8 * i));
}
inline uint64_t load_u64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

inline std::filesystem::path temp_dir(const std::string& name) {
  // tmpfs when there is one: the tests rewrite thousands of small files (ext4 flushes truncated-and-rewritten
  // files on close, which makes them slow on a shared disk). PBD_MCAP_TEST_DIR overrides.
  std::filesystem::path base = std::filesystem::temp_directory_path();
  if (const char* e = std::getenv("PBD_MCAP_TEST_DIR")) {
    base = e;
  } else if (::access("/dev/shm", W_OK) == 0) {
    base = "/dev/shm";
  }
  auto d = base / ("pbd_mcap_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

inline std::vector<uint8_t> read_file(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
inline void write_file(const std::filesystem::path& p, const uint8_t* d, size_t n) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(d), std::streamsize(n));
}

struct Sample {
  std::vector<Msg> messages;  // in write order
  std::vector<Attachment> attachments;
  std::vector<Metadata> metadata;
};

// Three channels (two with schemas, one without), message sizes 0..max_size, log times mostly increasing with
// some out of order inside a chunk, attachments and metadata between the messages.
inline Sample write_sample(const std::string& path, WriterOptions opt, size_t n_messages, uint32_t seed,
                           size_t max_size = 300) {
  Sample s;
  std::mt19937 rng(seed);
  Writer w(path, opt);
  uint16_t s1 = w.add_schema("pbd::msg::RobotState", "omgidl", std::string("module pbd { module msg { struct RobotState { double q[6]; }; }; };"));
  uint16_t s2 = w.add_schema("pbd::msg::DepthFrame", "omgidl", std::string("module pbd { module msg { struct DepthFrame { sequence<uint16> d; }; }; };"));
  const uint16_t ch[3] = {w.add_channel(s1, "robot/state", "cdr", {{"qos", "reliable"}, {"host", "lab-pc"}}),
                          w.add_channel(s2, "kinect/depth", "cdr"), w.add_channel(0, "raw/bytes", "")};
  const char* topics[3] = {"robot/state", "kinect/depth", "raw/bytes"};
  uint64_t t = 1'700'000'000'000'000'000ull;
  uint32_t seq[3] = {0, 0, 0};
  for (size_t i = 0; i < n_messages; ++i) {
    int c = int(rng() % 3);
    t += 1000 + rng() % 2'000'000;
    uint64_t lt = (rng() % 10 == 0) ? t - 500 - rng() % 400 : t;  // a few out of order
    Msg m{topics[c], ++seq[c], lt, lt - rng() % 1000, {}};
    m.data.resize(rng() % (max_size + 1));
    for (auto& b : m.data) b = uint8_t(rng());
    w.add_message(ch[c], m.seq, m.log_time, m.publish_time, m.data.data(), m.data.size());
    s.messages.push_back(std::move(m));
    if (i == n_messages / 3 || i == 2 * n_messages / 3) {
      Attachment a{t, t - 7, "calib_" + std::to_string(i) + ".yaml", "application/yaml", {}};
      a.data.resize(20 + rng() % 50);
      for (auto& b : a.data) b = uint8_t(rng());
      w.add_attachment(a);
      s.attachments.push_back(a);
      Metadata md{"run_" + std::to_string(i), {{"operator", "anna"}, {"robot", "ur10"}, {"i", std::to_string(i)}}};
      w.add_metadata(md);
      s.metadata.push_back(md);
    }
  }
  w.close();
  return s;
}

inline std::vector<Msg> read_all(Reader& r, ReadOptions o = {}, ScanReport* rep = nullptr) {
  std::vector<Msg> out;
  ScanReport x = r.read_messages(o, [&](const MessageView& m) { out.push_back(to_msg(m)); });
  if (rep) *rep = x;
  return out;
}

inline std::vector<Msg> sorted(std::vector<Msg> v) {
  std::stable_sort(v.begin(), v.end());
  return v;
}

}  // namespace pbd::mcap::test
