// Test helper of the player tests: writes recordings exactly as components/bag/README.md lays them out
// (pbd::mcap + pbd::bag conventions), so controlled cases (timing, instances, QoS, damage) need no recorder.
#pragma once

#include <pbd/bag/conventions.hpp>
#include <pbd/idl/idl_text.hpp>
#include <pbd/mcap/mcap.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace pbd::bag::test {

class RecordingWriter {
public:
  explicit RecordingWriter(const std::string& path, mcap::WriterOptions o = default_options()) : w_(path, o) {}
  static mcap::WriterOptions default_options() {
    mcap::WriterOptions o;
    o.profile = kProfile;
    o.compression = mcap::Compression::None;
    o.chunk_size = 4096;   // several chunks even in small files
    return o;
  }
  /// Adds a data channel (and, keyed, its instance channel); returns the data channel id.
  uint16_t topic(const TopicInfo& t) {
    uint16_t schema = 0;
    if (const char* text = pbd::idl::idl_text(t.type)) {
      auto s = schemas_.find(t.type);
      schema = s != schemas_.end() ? s->second : (schemas_[t.type] = w_.add_schema(t.type, kSchemaEncoding, std::string(text)));
    }
    const uint16_t id = w_.add_channel(schema, t.topic, kMessageEncoding, channel_metadata(t));
    if (t.keyed) {
      instance_[id] = w_.add_channel(0, instance_topic(t.topic), kInstanceEncoding, {{kKeyInstanceOf, t.topic}});
    }
    return id;
  }
  void data(uint16_t ch, int64_t log_time, const std::vector<uint8_t>& cdr, int64_t publish_time = 0) {
    const uint32_t seq = ++seq_[ch];
    w_.add_message(ch, seq, static_cast<uint64_t>(log_time), static_cast<uint64_t>(publish_time ? publish_time : log_time),
                   cdr.data(), cdr.size());
  }
  /// A keyed topic's sample: the instance record (kind, key) then, for data, the bytes (publish_time 0: log_time).
  void keyed(uint16_t ch, int64_t log_time, raw::Sample::Kind kind, const raw::KeyHash& key,
             const std::vector<uint8_t>& cdr = {}, int64_t publish_time = 0) {
    const uint32_t seq = ++seq_[ch];
    const uint64_t pt = static_cast<uint64_t>(publish_time ? publish_time : log_time);
    InstanceRecord r;
    r.kind = kind;
    r.key = key;
    const auto rec = encode_instance(r);
    w_.add_message(instance_.at(ch), seq, static_cast<uint64_t>(log_time), pt, rec.data(), rec.size());
    if (kind == raw::Sample::Kind::Data) {
      w_.add_message(ch, seq, static_cast<uint64_t>(log_time), pt, cdr.data(), cdr.size());
    }
  }
  void close() { w_.close(); }
  mcap::Writer& writer() { return w_; }

private:
  mcap::Writer w_;
  std::map<std::string, uint16_t> schemas_;
  std::map<uint16_t, uint16_t> instance_;
  std::map<uint16_t, uint32_t> seq_;
};

/// A little-endian CDR payload: encapsulation header then the bytes of `v` (opaque to the player).
inline std::vector<uint8_t> payload(uint32_t v, size_t size = 8) {
  std::vector<uint8_t> b{0x00, 0x01, 0x00, 0x00};
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<uint8_t>(v >> (8 * i)));
  while (b.size() < size + 4) b.push_back(0);
  return b;
}

inline TopicInfo topic_of(const std::string& name, const std::string& type, bool keyed = false, bool reliable = false,
                          bool transient_local = false) {
  TopicInfo t;
  t.topic = name;
  t.type = type;
  t.keyed = keyed;
  t.qos.reliable = reliable;
  t.qos.transient_local = transient_local;
  return t;
}

}  // namespace pbd::bag::test
