// pbd — raw topics and discovery: read and write any topic by name as serialized CDR, without compiled
// types, and hear when topics and writers appear or go. The one implementation under `pbd echo`,
// `pbd topics`, the MCAP recorder/player and the perturbation relay.
//
//   pbd::raw::Domain d(composition, machine, "pbd-recorder");     // own participant (or attach to one)
//   d.on_endpoint([&](const pbd::raw::Endpoint& e, bool alive) {  // on the Domain's event thread:
//     if (alive && e.writer) readers.push_back(d.reader(e));      //   creating entities here is fine
//   });
//   pbd::raw::Sample s;
//   while (r->wait(100ms)) while (r->take(s)) store(s.cdr, s.key, s.source_time_ns);   // s.cdr: MCAP `cdr`
//   auto w = d.writer(topic, type, keyed, qos);  w->write(s);      // keyed: s.key is the instance written
//
// Types are matched by name only (no type information on the wire; see ../shared/docs/fastdds_notes.md):
// a raw endpoint registers a byte-copying TopicDataType under the remote type name, with the keyed-ness
// of the topic. A sample is its whole serialized payload, 4-byte encapsulation header included.
#pragma once

#include <pbd/composition.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace eprosima::fastdds::dds {
class DomainParticipant;
}  // namespace eprosima::fastdds::dds

namespace pbd {
class Context;
}  // namespace pbd

namespace pbd::raw {

/// The QoS that decides whether two endpoints match, as discovery announces it (a writer's offer, a
/// reader's request) and as a raw endpoint is created with.
struct Qos {
  bool reliable = false;              ///< RELIABLE (else BEST_EFFORT)
  bool transient_local = false;       ///< TRANSIENT_LOCAL or stronger (else VOLATILE)
  double deadline_s = 0;              ///< 0: infinite [s]
  bool exclusive_ownership = false;   ///< EXCLUSIVE ownership (else SHARED)
  int32_t ownership_strength = 0;     ///< writers with exclusive ownership
  double lifespan_s = 0;              ///< 0: infinite [s]
  /// Data representations: a writer offers the first one, a reader accepts any listed. Empty: XCDR1.
  std::vector<std::string> representations;   ///< "XCDR1", "XML", "XCDR2"
  std::string describe() const;       ///< "reliable transient-local, deadline 0.1 s, exclusive(5), XCDR1"
};

/// An endpoint of another participant, learned from discovery.
struct Endpoint {
  std::string guid;                   ///< endpoint GUID as text
  std::string participant;            ///< GUID prefix of its participant as text
  std::string topic;                  ///< topic name
  std::string type;                   ///< type name (`pbd::msg::RobotState`)
  bool writer = false;                ///< writer (else reader)
  bool keyed = false;                 ///< WITH_KEY topic kind
  Qos qos;                            ///< what it offers (writer) or requests (reader)
};

/// A 16-byte instance key hash (RTPS KeyHash).
using KeyHash = std::array<uint8_t, 16>;

/// One sample as bytes.
struct Sample {
  enum class Kind { Data, Disposed, Unregistered };
  Kind kind = Kind::Data;             ///< Disposed/Unregistered: no bytes, only the key
  std::vector<uint8_t> cdr;           ///< serialized payload, encapsulation header included
  bool has_key = false;               ///< keyed topic: `key` is the instance
  KeyHash key{};                      ///< instance key hash (keyed topics)
  int64_t source_time_ns = 0;         ///< writer's source timestamp [ns since the Unix epoch]
  int64_t reception_time_ns = 0;      ///< local reception time [ns since the Unix epoch]
  std::string writer;                 ///< writer GUID as text (received samples)
  int64_t writer_sequence = 0;        ///< the writer's RTPS sequence number (received samples; 0: unknown).
                                      ///< Per writer they rise by 1 for every sample written, so a gap is a
                                      ///< sample this reader did not get (network loss, history overflow).
};

/// Another participant, learned from discovery: its name and the properties it propagates (participants
/// of this project announce `pbd.host`, `pbd.pid`, `pbd.machine`; see make_participant_qos).
struct Participant {
  std::string guid_prefix;            ///< GUID prefix as text (Endpoint::participant)
  std::string name;                   ///< participant name ("pbd/sim-lab/control")
  std::map<std::string, std::string> properties;   ///< propagated properties
};

/// Computes the key hash of a keyed sample from its bytes when the writer did not send it inline (other
/// vendors need not). Returns false when it cannot (the sample is then refused by Fast DDS).
using KeyFunction = std::function<bool(const std::string& type, const uint8_t* cdr, size_t size, KeyHash& key)>;

/// Key hashes of the IDL contract's keyed types (the IDL text embedded in this build, decoded with
/// pbd::idl_introspect), equal to those Fast DDS's generated types compute; false for other types.
KeyFunction cdr_key_function();

/// A reader of raw samples. Not copyable; destroying it deletes the DDS reader.
class Reader {
public:
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;
  /// Waits until a sample is available (true) or the timeout passed (false).
  bool wait(std::chrono::nanoseconds timeout);
  /// Takes the next sample (data, dispose or unregister); false when none is there.
  bool take(Sample& out);
  int matched_writers() const;        ///< writers matched right now
  /// Samples Fast DDS reported lost (SAMPLE_LOST) or rejected (SAMPLE_REJECTED) for this reader so far.
  uint64_t lost() const;
  const std::string& topic() const;
  const std::string& type() const;
  bool keyed() const;
  const Qos& qos() const;             ///< what it was created with

private:
  friend class Domain;
  struct Impl;
  explicit Reader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// A writer of raw samples (replay, relay). Not copyable; destroying it deletes the DDS writer.
class Writer {
public:
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  /// Writes the bytes (kind Data) as they are; on a keyed topic as instance `s.key` (s.has_key required),
  /// so a replay keeps the recorded instances. Disposed / Unregistered: disposes / unregisters `s.key`.
  /// source_time_ns > 0 is written as the source timestamp. False (with `error`) when refused.
  bool write(const Sample& s, std::string* error = nullptr);
  int matched_readers() const;        ///< readers matched right now
  /// Waits until at least `n` readers are matched (true) or the timeout passed.
  bool wait_matched(int n, std::chrono::nanoseconds timeout) const;
  /// Waits until every matched reliable reader has acknowledged every sample written so far (true), or the
  /// timeout passed (false). Immediate for a best-effort writer. The player drains with it before a clock tick.
  bool wait_acknowledged(std::chrono::nanoseconds timeout) const;
  const std::string& topic() const;

private:
  friend class Domain;
  struct Impl;
  explicit Writer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// A participant's view of a domain: discovery (endpoints of other participants) and raw endpoints.
/// Its readers and writers must be destroyed before it.
class Domain {
public:
  /// Joins the composition's domain (its discovery mode; `introspection`: a discovery-server client is a
  /// SUPER_CLIENT and sees every endpoint). Throws ConfigError when Fast DDS refuses.
  Domain(const Composition& composition, const std::string& machine, const std::string& participant_name,
         bool introspection = true);
  /// Uses an existing participant (e.g. ProcessHost::participant()), which must have no listener yet;
  /// the participant stays the caller's and must outlive this Domain.
  explicit Domain(eprosima::fastdds::dds::DomainParticipant* participant);
  ~Domain();
  Domain(const Domain&) = delete;
  Domain& operator=(const Domain&) = delete;

  /// Called with every endpoint that appears (alive) or goes (!alive); those known already are delivered
  /// first. Callbacks run one at a time on the Domain's own event thread (never on a Fast DDS thread), so
  /// they may create readers and writers. Returns an id for remove_callback.
  using EndpointCallback = std::function<void(const Endpoint& e, bool alive)>;
  int on_endpoint(EndpointCallback cb);
  /// Called when a topic gets its first writer (alive, with that writer) or loses its last (!alive).
  using WriterCallback = std::function<void(const Endpoint& writer, bool alive)>;
  int on_topic_writers(WriterCallback cb);
  /// After it returns the callback is never called again (also when called from inside one).
  void remove_callback(int id);

  /// Endpoints of other participants known now.
  std::vector<Endpoint> endpoints() const;
  /// The participant of GUID prefix `guid_prefix` (Endpoint::participant), if discovery announced it.
  std::optional<Participant> participant_info(const std::string& guid_prefix) const;
  /// Waits for a writer of `topic` (timeout < 0: forever); nullopt on timeout or when `stop` becomes true.
  std::optional<Endpoint> wait_writer(const std::string& topic, std::chrono::nanoseconds timeout,
                                      const std::atomic<bool>* stop = nullptr) const;

  /// A reader of `topic` under the type name `type` (keyed-ness must be the writers'), KEEP_LAST `depth`.
  std::unique_ptr<Reader> reader(const std::string& topic, const std::string& type, bool keyed, const Qos& qos,
                                 int depth = 100);
  /// A reader that matches writer `w` (its reliability, durability, ownership and representation).
  std::unique_ptr<Reader> reader(const Endpoint& w, int depth = 100);
  /// A writer of `topic` under the type name `type`, KEEP_LAST `depth`.
  std::unique_ptr<Writer> writer(const std::string& topic, const std::string& type, bool keyed, const Qos& qos,
                                 int depth = 100);
  /// Computes key hashes of keyed samples that arrive without one (see KeyFunction); set before readers.
  /// Default: cdr_key_function() (the types of this build's IDL contract). A keyed sample whose key
  /// cannot be computed is still delivered, with has_key == false.
  void set_key_function(KeyFunction f);

  eprosima::fastdds::dds::DomainParticipant* participant();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The raw view of the participant of the process that hosts the component of `ctx` (recorder, player
/// components): one Domain per process participant, shared by its components and created on first use;
/// the component drops its pointer in on_cleanup / on_shutdown at the latest. Raw endpoints cannot use a
/// type name that a component of the same process registered compiled, and the topics of the process's own
/// participant are not discovered (a recorder uses own_domain). Throws ConfigError when the
/// context is not the runtime's or its process has no participant yet.
std::shared_ptr<Domain> process_domain(Context& ctx);

/// A participant of its own for the component of `ctx` (a recorder), named `participant_name`, joining the
/// domain as its process does (the composition's discovery mode, transports and QoS, the process's machine).
/// Unlike process_domain it discovers the topics of its own process and may register any type name raw,
/// also one its process registered compiled (`system/heartbeat`); and it learns every participant's name and
/// host from their first announcement. The component owns it (destroy its endpoints first; release it in
/// on_cleanup / on_shutdown at the latest). Throws ConfigError (no host, Fast DDS refused).
std::shared_ptr<Domain> own_domain(Context& ctx, const std::string& participant_name, bool introspection = false);

}  // namespace pbd::raw
