// pbd_bench_rt — DDS-Security rows: keystores for the runtime compositions (pbd::security, as `pbd keys`
// makes them), and the discovery time of two participants with and without security.
#include "bench.hpp"

#include <pbd/composition_loader.hpp>
#include <pbd/runtime.hpp>
#include <pbd/security.hpp>

#include "pbd/msg/RobotPubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <thread>

namespace pbd::bench {

namespace fdds = eprosima::fastdds::dds;

void make_bench_keys(int domain, const std::string& dir) {
  namespace sec = pbd::security;
  std::filesystem::create_directories(dir + "/private");
  ::chmod(dir.c_str(), 0700);
  bool ca = false;
  for (bool together : {true, false}) {
    const Composition c = load_composition_text(bench_composition_yaml(domain, together), "bench_rt");
    const sec::Paths p = sec::paths(c);
    if (!ca) {
      sec::make_key(p.ca_key);
      sec::make_ca_cert(p.ca_key, p.ca_cert, c.name, 1);
      sec::smime_sign(p.ca_cert, p.ca_key, sec::governance_xml(c), p.governance);
      ca = true;
    }
    const std::time_t now = std::time(nullptr);
    for (const auto& id : sec::plan(c)) {
      std::filesystem::create_directories(p.identity_dir(id.name));
      sec::make_key(p.key(id.name));
      sec::make_csr(p.key(id.name), p.csr(id.name), sec::subject_of(c, id.name));
      sec::sign_csr(p.ca_cert, p.ca_key, p.csr(id.name), sec::subject_of(c, id.name), p.cert(id.name), 1);
      sec::smime_sign(p.ca_cert, p.ca_key, sec::permissions_xml(c, id, sec::subject_of(c, id.name), now - 60, now + 86400),
                      p.permissions(id.name));
    }
  }
}

std::vector<double> discovery_ms(int domain, int runs) {
  Composition c = load_composition_text(bench_composition_yaml(domain, false), "bench_rt");
  std::vector<double> out;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    fdds::DomainParticipant* ps[2] = {nullptr, nullptr};
    fdds::DataWriter* w = nullptr;
    fdds::DataReader* rd = nullptr;
    const char* ids[2] = {"controller", "robot"};
    for (int i = 0; i < 2; ++i) {
      c.security.identity = ids[i];
      ps[i] = create_participant(c, "local", std::string("bench-discovery-") + ids[i]);
      fdds::TypeSupport type(new msg::TwistCommandPubSubType());
      type.register_type(ps[i]);
      fdds::Topic* t = ps[i]->create_topic(kCommandTopic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
      if (i == 0) w = ps[i]->create_publisher(fdds::PUBLISHER_QOS_DEFAULT)->create_datawriter(t, fdds::DATAWRITER_QOS_DEFAULT);
      else rd = ps[i]->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT)->create_datareader(t, fdds::DATAREADER_QOS_DEFAULT);
    }
    bool matched = false;
    while (w && rd && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
      fdds::PublicationMatchedStatus ws;
      fdds::SubscriptionMatchedStatus rs;
      w->get_publication_matched_status(ws);
      rd->get_subscription_matched_status(rs);
      if (ws.current_count > 0 && rs.current_count > 0) {
        matched = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    out.push_back(matched ? ms : -1);
    for (auto* p : ps) {
      if (!p) continue;
      p->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
    }
  }
  return out;
}

}  // namespace pbd::bench
