// pbd_bench_rt — the bare Fast DDS side: what an application without the pbd runtime would write.
// QoS as the runtime's presets for these ports: QosSpec::state_stream() and QosSpec::command(), i.e.
// best-effort, volatile, keep-last 1; participant announcement period 0.5 s as the runtime's default.
#include "bench.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <pbd/msg/RobotPubSubTypes.h>
#include <pbd/runtime.hpp>   // make_participant_qos only: the bare participant gets the runtime's participant QoS

#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace fdds = eprosima::fastdds::dds;

namespace pbd::bench {
namespace {

using SteadyClock = std::chrono::steady_clock;

fdds::DataWriterQos writer_qos(fdds::Publisher* pub) {
  fdds::DataWriterQos q = pub->get_default_datawriter_qos();
  q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.data_sharing().off();   // as the runtime's ports
  q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  return q;
}

fdds::DataReaderQos reader_qos(fdds::Subscriber* sub) {
  fdds::DataReaderQos q = sub->get_default_datareader_qos();
  q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.data_sharing().off();
  return q;
}

/// One participant with the two topics; the robot side, the controller side, or both.
class Node {
public:
  explicit Node(int domain) {
    auto* f = fdds::DomainParticipantFactory::get_instance();
    // Same participant QoS (transports, discovery, announcement period) as a runtime process would get.
    Composition c;
    c.name = "bench_rt_bare";
    c.dds.domain = domain;
    c.dds.discovery = DiscoveryMode::Multicast;
    c.dds.lease_announcement_s = 0.5;
    MachineSpec m;
    m.name = "local";
    m.address = "127.0.0.1";
    c.machines.push_back(m);
    const fdds::DomainParticipantQos pq = make_participant_qos(c, "local", "pbd_bench_rt_bare");
    p_ = f->create_participant(static_cast<fdds::DomainId_t>(domain), pq);
    if (p_ == nullptr) throw std::runtime_error("bare: create_participant failed");
    state_type_ = fdds::TypeSupport(new msg::RobotStatePubSubType());
    cmd_type_ = fdds::TypeSupport(new msg::TwistCommandPubSubType());
    state_type_.register_type(p_);
    cmd_type_.register_type(p_);
    state_topic_ = p_->create_topic(kStateTopic, state_type_.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    cmd_topic_ = p_->create_topic(kCommandTopic, cmd_type_.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    pub_ = p_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    sub_ = p_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (!state_topic_ || !cmd_topic_ || !pub_ || !sub_) throw std::runtime_error("bare: entity creation failed");
  }
  ~Node() {
    if (p_ != nullptr) {
      p_->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(p_);
    }
  }
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  fdds::DomainParticipant* p_ = nullptr;
  fdds::TypeSupport state_type_, cmd_type_;
  fdds::Topic* state_topic_ = nullptr;
  fdds::Topic* cmd_topic_ = nullptr;
  fdds::Publisher* pub_ = nullptr;
  fdds::Subscriber* sub_ = nullptr;
};

/// Controller side: answers each state from the reader's listener (Fast DDS's receive thread).
class Responder : public fdds::DataReaderListener {
public:
  explicit Responder(Node& n) {
    writer_ = n.pub_->create_datawriter(n.cmd_topic_, writer_qos(n.pub_));
    reader_ = n.sub_->create_datareader(n.state_topic_, reader_qos(n.sub_), this);
    if (!writer_ || !reader_) throw std::runtime_error("bare: responder endpoints failed");
  }
  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    while (r->take_next_sample(&state_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      answer(state_, cmd_);
      writer_->write(&cmd_);
    }
  }

private:
  fdds::DataWriter* writer_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  msg::RobotState state_;
  msg::TwistCommand cmd_;
};

/// Robot side, like bench_robot: the answer is handled in the reader's listener (Fast DDS's receive
/// thread), which takes the time and writes the next state itself. When the answer arrives nested inside
/// our own write (same process: Fast DDS delivers intra-process samples synchronously), the write loop
/// that is already running sends the next state instead (no recursion). A watchdog on the calling thread
/// re-sends after a lost answer. Writes happen outside the mutex.
class Pinger : public fdds::DataReaderListener {
public:
  Pinger(Node& n, const PingOptions& o) : o_(o) {
    writer_ = n.pub_->create_datawriter(n.state_topic_, writer_qos(n.pub_));
    reader_ = n.sub_->create_datareader(n.cmd_topic_, reader_qos(n.sub_), this);
    rtt_.reserve(o.samples);
  }

  Stats run() {
    if (!writer_ || !reader_) return Stats{0, 0, 0, 0, 0, 0, false, "bare: pinger endpoints failed"};
    const auto match_deadline = SteadyClock::now() + o_.match_timeout;
    while (true) {
      fdds::PublicationMatchedStatus pm;
      fdds::SubscriptionMatchedStatus sm;
      writer_->get_publication_matched_status(pm);
      reader_->get_subscription_matched_status(sm);
      if (pm.current_count > 0 && sm.current_count > 0) break;
      if (SteadyClock::now() > match_deadline) return Stats{0, 0, 0, 0, 0, 0, false, "bare: no responder matched"};
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    {
      std::lock_guard<std::mutex> l(m_);
      sending_ = true;
      next_pending_ = true;
    }
    pump();
    std::unique_lock<std::mutex> l(m_);
    while (!done_) {
      cv_.wait_for(l, std::chrono::milliseconds(10));
      if (!done_ && !sending_ && outstanding_ && SteadyClock::now() - sent_at_ > o_.reply_timeout) {   // lost answer
        outstanding_ = false;
        if (warm_ok_ >= o_.warmup) ++lost_;
        ++seq_;
        sending_ = true;
        next_pending_ = true;
        l.unlock();
        pump();
        l.lock();
      }
    }
    l.unlock();
    reader_->set_listener(nullptr);
    if (!error_.empty()) return Stats{0, 0, 0, 0, 0, 0, false, error_};
    return summarize(std::move(rtt_), lost_);
  }

  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    bool send = false;
    while (r->take_next_sample(&cmd_, &info) == ReturnCode_t::RETCODE_OK) {
      const auto t1 = SteadyClock::now();
      std::lock_guard<std::mutex> l(m_);
      if (done_ || !info.valid_data || !outstanding_ || cmd_.seq() != seq_ || cmd_.state_stamp_ns() != state_.stamp_ns()) continue;
      outstanding_ = false;
      ++seq_;
      if (warm_ok_ < o_.warmup) {
        ++warm_ok_;
      } else {
        rtt_.push_back(std::chrono::duration<double, std::micro>(t1 - sent_at_).count());
        if (rtt_.size() >= o_.samples) {
          done_ = true;
          cv_.notify_all();
          continue;
        }
      }
      next_pending_ = true;
      if (!sending_) {   // nobody is inside write(): this thread sends the next state
        sending_ = true;
        send = true;
      }
    }
    if (send) pump();
  }

private:
  /// Writes states while one is due; the caller holds the `sending_` token.
  void pump() {
    while (true) {
      {
        std::lock_guard<std::mutex> l(m_);
        if (!next_pending_ || done_) {
          sending_ = false;
          return;
        }
        next_pending_ = false;
        if (warm_ok_ < o_.warmup && ++tries_ > o_.warmup * 20 + 200) {
          error_ = "bare: warm-up got no replies";
          done_ = true;
          sending_ = false;
          cv_.notify_all();
          return;
        }
        fill_state(state_, seq_, wall_ns());
        sent_at_ = SteadyClock::now();
        outstanding_ = true;
      }
      writer_->write(&state_);
    }
  }

  PingOptions o_;
  fdds::DataWriter* writer_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  std::mutex m_;
  std::condition_variable cv_;
  msg::RobotState state_;
  msg::TwistCommand cmd_;
  std::vector<double> rtt_;
  SteadyClock::time_point sent_at_{};
  uint64_t seq_ = 0;
  size_t warm_ok_ = 0, lost_ = 0, tries_ = 0;
  bool outstanding_ = false, done_ = false, sending_ = false, next_pending_ = false;
  std::string error_;
};

Stats ping(Node& n, const PingOptions& o) {
  Pinger p(n, o);
  return p.run();
}

}  // namespace

Stats bare_ping(const PingOptions& o) {
  Node n(o.domain);
  return ping(n, o);
}

void bare_respond(int domain, const std::atomic<bool>& stop) {
  Node n(domain);
  Responder resp(n);
  while (!stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  n.p_->delete_contained_entities();   // stop callbacks before the listener goes away
}

Stats bare_same_process(const PingOptions& o) {
  Node n(o.domain);
  Responder resp(n);
  Stats s = ping(n, o);
  n.p_->delete_contained_entities();
  return s;
}

}  // namespace pbd::bench
