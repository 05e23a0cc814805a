// pbd runtime — clocks (system, stepped, fake, topic), the clock publisher, the default log sink.
#include "runtime_core.hpp"

#include <pbd/msg/System.h>
#include <pbd/msg/SystemPubSubTypes.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <map>

namespace pbd {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

int64_t SystemClock::now_ns() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int64_t SystemClock::monotonic_ns() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

SteppedClock::SteppedClock(int64_t start_ns) : now_ns_(start_ns) {}

SteppedClock::~SteppedClock() = default;

int64_t SteppedClock::now_ns() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return now_ns_;
}

void SteppedClock::attach(detail::ExecutorCore* e) {
  std::lock_guard<std::mutex> lock(mutex_);
  executors_.push_back(e);
}

void SteppedClock::detach(detail::ExecutorCore* e) {
  std::lock_guard<std::mutex> advancing(advance_mutex_);
  std::lock_guard<std::mutex> lock(mutex_);
  executors_.erase(std::remove(executors_.begin(), executors_.end(), e), executors_.end());
}

void SteppedClock::advance_to(int64_t target) {
  // Lock order: mutex_ is never held while an executor's lock is taken (an executor reads now_ns()
  // under its own lock): the executors are copied, then asked one by one. advance_mutex_ keeps detach()
  // out, so the copies stay valid.
  std::lock_guard<std::mutex> advancing(advance_mutex_);
  std::vector<detail::ExecutorCore*> executors;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    target = std::max(target, now_ns_);
    executors = executors_;
  }
  for (;;) {
    detail::ExecutorCore* next = nullptr;
    int64_t due = std::numeric_limits<int64_t>::max();
    for (auto* e : executors) {   // first executor wins a tie: attach order = composition order
      const int64_t d = e->next_due();
      if (d < due) {
        due = d;
        next = e;
      }
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!next || due > target) {
        now_ns_ = target;
        return;
      }
      now_ns_ = std::max(now_ns_, due);
    }
    next->fire_one_due(due);
  }
}

void SteppedClock::rebase(int64_t t_ns) {
  std::lock_guard<std::mutex> advancing(advance_mutex_);
  std::vector<detail::ExecutorCore*> executors;
  int64_t delta;
  rebase_seq_.fetch_add(1, std::memory_order_acq_rel);   // odd: timers registered now wait (ExecutorCore::lock_at_now)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    delta = t_ns - now_ns_;
    now_ns_ = t_ns;
    executors = executors_;
  }
  for (auto* e : executors) {
    e->shift(delta);
  }
  rebase_seq_.fetch_add(1, std::memory_order_acq_rel);
}

bool SteppedClock::flush(std::chrono::milliseconds timeout) {
  {
    // The common case on every lockstep tick: nothing queued anywhere, nothing to allocate or wait for.
    std::lock_guard<std::mutex> lock(mutex_);
    if (std::none_of(executors_.begin(), executors_.end(), [](const detail::ExecutorCore* e) { return e->busy(); })) {
      return true;
    }
  }
  struct Pending {
    std::mutex m;
    std::condition_variable cv;
    size_t left = 0;
  };
  auto pending = std::make_shared<Pending>();
  {
    // As in advance_to: mutex_ is not held while an executor's lock is taken; advance_mutex_ keeps detach() out.
    std::lock_guard<std::mutex> advancing(advance_mutex_);
    std::vector<detail::ExecutorCore*> executors;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      executors = executors_;
    }
    std::lock_guard<std::mutex> l(pending->m);
    for (auto* e : executors) {
      if (!e->busy()) continue;   // nothing queued: nothing to wait for
      const bool queued = e->post_internal([pending] {
        std::lock_guard<std::mutex> done(pending->m);
        if (--pending->left == 0) pending->cv.notify_all();
      });
      pending->left += queued ? 1 : 0;   // a stopped executor has nothing left to run
    }
  }
  std::unique_lock<std::mutex> l(pending->m);
  return pending->cv.wait_for(l, timeout, [&] { return pending->left == 0; });
}

const char* to_string(Logger::Level level) {
  switch (level) {
    case Logger::Level::Debug: return "debug";
    case Logger::Level::Info: return "info";
    case Logger::Level::Warn: return "warn";
    case Logger::Level::Error: return "error";
  }
  return "?";
}

void stderr_log_sink(Logger::Level level, const std::string& prefix, const std::string& message) {
  std::string line = prefix;
  line += ' ';
  line += to_string(level);
  line += ": ";
  line += message;
  line += '\n';
  std::fwrite(line.data(), 1, line.size(), stderr);   // one write per line: lines of processes do not mix
}

namespace detail {

dds::Topic* find_or_create_topic(dds::DomainParticipant* participant, const std::string& name,
                                 const std::string& type_name, const std::function<dds::TopicDataType*()>& make_type) {
  if (auto* d = participant->lookup_topicdescription(name)) {
    auto* t = dynamic_cast<dds::Topic*>(d);
    if (!t || d->get_type_name() != type_name) {
      throw ConfigError("topic `" + name + "` exists in this participant with type " + d->get_type_name() +
                        ", not " + type_name);
    }
    return t;
  }
  if (!participant->find_type(type_name).get()) {
    dds::TypeSupport ts(make_type());
    ts->auto_fill_type_information(false);
    ts->auto_fill_type_object(false);
    if (ts.register_type(participant) != ReturnCode_t::RETCODE_OK) {
      throw ConfigError("Fast DDS refused to register type " + type_name);
    }
  }
  dds::Topic* t = participant->create_topic(name, type_name, dds::TOPIC_QOS_DEFAULT);
  if (!t) {
    throw ConfigError("Fast DDS refused to create topic `" + name + "`");
  }
  return t;
}

namespace {

dds::DataWriterQos clock_writer_qos() {
  dds::DataWriterQos q = dds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  q.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0.1);
  q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.data_sharing().off();
  q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0.05);
  return q;
}

dds::DataReaderQos clock_reader_qos() {
  dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.data_sharing().off();
  return q;
}

/// Wakes a waiting thread when a reader has data.
class WakeListener : public dds::DataReaderListener {
public:
  explicit WakeListener(std::function<void()> fn) : fn_(std::move(fn)) {}
  void on_data_available(dds::DataReader*) override { fn_(); }

private:
  std::function<void()> fn_;
};

/// The clock topics of a participant: ticks on `topic`, acknowledgements on `topic`_ack.
std::pair<dds::Topic*, dds::Topic*> clock_topics(dds::DomainParticipant* participant, const std::string& topic) {
  return {find_or_create_topic(participant, topic, "pbd::msg::ClockTick", [] { return new pbd::msg::ClockTickPubSubType(); }),
          find_or_create_topic(participant, topic + "_ack", "pbd::msg::ClockAck",
                               [] { return new pbd::msg::ClockAckPubSubType(); })};
}

/// One reader and one writer of the clock topics, on their own subscriber and publisher.
struct ClockEndpoints {
  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  dds::DataReader* reader = nullptr;
  dds::DataWriter* writer = nullptr;
  std::unique_ptr<WakeListener> listener;

  /// Throws ConfigError naming `what` when Fast DDS refuses an entity.
  void open(dds::DomainParticipant* p, dds::Topic* read, dds::Topic* write, std::function<void()> on_data,
            const std::string& what) {
    participant = p;
    publisher = p->create_publisher(dds::PUBLISHER_QOS_DEFAULT, nullptr, dds::StatusMask::none());
    subscriber = p->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT, nullptr, dds::StatusMask::none());
    listener = std::make_unique<WakeListener>(std::move(on_data));
    writer = publisher ? publisher->create_datawriter(write, clock_writer_qos(), nullptr, dds::StatusMask::none()) : nullptr;
    reader = subscriber ? subscriber->create_datareader(read, clock_reader_qos(), listener.get(),
                                                        dds::StatusMask::data_available())
                        : nullptr;
    if (!writer || !reader) {
      throw ConfigError(what + ": Fast DDS refused the reader of `" + read->get_name() + "` or the writer of `" +
                        write->get_name() + "`");
    }
  }
  void close() {
    if (reader) {
      reader->set_listener(nullptr);
      subscriber->delete_datareader(reader);
      reader = nullptr;
    }
    if (writer) {
      publisher->delete_datawriter(writer);
      writer = nullptr;
    }
    if (participant) {
      if (subscriber) participant->delete_subscriber(subscriber);
      if (publisher) participant->delete_publisher(publisher);
      subscriber = nullptr;
      publisher = nullptr;
      participant = nullptr;
    }
  }
};

}  // namespace

// ------------------------------------------------------------------------------------------------
// TopicClock

struct TopicClock::Impl {
  ClockEndpoints dds;
  std::mutex mutex;
  std::condition_variable cv;
  bool data = false;
  bool stop = false;
  std::thread thread;
  std::string follower;
  std::string topic;
  double lost_after_s = 2.0;
};

TopicClock::TopicClock(int64_t start_ns, LogFn log) : SteppedClock(start_ns), impl_(std::make_unique<Impl>()), log_(std::move(log)) {}

TopicClock::~TopicClock() { stop(); }

void TopicClock::start(dds::DomainParticipant* participant, const std::string& topic, const std::string& follower,
                       double lost_after_s) {
  Impl& d = *impl_;
  d.follower = follower;
  d.topic = topic;
  d.lost_after_s = lost_after_s;
  const auto [ticks, acks] = clock_topics(participant, topic);
  d.dds.open(participant, ticks, acks, [this] {
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->data = true;
    }
    impl_->cv.notify_one();
  }, "topic clock");
  d.thread = std::thread([this] {
    Impl& m = *impl_;
    pbd::msg::ClockTick tick;
    pbd::msg::ClockAck ack;
    ack.schema_version(pbd::msg::ClockAck_SCHEMA_VERSION);
    ack.process(m.follower);
    dds::SampleInfo info;
    bool started = false;
    std::string last_source;   // the last tick handled: a repeat of it (the publisher resending) is only acknowledged
    uint64_t last_tick = 0;
    int64_t last_time = 0;
    const auto lost_after = std::chrono::duration<double>(m.lost_after_s);
    std::unique_lock<std::mutex> lock(m.mutex);
    while (!m.stop) {
      if (!m.cv.wait_for(lock, lost_after, [&] { return m.stop || m.data; })) {
        if (started && !lost_.exchange(true)) {
          log_(Logger::Level::Warn, "topic clock: no tick on `" + m.topic + "` for " + std::to_string(m.lost_after_s) +
                                        " s: time stands still (is the simulator or player running?)");
        }
        continue;
      }
      if (m.stop) {
        break;
      }
      m.data = false;
      lock.unlock();
      while (m.dds.reader->take_next_sample(&tick, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) {
          continue;
        }
        if (lost_.exchange(false)) {
          log_(Logger::Level::Info, "topic clock: ticks again on `" + m.topic + "`");
        }
        const bool repeat = started && tick.tick() == last_tick && tick.time_ns() == last_time && tick.source() == last_source;
        if (repeat) {
          // handled already: acknowledge again
        } else if (!started) {
          rebase(tick.time_ns());   // the first tick: deadlines move along
          started = true;
        } else if (tick.time_ns() < now_ns()) {
          // a replay looping back: what arrived before this tick is handled on the old timeline first (bounded:
          // a component stuck in a callback does not stop the time for longer)
          if (!flush(std::chrono::milliseconds(500))) {
            log_(Logger::Level::Warn, "topic clock: a component did not finish its queued work within 500 ms before "
                                      "the time went back on `" + m.topic + "`");
          }
          rebase(tick.time_ns());
        } else {
          // Lockstep: what arrived before this tick (a replay's samples, the simulator's state) and waits in a
          // component's queue is handled at the old time first. Samples delivered inline ran on the receiving
          // thread before the tick was received. Only busy executors are waited for (bounded, as above).
          if (tick.lockstep() && !flush(std::chrono::milliseconds(500))) {
            log_(Logger::Level::Warn, "topic clock: a component did not finish its queued work within 500 ms of a tick on `" +
                                          m.topic + "`");
          }
          advance_to(tick.time_ns());
        }
        if (!repeat) {
          last_source = tick.source();
          last_tick = tick.tick();
          last_time = tick.time_ns();
          ticks_.fetch_add(1);
        }
        ack.source(tick.source());
        ack.tick(tick.tick());
        ack.time_ns(tick.time_ns());
        m.dds.writer->write(&ack);
      }
      lock.lock();
    }
  });
}

void TopicClock::stop() {
  Impl& d = *impl_;
  {
    std::lock_guard<std::mutex> lock(d.mutex);
    d.stop = true;
  }
  d.cv.notify_all();
  if (d.thread.joinable()) {
    d.thread.join();
  }
  d.dds.close();
}

}  // namespace detail

// ------------------------------------------------------------------------------------------------
// ClockPublisher

struct ClockPublisher::Impl {
  detail::ClockEndpoints dds;
  std::string source;
  std::mutex mutex;
  std::condition_variable cv;
  std::map<std::string, uint64_t> acked;   // follower → last tick acknowledged
  uint64_t tick = 0;
  uint64_t timeouts = 0;
  uint64_t resends = 0;
  pbd::msg::ClockTick sample;
  pbd::msg::ClockAck ack;

  void take_acks() {
    dds::SampleInfo info;
    std::lock_guard<std::mutex> lock(mutex);
    while (dds.reader->take_next_sample(&ack, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data && ack.source() == source) {
        uint64_t& a = acked[ack.process()];
        a = std::max(a, ack.tick());
      }
    }
    cv.notify_all();
  }
};

ClockPublisher::ClockPublisher(dds::DomainParticipant* participant, std::string source, std::string topic)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.source = std::move(source);
  const auto [ticks, acks] = detail::clock_topics(participant, topic);
  d.dds.open(participant, acks, ticks, [this] { impl_->take_acks(); }, "clock publisher");
  d.sample.schema_version(pbd::msg::ClockTick_SCHEMA_VERSION);
  d.sample.source(d.source);
}

ClockPublisher::~ClockPublisher() { impl_->dds.close(); }

int ClockPublisher::followers() const {
  // A follower counts once both of its endpoints are matched: its tick reader and its ack writer.
  dds::SubscriptionMatchedStatus acks;
  impl_->dds.reader->get_subscription_matched_status(acks);
  dds::PublicationMatchedStatus ticks;
  impl_->dds.writer->get_publication_matched_status(ticks);
  return std::min(acks.current_count, ticks.current_count);
}

int ClockPublisher::publish(int64_t t_ns, bool lockstep, std::chrono::milliseconds timeout,
                            std::chrono::milliseconds resend) {
  Impl& d = *impl_;
  const int expected = followers();
  uint64_t k;
  {
    std::lock_guard<std::mutex> lock(d.mutex);
    k = ++d.tick;
  }
  d.sample.tick(k);
  d.sample.time_ns(t_ns);
  d.sample.lockstep(lockstep);
  d.dds.writer->write(&d.sample);
  auto count = [&] {
    int n = 0;
    for (const auto& [p, a] : d.acked) n += a >= k ? 1 : 0;
    return n;
  };
  std::unique_lock<std::mutex> lock(d.mutex);
  if (!lockstep || expected == 0) {
    return count();
  }
  const auto until = std::chrono::steady_clock::now() + timeout;
  const auto slice = std::max(resend, std::chrono::milliseconds(1));
  for (;;) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= until) {
      ++d.timeouts;
      break;
    }
    if (d.cv.wait_for(lock, std::min<std::chrono::steady_clock::duration>(slice, until - now),
                      [&] { return count() >= expected; })) {
      break;
    }
    if (std::chrono::steady_clock::now() < until) {
      ++d.resends;
      lock.unlock();
      d.dds.writer->write(&d.sample);   // the same tick again
      lock.lock();
    }
  }
  return count();
}

uint64_t ClockPublisher::ticks() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->tick;
}

uint64_t ClockPublisher::resends() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->resends;
}

uint64_t ClockPublisher::timeouts() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->timeouts;
}

}  // namespace pbd
