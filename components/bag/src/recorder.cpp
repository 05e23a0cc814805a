// pbd::bag — the MCAP recorder on DDS (recorder.hpp): discovery, one raw reader + thread per recorded topic,
// drop accounting from RTPS sequence numbers, the control/status topics.
#include <pbd/bag/recorder.hpp>

#include <pbd/msg/Recording.h>
#include <pbd/msg/RecordingPubSubTypes.h>
#include <pbd/topic_traits.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include <unistd.h>

namespace pbd::bag {

namespace {

int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// Per writer of a topic: the range of sequence numbers taken and how many (gaps = lost samples).
struct SeqRange {
  int64_t min = 0, max = 0;
  uint64_t count = 0;
  uint64_t lost() const { return count == 0 ? 0 : static_cast<uint64_t>(std::max<int64_t>(0, max - min + 1 - static_cast<int64_t>(count))); }
};

/// Serializes a compiled sample with its PubSubType (encapsulation header included) and its key hash.
template <class PubSub, class T>
raw::Sample to_raw(const T& msg) {
  PubSub ps;
  raw::Sample s;
  auto* m = const_cast<T*>(&msg);
  eprosima::fastrtps::rtps::SerializedPayload_t pl(ps.getSerializedSizeProvider(m)());
  if (ps.serialize(m, &pl)) s.cdr.assign(pl.data, pl.data + pl.length);
  eprosima::fastrtps::rtps::InstanceHandle_t h;
  if (ps.m_isGetKeyDefined && ps.getKey(m, &h, false)) {
    s.has_key = true;
    std::memcpy(s.key.data(), h.value, 16);
  }
  return s;
}

template <class PubSub, class T>
bool from_raw(const raw::Sample& s, T& out) {
  PubSub ps;
  eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(s.cdr.size()));
  std::memcpy(pl.data, s.cdr.data(), s.cdr.size());
  pl.length = static_cast<uint32_t>(s.cdr.size());
  try {
    return ps.deserialize(&pl, &out);
  } catch (...) {
    return false;
  }
}

}  // namespace

bool command_of(const pbd::msg::RecordingControl& m, Command& out) {
  switch (m.command()) {
    case pbd::msg::RECORDING_START: out = Command::Start; return true;
    case pbd::msg::RECORDING_PAUSE: out = Command::Pause; return true;
    case pbd::msg::RECORDING_STOP: out = Command::Stop; return true;
    case pbd::msg::RECORDING_SNAPSHOT: out = Command::Snapshot; return true;
    case pbd::msg::RECORDING_SPLIT: out = Command::Split; return true;
  }
  return false;
}

void to_msg(const RecorderStatus& s, const std::string& recorder, const std::string& host, int64_t stamp_ns,
            pbd::msg::RecordingStatus& out) {
  out.schema_version(pbd::TopicTraits<pbd::msg::RecordingStatus>::schema_version);
  out.recorder(recorder);
  out.host(host);
  switch (s.state) {
    case RecorderState::Recording: out.state(pbd::msg::RECORDING_STATE_RECORDING); break;
    case RecorderState::Paused: out.state(pbd::msg::RECORDING_STATE_PAUSED); break;
    case RecorderState::Stopped: out.state(pbd::msg::RECORDING_STATE_STOPPED); break;
    case RecorderState::Snapshot: out.state(pbd::msg::RECORDING_STATE_SNAPSHOT); break;
  }
  out.file(!s.file.empty() ? s.file : s.files.empty() ? std::string() : s.files.back());
  out.files(static_cast<uint32_t>(s.files.size()));
  out.messages(s.messages);
  out.bytes(s.bytes);
  out.dropped(s.dropped);
  out.stamp_ns(stamp_ns);
  out.last_request_id(s.last_request_id);
  out.error(s.error);
  out.topics().clear();
  for (const auto& t : s.topics) {
    pbd::msg::RecordedTopic r;
    r.topic(t.topic);
    r.type_name(t.type);
    r.messages(t.written);
    r.dropped_reader(t.dropped_reader);
    r.dropped_queue(t.dropped_queue);
    r.paused(t.paused);
    out.topics().push_back(std::move(r));
  }
}

struct Recorder::Impl {
  std::shared_ptr<raw::Domain> domain;
  DdsRecorderOptions o;
  TopicFilter filter;
  RecorderCore* core = nullptr;
  Recorder* self = nullptr;
  int callback = 0;
  std::atomic<bool> stop{false};

  struct TopicReader {
    int index = 0;
    bool transient_local = false;
    int64_t created_ns = 0;
    std::unique_ptr<raw::Reader> reader;
    std::thread thread;
    std::map<std::string, SeqRange> writers;   // reader thread only
  };
  mutable std::mutex mu;
  std::map<std::string, std::unique_ptr<TopicReader>> readers;   // by topic
  std::map<std::string, std::string> refused;                     // topic -> why (logged once)

  // Control / status (raw endpoints, CLI).
  std::unique_ptr<raw::Reader> control_reader;
  std::unique_ptr<raw::Writer> status_writer;
  std::thread control_thread;
  std::mutex status_mu;
  std::condition_variable status_cv;
  bool status_due = true;

  Impl(std::shared_ptr<raw::Domain> d, DdsRecorderOptions opt) : domain(std::move(d)), o(std::move(opt)), filter(o.selection) {}

  void on_endpoint(const raw::Endpoint& e, bool alive) {
    if (!alive || !e.writer) return;
    if (e.topic.rfind("_pbd/", 0) == 0 || !filter.matches(e.topic)) return;
    const raw::Participant* pp = nullptr;
    auto part = domain->participant_info(e.participant);
    if (part) pp = &*part;
    auto prop = [&](const char* k) {
      if (!pp) return std::string();
      auto it = pp->properties.find(k);
      return it == pp->properties.end() ? std::string() : it->second;
    };
    WriterInfo w{e.topic, e.type, e.guid, e.participant, pp ? pp->name : std::string(), prop("pbd.host"),
                 prop("pbd.pid"), prop("pbd.machine"), e.qos};
    std::unique_lock<std::mutex> l(mu);
    if (stop || refused.count(e.topic)) return;   // refused once (said so): not tried again per writer
    auto it = readers.find(e.topic);
    if (it != readers.end()) {
      // Another writer of a recorded topic: kept as metadata (a different type is refused by add_topic).
      const raw::Qos& rq = it->second->reader->qos();
      const bool matches = (!rq.reliable || e.qos.reliable) && (!rq.transient_local || e.qos.transient_local);
      l.unlock();
      if (!matches) {
        std::cerr << "pbd record: topic `" << e.topic << "`: writer " << e.guid << " offers " << e.qos.describe()
                  << ", weaker than the first writer's (" << rq.describe()
                  << ") that the recorder's reader asks for: its samples are not recorded\n";
      }
      try {
        core->add_topic({e.topic, e.type, e.keyed, e.qos});
        core->add_writer(w);
      } catch (const std::exception& ex) {
        note_refused(e.topic, ex.what());
      }
      return;
    }
    auto tr = std::make_unique<TopicReader>();
    try {
      tr->index = core->add_topic({e.topic, e.type, e.keyed, e.qos});
      tr->reader = domain->reader(e, o.reader_depth);
    } catch (const std::exception& ex) {
      l.unlock();
      note_refused(e.topic, ex.what());
      return;
    }
    core->add_writer(w);
    tr->transient_local = e.qos.transient_local;
    tr->created_ns = wall_ns();
    TopicReader* p = tr.get();
    tr->thread = std::thread([this, p] { read_loop(*p); });
    readers.emplace(e.topic, std::move(tr));
  }

  void note_refused(const std::string& topic, const std::string& why) {
    std::lock_guard<std::mutex> l(mu);
    if (refused.emplace(topic, why).second) std::cerr << "pbd record: topic `" << topic << "` not recorded: " << why << "\n";
  }

  void read_loop(TopicReader& t) {
    raw::Sample s;
    uint64_t last_lost = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      if (!t.reader->wait(std::chrono::milliseconds(100))) continue;
      if (o.reader_hook) o.reader_hook(t.reader->topic());
      bool any = false;
      while (t.reader->take(s)) {
        any = true;
        account(t, s);
        core->push(t.index, std::move(s));
        s = raw::Sample();
      }
      if (any) {
        uint64_t gaps = 0;
        for (const auto& [g, r] : t.writers) gaps += r.lost();
        const uint64_t lost = std::max(gaps, t.reader->lost());
        if (lost != last_lost) {
          core->set_dropped_reader(t.index, lost);
          last_lost = lost;
        }
      }
    }
  }

  static void account(TopicReader& t, const raw::Sample& s) {
    if (s.writer_sequence <= 0) return;
    // Historical samples of a transient-local writer (written before this reader existed): the writer's
    // history holds only some of them, so their gaps are not drops; counting starts after them.
    if (t.transient_local && s.source_time_ns > 0 && s.source_time_ns < t.created_ns) return;
    SeqRange& r = t.writers[s.writer];
    if (r.count == 0) {
      r.min = r.max = s.writer_sequence;
    } else {
      r.min = std::min(r.min, s.writer_sequence);
      r.max = std::max(r.max, s.writer_sequence);
    }
    ++r.count;
  }

  void start_control() {
    const std::string ctype = pbd::TopicTraits<pbd::msg::RecordingControl>::type_name;
    const std::string stype = pbd::TopicTraits<pbd::msg::RecordingStatus>::type_name;
    raw::Qos cq;
    cq.reliable = true;
    control_reader = domain->reader(o.control_topic, ctype, false, cq, 100);
    raw::Qos sq;
    sq.reliable = true;
    sq.transient_local = true;
    status_writer = domain->writer(o.status_topic, stype, true, sq, 1);
    control_thread = std::thread([this] { control_loop(); });
  }

  void publish_status() {
    if (!status_writer) return;
    pbd::msg::RecordingStatus m;
    to_msg(core->status(), o.core.recorder_name, o.core.host, wall_ns(), m);
    raw::Sample s = to_raw<pbd::msg::RecordingStatusPubSubType>(m);
    s.source_time_ns = m.stamp_ns();
    status_writer->write(s);
  }

  void control_loop() {
    raw::Sample s;
    auto next_status = std::chrono::steady_clock::now();
    while (!stop.load()) {
      if (control_reader->wait(std::chrono::milliseconds(50))) {
        while (control_reader->take(s)) {
          if (s.kind != raw::Sample::Kind::Data) continue;
          pbd::msg::RecordingControl m;
          if (!from_raw<pbd::msg::RecordingControlPubSubType>(s, m)) {
            std::cerr << "pbd record: " << o.control_topic << ": a sample that does not decode as RecordingControl ("
                      << s.cdr.size() << " bytes) ignored\n";
            continue;
          }
          self->control(m);
        }
      }
      bool due = false;
      {
        std::lock_guard<std::mutex> l(status_mu);
        due = status_due;
        status_due = false;
      }
      if (due || std::chrono::steady_clock::now() >= next_status) {
        publish_status();
        next_status = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                              std::chrono::duration<double>(o.status_period_s));
      }
    }
  }
};

Recorder::Recorder(std::shared_ptr<raw::Domain> domain, DdsRecorderOptions options) {
  if (!domain) throw Error("recorder: no DDS domain");
  if (options.core.host.empty()) {
    char h[256] = {0};
    if (::gethostname(h, sizeof h - 1) == 0) options.core.host = h;
  }
  impl_ = std::make_unique<Impl>(std::move(domain), options);   // throws on a bad regex
  core_ = std::make_unique<RecorderCore>(options.core);          // throws on an existing file
  impl_->core = core_.get();
  impl_->self = this;
  if (options.control) impl_->start_control();
  on_change(nullptr);
  impl_->callback = impl_->domain->on_endpoint([this](const raw::Endpoint& e, bool alive) { impl_->on_endpoint(e, alive); });
}

void Recorder::on_change(std::function<void()> fn) {
  core_->on_change([this, fn] {
    {
      std::lock_guard<std::mutex> l(impl_->status_mu);
      impl_->status_due = true;
    }
    if (fn) fn();
  });
}

Recorder::~Recorder() {
  try {
    close();
  } catch (...) {
  }
}

void Recorder::control(const pbd::msg::RecordingControl& m) {
  if (!m.recorder().empty() && m.recorder() != impl_->o.core.recorder_name) return;
  Command c;
  if (!command_of(m, c)) {
    std::cerr << "pbd record: " << impl_->o.control_topic << ": unknown command " << static_cast<int>(m.command())
              << " ignored\n";
    return;
  }
  core_->command(c, m.request_id());
}

size_t Recorder::topics() const {
  std::lock_guard<std::mutex> l(impl_->mu);
  return impl_->readers.size();
}

void Recorder::close() {
  if (!impl_ || impl_->stop.exchange(true)) return;
  impl_->domain->remove_callback(impl_->callback);
  std::map<std::string, std::unique_ptr<Impl::TopicReader>> readers;
  {
    std::lock_guard<std::mutex> l(impl_->mu);
    readers.swap(impl_->readers);
  }
  for (auto& [t, r] : readers) {
    if (r->thread.joinable()) r->thread.join();
  }
  if (impl_->control_thread.joinable()) impl_->control_thread.join();
  core_->close();
  impl_->publish_status();   // the final state (stopped) for remote watchers
  readers.clear();
  impl_->control_reader.reset();
  impl_->status_writer.reset();
}

}  // namespace pbd::bag
