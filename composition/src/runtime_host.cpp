// pbd runtime — ProcessHost: one participant, the components of one process, heartbeats.
#include "runtime_core.hpp"

#include <pbd/msg/System.h>
#include <pbd/msg/SystemPubSubTypes.h>
#include <pbd/msg/type_list.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <unistd.h>

#include <cmath>

namespace pbd {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string StartReport::str() const {
  std::string s;
  for (const auto& f : failures) {
    s += (s.empty() ? "" : "\n") + f;
  }
  return s;
}

QosSpec status_qos() { return QosSpec::latched(); }

namespace {

eprosima::fastrtps::Duration_t seconds(double s) { return eprosima::fastrtps::Duration_t(s); }

void apply_common(const QosSpec& q, dds::ReliabilityQosPolicy& rel, dds::DurabilityQosPolicy& dur,
                  dds::HistoryQosPolicy& hist, dds::ResourceLimitsQosPolicy& res, dds::DeadlineQosPolicy& deadline,
                  dds::LifespanQosPolicy& lifespan) {
  rel.kind = q.reliability == QosSpec::Reliability::Reliable ? dds::RELIABLE_RELIABILITY_QOS
                                                              : dds::BEST_EFFORT_RELIABILITY_QOS;
  rel.max_blocking_time = seconds(0.1);
  dur.kind = q.durability == QosSpec::Durability::TransientLocal ? dds::TRANSIENT_LOCAL_DURABILITY_QOS
                                                                  : dds::VOLATILE_DURABILITY_QOS;
  const int32_t depth = std::max<int32_t>(q.depth, 1);
  hist.kind = q.history == QosSpec::History::KeepAll ? dds::KEEP_ALL_HISTORY_QOS : dds::KEEP_LAST_HISTORY_QOS;
  hist.depth = depth;
  // Limits consistent with Fast DDS's check (max_samples >= max_instances * max_samples_per_instance);
  // memory is allocated as needed (allocated_samples is only the initial reservation).
  res.max_instances = 256;
  res.max_samples_per_instance = q.history == QosSpec::History::KeepAll ? 10000 : depth;
  res.max_samples = res.max_instances * res.max_samples_per_instance;
  res.allocated_samples = std::min(depth, 64);
  if (q.deadline_s > 0) {
    deadline.period = seconds(q.deadline_s);
  }
  if (q.lifespan_s > 0) {
    lifespan.duration = seconds(q.lifespan_s);
  }
}

dds::DataWriterQos writer_qos(const QosSpec& q) {
  dds::DataWriterQos w = dds::DATAWRITER_QOS_DEFAULT;
  apply_common(q, w.reliability(), w.durability(), w.history(), w.resource_limits(), w.deadline(), w.lifespan());
  w.reliable_writer_qos().times.heartbeatPeriod = seconds(0.1);
  w.data_sharing().off();
  w.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
  return w;
}

dds::DataReaderQos reader_qos(const QosSpec& q) {
  dds::DataReaderQos r = dds::DATAREADER_QOS_DEFAULT;
  apply_common(q, r.reliability(), r.durability(), r.history(), r.resource_limits(), r.deadline(), r.lifespan());
  r.data_sharing().off();
  return r;
}

/// TopicTraits<T>::schema_version by DDS type name, for every topic type of this build (0: unknown).
uint16_t schema_version_of(const std::string& type_name) {
#define PBD_DETAIL_VERSION(Name)                                                      \
  if (type_name == TopicTraits<pbd::msg::Name>::type_name) {                          \
    return TopicTraits<pbd::msg::Name>::schema_version;                               \
  }
  PBD_IDL_FOR_EACH_TOPIC_TYPE(PBD_DETAIL_VERSION)
#undef PBD_DETAIL_VERSION
  return 0;
}

/// The registered type of every port: the generated TopicDataType, except that serialize() stamps the
/// type's schema_version into the CDR bytes when the sample says 0 (idl/README.md: writers set it; the
/// generated constructor leaves 0). Done on the serialized payload, never on the caller's sample: it
/// stays const, nothing is copied or allocated. Every topic type's first member is `unsigned short
/// schema_version` (checked by the IDL scanner), i.e. payload bytes 4..5 after the encapsulation header
/// (bytes 0..1: 0x0000 big-endian CDR, 0x0001 little-endian). Fast DDS serializes every sample, also for
/// readers in the same process, so every reader sees the stamped version.
class VersionStampingType : public dds::TopicDataType {
public:
  VersionStampingType(dds::TopicDataType* inner, uint16_t version) : inner_(inner), version_(version) {
    setName(inner_->getName());
    m_typeSize = inner_->m_typeSize;
    m_isGetKeyDefined = inner_->m_isGetKeyDefined;
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    if (!inner_->serialize(data, payload)) {
      return false;
    }
    if (version_ != 0 && payload->length >= 6 && payload->data[0] == 0 && payload->data[1] <= 1 &&
        payload->data[4] == 0 && payload->data[5] == 0) {
      const bool little = payload->data[1] == 1;
      payload->data[4] = static_cast<uint8_t>(little ? version_ & 0xff : version_ >> 8);
      payload->data[5] = static_cast<uint8_t>(little ? version_ >> 8 : version_ & 0xff);
    }
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    return inner_->deserialize(payload, data);
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return inner_->getSerializedSizeProvider(data);
  }
  void* createData() override { return inner_->createData(); }
  void deleteData(void* data) override { inner_->deleteData(data); }
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* ihandle, bool force_md5 = false) override {
    return inner_->getKey(data, ihandle, force_md5);
  }
  bool is_bounded() const override { return inner_->is_bounded(); }
  bool is_plain() const override { return inner_->is_plain(); }
  bool construct_sample(void* memory) const override { return inner_->construct_sample(memory); }

private:
  std::unique_ptr<dds::TopicDataType> inner_;
  uint16_t version_;
};

std::string host_name() {
  char buf[256] = {0};
  if (::gethostname(buf, sizeof buf - 1) != 0) {
    return "";
  }
  return buf;
}

}  // namespace

struct ProcessHost::Impl {
  Composition composition;
  const ProcessSpec* proc = nullptr;
  std::string machine;
  HostOptions options;
  std::shared_ptr<Clock> clock;
  FakeClock* fake = nullptr;

  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  std::map<std::string, dds::Topic*> topics;            // topic name -> topic
  std::map<std::string, std::string> topic_types;       // topic name -> type name
  std::map<std::string, dds::TypeSupport> types;         // type name -> registered type
  std::vector<std::unique_ptr<detail::ComponentCore>> cores;

  dds::DataWriter* status_writer = nullptr;
  pbd::msg::ComponentStatus status_sample;
  std::string host;
  std::mutex hb_mutex;
  std::condition_variable hb_cv;
  bool hb_dirty = true;
  bool hb_stop = false;
  std::thread hb_thread;
  std::mutex lifecycle_mutex;   // start / shutdown
  bool shut_down = false;

  void log(Logger::Level level, const std::string& m) {
    if (level >= options.min_level && options.log_sink) {
      options.log_sink(level, "[" + proc->name + "]", m);
    }
  }

  dds::Topic* topic_for(const std::string& name, const PortInfo& port, const ComponentSpec::PortBinding& b,
                        const std::string& who) {
    auto it = topics.find(name);
    if (it != topics.end()) {
      if (topic_types[name] != port.type_name) {
        throw ConfigError(who + ": topic `" + name + "` has type " + port.type_name +
                          " here but another port of this process uses it with type " + topic_types[name]);
      }
      return it->second;
    }
    if (!types.count(port.type_name)) {
      dds::TypeSupport ts(new VersionStampingType(static_cast<dds::TopicDataType*>(b.make_type_support()),
                                                  schema_version_of(port.type_name)));
      ts->auto_fill_type_information(false);
      ts->auto_fill_type_object(false);
      if (ts.register_type(participant) != ReturnCode_t::RETCODE_OK) {
        throw ConfigError(who + ": Fast DDS refused to register type " + port.type_name);
      }
      types.emplace(port.type_name, ts);
    }
    dds::Topic* t = participant->create_topic(name, port.type_name, dds::TOPIC_QOS_DEFAULT);
    if (!t) {
      throw ConfigError(who + ": Fast DDS refused to create topic `" + name + "`");
    }
    topics[name] = t;
    topic_types[name] = port.type_name;
    return t;
  }

  void bind_ports(detail::ComponentCore& core) {
    const ComponentSpec& spec = core.spec();
    const ComponentInstance& inst = core.instance();
    for (size_t i = 0; i < spec.ports.size(); ++i) {
      const PortInfo& port = spec.ports[i];
      const auto& b = spec.bindings[i];
      const std::string who = inst.where.file.empty() ? "component `" + inst.name + "` port `" + port.name + "`"
                                                      : inst.where.str() + ": component `" + inst.name + "` port `" +
                                                            port.name + "`";
      const std::string topic_name = inst.topic_of(port);
      dds::Topic* topic = topic_for(topic_name, port, b, who);
      auto profile = inst.qos_profiles.find(port.name);
      if (port.direction == Direction::Read) {
        dds::DataReaderQos q = reader_qos(port.qos);
        if (profile != inst.qos_profiles.end() &&
            subscriber->get_datareader_qos_from_profile(profile->second, q) != ReturnCode_t::RETCODE_OK) {
          throw ConfigError(who + ": no data reader profile `" + profile->second + "` in QoS file `" +
                            composition.dds.qos_file + "`");
        }
        if (b.keyed) {
          q.expects_inline_qos(true);   // Fast DDS 2.9 (Debian) asserts on keyed readers without it
        }
        detail::InputBase* input = b.input(core.component());
        auto rp = std::make_unique<detail::ReaderPort>(core, input, topic_name, port);
        input->bind(rp.get());
        dds::StatusMask mask = dds::StatusMask::data_available() << dds::StatusMask::requested_deadline_missed();
        dds::DataReader* r = subscriber->create_datareader(topic, q, rp.get(), mask);
        if (!r) {
          throw ConfigError(who + ": Fast DDS refused to create the reader of `" + topic_name + "` (QoS " +
                            port.qos.describe() + ")");
        }
        rp->set_reader(r);
        core.readers().push_back(std::move(rp));
      } else {
        dds::DataWriterQos q = writer_qos(port.qos);
        if (profile != inst.qos_profiles.end() &&
            publisher->get_datawriter_qos_from_profile(profile->second, q) != ReturnCode_t::RETCODE_OK) {
          throw ConfigError(who + ": no data writer profile `" + profile->second + "` in QoS file `" +
                            composition.dds.qos_file + "`");
        }
        auto wp = std::make_unique<detail::WriterPort>(core, topic_name, port);
        dds::DataWriter* w = publisher->create_datawriter(topic, q, nullptr, dds::StatusMask::none());
        if (!w) {
          throw ConfigError(who + ": Fast DDS refused to create the writer of `" + topic_name + "` (QoS " +
                            port.qos.describe() + ")");
        }
        wp->set_writer(w);
        b.output(core.component())->bind(wp.get());
        core.writers().push_back(std::move(wp));
      }
    }
  }

  void mark_dirty() {
    {
      std::lock_guard<std::mutex> lock(hb_mutex);
      hb_dirty = true;
    }
    hb_cv.notify_one();
  }

  void publish_status() {
    if (!status_writer) {
      return;
    }
    auto& s = status_sample;
    for (auto& c : cores) {
      s.schema_version(pbd::msg::ComponentStatus_SCHEMA_VERSION);
      s.name(c->name());
      s.component_type(c->spec().type);
      s.process(proc->name);
      s.machine(machine);
      s.host(host);
      s.pid(static_cast<int32_t>(::getpid()));
      s.state(static_cast<pbd::msg::LifecycleState>(static_cast<int>(c->state())));
      s.reason(c->reason());
      s.stamp_ns(clock->now_ns());
      s.state_since_ns(c->state_since_ns());
      s.period_s(options.heartbeat_period_s);
      s.samples_in(c->samples_in.load());
      s.samples_out(c->samples_out.load());
      s.samples_refused(c->samples_refused.load());
      s.writes_refused(c->writes_refused.load());
      s.errors(c->errors.load());
      s.restarts(options.restarts);
      status_writer->write(&s);
    }
  }

  void heartbeat_loop() {
    std::unique_lock<std::mutex> lock(hb_mutex);
    const auto period = std::chrono::duration<double>(options.heartbeat_period_s > 0 ? options.heartbeat_period_s : 1.0);
    while (!hb_stop) {
      hb_cv.wait_for(lock, period, [this] { return hb_stop || hb_dirty; });
      if (hb_stop) {
        break;
      }
      hb_dirty = false;
      lock.unlock();
      publish_status();
      lock.lock();
    }
  }
};

ProcessHost::ProcessHost(const Composition& composition, const std::string& process, HostOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.composition = composition;
  d.options = std::move(options);
  if (!d.options.log_sink) {
    d.options.log_sink = &stderr_log_sink;
  }
  d.clock = d.options.clock ? d.options.clock : std::make_shared<SystemClock>();
  d.fake = dynamic_cast<FakeClock*>(d.clock.get());
  d.proc = d.composition.process(process);
  if (!d.proc) {
    std::string known;
    for (const auto& p : d.composition.processes) {
      known += (known.empty() ? "" : ", ") + p.name;
    }
    throw ConfigError("process `" + process + "` is not in composition `" + d.composition.name +
                      "` (processes: " + (known.empty() ? "none" : known) + ")");
  }
  d.machine = d.options.machine.empty() ? d.proc->machine : d.options.machine;
  d.host = host_name();

  // Resolve every type and parameter before touching DDS; report every problem at once.
  std::vector<std::string> errors;
  if (d.options.load_plugins) {
    for (const auto& plugin : d.composition.plugins) {
      try {
        Registry::global().load_plugin(plugin);
      } catch (const std::exception& e) {
        errors.push_back(e.what());
      }
    }
  }
  std::vector<const ComponentSpec*> specs;
  for (const auto& inst : d.proc->components) {
    const std::string at = inst.where.file.empty() ? "" : inst.where.str() + ": ";
    try {
      const ComponentSpec& spec = Registry::global().get(inst.type);
      specs.push_back(&spec);
      for (const auto& [key, value] : inst.params) {
        if (!spec.find_param(key)) {
          std::string known;
          for (const auto& p : spec.params) {
            known += (known.empty() ? "" : ", ") + p.name;
          }
          errors.push_back(at + "component `" + inst.name + "` (" + inst.type + "): unknown parameter `" + key +
                           "` (parameters: " + (known.empty() ? "none" : known) + ")");
        }
      }
    } catch (const std::exception& e) {
      specs.push_back(nullptr);
      errors.push_back(at + "component `" + inst.name + "`: " + e.what());
    }
  }
  if (!errors.empty()) {
    std::string all;
    for (const auto& e : errors) {
      all += (all.empty() ? "" : "\n") + e;
    }
    throw ConfigError(all);
  }

  try {
    int index = 0;   // the process index: a participant id unique in the composition (unicast peers)
    while (&d.composition.processes[static_cast<size_t>(index)] != d.proc) {
      ++index;
    }
    d.participant = create_participant(d.composition, d.machine, "pbd/" + d.composition.name + "/" + d.proc->name,
                                       false, d.composition.dds.discovery == DiscoveryMode::Unicast ? index : -1);
    d.publisher = d.participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT, nullptr, dds::StatusMask::none());
    d.subscriber = d.participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT, nullptr, dds::StatusMask::none());
    if (!d.publisher || !d.subscriber) {
      throw ConfigError("Fast DDS refused to create the publisher/subscriber of process `" + d.proc->name + "`");
    }
    {  // heartbeats
      PortInfo status_port;
      status_port.name = "status";
      status_port.topic = status_topic();
      status_port.type_name = TopicTraits<pbd::msg::ComponentStatus>::type_name;
      status_port.qos = status_qos();
      ComponentSpec::PortBinding b;
      b.make_type_support = []() -> void* { return new pbd::msg::ComponentStatusPubSubType(); };
      dds::Topic* t = d.topic_for(status_topic(), status_port, b, "process `" + d.proc->name + "` heartbeats");
      d.status_writer = d.publisher->create_datawriter(t, writer_qos(status_qos()), nullptr, dds::StatusMask::none());
    }

    for (size_t i = 0; i < d.proc->components.size(); ++i) {
      const ComponentInstance& inst = d.proc->components[i];
      const ComponentSpec& spec = *specs[i];
      auto core = std::make_unique<detail::ComponentCore>(spec, inst, d.proc->name, *d.clock, d.fake,
                                                          d.options.log_sink, d.options.min_level,
                                                          [impl = impl_.get()] { impl->mark_dirty(); });
      for (size_t p = 0; p < spec.params.size(); ++p) {
        auto it = inst.params.find(spec.params[p].name);
        if (it == inst.params.end()) {
          continue;   // the field keeps its in-class default
        }
        try {
          spec.set_param[p](core->component(), it->second);
        } catch (const std::exception& e) {
          auto w = inst.param_where.find(it->first);
          const std::string at = w != inst.param_where.end() ? w->second.str() + ": "
                                 : inst.where.file.empty()  ? ""
                                                            : inst.where.str() + ": ";
          throw ConfigError(at + "component `" + inst.name + "`: " + e.what());
        }
      }
      d.bind_ports(*core);
      core->executor().start();
      d.cores.push_back(std::move(core));
    }
  } catch (...) {
    shutdown();
    throw;
  }
  d.hb_thread = std::thread([impl = impl_.get()] { impl->heartbeat_loop(); });
}

ProcessHost::~ProcessHost() { shutdown(); }

StartReport ProcessHost::start() {
  StartReport report = configure_all();
  if (report.ok) {
    report = activate_all();
  }
  return report;
}

namespace {
void add_failure(StartReport& report, detail::ComponentCore& c, const char* step) {
  report.ok = false;
  const std::string reason = c.reason();
  report.failures.push_back("component `" + c.name() + "` (" + c.spec().type + "): " + step + " failed" +
                            (reason.empty() ? std::string() : ": " + reason));
}

/// A lifecycle request after shutdown is refused with a failure naming the process.
bool refused_after_shutdown(bool shut_down, const std::string& process, StartReport& report) {
  if (shut_down) {
    report.ok = false;
    report.failures.push_back("process `" + process + "` is shut down");
  }
  return shut_down;
}
}  // namespace

StartReport ProcessHost::configure_all() {
  Impl& d = *impl_;
  std::lock_guard<std::mutex> lock(d.lifecycle_mutex);
  StartReport report;
  if (refused_after_shutdown(d.shut_down, d.proc->name, report)) {
    return report;
  }
  for (auto& c : d.cores) {
    if (!c->configure()) {
      add_failure(report, *c, "configure");
    }
  }
  if (!report.ok) {
    d.log(Logger::Level::Error, "configure failed:\n" + report.str());
  }
  d.mark_dirty();
  return report;
}

StartReport ProcessHost::activate_all() {
  Impl& d = *impl_;
  std::lock_guard<std::mutex> lock(d.lifecycle_mutex);
  StartReport report;
  if (refused_after_shutdown(d.shut_down, d.proc->name, report)) {
    return report;
  }
  std::vector<detail::ComponentCore*> activated;
  for (auto& c : d.cores) {
    if (c->state() == LifecycleState::Active) {
      continue;
    }
    if (c->activate()) {
      activated.push_back(c.get());
    } else {
      add_failure(report, *c, c->state() == LifecycleState::Unconfigured ? "activate (not configured)" : "activate");
      break;
    }
  }
  if (!report.ok) {   // all or nothing: undo the activations
    for (auto it = activated.rbegin(); it != activated.rend(); ++it) {
      (*it)->deactivate();
    }
    d.log(Logger::Level::Error, "activation failed, " + std::to_string(activated.size()) +
                                    " component(s) deactivated again:\n" + report.str());
  } else {
    d.log(Logger::Level::Info, std::to_string(d.cores.size()) + " component(s) active");
  }
  d.mark_dirty();
  return report;
}

void ProcessHost::deactivate_all() {
  Impl& d = *impl_;
  std::lock_guard<std::mutex> lock(d.lifecycle_mutex);
  for (auto it = d.cores.rbegin(); it != d.cores.rend(); ++it) {
    (*it)->deactivate();
  }
  d.mark_dirty();
}

void ProcessHost::shutdown() {
  Impl& d = *impl_;
  std::lock_guard<std::mutex> lock(d.lifecycle_mutex);
  if (d.shut_down) {
    return;
  }
  d.shut_down = true;
  for (auto it = d.cores.rbegin(); it != d.cores.rend(); ++it) {
    (*it)->deactivate();
  }
  for (auto& c : d.cores) {   // no more deliveries from Fast DDS threads
    for (auto& r : c->readers()) {
      if (auto* reader = r->reader()) {
        reader->set_listener(nullptr);
      }
      r->close();
    }
  }
  for (auto it = d.cores.rbegin(); it != d.cores.rend(); ++it) {
    (*it)->executor().stop();
  }
  for (auto it = d.cores.rbegin(); it != d.cores.rend(); ++it) {
    (*it)->shutdown();
  }
  {
    std::lock_guard<std::mutex> hb(d.hb_mutex);
    d.hb_stop = true;
  }
  d.hb_cv.notify_all();
  if (d.hb_thread.joinable()) {
    d.hb_thread.join();
  }
  d.publish_status();   // Finalized, kept by transient-local readers until the participant goes
  if (d.participant) {
    d.participant->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(d.participant);
    d.participant = nullptr;
  }
  for (auto it = d.cores.rbegin(); it != d.cores.rend(); ++it) {
    it->reset();
  }
  d.cores.clear();
  d.status_writer = nullptr;
}

Component* ProcessHost::component(const std::string& name) {
  for (auto& c : impl_->cores) {
    if (c->name() == name) {
      return &c->component();
    }
  }
  return nullptr;
}

std::vector<ComponentStatusView> ProcessHost::status() const {
  std::vector<ComponentStatusView> out;
  for (const auto& c : impl_->cores) {
    ComponentStatusView v;
    v.name = c->name();
    v.type = c->spec().type;
    v.state = c->state();
    v.reason = c->reason();
    v.samples_in = c->samples_in.load();
    v.samples_out = c->samples_out.load();
    v.samples_refused = c->samples_refused.load();
    v.writes_refused = c->writes_refused.load();
    v.errors = c->errors.load();
    out.push_back(std::move(v));
  }
  return out;
}

bool ProcessHost::any_error() const {
  for (const auto& c : impl_->cores) {
    if (c->state() == LifecycleState::Error) {
      return true;
    }
  }
  return false;
}

dds::DomainParticipant* ProcessHost::participant() { return impl_->participant; }
const std::string& ProcessHost::process() const { return impl_->proc->name; }
const std::string& ProcessHost::machine() const { return impl_->machine; }

}  // namespace pbd
