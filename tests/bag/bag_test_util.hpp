// Helpers of the pbd::bag recorder tests: read a recording back, make samples (raw, or the bytes of compiled
// ones), temporary folders; waiting and small compositions come from tests/common/host_test_util.hpp.
#pragma once

#include "../common/host_test_util.hpp"
#include "../common/raw_sample.hpp"

#include <pbd/bag/conventions.hpp>
#include <pbd/mcap/mcap.hpp>
#include <pbd/raw.hpp>
#include <pbd/topic_traits.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <thread>

#include <unistd.h>
#include <vector>

namespace pbd::test {

struct ReadMessage {
  std::string topic;
  uint32_t sequence = 0;
  uint64_t log_time = 0, publish_time = 0;
  std::vector<uint8_t> data;
};

struct ReadBack {
  std::map<uint16_t, mcap::Channel> channels;
  std::map<uint16_t, mcap::Schema> schemas;
  std::vector<ReadMessage> messages;   // file order (linear) / indexed order
  std::vector<mcap::Metadata> metadata;
  bool summary = false;
  std::vector<ReadMessage> on(const std::string& topic) const {
    std::vector<ReadMessage> out;
    for (const auto& m : messages) {
      if (m.topic == topic) out.push_back(m);
    }
    return out;
  }
  const mcap::Channel* channel(const std::string& topic) const {
    for (const auto& [id, c] : channels) {
      if (c.topic == topic) return &c;
    }
    return nullptr;
  }
  const mcap::Metadata* meta(const std::string& name) const {
    for (const auto& m : metadata) {
      if (m.name == name) return &m;
    }
    return nullptr;
  }
};

/// Reads every message with the summary (indexed) when there is one, else by a tolerant linear scan.
inline ReadBack read_back(const std::string& path) {
  ReadBack rb;
  mcap::Reader r(path);
  rb.summary = r.has_summary();
  if (rb.summary) {
    rb.channels = r.summary().channels;
    rb.schemas = r.summary().schemas;
    rb.metadata = r.read_metadata();
    r.read_messages({}, [&](const mcap::MessageView& m) {
      rb.messages.push_back({m.channel->topic, m.sequence, m.log_time, m.publish_time,
                             std::vector<uint8_t>(m.data, m.data + m.size)});
    });
    std::stable_sort(rb.messages.begin(), rb.messages.end(),
                     [](const ReadMessage& a, const ReadMessage& b) { return a.topic < b.topic || (a.topic == b.topic && a.sequence < b.sequence); });
  } else {
    mcap::RecordVisitor v;
    v.schema = [&](const mcap::Schema& s) { rb.schemas[s.id] = s; };
    v.channel = [&](const mcap::Channel& c) { rb.channels[c.id] = c; };
    v.message = [&](const mcap::MessageView& m) {
      rb.messages.push_back({rb.channels.count(m.channel_id) ? rb.channels[m.channel_id].topic : "?", m.sequence,
                             m.log_time, m.publish_time, std::vector<uint8_t>(m.data, m.data + m.size)});
    };
    v.metadata = [&](const mcap::Metadata& m, uint64_t) { rb.metadata.push_back(m); };
    r.scan(v, true);
  }
  return rb;
}

/// A fresh folder under the build's temporary directory, removed at destruction.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name) {
    path = std::filesystem::temp_directory_path() / ("pbd_bag_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string file(const std::string& n) const { return (path / n).string(); }
};

/// A CDR payload: encapsulation header (little endian) + `n` bytes of pattern `seed`.
inline std::vector<uint8_t> payload(size_t n, uint8_t seed) {
  std::vector<uint8_t> v{0x00, 0x01, 0x00, 0x00};
  for (size_t i = 0; i < n; ++i) v.push_back(static_cast<uint8_t>(seed + i * 7));
  return v;
}

inline raw::Sample sample(size_t n, uint8_t seed, int64_t t_ns) {
  raw::Sample s;
  s.cdr = payload(n, seed);
  s.source_time_ns = t_ns - 1000;
  s.reception_time_ns = t_ns;
  return s;
}


/// A compiled sample from its serialized bytes (false when they do not deserialize).
template <class T>
bool from_bytes(const std::vector<uint8_t>& b, T& out) {
  typename TopicTraits<T>::PubSubType ps;
  eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(b.size()));
  std::memcpy(pl.data, b.data(), b.size());
  pl.length = static_cast<uint32_t>(b.size());
  return ps.deserialize(&pl, &out);
}

}  // namespace pbd::test
