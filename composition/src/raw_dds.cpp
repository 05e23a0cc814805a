// pbd — raw topics and discovery (raw.hpp): a byte-copying TopicDataType registered under the remote type
// name, readers and writers of it, and a discovery listener whose events are delivered on an event thread.
#include <pbd/raw.hpp>
#include <pbd/runtime.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

namespace fdds = ::eprosima::fastdds::dds;
namespace rtps = ::eprosima::fastrtps::rtps;
using eprosima::fastrtps::types::ReturnCode_t;

namespace pbd::raw {

std::string Qos::describe() const {
  std::ostringstream o;
  o << (reliable ? "reliable" : "best-effort") << (transient_local ? " transient-local" : " volatile");
  if (deadline_s > 0) o << ", deadline " << deadline_s << " s";
  if (exclusive_ownership) o << ", exclusive ownership (strength " << ownership_strength << ")";
  if (lifespan_s > 0) o << ", lifespan " << lifespan_s << " s";
  o << ", ";
  if (representations.empty()) {
    o << "XCDR1";
  } else {
    for (size_t i = 0; i < representations.size(); ++i) o << (i ? "/" : "") << representations[i];
  }
  return o.str();
}

namespace {

std::string guid_text(const rtps::GUID_t& g) {
  std::ostringstream o;
  o << g;
  return o.str();
}
std::string prefix_text(const rtps::GuidPrefix_t& p) {
  std::ostringstream o;
  o << p;
  return o.str();
}

double seconds(const eprosima::fastrtps::Duration_t& d) {
  if (d == eprosima::fastrtps::c_TimeInfinite) return 0;
  return static_cast<double>(d.seconds) + static_cast<double>(d.nanosec) * 1e-9;
}
eprosima::fastrtps::Duration_t duration(double s) {
  return s > 0 ? eprosima::fastrtps::Duration_t(s) : eprosima::fastrtps::c_TimeInfinite;
}

const char* representation_name(fdds::DataRepresentationId_t r) {
  switch (r) {
    case fdds::XCDR_DATA_REPRESENTATION: return "XCDR1";
    case fdds::XML_DATA_REPRESENTATION: return "XML";
    case fdds::XCDR2_DATA_REPRESENTATION: return "XCDR2";
  }
  return "?";
}
fdds::DataRepresentationId_t representation_id(const std::string& s) {
  if (s == "XCDR2") return fdds::XCDR2_DATA_REPRESENTATION;
  if (s == "XML") return fdds::XML_DATA_REPRESENTATION;
  return fdds::XCDR_DATA_REPRESENTATION;
}

template <class Q>
Qos qos_of(const Q& q, bool writer) {
  Qos o;
  o.reliable = q.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS;
  o.transient_local = q.m_durability.kind != fdds::VOLATILE_DURABILITY_QOS;
  o.deadline_s = seconds(q.m_deadline.period);
  o.exclusive_ownership = q.m_ownership.kind == fdds::EXCLUSIVE_OWNERSHIP_QOS;
  for (auto r : q.representation.m_value) o.representations.push_back(representation_name(r));
  (void)writer;
  return o;
}

/// The instance of keyed samples whose key could not be computed.
const KeyHash& unknown_key() {
  static const KeyHash k{'p', 'b', 'd', ':', 'n', 'o', '-', 'k', 'e', 'y', 0, 0, 0, 0, 0, 1};
  return k;
}

/// A TopicDataType that knows no layout: registered under the remote type name, it copies the bytes.
class RawType : public fdds::TopicDataType {
public:
  RawType(const std::string& name, bool keyed, KeyFunction key_fn) : key_fn_(std::move(key_fn)) {
    setName(name.c_str());
    m_typeSize = 4096;              // initial payload size; bigger samples grow the buffer
    m_isGetKeyDefined = keyed;      // the topic kind must match the writer's
    auto_fill_type_object(false);   // match on the type name only
    auto_fill_type_information(false);
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const auto& v = static_cast<Sample*>(data)->cdr;
    if (payload->max_size < v.size()) payload->reserve(static_cast<uint32_t>(v.size()));
    std::copy(v.begin(), v.end(), payload->data);
    payload->length = static_cast<uint32_t>(v.size());
    if (v.size() >= 2) payload->encapsulation = v[1] & 1 ? CDR_LE : CDR_BE;
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    auto* s = static_cast<Sample*>(data);
    s->cdr.assign(payload->data, payload->data + payload->length);
    s->has_key = false;
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<uint32_t>(static_cast<Sample*>(data)->cdr.size()); };
  }
  void* createData() override { return new Sample(); }
  void deleteData(void* data) override { delete static_cast<Sample*>(data); }
  /// The instance: the sample's own key (a replayed sample), else computed from the bytes. Fast DDS asks
  /// for it when a keyed sample arrives without a key hash inline (another vendor's writer); a sample
  /// whose key cannot be computed goes to one marker instance (reported as has_key == false) rather
  /// than being left without an instance in the reader's history.
  bool getKey(void* data, rtps::InstanceHandle_t* handle, bool) override {
    if (!m_isGetKeyDefined) return false;
    auto* s = static_cast<Sample*>(data);
    KeyHash k{};
    if (s->has_key) {
      k = s->key;
    } else if (!key_fn_ || !key_fn_(getName(), s->cdr.data(), s->cdr.size(), k)) {
      k = unknown_key();
    }
    std::memcpy(handle->value, k.data(), 16);
    return true;
  }

private:
  KeyFunction key_fn_;
};

int64_t ns_of(const rtps::Time_t& t) {
  return static_cast<int64_t>(t.seconds()) * 1'000'000'000 + static_cast<int64_t>(t.nanosec());
}

}  // namespace

// ----------------------------------------------------------------------------------------------------
// Reader, Writer

struct Reader::Impl {
  fdds::DomainParticipant* p = nullptr;
  fdds::Subscriber* sub = nullptr;
  fdds::Topic* topic = nullptr;
  fdds::DataReader* r = nullptr;
  std::string topic_name, type;
  bool keyed = false;
  Qos qos;
  std::function<void()> release;   // the Domain's bookkeeping of the topic
  Sample scratch;
};

Reader::Reader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Reader::~Reader() {
  if (impl_->r) impl_->sub->delete_datareader(impl_->r);
  if (impl_->sub) impl_->p->delete_subscriber(impl_->sub);
  if (impl_->release) impl_->release();
}
bool Reader::wait(std::chrono::nanoseconds timeout) {
  if (impl_->r->get_unread_count() > 0) return true;
  const auto ns = std::max<int64_t>(timeout.count(), 0);
  return impl_->r->wait_for_unread_message(
      eprosima::fastrtps::Duration_t(static_cast<int32_t>(ns / 1'000'000'000), static_cast<uint32_t>(ns % 1'000'000'000)));
}
bool Reader::take(Sample& out) {
  fdds::SampleInfo info;
  if (impl_->r->take_next_sample(&out, &info) != ReturnCode_t::RETCODE_OK) return false;
  out.kind = info.valid_data ? Sample::Kind::Data
             : info.instance_state == fdds::NOT_ALIVE_DISPOSED_INSTANCE_STATE ? Sample::Kind::Disposed
                                                                              : Sample::Kind::Unregistered;
  if (!info.valid_data) out.cdr.clear();
  out.has_key = impl_->keyed && info.instance_handle.isDefined();
  if (out.has_key) std::memcpy(out.key.data(), info.instance_handle.value, 16);
  if (out.has_key && out.key == unknown_key()) out.has_key = false;
  out.source_time_ns = ns_of(info.source_timestamp);
  out.reception_time_ns = ns_of(info.reception_timestamp);
  out.writer = guid_text(rtps::iHandle2GUID(info.publication_handle));
  out.writer_sequence = info.sample_identity.sequence_number().to64long();
  return true;
}
int Reader::matched_writers() const {
  fdds::SubscriptionMatchedStatus st;
  impl_->r->get_subscription_matched_status(st);
  return st.current_count;
}
uint64_t Reader::lost() const {
  fdds::SampleLostStatus lost;
  fdds::SampleRejectedStatus rejected;
  uint64_t n = 0;
  if (impl_->r->get_sample_lost_status(lost) == ReturnCode_t::RETCODE_OK) n += static_cast<uint64_t>(lost.total_count);
  if (impl_->r->get_sample_rejected_status(rejected) == ReturnCode_t::RETCODE_OK) {
    n += static_cast<uint64_t>(rejected.total_count);
  }
  return n;
}
const std::string& Reader::topic() const { return impl_->topic_name; }
const std::string& Reader::type() const { return impl_->type; }
bool Reader::keyed() const { return impl_->keyed; }
const Qos& Reader::qos() const { return impl_->qos; }

struct Writer::Impl {
  fdds::DomainParticipant* p = nullptr;
  fdds::Publisher* pub = nullptr;
  fdds::DataWriter* w = nullptr;
  std::string topic_name;
  bool keyed = false;
  std::function<void()> release;
};

Writer::Writer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Writer::~Writer() {
  if (impl_->w) impl_->pub->delete_datawriter(impl_->w);
  if (impl_->pub) impl_->p->delete_publisher(impl_->pub);
  if (impl_->release) impl_->release();
}
bool Writer::write(const Sample& s, std::string* error) {
  auto fail = [&](const std::string& m) {
    if (error) *error = "topic `" + impl_->topic_name + "`: " + m;
    return false;
  };
  if (impl_->keyed && !s.has_key) return fail("a keyed topic needs the sample's instance key (has_key)");
  rtps::InstanceHandle_t h;
  if (impl_->keyed) std::memcpy(h.value, s.key.data(), 16);
  auto* data = const_cast<Sample*>(&s);
  ReturnCode_t rc = ReturnCode_t::RETCODE_OK;
  switch (s.kind) {
    case Sample::Kind::Data:
      if (s.cdr.size() < 4) return fail("a sample needs at least the 4-byte encapsulation header");
      if (s.source_time_ns > 0) {
        eprosima::fastrtps::Time_t t(static_cast<int32_t>(s.source_time_ns / 1'000'000'000),
                                     static_cast<uint32_t>(s.source_time_ns % 1'000'000'000));
        rc = impl_->w->write_w_timestamp(data, impl_->keyed ? h : rtps::c_InstanceHandle_Unknown, t);
      } else {
        rc = impl_->w->write(data, impl_->keyed ? h : rtps::c_InstanceHandle_Unknown);
      }
      break;
    case Sample::Kind::Disposed:
      if (!impl_->keyed) return fail("dispose needs a keyed topic");
      rc = impl_->w->dispose(data, h);
      break;
    case Sample::Kind::Unregistered:
      if (!impl_->keyed) return fail("unregister needs a keyed topic");
      rc = impl_->w->unregister_instance(data, h);
      break;
  }
  if (rc != ReturnCode_t::RETCODE_OK) return fail("Fast DDS refused the write (return code " + std::to_string(rc()) + ")");
  return true;
}
int Writer::matched_readers() const {
  fdds::PublicationMatchedStatus st;
  impl_->w->get_publication_matched_status(st);
  return st.current_count;
}
bool Writer::wait_matched(int n, std::chrono::nanoseconds timeout) const {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (matched_readers() < n) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}
bool Writer::wait_acknowledged(std::chrono::nanoseconds timeout) const {
  const auto ns = std::max<int64_t>(timeout.count(), 0);
  const eprosima::fastrtps::Duration_t d(static_cast<int32_t>(ns / 1'000'000'000), static_cast<uint32_t>(ns % 1'000'000'000));
  return impl_->w->wait_for_acknowledgments(d) == ReturnCode_t::RETCODE_OK;
}
const std::string& Writer::topic() const { return impl_->topic_name; }

// ----------------------------------------------------------------------------------------------------
// Domain

struct Domain::Impl : public fdds::DomainParticipantListener {
  fdds::DomainParticipant* p = nullptr;
  bool owned = false;
  rtps::GuidPrefix_t own_prefix;

  mutable std::mutex mutex;
  mutable std::condition_variable cv;
  std::map<rtps::GUID_t, Endpoint> endpoints;
  std::map<std::string, Participant> participants;   // by GUID prefix text

  // Events delivered on the event thread, one callback at a time.
  struct Event {
    Endpoint e;
    bool alive = true;
    int replay_for = 0;                 // != 0: the endpoints known when callback `replay_for` was added
    std::vector<Endpoint> snapshot;
  };
  std::deque<Event> events;
  struct Callback {
    int id;
    bool topic_writers;   // WriterCallback semantics
    std::function<void(const Endpoint&, bool)> fn;
  };
  std::vector<Callback> callbacks;
  int next_id = 1;
  bool stopping = false;
  std::thread events_thread;
  std::thread::id events_thread_id;
  std::mutex dispatch_mutex;   // held while a callback runs (remove_callback waits for it)
  std::map<std::string, int> writers_per_topic;   // for topic_writers callbacks (event-thread view)

  // Registered types and topics, shared by the raw endpoints.
  std::mutex entities_mutex;
  struct TopicEntry {
    fdds::Topic* topic = nullptr;
    int users = 0;
  };
  std::map<std::string, TopicEntry> topics;
  std::map<std::string, std::pair<bool, int>> types;   // type → keyed, users
  KeyFunction key_fn = cdr_key_function();   // the contract's types; set_key_function replaces it
  bool async_publishing = false;             // the composition's dds.transport.async_publishing

  void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.info.m_guid.guidPrefix == own_prefix) return;
    const std::string prefix = prefix_text(info.info.m_guid.guidPrefix);
    std::lock_guard<std::mutex> l(mutex);
    if (info.status == rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT ||
        info.status == rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT) {
      participants.erase(prefix);
      return;
    }
    Participant who;
    who.guid_prefix = prefix;
    who.name = info.info.m_participantName.to_string();
    for (auto it = info.info.m_properties.begin(); it != info.info.m_properties.end(); ++it) {
      who.properties[it->first()] = it->second();
    }
    participants[prefix] = std::move(who);
  }
  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    const bool gone = info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER;
    Endpoint e;
    e.guid = guid_text(info.info.guid());
    e.participant = prefix_text(info.info.guid().guidPrefix);
    e.topic = info.info.topicName().to_string();
    e.type = info.info.typeName().to_string();
    e.writer = true;
    e.keyed = info.info.topicKind() == rtps::WITH_KEY;
    e.qos = qos_of(info.info.m_qos, true);
    e.qos.ownership_strength = static_cast<int32_t>(info.info.m_qos.m_ownershipStrength.value);
    e.qos.lifespan_s = seconds(info.info.m_qos.m_lifespan.duration);
    update(info.info.guid(), e, gone, info.status == rtps::WriterDiscoveryInfo::CHANGED_QOS_WRITER);
  }
  void on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    const bool gone = info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER;
    Endpoint e;
    e.guid = guid_text(info.info.guid());
    e.participant = prefix_text(info.info.guid().guidPrefix);
    e.topic = info.info.topicName().to_string();
    e.type = info.info.typeName().to_string();
    e.writer = false;
    e.keyed = info.info.topicKind() == rtps::WITH_KEY;
    e.qos = qos_of(info.info.m_qos, false);
    update(info.info.guid(), e, gone, info.status == rtps::ReaderDiscoveryInfo::CHANGED_QOS_READER);
  }

  void push_event(const Endpoint& e, bool alive) {
    Event ev;
    ev.e = e;
    ev.alive = alive;
    events.push_back(std::move(ev));
  }

  void update(const rtps::GUID_t& g, const Endpoint& e, bool gone, bool changed) {
    if (g.guidPrefix == own_prefix) return;
    std::lock_guard<std::mutex> l(mutex);
    if (gone) {
      auto it = endpoints.find(g);
      if (it == endpoints.end()) return;
      push_event(it->second, false);
      endpoints.erase(it);
    } else {
      const bool known = endpoints.count(g) > 0;
      endpoints[g] = e;
      if (known && changed) push_event(e, false);   // a QoS change: gone and back with the new QoS
      if (!known || changed) push_event(e, true);
    }
    cv.notify_all();
  }

  void start_events() {
    events_thread = std::thread([this] {
      events_thread_id = std::this_thread::get_id();
      std::unique_lock<std::mutex> l(mutex);
      for (;;) {
        cv.wait(l, [&] { return stopping || !events.empty(); });
        if (stopping) return;
        Event ev = std::move(events.front());
        events.pop_front();
        std::vector<Callback> cbs = callbacks;
        l.unlock();
        dispatch(ev, cbs);
        l.lock();
      }
    });
  }

  void dispatch(const Event& ev, const std::vector<Callback>& cbs) {
    std::lock_guard<std::mutex> d(dispatch_mutex);
    if (ev.replay_for != 0) {
      for (const auto& cb : cbs) {
        if (cb.id != ev.replay_for) continue;
        std::map<std::string, bool> topics_done;
        for (const auto& x : ev.snapshot) {
          if (!still_registered(cb.id)) return;
          if (cb.topic_writers) {
            if (!x.writer || topics_done[x.topic]) continue;
            topics_done[x.topic] = true;
          }
          cb.fn(x, true);
        }
      }
      return;
    }
    bool topic_event = false;
    if (ev.e.writer) {
      int& n = writers_per_topic[ev.e.topic];
      topic_event = ev.alive ? n++ == 0 : --n == 0;
      if (n == 0) writers_per_topic.erase(ev.e.topic);
    }
    for (const auto& cb : cbs) {
      if (!still_registered(cb.id)) continue;
      if (cb.topic_writers && !topic_event) continue;
      cb.fn(ev.e, ev.alive);
    }
  }
  bool still_registered(int id) {
    std::lock_guard<std::mutex> l(mutex);
    for (const auto& c : callbacks) {
      if (c.id == id) return true;
    }
    return false;
  }

  int add_callback(bool topic_writers, std::function<void(const Endpoint&, bool)> fn) {
    // The endpoints known now go to the new callback first, through the event queue (so in order with
    // the news that follow).
    std::lock_guard<std::mutex> l(mutex);
    const int id = next_id++;
    callbacks.push_back({id, topic_writers, std::move(fn)});
    Event ev;
    ev.replay_for = id;
    for (const auto& [g, e] : endpoints) ev.snapshot.push_back(e);
    events.push_back(std::move(ev));
    cv.notify_all();
    return id;
  }

  /// Registers `type` (once) and creates `topic` (once); the returned function releases both.
  std::pair<fdds::Topic*, std::function<void()>> acquire_topic(const std::string& topic, const std::string& type,
                                                               bool keyed);
};

Domain::Domain(const Composition& composition, const std::string& machine, const std::string& participant_name,
               bool introspection)
    : impl_(std::make_unique<Impl>()) {
  if (composition.dds.domain < 0 || composition.dds.domain > 232) {
    throw ConfigError("DDS domain " + std::to_string(composition.dds.domain) + " is outside 0..232");
  }
  const auto qos = make_participant_qos(composition, machine, participant_name, introspection);
  // Listener installed with StatusMask::none(): with data_on_readers in the mask the participant would
  // swallow the readers' data_available.
  impl_->p = fdds::DomainParticipantFactory::get_instance()->create_participant(
      static_cast<fdds::DomainId_t>(composition.dds.domain), qos, impl_.get(), fdds::StatusMask::none());
  if (!impl_->p) {
    throw ConfigError("cannot join DDS domain " + std::to_string(composition.dds.domain) +
                      " (Fast DDS refused the participant `" + participant_name + "`)");
  }
  impl_->owned = true;
  impl_->async_publishing = composition.dds.transport.async_publishing;
  impl_->own_prefix = impl_->p->guid().guidPrefix;
  impl_->start_events();
}

Domain::Domain(fdds::DomainParticipant* participant) : impl_(std::make_unique<Impl>()) {
  if (!participant) throw ConfigError("raw::Domain: no participant");
  if (participant->get_listener()) {
    throw ConfigError("raw::Domain: the participant already has a listener (discovery would be lost)");
  }
  impl_->p = participant;
  impl_->own_prefix = participant->guid().guidPrefix;
  participant->set_listener(impl_.get(), fdds::StatusMask::none());
  impl_->start_events();
}

Domain::~Domain() {
  impl_->p->set_listener(nullptr);
  {
    std::lock_guard<std::mutex> l(impl_->mutex);
    impl_->stopping = true;
    impl_->cv.notify_all();
  }
  if (impl_->events_thread.joinable()) impl_->events_thread.join();
  {
    std::lock_guard<std::mutex> l(impl_->entities_mutex);
    for (auto& [n, t] : impl_->topics) impl_->p->delete_topic(t.topic);
    for (auto& [n, t] : impl_->types) impl_->p->unregister_type(n);
    impl_->topics.clear();
  }
  if (impl_->owned) {
    impl_->p->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(impl_->p);
  }
}

int Domain::on_endpoint(EndpointCallback cb) { return impl_->add_callback(false, std::move(cb)); }
int Domain::on_topic_writers(WriterCallback cb) { return impl_->add_callback(true, std::move(cb)); }

void Domain::remove_callback(int id) {
  {
    std::lock_guard<std::mutex> l(impl_->mutex);
    impl_->callbacks.erase(std::remove_if(impl_->callbacks.begin(), impl_->callbacks.end(),
                                          [&](const Impl::Callback& c) { return c.id == id; }),
                           impl_->callbacks.end());
  }
  // Wait for a running callback to end, unless we are that callback.
  if (std::this_thread::get_id() != impl_->events_thread_id) {
    std::lock_guard<std::mutex> d(impl_->dispatch_mutex);
  }
}

std::vector<Endpoint> Domain::endpoints() const {
  std::lock_guard<std::mutex> l(impl_->mutex);
  std::vector<Endpoint> out;
  for (const auto& [g, e] : impl_->endpoints) out.push_back(e);
  return out;
}

std::optional<Endpoint> Domain::wait_writer(const std::string& topic, std::chrono::nanoseconds timeout,
                                            const std::atomic<bool>* stop) const {
  const auto end = std::chrono::steady_clock::now() + timeout;
  std::unique_lock<std::mutex> l(impl_->mutex);
  for (;;) {
    for (const auto& [g, e] : impl_->endpoints) {
      if (e.writer && e.topic == topic) return e;
    }
    if ((stop && *stop) || (timeout.count() >= 0 && std::chrono::steady_clock::now() >= end)) return std::nullopt;
    impl_->cv.wait_for(l, std::chrono::milliseconds(100));
  }
}

std::optional<Participant> Domain::participant_info(const std::string& guid_prefix) const {
  std::lock_guard<std::mutex> l(impl_->mutex);
  auto it = impl_->participants.find(guid_prefix);
  if (it == impl_->participants.end()) return std::nullopt;
  return it->second;
}

void Domain::set_key_function(KeyFunction f) {
  std::lock_guard<std::mutex> l(impl_->entities_mutex);
  impl_->key_fn = std::move(f);
}

fdds::DomainParticipant* Domain::participant() { return impl_->p; }

namespace {

}  // namespace

std::pair<fdds::Topic*, std::function<void()>> Domain::Impl::acquire_topic(const std::string& topic,
                                                                           const std::string& type, bool keyed) {
  Impl& d = *this;
  std::lock_guard<std::mutex> l(d.entities_mutex);
  auto ty = d.types.find(type);
  if (ty == d.types.end()) {
    fdds::TypeSupport ts(new RawType(type, keyed, d.key_fn));
    if (ts.register_type(d.p) != ReturnCode_t::RETCODE_OK) {
      throw ConfigError("raw topic `" + topic + "`: Fast DDS refused to register type `" + type +
                        "` (a compiled type of that name is registered on this participant)");
    }
    ty = d.types.emplace(type, std::make_pair(keyed, 0)).first;
  } else if (ty->second.first != keyed) {
    throw ConfigError("raw topic `" + topic + "`: type `" + type + "` is registered here as " +
                      (ty->second.first ? "keyed" : "unkeyed") + ", asked " + (keyed ? "keyed" : "unkeyed"));
  }
  auto& t = d.topics[topic];
  if (!t.topic) {
    t.topic = d.p->create_topic(topic, type, fdds::TOPIC_QOS_DEFAULT);
    if (!t.topic) {
      d.topics.erase(topic);
      throw ConfigError("raw topic `" + topic + "`: Fast DDS refused to create it with type `" + type +
                        "` (is the topic already used with another type on this participant?)");
    }
  }
  ++t.users;
  ++ty->second.second;
  fdds::Topic* result = t.topic;
  Impl* dp = &d;
  return {result, [dp, topic, type] {
            std::lock_guard<std::mutex> ll(dp->entities_mutex);
            auto it = dp->topics.find(topic);
            if (it != dp->topics.end() && --it->second.users == 0) {
              dp->p->delete_topic(it->second.topic);
              dp->topics.erase(it);
            }
            auto ty2 = dp->types.find(type);
            if (ty2 != dp->types.end() && --ty2->second.second == 0) {
              dp->p->unregister_type(type);
              dp->types.erase(ty2);
            }
          }};
}

namespace {

template <class Q>
void apply(Q& q, const Qos& o, int depth) {
  q.reliability().kind = o.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = o.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  q.deadline().period = duration(o.deadline_s);
  q.ownership().kind = o.exclusive_ownership ? fdds::EXCLUSIVE_OWNERSHIP_QOS : fdds::SHARED_OWNERSHIP_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = std::max(depth, 1);
  // Fast DDS's default resource limits allow 10 instances: the 11th instance of a keyed topic (an 11th
  // component's heartbeat, an 11th robot) would be refused. `depth` per instance, up to 4096 instances;
  // memory is allocated as needed (allocated_samples is the initial reservation).
  q.resource_limits().max_instances = 4096;
  q.resource_limits().max_samples_per_instance = std::max(depth, 1);
  q.resource_limits().max_samples = 4096 * std::max(depth, 1);
  q.resource_limits().allocated_samples = std::min(std::max(depth, 1), 64);
}
fdds::DataRepresentationQosPolicy representation_policy(const Qos& o) {
  fdds::DataRepresentationQosPolicy p;
  for (const auto& r : o.representations) p.m_value.push_back(representation_id(r));
  return p;
}

}  // namespace

std::unique_ptr<Reader> Domain::reader(const std::string& topic, const std::string& type, bool keyed, const Qos& qos,
                                       int depth) {
  auto [t, release] = impl_->acquire_topic(topic, type, keyed);
  auto ri = std::make_unique<Reader::Impl>();
  ri->p = impl_->p;
  ri->topic = t;
  ri->topic_name = topic;
  ri->type = type;
  ri->keyed = keyed;
  ri->qos = qos;
  ri->release = release;
  ri->sub = impl_->p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  apply(rq, qos, depth);
  rq.type_consistency().representation = representation_policy(qos);
  rq.deadline().period = eprosima::fastrtps::c_TimeInfinite;   // a reader asks for no deadline: matches any offer
  ri->r = ri->sub ? ri->sub->create_datareader(t, rq) : nullptr;
  if (!ri->r) {
    if (ri->sub) impl_->p->delete_subscriber(ri->sub);
    release();
    throw ConfigError("raw topic `" + topic + "`: Fast DDS refused the reader (" + qos.describe() + ")");
  }
  return std::unique_ptr<Reader>(new Reader(std::move(ri)));
}

std::unique_ptr<Reader> Domain::reader(const Endpoint& w, int depth) {
  Qos q = w.qos;
  q.deadline_s = 0;
  return reader(w.topic, w.type, w.keyed, q, depth);
}

std::unique_ptr<Writer> Domain::writer(const std::string& topic, const std::string& type, bool keyed, const Qos& qos,
                                       int depth) {
  auto [t, release] = impl_->acquire_topic(topic, type, keyed);
  auto wi = std::make_unique<Writer::Impl>();
  wi->p = impl_->p;
  wi->topic_name = topic;
  wi->keyed = keyed;
  wi->release = release;
  wi->pub = impl_->p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  apply(wq, qos, depth);
  wq.representation() = representation_policy(qos);
  wq.ownership_strength().value = static_cast<uint32_t>(std::max(qos.ownership_strength, 0));
  wq.lifespan().duration = duration(qos.lifespan_s);
  wq.data_sharing().off();
  // Unregistered means unregistered (a replay writes what was recorded): without this, Fast DDS's default
  // disposes an instance when it is unregistered and readers see NOT_ALIVE_DISPOSED instead.
  wq.writer_data_lifecycle().autodispose_unregistered_instances = false;
  if (impl_->async_publishing) {
    wq.publish_mode().kind = fdds::ASYNCHRONOUS_PUBLISH_MODE;
    wq.publish_mode().flow_controller_name = flow_controller_name();
  }
  wi->w = wi->pub ? wi->pub->create_datawriter(t, wq) : nullptr;
  if (!wi->w) {
    if (wi->pub) impl_->p->delete_publisher(wi->pub);
    release();
    throw ConfigError("raw topic `" + topic + "`: Fast DDS refused the writer (" + qos.describe() + ")");
  }
  return std::unique_ptr<Writer>(new Writer(std::move(wi)));
}

}  // namespace pbd::raw
