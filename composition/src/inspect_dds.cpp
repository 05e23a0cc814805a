// pbd — live inspection of a DDS domain: topics from discovery, type-agnostic echo (both on pbd::raw, the
// raw topics and discovery API), component heartbeats on system/heartbeat (and system/status of older builds).
#include <pbd/composition_loader.hpp>
#include <pbd/inspect.hpp>
#include <pbd/raw.hpp>
#include <pbd/runtime.hpp>

#include <pbd/msg/System.h>
#include <pbd/msg/SystemPubSubTypes.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <iomanip>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

namespace fdds = ::eprosima::fastdds::dds;
namespace rtps = ::eprosima::fastrtps::rtps;

namespace pbd::inspect {

std::string Target::describe() const {
  std::string s = "domain " + std::to_string(composition.dds.domain);
  if (!composition.file.empty()) s += " (composition " + composition.file + (machine.empty() ? "" : ", machine " + machine) + ")";
  return s;
}

Target domain_target(int domain) {
  if (domain < 0 || domain > 232) throw ConfigError("domain " + std::to_string(domain) + " is out of range 0..232");
  Target t;
  t.composition.dds.domain = domain;
  t.composition.name = "domain-" + std::to_string(domain);
  MachineSpec m;
  m.name = "localhost";
  m.address = "127.0.0.1";
  t.composition.machines.push_back(m);
  return t;
}

Target composition_target(const std::string& file, const std::string& machine) {
  Target t;
  t.composition = load_composition(file);
  if (!machine.empty() && !t.composition.machine(machine)) throw ConfigError("unknown machine `" + machine + "` in " + file);
  t.machine = machine.empty() && !t.composition.machines.empty() ? t.composition.machines.front().name : machine;
  return t;
}

namespace {

using RawSample = std::vector<uint8_t>;

std::string hex(const RawSample& b, size_t max = 256) {
  std::ostringstream o;
  for (size_t i = 0; i < b.size() && i < max; ++i) {
    if (i && i % 32 == 0) o << "\n  ";
    char x[4];
    std::snprintf(x, sizeof x, "%02x", b[i]);
    o << x << (i % 32 == 31 ? "" : " ");
  }
  if (b.size() > max) o << "... (" << b.size() << " bytes)";
  return o.str();
}

const char* state_name(pbd::msg::LifecycleState s) {
  switch (s) {
    case pbd::msg::LIFECYCLE_UNCONFIGURED: return "unconfigured";
    case pbd::msg::LIFECYCLE_INACTIVE: return "inactive";
    case pbd::msg::LIFECYCLE_ACTIVE: return "active";
    case pbd::msg::LIFECYCLE_ERROR: return "error";
    case pbd::msg::LIFECYCLE_FINALIZED: return "finalized";
  }
  return "?";
}

void sleep_s(double s, const std::atomic<bool>* stop = nullptr) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(s);
  while (std::chrono::steady_clock::now() < end && !(stop && *stop)) std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

}  // namespace

std::vector<SeenTopic> discover_topics(const Target& target, double wait_s) {
  raw::Domain d(target.composition, target.machine, "pbd-topics");
  sleep_s(wait_s);
  std::map<std::string, SeenTopic> topics;
  for (const auto& e : d.endpoints()) {
    SeenTopic& t = topics[e.topic];
    t.name = e.topic;
    if (std::find(t.types.begin(), t.types.end(), e.type) == t.types.end()) t.types.push_back(e.type);
    (e.writer ? t.writers : t.readers)++;
    t.keyed = t.keyed || e.keyed;
  }
  std::vector<SeenTopic> out;
  for (auto& [n, t] : topics) out.push_back(std::move(t));
  return out;
}

int echo(const Target& target, const EchoOptions& o, std::ostream& out, const std::atomic<bool>& stop) {
  std::unique_ptr<raw::Domain> d;
  try {
    d = std::make_unique<raw::Domain>(target.composition, target.machine, "pbd-echo");
    d->set_key_function(raw::cdr_key_function());   // keyed writers of other vendors send no key hash
  } catch (const ConfigError& e) {
    std::cerr << "pbd echo: " << e.what() << "\n";
    return 1;
  }
  const auto timeout = o.wait_s > 0 ? std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(o.wait_s))
                                    : std::chrono::nanoseconds(-1);
  const auto w = d->wait_writer(o.topic, timeout, &stop);
  if (!w) {
    if (stop) return 0;
    std::cerr << "pbd echo: no writer of topic `" << o.topic << "` on " << target.describe() << " within " << o.wait_s
              << " s\n";
    return 1;
  }
  std::unique_ptr<raw::Reader> reader;
  try {
    reader = d->reader(*w);
  } catch (const ConfigError& e) {
    std::cerr << "pbd echo: " << e.what() << "\n";
    return 1;
  }
  out << "# topic " << o.topic << " [" << w->type << "]" << (w->keyed ? " keyed" : "") << ", " << w->qos.describe()
      << "\n"
      << std::flush;
  if (!o.decoder) out << "# no IDL decoder in this build: raw CDR bytes shown\n";
  int64_t n = 0;
  raw::Sample sample;
  auto last = std::chrono::steady_clock::now();
  while (!stop && (o.count <= 0 || n < o.count)) {
    if (reader->wait(std::chrono::milliseconds(200))) {
      while (reader->take(sample)) {
        if (sample.kind != raw::Sample::Kind::Data) continue;
        last = std::chrono::steady_clock::now();
        ++n;
        out << "--- " << o.topic << " #" << n << " (" << sample.cdr.size() << " bytes, source time "
            << sample.source_time_ns / 1'000'000'000 << "." << std::setw(9) << std::setfill('0')
            << sample.source_time_ns % 1'000'000'000 << std::setfill(' ') << ")\n";
        std::string text;
        if (o.decoder) {
          try {
            text = o.decoder(w->type, sample.cdr);
          } catch (const std::exception& e) {
            text = std::string("# cannot decode: ") + e.what() + "\n  " + hex(sample.cdr);
          }
        } else {
          text = "  " + hex(sample.cdr);
        }
        out << text << (text.empty() || text.back() != '\n' ? "\n" : "") << std::flush;
        if (o.hex && o.decoder) out << "# bytes:\n  " << hex(sample.cdr, SIZE_MAX) << "\n";
        if (o.count > 0 && n >= o.count) break;
      }
    }
    if (o.wait_s > 0 && std::chrono::steady_clock::now() - last > std::chrono::duration<double>(o.wait_s)) {
      std::cerr << "pbd echo: no sample on `" << o.topic << "` for " << o.wait_s << " s (" << n << " received)\n";
      return 1;
    }
  }
  return 0;
}

namespace {

/// A keep-last-1 reader of heartbeats of type T on `topic`.
template <class PubSub>
fdds::DataReader* status_reader(fdds::DomainParticipant* p, const char* topic_name) {
  fdds::TypeSupport type(new PubSub());
  type.register_type(p);
  fdds::Topic* topic = p->create_topic(topic_name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* sub = topic ? p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT) : nullptr;
  if (!sub) throw ConfigError(std::string("cannot create topic ") + topic_name);
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  const QosSpec q = status_qos();
  rq.reliability().kind = q.reliability == QosSpec::Reliability::Reliable ? fdds::RELIABLE_RELIABILITY_QOS
                                                                         : fdds::BEST_EFFORT_RELIABILITY_QOS;
  rq.durability().kind = q.durability == QosSpec::Durability::TransientLocal ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS
                                                                            : fdds::VOLATILE_DURABILITY_QOS;
  rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 1;
  fdds::DataReader* reader = sub->create_datareader(topic, rq);
  if (!reader) throw ConfigError(std::string("cannot create a reader of ") + topic_name);
  return reader;
}

template <class M>
StatusRow row_of(const M& m, const std::string& composition, int64_t received_ns, int64_t now_ns) {
  StatusRow r;
  r.composition = composition;
  r.machine = m.machine();
  r.host = m.host();
  r.process = m.process();
  r.pid = m.pid();
  r.component = m.name();
  r.type = m.component_type();
  r.state = state_name(m.state());
  r.reason = m.reason();
  // Under a topic clock the stamp is simulated time: the age is then measured from our reception.
  const int64_t stamp = m.clock() == pbd::msg::CLOCK_TOPIC ? received_ns : m.stamp_ns();
  r.age_s = static_cast<double>(now_ns - stamp) * 1e-9;
  r.clock = m.clock() == pbd::msg::CLOCK_TOPIC ? "topic" : m.clock() == pbd::msg::CLOCK_MANUAL ? "manual" : "system";
  r.errors = m.errors();
  r.recoveries = m.recoveries();
  r.samples_dropped = m.samples_dropped();
  r.stale_inputs = m.stale_inputs();
  r.motion_armed = m.motion_armed();
  r.loop_iterations = m.loop_iterations();
  r.loop_overruns = m.loop_overruns();
  r.loop_late_p99_s = m.loop_late_p99_s();
  r.loop_late_max_s = m.loop_late_max_s();
  r.period_s = m.period_s();
  r.stale = m.state() != pbd::msg::LIFECYCLE_FINALIZED && m.period_s() > 0 && r.age_s > 3 * m.period_s();
  r.restarts = m.restarts();
  r.samples_in = m.samples_in();
  r.samples_out = m.samples_out();
  return r;
}

}  // namespace

std::vector<StatusRow> collect_status(const Target& target, double wait_s) {
  raw::Domain d(target.composition, target.machine, "pbd-status");
  fdds::DomainParticipant* p = d.participant();
  fdds::DataReader* reader = status_reader<pbd::msg::ComponentHeartbeatPubSubType>(p, status_topic());
  // Peers of builds before ComponentHeartbeat (their composition is not known: shown as "?").
  fdds::DataReader* legacy = status_reader<pbd::msg::ComponentStatusPubSubType>(p, legacy_status_topic());
  // The newest heartbeat per (composition, host, machine, process, component, pid).
  using Key = std::tuple<std::string, std::string, std::string, std::string, std::string, int32_t>;
  std::map<Key, std::pair<pbd::msg::ComponentHeartbeat, int64_t>> latest;   // and local reception time
  std::map<Key, std::pair<pbd::msg::ComponentStatus, int64_t>> latest_legacy;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  pbd::msg::ComponentHeartbeat hb;
  pbd::msg::ComponentStatus st;
  fdds::SampleInfo info;
  do {
    if (reader->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000))) {
      while (reader->take_next_sample(&hb, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        auto& slot = latest[Key{hb.composition(), hb.host(), hb.machine(), hb.process(), hb.name(), hb.pid()}];
        if (hb.stamp_ns() >= slot.first.stamp_ns()) slot = {hb, SystemClock().now_ns()};
      }
    }
    while (legacy->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      auto& slot = latest_legacy[Key{"?", st.host(), st.machine(), st.process(), st.name(), st.pid()}];
      if (st.stamp_ns() >= slot.first.stamp_ns()) slot = {st, SystemClock().now_ns()};
    }
  } while (std::chrono::steady_clock::now() < end);
  const int64_t now_ns = SystemClock().now_ns();
  std::vector<StatusRow> rows;
  for (const auto& [k, m] : latest) {
    rows.push_back(row_of(m.first, m.first.composition(), m.second, now_ns));
    rows.back().samples_lost = m.first.samples_lost();   // ComponentHeartbeat v2 (ComponentStatus has none)
  }
  for (const auto& [k, m] : latest_legacy) rows.push_back(row_of(m.first, "?", m.second, now_ns));
  std::sort(rows.begin(), rows.end(), [](const StatusRow& a, const StatusRow& b) {
    return std::tie(a.composition, a.machine, a.process, a.component, a.pid) <
           std::tie(b.composition, b.machine, b.process, b.component, b.pid);
  });
  return rows;
}

std::string status_table(const std::vector<StatusRow>& rows) {
  std::ostringstream o;
  if (rows.empty()) return "no component heartbeats seen\n";
  auto w = [&](size_t n) { return std::setw(static_cast<int>(n)); };
  o << std::left << w(14) << "COMPOSITION" << w(12) << "MACHINE" << w(16) << "PROCESS" << w(8) << "PID" << w(18) << "COMPONENT" << w(13) << "STATE"
    << w(9) << "AGE" << w(9) << "RESTARTS" << w(9) << "ERR/REC" << w(20) << "IN/OUT/DROP/LOST" << w(24) << "LOOP p99/max ms (OVR)"
    << "REASON\n";
  for (const auto& r : rows) {
    char age[32], loop[48];
    std::snprintf(age, sizeof age, "%.1fs%s", r.age_s, r.stale ? "!" : "");
    if (r.loop_iterations > 0) {
      std::snprintf(loop, sizeof loop, "%.2f/%.2f (%llu)", r.loop_late_p99_s * 1e3, r.loop_late_max_s * 1e3,
                    static_cast<unsigned long long>(r.loop_overruns));
    } else {
      std::snprintf(loop, sizeof loop, "-");
    }
    std::string state = r.stale ? r.state + "?" : r.state;
    if (r.motion_armed) state += "+armed";
    std::string reason = r.reason;
    if (r.stale_inputs > 0) reason = std::to_string(r.stale_inputs) + " stale input(s)" + (reason.empty() ? "" : "; " + reason);
    o << w(14) << r.composition << w(12) << r.machine << w(16) << r.process << w(8) << r.pid << w(18) << r.component << w(13) << state << w(9)
      << age << w(9) << r.restarts << w(9) << (std::to_string(r.errors) + "/" + std::to_string(r.recoveries)) << w(20)
      << (std::to_string(r.samples_in) + "/" + std::to_string(r.samples_out) + "/" + std::to_string(r.samples_dropped) +
          "/" + std::to_string(r.samples_lost))
      << w(24) << loop << reason << "\n";
  }
  bool any_stale = false;
  for (const auto& r : rows) any_stale = any_stale || r.stale;
  if (any_stale) o << "(! : no heartbeat for more than 3 periods: the component is probably gone)\n";
  return o.str();
}

}  // namespace pbd::inspect
