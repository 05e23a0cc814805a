// pbd runtime — joining a composition's DDS domain: XML profiles, discovery mode, locators.
#include <pbd/runtime.hpp>
#include <pbd/security.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/flowcontrol/FlowControllerDescriptor.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <set>

#include <unistd.h>

namespace pbd {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using eprosima::fastrtps::types::ReturnCode_t;

void load_qos_profiles(const Composition& composition) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  static bool defaults_loaded = false;
  std::lock_guard<std::mutex> lock(mutex);
  auto* factory = dds::DomainParticipantFactory::get_instance();
  if (!defaults_loaded) {
    factory->load_profiles();   // FASTRTPS_DEFAULT_PROFILES_FILE / ./DEFAULT_FASTRTPS_PROFILES.xml, if any
    defaults_loaded = true;
  }
  const std::string& file = composition.dds.qos_file;
  if (file.empty() || loaded.count(file)) {
    return;
  }
  if (factory->load_XML_profiles_file(file) != ReturnCode_t::RETCODE_OK) {
    throw ConfigError((composition.dds.where.file.empty() ? std::string() : composition.dds.where.str() + ": ") +
                      "QoS file `" + file + "`: Fast DDS could not load it as XML profiles (missing file or "
                      "invalid XML; Fast DDS logs the details)");
  }
  loaded.insert(file);
}

namespace {

rtps::Locator_t udp_locator(const std::string& address, uint32_t port, const std::string& what) {
  rtps::Locator_t loc;
  loc.kind = LOCATOR_KIND_UDPv4;
  if (!rtps::IPLocator::setIPv4(loc, address) || !rtps::IPLocator::isIPv4(address)) {
    throw ConfigError(what + ": `" + address + "` is not an IPv4 address");
  }
  loc.port = port;
  return loc;
}

const MachineSpec& machine_of(const Composition& c, const std::string& machine, const char* mode) {
  const MachineSpec* m = c.machine(machine);
  if (!m) {
    std::string known;
    for (const auto& x : c.machines) {
      known += (known.empty() ? "" : ", ") + x.name;
    }
    throw ConfigError(std::string("discovery `") + mode + "` needs this process's machine, but `" + machine +
                      "` is not in `machines:` (machines: " + (known.empty() ? "none" : known) + ")");
  }
  return *m;
}

/// Metatraffic and user traffic only on this machine's address, unicast, no multicast locators: a
/// unicast-only link (no MULTICAST flag, no multicast route) then carries everything. Without it Fast DDS
/// announces locators of every interface (and multicast ones), which the peer may not be able to reach.
void pin_unicast_locators(dds::DomainParticipantQos& qos, const MachineSpec& me) {
  auto& builtin = qos.wire_protocol().builtin;
  const std::string what = "machine `" + me.name + "`";
  builtin.metatrafficMulticastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.push_back(udp_locator(me.address, 0, what));
  builtin.avoid_builtin_multicast = true;
  qos.wire_protocol().default_unicast_locator_list.clear();
  qos.wire_protocol().default_unicast_locator_list.push_back(udp_locator(me.address, 0, what));
  qos.wire_protocol().default_multicast_locator_list.clear();
}

}  // namespace

dds::DomainParticipantQos make_participant_qos(const Composition& composition, const std::string& machine,
                                               const std::string& participant_name, bool introspection,
                                               int participant_id) {
  load_qos_profiles(composition);   // before any QoS is read: the XML default profile applies below
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos = factory->get_default_participant_qos();
  qos.name(participant_name);
  // Who this participant is, announced in discovery (propagated properties): a recorder keeps them per
  // writer (pbd::raw::Participant, components/bag/README.md).
  {
    char host[256] = {0};
    if (::gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
    qos.properties().properties().emplace_back("pbd.host", host, true);
    qos.properties().properties().emplace_back("pbd.pid", std::to_string(::getpid()), true);
    qos.properties().properties().emplace_back("pbd.machine", machine, true);
  }
  // DDS-Security (composition `security:`): this program's identity, its files checked first (Fast DDS
  // would only log why it refuses them). Without an identity (a CLI tool not given one) the participant
  // joins without security: it sees nothing protected (the caller says why).
  if (composition.security.enabled && !composition.security.identity.empty()) {
    security::require(composition, composition.security.identity);
    for (const auto& [name, value] : security::properties(composition, composition.security.identity)) {
      qos.properties().properties().emplace_back(name, value);
    }
  }
  auto& builtin = qos.wire_protocol().builtin;
  auto& disc = builtin.discovery_config;
  const double announce = composition.dds.lease_announcement_s > 0 ? composition.dds.lease_announcement_s : 0.5;
  disc.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(announce);
  disc.leaseDuration = eprosima::fastrtps::Duration_t(std::max(10.0, 10.0 * announce));
  disc.initial_announcements.count = 5;
  disc.initial_announcements.period = eprosima::fastrtps::Duration_t(0.1);

  if (participant_id >= 0) {
    qos.wire_protocol().participant_id = participant_id;
  }
  // Transport settings for large samples: shared memory and UDPv4 with the composition's sizes.
  const TransportSpec& ts = composition.dds.transport;
  if (ts.custom()) {
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    if (ts.shm_segment_bytes > 0) shm->segment_size(static_cast<uint32_t>(ts.shm_segment_bytes));
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    if (ts.socket_buffer_bytes > 0) {
      udp->sendBufferSize = static_cast<uint32_t>(ts.socket_buffer_bytes);
      udp->receiveBufferSize = static_cast<uint32_t>(ts.socket_buffer_bytes);
    }
    qos.transport().use_builtin_transports = false;
    qos.transport().user_transports.clear();
    if (ts.shared_memory) {
      qos.transport().user_transports.push_back(shm);
    }
    qos.transport().user_transports.push_back(udp);
  }
  if (ts.async_publishing) {
    auto fc = std::make_shared<eprosima::fastdds::rtps::FlowControllerDescriptor>();
    fc->name = flow_controller_name();
    fc->max_bytes_per_period = static_cast<int32_t>(ts.flow_bytes_per_period);
    fc->period_ms = static_cast<uint64_t>(ts.flow_period_ms);
    qos.flow_controllers().push_back(fc);
  }
  switch (composition.dds.discovery) {
    case DiscoveryMode::Multicast:
      break;
    case DiscoveryMode::Unicast: {
      const MachineSpec& me = machine_of(composition, machine, "unicast");
      // Initial peers: every machine, at the well-known metatraffic unicast ports of the first
      // participants of the domain (RTPS: 7400 + 250 * domain + 10 + 2 * participant id).
      const uint32_t ids = static_cast<uint32_t>(composition.processes.size()) + 8;
      if (participant_id < 0) {
        qos.wire_protocol().participant_id =
            static_cast<int32_t>(composition.processes.size() + static_cast<size_t>(::getpid()) % 8);
      }
      const uint32_t base = 7400 + 250 * static_cast<uint32_t>(composition.dds.domain) + 10;
      builtin.initialPeersList.clear();
      std::set<std::string> seen;
      for (const auto& m : composition.machines) {
        if (!seen.insert(m.address).second) {
          continue;
        }
        for (uint32_t id = 0; id < ids; ++id) {
          builtin.initialPeersList.push_back(udp_locator(m.address, base + 2 * id, "machine `" + m.name + "`"));
        }
      }
      pin_unicast_locators(qos, me);
      break;
    }
    case DiscoveryMode::Server: {
      const MachineSpec* server = composition.machine(composition.dds.server_machine);
      if (!server) {
        throw ConfigError("discovery `server`: server machine `" + composition.dds.server_machine +
                          "` is not in `machines:`");
      }
      disc.discoveryProtocol = introspection ? rtps::DiscoveryProtocol_t::SUPER_CLIENT
                                             : rtps::DiscoveryProtocol_t::CLIENT;
      disc.discoveryServer_client_syncperiod = eprosima::fastrtps::Duration_t(0.25);
      disc.m_DiscoveryServers.clear();
      eprosima::fastdds::rtps::RemoteServerAttributes remote;
      // The prefix `fastdds discovery -i 0` uses (eProsima's default ROS 2 server prefix for id 0).
      if (!eprosima::fastdds::rtps::get_server_client_default_guidPrefix(0, remote.guidPrefix)) {
        remote.ReadguidPrefix(eprosima::fastdds::rtps::DEFAULT_ROS2_SERVER_GUIDPREFIX);
      }
      if (composition.dds.server_port <= 0 || composition.dds.server_port > 65535) {
        throw ConfigError("discovery `server`: port " + std::to_string(composition.dds.server_port) +
                          " is not a UDP port (1..65535)");
      }
      remote.metatrafficUnicastLocatorList.push_back(udp_locator(
          server->address, static_cast<uint32_t>(composition.dds.server_port), "server machine `" + server->name + "`"));
      disc.m_DiscoveryServers.push_back(remote);
      // A client reaches the server by unicast; it must also be reachable by unicast itself (the server
      // and the other clients send to the locators it announces): pin them to this machine's address
      // as in unicast mode. A tool without a machine (machine not in `machines:`) keeps the defaults.
      if (const MachineSpec* me = composition.machine(machine)) {
        pin_unicast_locators(qos, *me);
      }
      break;
    }
  }
  return qos;
}

dds::DomainParticipant* create_participant(const Composition& composition, const std::string& machine,
                                           const std::string& participant_name, bool introspection,
                                           int participant_id) {
  const dds::DomainParticipantQos qos =
      make_participant_qos(composition, machine, participant_name, introspection, participant_id);
  if (composition.dds.domain < 0 || composition.dds.domain > 232) {
    throw ConfigError("DDS domain " + std::to_string(composition.dds.domain) + " is outside 0..232");
  }
  auto* p = dds::DomainParticipantFactory::get_instance()->create_participant(
      static_cast<dds::DomainId_t>(composition.dds.domain), qos, nullptr, dds::StatusMask::none());
  if (!p) {
    throw ConfigError("Fast DDS refused to create the participant `" + participant_name + "` on domain " +
                      std::to_string(composition.dds.domain) + " (Fast DDS logs the details)");
  }
  return p;
}

}  // namespace pbd
