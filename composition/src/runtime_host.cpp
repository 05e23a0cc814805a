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

#include <pthread.h>
#include <sched.h>
#include <csignal>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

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

void apply_common(const QosSpec& q, bool keyed, dds::ReliabilityQosPolicy& rel, dds::DurabilityQosPolicy& dur,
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
  // Bounded, from the declaration: `depth` samples per instance also under KEEP_ALL (a reliable writer
  // then blocks, at most max_blocking_time, rather than the history growing without bound); limits
  // consistent with Fast DDS's check (max_samples >= max_instances * max_samples_per_instance). Memory
  // is allocated as needed (allocated_samples is only the initial reservation).
  res.max_instances = keyed ? 256 : 1;
  res.max_samples_per_instance = depth;
  res.max_samples = res.max_instances * res.max_samples_per_instance;
  res.allocated_samples = std::min(depth, 64);
  if (q.deadline_s > 0) {
    deadline.period = seconds(q.deadline_s);
  }
  if (q.lifespan_s > 0) {
    lifespan.duration = seconds(q.lifespan_s);
  }
}

dds::DataWriterQos writer_qos(const QosSpec& q, bool keyed) {
  dds::DataWriterQos w = dds::DATAWRITER_QOS_DEFAULT;
  apply_common(q, keyed, w.reliability(), w.durability(), w.history(), w.resource_limits(), w.deadline(), w.lifespan());
  w.reliable_writer_qos().times.heartbeatPeriod = seconds(0.1);
  w.data_sharing().off();
  w.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
  return w;
}

dds::DataReaderQos reader_qos(const QosSpec& q, bool keyed) {
  dds::DataReaderQos r = dds::DATAREADER_QOS_DEFAULT;
  apply_common(q, keyed, r.reliability(), r.durability(), r.history(), r.resource_limits(), r.deadline(), r.lifespan());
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

/// The registered type of every port: the generated TopicDataType, except that
///  - serialize() stamps the type's schema_version into the CDR bytes when the sample says 0
///    (idl/README.md: writers set it; the generated constructor leaves 0). Done on the serialized
///    payload, never on the caller's sample: it stays const, nothing is copied or allocated;
///  - deserialize() reads the version first and does not decode a payload of another version (its layout
///    differs): it only sets the sample's schema_version to the one received, or to 0xFFFF when the
///    payload does not decode, so that the reader port drops and counts it (Fast DDS 2.9 ignores a
///    failed deserialize and would hand over a half-filled sample).
/// Every topic type's first member is `unsigned short schema_version` (checked by the IDL scanner), i.e.
/// payload bytes 4..5 after the encapsulation header (bytes 0..1: 0x0000 big-endian CDR, 0x0001 little-
/// endian). Fast DDS serializes every sample, also for readers in the same process.
class VersionStampingType : public dds::TopicDataType {
public:
  VersionStampingType(dds::TopicDataType* inner, uint16_t version, void (*set_version)(void*, uint16_t))
      : inner_(inner), version_(version), set_version_(set_version) {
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
    if (version_ != 0 && set_version_ && payload->length >= 6 && payload->data[0] == 0 && payload->data[1] <= 1) {
      const bool little = payload->data[1] == 1;
      const auto v = static_cast<uint16_t>(little ? payload->data[4] | (payload->data[5] << 8)
                                                  : (payload->data[4] << 8) | payload->data[5]);
      if (v != 0 && v != version_) {
        set_version_(data, v);
        return true;
      }
    }
    if (!inner_->deserialize(payload, data)) {
      if (set_version_) {
        set_version_(data, 0xFFFF);
      }
    }
    return true;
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
  void (*set_version_)(void*, uint16_t);
};

/// Recovery bookkeeping of one component (host recovery thread only).
struct RecoveryState {
  std::vector<double> attempts;   // steady seconds of past attempts (inside the window)
  bool scheduled = false;
  double due_s = 0;
  bool gave_up = false;
};

double steady_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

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
  SteppedClock* stepped = nullptr;
  detail::TopicClock* topic_clock = nullptr;
  detail::RtSettings rt;
  std::unique_ptr<detail::FdPoller> poller;

  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  std::map<std::string, dds::Topic*> topics;            // topic name -> topic
  std::map<std::string, std::string> topic_types;       // topic name -> type name
  std::map<std::string, dds::TypeSupport> types;         // type name -> registered type
  std::vector<std::unique_ptr<detail::ComponentCore>> cores;
  struct ReaderSetup {
    dds::Topic* topic = nullptr;
    dds::DataReaderQos qos;
  };
  std::map<detail::ReaderPort*, ReaderSetup> reader_setup;   // to recreate latched readers on recovery

  dds::DataWriter* status_writer = nullptr;
  pbd::msg::ComponentHeartbeat status_sample;
  std::string host;
  std::mutex hb_mutex;
  std::condition_variable hb_cv;
  bool hb_dirty = true;
  bool hb_stop = false;
  std::thread hb_thread;
  std::mutex lifecycle_mutex;   // start / shutdown / recoveries
  bool shut_down = false;

  std::mutex rec_mutex;
  std::condition_variable rec_cv;
  bool rec_dirty = false;
  bool rec_stop = false;
  bool fatal_sent = false;
  std::atomic<bool> exit_sent{false};   // a component asked the process to exit (once)
  std::map<detail::ComponentCore*, RecoveryState> recovery;
  std::thread rec_thread;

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
                                                  schema_version_of(port.type_name), b.set_version));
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
        dds::DataReaderQos q = reader_qos(port.qos, b.keyed);
        if (profile != inst.qos_profiles.end() &&
            subscriber->get_datareader_qos_from_profile(profile->second, q) != ReturnCode_t::RETCODE_OK) {
          throw ConfigError(who + ": no data reader profile `" + profile->second + "` in QoS file `" +
                            composition.dds.qos_file + "`");
        }
        detail::InputBase* input = b.input(core.component());
        detail::ReaderPort::Effective eff;   // from the QoS in force (an XML profile may change it)
        eff.reliable = q.reliability().kind == dds::RELIABLE_RELIABILITY_QOS;
        eff.latched = q.durability().kind != dds::VOLATILE_DURABILITY_QOS;
        eff.keep_all = q.history().kind == dds::KEEP_ALL_HISTORY_QOS;
        eff.depth = q.history().kind == dds::KEEP_ALL_HISTORY_QOS
                        ? std::max<int32_t>(q.resource_limits().max_samples_per_instance, 1)
                        : std::max<int32_t>(q.history().depth, 1);
        auto rp = std::make_unique<detail::ReaderPort>(core, input, topic_name, port, b,
                                                       types.at(port.type_name).get(), eff);
        input->bind(rp.get());
        dds::StatusMask mask = dds::StatusMask::data_available() << dds::StatusMask::requested_deadline_missed()
                                << dds::StatusMask::sample_lost();
        dds::DataReader* r = subscriber->create_datareader(topic, q, rp.get(), mask);
        if (!r) {
          throw ConfigError(who + ": Fast DDS refused to create the reader of `" + topic_name + "` (QoS " +
                            port.qos.describe() + ")");
        }
        rp->set_reader(r);
        reader_setup[rp.get()] = ReaderSetup{topic, q};
        core.readers().push_back(std::move(rp));
      } else {
        dds::DataWriterQos q = writer_qos(port.qos, b.keyed);
        if (profile != inst.qos_profiles.end() &&
            publisher->get_datawriter_qos_from_profile(profile->second, q) != ReturnCode_t::RETCODE_OK) {
          throw ConfigError(who + ": no data writer profile `" + profile->second + "` in QoS file `" +
                            composition.dds.qos_file + "`");
        }
        if (composition.dds.transport.async_publishing) {   // through the participant's flow controller
          q.publish_mode().kind = dds::ASYNCHRONOUS_PUBLISH_MODE;
          q.publish_mode().flow_controller_name = flow_controller_name();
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
    {
      std::lock_guard<std::mutex> lock(rec_mutex);
      rec_dirty = true;
    }
    rec_cv.notify_one();
  }

  /// A latched input's reader is deleted and created again, so that the writers send their history
  /// anew (what a recovered component had taken is gone with its state).
  void recreate_latched_readers(detail::ComponentCore& core) {
    for (auto& r : core.readers()) {
      auto it = reader_setup.find(r.get());
      if (it == reader_setup.end() || it->second.qos.durability().kind == dds::VOLATILE_DURABILITY_QOS) {
        continue;
      }
      dds::DataReader* old = r->reader();
      if (it == reader_setup.end() || !old) {
        continue;
      }
      old->set_listener(nullptr);
      r->close();
      subscriber->delete_datareader(old);
      r->set_reader(nullptr);
      dds::StatusMask mask = dds::StatusMask::data_available() << dds::StatusMask::requested_deadline_missed()
                                << dds::StatusMask::sample_lost();
      dds::DataReader* fresh = subscriber->create_datareader(it->second.topic, it->second.qos, r.get(), mask);
      r->set_reader(fresh);
      r->reopen();
      if (!fresh) {
        core.fail("recovery: Fast DDS refused to recreate the reader of `" + r->topic() + "`");
      }
    }
  }

  /// A component asked the process to end (ctx().exit_process): the first request goes to the options' handler.
  void exit_request(int code, const std::string& why) {
    if (exit_sent.exchange(true)) {
      return;
    }
    if (options.on_exit_request) {
      options.on_exit_request(code, why);
    } else {
      log(Logger::Level::Warn, "exit requested (code " + std::to_string(code) + ", " + why +
                                   ") but the host has no exit handler: going on");
    }
  }

  void fatal(const std::string& why) {
    if (fatal_sent) {
      return;
    }
    fatal_sent = true;
    log(Logger::Level::Error, why);
    if (options.on_fatal) {
      options.on_fatal(why);
    }
  }

  /// The host's recovery thread: applies `on_component_error` to components in error.
  void recovery_loop() {
    const ErrorPolicy policy = proc->on_component_error;
    const RecoveryPolicy& rp = proc->recovery;
    std::unique_lock<std::mutex> lock(rec_mutex);
    while (!rec_stop) {
      double next = -1;
      const double now = steady_s();
      detail::ComponentCore* due = nullptr;
      for (auto& c : cores) {
        RecoveryState& st = recovery[c.get()];
        if (c->state() != LifecycleState::Error || policy == ErrorPolicy::Stay || st.gave_up) {
          continue;
        }
        if (policy == ErrorPolicy::Exit) {
          st.gave_up = true;
          lock.unlock();
          fatal("component `" + c->name() + "` (" + c->spec().type + ") failed: " + c->reason() +
                "; on_component_error: exit");
          lock.lock();
          continue;
        }
        if (!st.scheduled) {
          auto& a = st.attempts;
          a.erase(std::remove_if(a.begin(), a.end(), [&](double t) { return t <= now - rp.window_s; }), a.end());
          if (static_cast<int>(a.size()) >= rp.max_attempts) {
            st.gave_up = true;
            lock.unlock();
            fatal("component `" + c->name() + "` (" + c->spec().type + "): gave up after " + std::to_string(a.size()) +
                  " recoveries within " + std::to_string(static_cast<int>(rp.window_s)) + " s; last error: " + c->reason());
            lock.lock();
            continue;
          }
          const double delay = std::min(rp.backoff_initial_s * std::pow(2.0, static_cast<double>(a.size())), rp.backoff_max_s);
          st.scheduled = true;
          st.due_s = now + delay;
          log(Logger::Level::Warn, "component `" + c->name() + "` in error (" + c->reason() + "): recovering in " +
                                       std::to_string(delay).substr(0, 5) + " s (attempt " + std::to_string(a.size() + 1) +
                                       " of at most " + std::to_string(rp.max_attempts) + ")");
        }
        if (st.due_s <= now && !due) {
          due = c.get();
        } else if (next < 0 || st.due_s - now < next) {
          next = std::max(0.0, st.due_s - now);
        }
      }
      if (due) {
        RecoveryState& st = recovery[due];
        st.scheduled = false;
        st.attempts.push_back(now);
        lock.unlock();
        recover(*due);
        lock.lock();
        continue;
      }
      if (!rec_dirty) {
        if (next < 0) {
          rec_cv.wait(lock, [&] { return rec_stop || rec_dirty; });
        } else {
          rec_cv.wait_for(lock, std::chrono::duration<double>(next), [&] { return rec_stop || rec_dirty; });
        }
      }
      rec_dirty = false;
    }
  }

  /// Error → cleanup → configure → activate. The component comes up disarmed (no motion by itself).
  void recover(detail::ComponentCore& c) {
    std::lock_guard<std::mutex> lifecycle(lifecycle_mutex);
    if (shut_down || c.state() != LifecycleState::Error) {
      return;
    }
    const std::string was = c.reason();
    if (!c.cleanup()) {
      log(Logger::Level::Error, "recovery of `" + c.name() + "`: on_cleanup failed: " + c.reason());
      return;
    }
    recreate_latched_readers(c);
    if (c.configure() && c.activate()) {
      c.recoveries.fetch_add(1);
      log(Logger::Level::Info, "component `" + c.name() + "` recovered (it had failed: " + was + "); motion outputs disarmed");
    } else {
      log(Logger::Level::Error, "recovery of `" + c.name() + "` failed: " + c.reason());
    }
    mark_dirty();
  }

  void publish_status() {
    if (!status_writer) {
      return;
    }
    auto& s = status_sample;
    for (auto& c : cores) {
      s.schema_version(pbd::msg::ComponentHeartbeat_SCHEMA_VERSION);
      s.composition(composition.name);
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
      s.clock(static_cast<pbd::msg::ClockKind>(static_cast<int>(clock->kind())));
      s.samples_dropped(c->samples_dropped.load());
      s.samples_lost(c->samples_lost.load());
      s.posts_dropped(c->executor().posts_dropped());
      s.recoveries(c->recoveries.load());
      s.stale_inputs(c->stale_inputs());
      s.motion_armed(c->motion_armed());
      const LoopStats ls = c->executor().first_loop_stats();
      s.loop_iterations(ls.iterations);
      s.loop_overruns(ls.overruns);
      s.loop_period_s(static_cast<double>(ls.period_ns) * 1e-9);
      s.loop_late_p50_s(static_cast<double>(ls.late_p50_ns) * 1e-9);
      s.loop_late_p99_s(static_cast<double>(ls.late_p99_ns) * 1e-9);
      s.loop_late_max_s(static_cast<double>(ls.late_max_ns) * 1e-9);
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
  // The process's clock: the options' (tests), the topic clock, or the system clock.
  if (d.options.clock) {
    d.clock = d.options.clock;
  } else if (d.proc->clock.kind == ClockKind::Topic) {
    auto tc = std::make_shared<detail::TopicClock>(SystemClock().now_ns(), [impl = impl_.get()](Logger::Level l, const std::string& m) {
      impl->log(l, m);
    });
    d.topic_clock = tc.get();
    d.clock = tc;
  } else {
    d.clock = std::make_shared<SystemClock>();
  }
  d.stepped = dynamic_cast<SteppedClock*>(d.clock.get());
  // Components own TCP sockets: a peer that goes away must not kill the process with SIGPIPE.
  std::signal(SIGPIPE, SIG_IGN);
  d.rt.priority = d.proc->realtime.priority;
  d.poller = std::make_unique<detail::FdPoller>();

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
  // Real-time settings: applied or refused here, never silently ignored.
  const std::string rt_at = d.proc->where.file.empty() ? "process `" + d.proc->name + "`"
                                                       : d.proc->where.str() + ": process `" + d.proc->name + "`";
  if (!d.proc->realtime.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    const long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    for (int cpu : d.proc->realtime.cpus) {
      if (cpu < 0 || cpu >= ncpu || cpu >= CPU_SETSIZE) {
        errors.push_back(rt_at + ": realtime.cpus: CPU " + std::to_string(cpu) + " does not exist (this machine has CPUs 0.." +
                         std::to_string(ncpu - 1) + ")");
      } else {
        CPU_SET(cpu, &set);
      }
    }
    if (errors.empty() && sched_setaffinity(0, sizeof set, &set) != 0) {
      errors.push_back(rt_at + ": realtime.cpus: CPU affinity refused: " + std::strerror(errno));
    }
  }
  if (d.proc->realtime.priority > 0) {
    int rc = 0;
    std::thread probe([&] {
      sched_param sp{};
      sp.sched_priority = d.proc->realtime.priority;
      rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    });
    probe.join();
    if (rc != 0) {
      errors.push_back(rt_at + ": realtime.priority " + std::to_string(d.proc->realtime.priority) +
                       ": SCHED_FIFO was refused (" + std::strerror(rc) +
                       "): run as root, give the program CAP_SYS_NICE, or allow it with `ulimit -r " +
                       std::to_string(d.proc->realtime.priority) + "` (limits.conf rtprio)");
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
    d.composition.security.identity = d.proc->name;   // DDS-Security: this process's identity (security.hpp)
    d.participant = create_participant(d.composition, d.machine, "pbd/" + d.composition.name + "/" + d.proc->name,
                                       false, d.composition.dds.discovery == DiscoveryMode::Unicast ? index : -1);
    d.publisher = d.participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT, nullptr, dds::StatusMask::none());
    {  // the inputs' readers are created disabled: each is announced when its component first accepts
       // (ComponentCore::enable_readers), never while it would take and refuse what writers send it
      dds::SubscriberQos sq = dds::SUBSCRIBER_QOS_DEFAULT;
      sq.entity_factory().autoenable_created_entities = false;
      d.subscriber = d.participant->create_subscriber(sq, nullptr, dds::StatusMask::none());
    }
    if (!d.publisher || !d.subscriber) {
      throw ConfigError("Fast DDS refused to create the publisher/subscriber of process `" + d.proc->name + "`");
    }
    {  // heartbeats
      PortInfo status_port;
      status_port.name = "status";
      status_port.topic = status_topic();
      status_port.type_name = TopicTraits<pbd::msg::ComponentHeartbeat>::type_name;
      status_port.qos = status_qos();
      ComponentSpec::PortBinding b;
      b.make_type_support = []() -> void* { return new pbd::msg::ComponentHeartbeatPubSubType(); };
      dds::Topic* t = d.topic_for(status_topic(), status_port, b, "process `" + d.proc->name + "` heartbeats");
      d.status_writer = d.publisher->create_datawriter(t, writer_qos(status_qos(), true), nullptr, dds::StatusMask::none());
    }

    for (size_t i = 0; i < d.proc->components.size(); ++i) {
      const ComponentInstance& inst = d.proc->components[i];
      const ComponentSpec& spec = *specs[i];
      auto core = std::make_unique<detail::ComponentCore>(spec, inst, d.proc->name, *d.clock, d.stepped,
                                                          d.options.log_sink, d.options.min_level, d.rt,
                                                          d.poller.get(), [impl = impl_.get()] { impl->mark_dirty(); });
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
      core->set_participant(d.participant);
      core->set_dds_target(&d.composition, d.machine);
      core->set_exit_handler([impl = impl_.get()](int code, const std::string& why) { impl->exit_request(code, why); });
      detail::ComponentCore& bound = *core;
      d.cores.push_back(std::move(core));   // owned by the host before its readers exist: a failure below is
      d.bind_ports(bound);                  // cleaned up by shutdown() (listeners removed before deletion)
      bound.executor().start();
    }
    if (d.topic_clock) {
      d.topic_clock->start(d.participant, d.proc->clock.topic, d.composition.name + "/" + d.proc->name,
                           d.proc->clock.lost_after_s);
    }
  } catch (...) {
    shutdown();
    throw;
  }
  d.hb_thread = std::thread([impl = impl_.get()] { impl->heartbeat_loop(); });
  d.rec_thread = std::thread([impl = impl_.get()] { impl->recovery_loop(); });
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
  {  // no recovery from now on
    std::lock_guard<std::mutex> rec(d.rec_mutex);
    d.rec_stop = true;
  }
  d.rec_cv.notify_all();
  if (d.rec_thread.joinable() && d.rec_thread.get_id() != std::this_thread::get_id()) {
    d.rec_thread.join();
  }
  std::lock_guard<std::mutex> lock(d.lifecycle_mutex);
  if (d.shut_down) {
    return;
  }
  d.shut_down = true;
  if (d.topic_clock) {
    d.topic_clock->stop();   // no more stepping from the clock thread
  }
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
  if (d.poller) {
    d.poller->stop();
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
    v.samples_dropped = c->samples_dropped.load();
    v.samples_lost = c->samples_lost.load();
    v.posts_dropped = c->executor().posts_dropped();
    v.recoveries = c->recoveries.load();
    v.stale_inputs = c->stale_inputs();
    v.motion_armed = c->motion_armed();
    v.loop = c->executor().first_loop_stats();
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

uint64_t ProcessHost::error_count() const {
  uint64_t n = 0;
  for (const auto& c : impl_->cores) {
    n += c->errors.load();
  }
  return n;
}

const Clock& ProcessHost::clock() const { return *impl_->clock; }

dds::DomainParticipant* ProcessHost::participant() { return impl_->participant; }
const std::string& ProcessHost::process() const { return impl_->proc->name; }
const std::string& ProcessHost::machine() const { return impl_->machine; }

}  // namespace pbd
