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

#include <stdexcept>
#include <thread>

namespace dds = eprosima::fastdds::dds;

namespace pbd::bench {
namespace {

using SteadyClock = std::chrono::steady_clock;

dds::DataWriterQos writer_qos(dds::Publisher* pub) {
  dds::DataWriterQos q = pub->get_default_datawriter_qos();
  q.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.data_sharing().off();   // as the runtime's ports
  q.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
  return q;
}

dds::DataReaderQos reader_qos(dds::Subscriber* sub) {
  dds::DataReaderQos q = sub->get_default_datareader_qos();
  q.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.data_sharing().off();
  q.expects_inline_qos(true);   // keyed topics (see docs/fastdds_notes.md), as the runtime's readers
  return q;
}

/// One participant with the two topics; the robot side, the controller side, or both.
class Node {
public:
  explicit Node(int domain) {
    auto* f = dds::DomainParticipantFactory::get_instance();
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
    const dds::DomainParticipantQos pq = make_participant_qos(c, "local", "pbd_bench_rt_bare");
    p_ = f->create_participant(static_cast<dds::DomainId_t>(domain), pq);
    if (p_ == nullptr) throw std::runtime_error("bare: create_participant failed");
    state_type_ = dds::TypeSupport(new msg::RobotStatePubSubType());
    cmd_type_ = dds::TypeSupport(new msg::TwistCommandPubSubType());
    state_type_.register_type(p_);
    cmd_type_.register_type(p_);
    state_topic_ = p_->create_topic(kStateTopic, state_type_.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    cmd_topic_ = p_->create_topic(kCommandTopic, cmd_type_.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    pub_ = p_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    sub_ = p_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
    if (!state_topic_ || !cmd_topic_ || !pub_ || !sub_) throw std::runtime_error("bare: entity creation failed");
  }
  ~Node() {
    if (p_ != nullptr) {
      p_->delete_contained_entities();
      dds::DomainParticipantFactory::get_instance()->delete_participant(p_);
    }
  }
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  dds::DomainParticipant* p_ = nullptr;
  dds::TypeSupport state_type_, cmd_type_;
  dds::Topic* state_topic_ = nullptr;
  dds::Topic* cmd_topic_ = nullptr;
  dds::Publisher* pub_ = nullptr;
  dds::Subscriber* sub_ = nullptr;
};

/// Controller side: answers each state from the reader's listener (Fast DDS's receive thread).
class Responder : public dds::DataReaderListener {
public:
  explicit Responder(Node& n) {
    writer_ = n.pub_->create_datawriter(n.cmd_topic_, writer_qos(n.pub_));
    reader_ = n.sub_->create_datareader(n.state_topic_, reader_qos(n.sub_), this);
    if (!writer_ || !reader_) throw std::runtime_error("bare: responder endpoints failed");
  }
  void on_data_available(dds::DataReader* r) override {
    dds::SampleInfo info;
    while (r->take_next_sample(&state_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      answer(state_, cmd_);
      writer_->write(&cmd_);
    }
  }

private:
  dds::DataWriter* writer_ = nullptr;
  dds::DataReader* reader_ = nullptr;
  msg::RobotState state_;
  msg::TwistCommand cmd_;
};

/// Robot side: write, then block on the reader until the matching command arrives.
Stats ping(Node& n, const PingOptions& o) {
  dds::DataWriter* w = n.pub_->create_datawriter(n.state_topic_, writer_qos(n.pub_));
  dds::DataReader* r = n.sub_->create_datareader(n.cmd_topic_, reader_qos(n.sub_));
  if (!w || !r) return Stats{0, 0, 0, 0, 0, 0, false, "bare: pinger endpoints failed"};
  const auto match_deadline = SteadyClock::now() + o.match_timeout;
  while (true) {
    dds::PublicationMatchedStatus pm;
    dds::SubscriptionMatchedStatus sm;
    w->get_publication_matched_status(pm);
    r->get_subscription_matched_status(sm);
    if (pm.current_count > 0 && sm.current_count > 0) break;
    if (SteadyClock::now() > match_deadline) return Stats{0, 0, 0, 0, 0, 0, false, "bare: no responder matched"};
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  msg::RobotState state;
  msg::TwistCommand cmd;
  std::vector<double> rtt;
  rtt.reserve(o.samples);
  size_t warm_ok = 0, lost = 0, warm_tries = 0;
  uint64_t seq = 0;
  while (rtt.size() < o.samples) {
    const bool warming = warm_ok < o.warmup;
    if (warming && ++warm_tries > o.warmup * 20 + 200) return Stats{0, 0, 0, 0, 0, 0, false, "bare: warm-up got no replies"};
    fill_state(state, seq, wall_ns());
    const auto t0 = SteadyClock::now();
    w->write(&state);
    bool got = false;
    const auto deadline = t0 + o.reply_timeout;
    while (!got) {
      const auto left = deadline - SteadyClock::now();
      if (left <= std::chrono::nanoseconds(0)) break;
      const double left_s = std::chrono::duration<double>(left).count();
      if (!r->wait_for_unread_message(eprosima::fastrtps::Duration_t(left_s))) break;
      dds::SampleInfo info;
      while (r->take_next_sample(&cmd, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data && cmd.seq() == seq && cmd.state_stamp_ns() == state.stamp_ns()) got = true;
      }
    }
    const auto t1 = SteadyClock::now();
    ++seq;
    if (!got) {
      if (!warming) ++lost;
      continue;
    }
    if (warming) {
      ++warm_ok;
      continue;
    }
    rtt.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  return summarize(std::move(rtt), lost);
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
