// pbd::bag — how a DDS recording is laid out in MCAP: the one definition shared by the recorder
// (`pbd record`, the `mcap_recorder` component), the player (`pbd replay`, `mcap_player`) and `pbd bag`.
// No DDS entities here (only pbd::raw's plain Qos/Sample/KeyHash types); tested without a participant.
//
// A recorded topic (one DDS topic name with one type name) is one MCAP channel:
//   topic            = the DDS topic name ("robot/state")
//   message_encoding = "cdr": the serialized payload as DDS carries it, 4-byte encapsulation header included
//   schema           = the type's self-contained IDL text, name = the fully qualified type name, encoding
//                      "omgidl", for contract types (pbd::idl::idl_text); schema id 0 (none) for a type this
//                      build does not know — its name is still in the channel metadata
//   metadata         = the keys below (kKey*): type name, keyed-ness and the QoS the first writer offered
//   per message      : log_time = when the recorder received the sample (its clock), publish_time = the
//                      writer's source timestamp (the writer's clock: across machines they agree only as
//                      well as the clocks are synchronised), sequence = 1, 2, ... per channel
// A keyed topic also has an instance channel (topic instance_topic(topic), message_encoding
// kInstanceEncoding, no schema): for every sample of the data channel, in file order immediately before
// it when it carries data, one 17-byte record (kind, 16-byte key hash) with the SAME sequence and
// log_time. Dispose/unregister samples exist only there (they have no bytes). A player pairs a data
// message with the instance record of its sequence, so a replay writes the recorded instances even of
// types it cannot decode.
#pragma once

#include <pbd/raw.hpp>

#include <array>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>

namespace pbd::bag {

/// A recording that does not follow these conventions (names channel, key and value).
class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

inline constexpr const char* kMessageEncoding = "cdr";
inline constexpr const char* kSchemaEncoding = "omgidl";
inline constexpr const char* kInstanceEncoding = "pbd.instance";
inline constexpr const char* kInstanceTopicPrefix = "_pbd/instances/";
inline constexpr const char* kProfile = "pbdds";   ///< MCAP Header profile of files the project writes

// Channel metadata keys (values are text).
inline constexpr const char* kKeyType = "dds.type";                   ///< "pbd::msg::RobotState"
inline constexpr const char* kKeyKeyed = "dds.keyed";                 ///< "true" | "false"
inline constexpr const char* kKeyReliability = "dds.reliability";     ///< "reliable" | "best_effort"
inline constexpr const char* kKeyDurability = "dds.durability";       ///< "volatile" | "transient_local"
inline constexpr const char* kKeyDeadline = "dds.deadline_s";         ///< seconds, "0" = infinite
inline constexpr const char* kKeyLifespan = "dds.lifespan_s";         ///< seconds, "0" = infinite
inline constexpr const char* kKeyOwnership = "dds.ownership";         ///< "shared" | "exclusive"
inline constexpr const char* kKeyStrength = "dds.ownership_strength"; ///< integer
inline constexpr const char* kKeyRepresentation = "dds.representation";  ///< "XCDR1" or "XCDR1,XCDR2"; "" = XCDR1
inline constexpr const char* kKeyInstanceOf = "dds.instance_of";      ///< instance channel: the data channel's topic

// Metadata records of a recording (MCAP Metadata, values are text). Added by the recorder (issue 11 item 2).
/// At the start of every file: recorder (name), host, pid, file_index, started_ns, compression, durability.
inline constexpr const char* kMetaRecording = "pbd.recording";
/// One per writer of a recorded topic (when the file opens, and when a writer appears while it is open):
/// topic, type, guid, participant (GUID prefix), participant_name, host, pid, machine (the `pbd.*`
/// properties its participant announces; "" when it announced none), qos (raw::Qos::describe()).
inline constexpr const char* kMetaWriter = "pbd.writer";
/// At the end of every file: key = topic, value = "reader=N queue=M" — samples of that topic lost, while
/// this file was open, before the recorder took them (DDS sequence gaps, SAMPLE_LOST/REJECTED) and because
/// the writer thread's queue was full. Every recorded topic is listed (zeros too): no record = the file
/// was not closed (a killed recorder), not "no drops".
inline constexpr const char* kMetaDropped = "pbd.dropped";
/// At the end of every file: messages, stopped_ns, dropped_total (all topics, this file).
inline constexpr const char* kMetaRecordingEnd = "pbd.recording_end";

/// "reader=N queue=M" (kMetaDropped values) and back; false for other text.
std::string dropped_value(uint64_t reader, uint64_t queue);
bool parse_dropped_value(const std::string& v, uint64_t& reader, uint64_t& queue);

/// What a recording keeps of a topic.
struct TopicInfo {
  std::string topic;
  std::string type;
  bool keyed = false;
  raw::Qos qos;          ///< as the (first) writer offered it
};

/// The channel metadata of `t` (every key above except kKeyInstanceOf).
std::map<std::string, std::string> channel_metadata(const TopicInfo& t);

/// Reads a data channel's metadata back. Missing optional QoS keys take the DDS defaults of a
/// best-effort volatile writer; a malformed value throws Error naming `where` (e.g. "file.mcap channel 3
/// `robot/state`"), the key and the value. kKeyType is required.
TopicInfo topic_info(const std::string& topic, const std::map<std::string, std::string>& metadata,
                     const std::string& where);

/// The instance channel's topic of keyed topic `topic` ("_pbd/instances/robot/state").
std::string instance_topic(const std::string& topic);
/// True for instance channels (by topic prefix and encoding); such channels are not DDS topics.
bool is_instance_channel(const std::string& topic, const std::string& message_encoding);

/// One instance record: the sample kind and its key hash.
struct InstanceRecord {
  raw::Sample::Kind kind = raw::Sample::Kind::Data;
  raw::KeyHash key{};
};
inline constexpr size_t kInstanceRecordSize = 17;
/// kind byte (0 data, 1 disposed, 2 unregistered) then the 16 key bytes.
std::array<uint8_t, kInstanceRecordSize> encode_instance(const InstanceRecord& r);
/// False (with `error` naming the size or kind byte) for bytes that are not an instance record.
bool decode_instance(const uint8_t* data, size_t size, InstanceRecord& out, std::string* error = nullptr);

}  // namespace pbd::bag
