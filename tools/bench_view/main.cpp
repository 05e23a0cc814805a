// pbd_bench_view — the live view's cost, measured: robot/state-like samples (pbd::msg::RobotState) written at a
// fixed rate on DDS; a plain raw DDS reader of the topic (the baseline) and WebSocket clients of a ViewServer
// (pbd::view, in this process, on its own participant) timestamp each sample's arrival. Latency = arrival − write
// (steady clock, one host). Scenarios: one client; one client beside a client that never reads (its drops are
// counted); four clients (the first is measured). Prints median, p99 and worst per scenario, baseline first.
//   pbd_bench_view [--samples N (2500)] [--rate HZ (500)] [--domain D (42)] [--port P (2010)]
#include <mini_ws.hpp>

#include <pbd/raw.hpp>
#include <pbd/topic_traits.hpp>
#include <pbd/view/server.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }

/// Arrival times by seq.
struct Arrivals {
  std::vector<int64_t> at;
  explicit Arrivals(size_t n) : at(n, 0) {}
  void seen(uint64_t seq) {
    if (seq < at.size() && at[seq] == 0) at[seq] = now_ns();
  }
};

bool seq_of(const uint8_t* cdr, size_t n, uint64_t& seq) {
  pbd::msg::RobotStatePubSubType ps;
  pbd::msg::RobotState m;
  eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(n));
  std::memcpy(pl.data, cdr, n);
  pl.length = static_cast<uint32_t>(n);
  if (!ps.deserialize(&pl, &m)) return false;
  seq = m.seq();
  return true;
}

struct Figures {
  size_t received = 0;
  double median_us = 0, p99_us = 0, worst_us = 0;
};
Figures figures(const std::vector<int64_t>& sent, const Arrivals& a) {
  std::vector<double> us;
  for (size_t i = 0; i < sent.size(); ++i)
    if (a.at[i] > 0 && sent[i] > 0) us.push_back(static_cast<double>(a.at[i] - sent[i]) / 1e3);
  Figures f;
  f.received = us.size();
  if (us.empty()) return f;
  std::sort(us.begin(), us.end());
  f.median_us = us[us.size() / 2];
  f.p99_us = us[std::min(us.size() - 1, static_cast<size_t>(0.99 * static_cast<double>(us.size())))];
  f.worst_us = us.back();
  return f;
}

/// A WebSocket client that subscribes to robot/state and timestamps every sample (or, slow, never reads again).
struct Client {
  pbd::test::MiniWs ws;
  Arrivals arrivals;
  std::thread th;
  std::atomic<bool> stop{false}, subscribed{false};
  Client(uint16_t port, size_t n, bool slow) : ws(port, slow ? 4096 : 0), arrivals(n) {
    pbd::view::ChannelId ch = 0;
    for (auto adv = ws.next("advertise"); adv && !ch; adv = ch ? adv : ws.next("advertise"))
      for (const auto& c : (*adv)["channels"])
        if (c["topic"] == "robot/state") ch = c["id"].get<pbd::view::ChannelId>();
    if (!ch) return;
    ws.text(pbd::view::encode_subscribe({{1, ch}}));
    subscribed = true;
    if (slow) return;
    th = std::thread([this] {
      uint8_t code;
      std::string p;
      while (!stop) {
        if (!ws.frame(code, p, 100)) continue;
        pbd::view::MessageData m;
        uint64_t seq = 0;
        if (code == 0x2 && pbd::view::decode_message_data(reinterpret_cast<const uint8_t*>(p.data()), p.size(), m) &&
            seq_of(m.payload, m.size, seq))
          arrivals.seen(seq);
      }
    });
  }
  ~Client() {
    stop = true;
    if (th.joinable()) th.join();
  }
};

}  // namespace

int main(int argc, char** argv) {
  size_t samples = 2500;
  double rate = 500;
  int domain = 42;
  int port = 2010;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--samples") samples = std::stoul(argv[i + 1]);
    else if (a == "--rate") rate = std::stod(argv[i + 1]);
    else if (a == "--domain") domain = std::stoi(argv[i + 1]);
    else if (a == "--port") port = std::stoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: pbd_bench_view [--samples N] [--rate HZ] [--domain D] [--port P]\n");
      return 2;
    }
  }
  pbd::Composition comp;
  comp.name = "bench-view";
  comp.dds.domain = domain;
  pbd::MachineSpec m;
  m.name = "local";
  m.address = "127.0.0.1";
  comp.machines.push_back(m);
  auto pub = std::make_shared<pbd::raw::Domain>(comp, "local", "bench-view-writer", false);
  auto base = std::make_shared<pbd::raw::Domain>(comp, "local", "bench-view-baseline", false);
  pbd::raw::Qos q;   // robot/state: best-effort volatile, as the bridge writes it
  auto w = pub->writer("robot/state", pbd::TopicTraits<pbd::msg::RobotState>::type_name, true, q, 1);
  auto r = base->reader("robot/state", pbd::TopicTraits<pbd::msg::RobotState>::type_name, true, q, 100);

  std::printf("pbd_bench_view: %zu RobotState samples at %.0f Hz per scenario (best-effort, one host); latency = "
              "arrival - write [us]\n", samples, rate);
  std::printf("%-34s %-22s %9s %9s %9s %9s %s\n", "scenario", "receiver", "received", "median", "p99", "worst", "notes");
  const char* names[] = {"1 client", "1 client + 1 never reading", "4 clients"};
  for (int scenario = 0; scenario < 3; ++scenario) {
    pbd::view::ServerOptions o;
    o.address = "127.0.0.1";
    o.port = static_cast<uint16_t>(port + scenario);
    o.views = false;
    pbd::view::ViewServer server(std::make_shared<pbd::raw::Domain>(comp, "local", "bench-view-server", false), o);
    while (server.stats().core.channels < 1) std::this_thread::sleep_for(10ms);
    std::vector<std::unique_ptr<Client>> clients;
    if (scenario == 1) clients.push_back(std::make_unique<Client>(o.port, samples, true));
    const int fast = scenario == 2 ? 4 : 1;
    for (int i = 0; i < fast; ++i) clients.push_back(std::make_unique<Client>(o.port, samples, false));
    while (server.stats().readers < 1 || !w->wait_matched(2, 10ms)) std::this_thread::sleep_for(10ms);
    std::this_thread::sleep_for(300ms);   // discovery settles

    Arrivals baseline(samples);
    std::atomic<bool> stop{false};
    std::thread bt([&] {
      pbd::raw::Sample s;
      while (!stop) {
        if (!r->wait(100ms)) continue;
        uint64_t seq;
        while (r->take(s))
          if (seq_of(s.cdr.data(), s.cdr.size(), seq)) baseline.seen(seq);
      }
    });
    std::vector<int64_t> sent(samples, 0);
    pbd::msg::RobotState st;
    st.schema_version(pbd::TopicTraits<pbd::msg::RobotState>::schema_version);
    st.robot_id("ur10");
    pbd::msg::RobotStatePubSubType ps;
    const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / rate));
    auto next = Clock::now();
    for (size_t i = 0; i < samples; ++i) {
      st.seq(i);
      st.tcp_pose().position().x(0.001 * static_cast<double>(i));
      eprosima::fastrtps::rtps::SerializedPayload_t pl(ps.getSerializedSizeProvider(&st)());
      ps.serialize(&st, &pl);
      pbd::raw::Sample s;
      s.cdr.assign(pl.data, pl.data + pl.length);
      eprosima::fastrtps::rtps::InstanceHandle_t h;
      ps.getKey(&st, &h, false);
      s.has_key = true;
      std::memcpy(s.key.data(), h.value, 16);
      sent[i] = now_ns();
      w->write(s);
      next += period;
      std::this_thread::sleep_until(next);
    }
    std::this_thread::sleep_for(500ms);
    stop = true;
    bt.join();
    const Figures fb = figures(sent, baseline);
    const Client& measured = *clients[scenario == 1 ? 1 : 0];
    const Figures fv = figures(sent, measured.arrivals);
    const auto cs = server.client_stats();
    std::string notes;
    if (scenario == 1 && !cs.empty())
      notes = "never-reading client: " + std::to_string(cs[0].sent) + " sent, " + std::to_string(cs[0].dropped) +
              " dropped, " + std::to_string(cs[0].queued) + " queued";
    if (scenario == 2) {
      size_t all = 0;
      std::string medians;
      for (const auto& c : clients) {
        const Figures f = figures(sent, c->arrivals);
        all += f.received;
        medians += (medians.empty() ? "" : " / ") + std::to_string(static_cast<int>(f.median_us));
      }
      notes = "medians " + medians + " us; ";
      notes += "all 4 clients: " + std::to_string(all) + " of " + std::to_string(4 * samples);
    }
    std::printf("%-34s %-22s %9zu %9.0f %9.0f %9.0f\n", names[scenario], "DDS reader (baseline)", fb.received,
                fb.median_us, fb.p99_us, fb.worst_us);
    std::printf("%-34s %-22s %9zu %9.0f %9.0f %9.0f %s\n", names[scenario], "WebSocket client", fv.received,
                fv.median_us, fv.p99_us, fv.worst_us, notes.c_str());
    clients.clear();
    server.close();
  }
  return 0;
}
