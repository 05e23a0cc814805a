// pbd::view — the live view server on websocketpp + pbd::raw (see server.hpp).
#include <pbd/view/server.hpp>

#include <pbd/component.hpp>
#include <pbd/idl/idl_text.hpp>
#include <pbd/topic_traits.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <unistd.h>

namespace pbd::view {

namespace {

using WsServer = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;

int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}
int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// A compiled sample from raw bytes (false when they do not deserialize).
template <class T>
bool from_cdr(const std::vector<uint8_t>& cdr, T& out) {
  typename pbd::TopicTraits<T>::PubSubType ps;
  eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(cdr.size()));
  if (!cdr.empty()) std::memcpy(pl.data, cdr.data(), cdr.size());
  pl.length = static_cast<uint32_t>(cdr.size());
  try {
    return ps.deserialize(&pl, &out);
  } catch (...) {
    return false;
  }
}

}  // namespace

struct ViewServer::Impl {
  enum class Src { RobotState, Demonstrations, Model, Target, Safety, Executor, None };

  struct Reading {
    std::unique_ptr<pbd::raw::Reader> reader;
    std::thread thread;
    std::atomic<bool> stop{false};
  };
  struct Topic {
    std::string name, type;
    pbd::raw::Endpoint writer;
    ChannelId channel = 0;                 // 0: not advertised (excluded or no schema)
    Src src = Src::None;                   // a view source
    std::unique_ptr<Reading> reading;
  };

  std::shared_ptr<pbd::raw::Domain> domain;
  ServerOptions o;
  int writer_cb = -1;

  // the protocol state (core_mu)
  mutable std::mutex core_mu;
  ServerCore core;
  std::map<Hdl, ClientId, std::owner_less<Hdl>> conns;
  std::vector<std::pair<ClientId, Hdl>> order;   // connection order (client_stats)
  ClientId next_client = 1;

  // topics and readers (topics_mu; taken before core_mu, never while holding it)
  mutable std::mutex topics_mu;
  std::map<std::string, Topic> topics;
  std::map<ChannelId, std::string> channel_topic;
  std::map<ChannelId, ViewId> view_of_channel;
  std::vector<ChannelId> view_channel;           // by ViewId
  bool views_wanted = false;
  std::set<std::string> unknown_logged;

  // views (views_mu)
  std::mutex views_mu;
  std::unique_ptr<Views> views;

  std::atomic<uint64_t> samples{0}, undecodable{0};

  asio::io_context io;
  WsServer ws;
  std::unique_ptr<asio::steady_timer> timer;
  std::thread io_thread;
  std::atomic<bool> pump_posted{false};
  std::atomic<bool> closed{false};
  uint16_t bound_port = 0;

  Impl(std::shared_ptr<pbd::raw::Domain> d, ServerOptions opts) : domain(std::move(d)), o(std::move(opts)), core(core_options(o)) {
    if (o.views) views = std::make_unique<Views>(o.view);   // validates (throws std::invalid_argument)
  }

  static CoreOptions core_options(const ServerOptions& o) {
    CoreOptions c = o.core;
    if (c.session_id.empty()) c.session_id = std::to_string(::getpid()) + "-" + std::to_string(wall_ns());
    return c;
  }

  void log(const std::string& line) const {
    if (o.log) o.log(line);
  }

  Src source_of(const std::string& topic, const std::string& type) const {
    const ViewTopics& t = o.view_topics;
    if (topic == t.robot_state && type == TopicTraits<pbd::msg::RobotState>::type_name) return Src::RobotState;
    if (topic == t.demonstrations && type == TopicTraits<pbd::msg::Demonstration>::type_name) return Src::Demonstrations;
    if (topic == t.model && type == TopicTraits<pbd::msg::DsModel>::type_name) return Src::Model;
    if (topic == t.target && type == TopicTraits<pbd::msg::Target>::type_name) return Src::Target;
    if (topic == t.safety && type == TopicTraits<pbd::msg::SafetyStatus>::type_name) return Src::Safety;
    if (topic == t.executor && type == TopicTraits<pbd::msg::ExecutorStatus>::type_name) return Src::Executor;
    return Src::None;
  }

  bool selected(const std::string& topic) const {
    if (topic.rfind("_pbd/", 0) == 0) return false;
    if (std::find(o.exclude_topics.begin(), o.exclude_topics.end(), topic) != o.exclude_topics.end()) return false;
    return o.topics.empty() || std::find(o.topics.begin(), o.topics.end(), topic) != o.topics.end();
  }

  void start() {
    if (views) {
      std::lock_guard<std::mutex> lk(core_mu);
      for (const ViewSpec& v : view_specs()) {
        Channel c{0, v.topic, "json", v.schema_name, v.schema, "jsonschema"};
        const ChannelId id = core.add_channel(c, v.latched);
        view_channel.push_back(id);
        view_of_channel[id] = v.id;
      }
    }
    ws.clear_access_channels(websocketpp::log::alevel::all);
    ws.clear_error_channels(websocketpp::log::elevel::all);
    ws.init_asio(&io);
    ws.set_reuse_addr(true);
    ws.set_max_message_size(o.max_frame_bytes);
    ws.set_validate_handler([this](Hdl h) { return validate(h); });
    ws.set_open_handler([this](Hdl h) { opened(h); });
    ws.set_close_handler([this](Hdl h) { gone(h, "closed"); });
    ws.set_fail_handler([this](Hdl h) { gone(h, "failed"); });
    ws.set_message_handler([this](Hdl h, WsServer::message_ptr m) { message(h, m); });
    std::error_code ec;
    const asio::ip::address addr = asio::ip::make_address(o.address, ec);
    if (ec) throw pbd::ConfigError("view server: address `" + o.address + "` is not an IP address: " + ec.message());
    ws.listen(asio::ip::tcp::endpoint(addr, o.port), ec);
    if (ec) throw pbd::ConfigError("view server: cannot listen on " + o.address + ":" + std::to_string(o.port) + ": " + ec.message());
    asio::error_code aec;
    const auto ep = ws.get_local_endpoint(aec);
    bound_port = aec ? o.port : ep.port();
    ws.start_accept(ec);
    if (ec) throw pbd::ConfigError("view server: cannot accept on " + o.address + ":" + std::to_string(bound_port) + ": " + ec.message());
    timer = std::make_unique<asio::steady_timer>(io);
    arm_timer();
    io_thread = std::thread([this] {
      for (;;) {
        try {
          io.run();
          return;
        } catch (const std::exception& e) {   // a handler's exception must not end the server
          log(std::string("view server: ") + e.what());
        }
      }
    });
    // topics: the callback runs on the Domain's event thread; known writers are delivered first
    writer_cb = domain->on_topic_writers([this](const pbd::raw::Endpoint& w, bool alive) { topic_event(w, alive); });
    log("view server: listening on ws://" + o.address + ":" + std::to_string(bound_port) + " (" + kSubprotocol + ")");
  }

  void arm_timer() {
    timer->expires_after(std::chrono::milliseconds(5));
    timer->async_wait([this](const asio::error_code& ec) {
      if (ec || closed) return;
      pump();
      arm_timer();
    });
  }

  bool validate(Hdl h) {
    std::error_code ec;
    auto con = ws.get_con_from_hdl(h, ec);
    if (ec) return false;
    const auto& subs = con->get_requested_subprotocols();
    if (std::find(subs.begin(), subs.end(), kSubprotocol) == subs.end()) {
      log("view server: refused a connection from " + con->get_remote_endpoint() + " without subprotocol " + kSubprotocol);
      con->set_status(websocketpp::http::status_code::bad_request);
      con->set_body(std::string("this is a Foxglove WebSocket server: request subprotocol ") + kSubprotocol + "\n");
      return false;
    }
    con->select_subprotocol(kSubprotocol, ec);
    return !ec;
  }

  void opened(Hdl h) {
    std::string who;
    {
      std::error_code ec;
      auto con = ws.get_con_from_hdl(h, ec);
      if (!ec) {
        who = con->get_remote_endpoint();
        // small frames go out at once: no Nagle delay behind the client's delayed ACK (up to 40 ms a frame)
        asio::error_code ignored;
        con->get_raw_socket().set_option(asio::ip::tcp::no_delay(true), ignored);
      }
    }
    {
      std::lock_guard<std::mutex> lk(core_mu);
      const ClientId id = next_client++;
      conns[h] = id;
      order.emplace_back(id, h);
      core.connect(id);
    }
    log("view server: client " + who + " connected");
    pump();
  }

  void gone(Hdl h, const char* how) {
    std::vector<ChannelId> changes;
    {
      std::lock_guard<std::mutex> lk(core_mu);
      const auto it = conns.find(h);
      if (it == conns.end()) return;
      core.disconnect(it->second);
      order.erase(std::remove_if(order.begin(), order.end(), [&](const auto& p) { return p.first == it->second; }), order.end());
      conns.erase(it);
      changes = core.take_demand_changes();
    }
    log(std::string("view server: a client ") + how);
    apply(changes);
  }

  void message(Hdl h, WsServer::message_ptr m) {
    std::vector<ChannelId> changes;
    {
      std::lock_guard<std::mutex> lk(core_mu);
      const auto it = conns.find(h);
      if (it == conns.end()) return;
      const std::string& p = m->get_payload();
      if (m->get_opcode() == websocketpp::frame::opcode::text) {
        core.on_text(it->second, p, steady_ns());
      } else {
        core.on_binary(it->second, reinterpret_cast<const uint8_t*>(p.data()), p.size(), steady_ns());
      }
      changes = core.take_demand_changes();
    }
    apply(changes);
    pump();
  }

  /// Sends what the core queued, while each socket's send buffer is below the budget (io thread).
  void pump() {
    pump_posted = false;
    struct Out {
      Hdl h;
      std::vector<Frame> frames;
      bool close = false;
    };
    std::vector<Out> outs;
    {
      std::lock_guard<std::mutex> lk(core_mu);
      for (const auto& [id, h] : order) {
        std::error_code ec;
        auto con = ws.get_con_from_hdl(h, ec);
        if (ec) continue;
        Out out{h, {}, core.should_close(id)};
        if (!out.close) {
          const size_t buffered = con->get_buffered_amount();
          size_t budget = buffered < o.socket_budget_bytes ? o.socket_budget_bytes - buffered : 0;
          Frame f;
          while (budget > 0 && core.pop(id, f)) {
            budget = f.bytes.size() >= budget ? 0 : budget - f.bytes.size();
            out.frames.push_back(std::move(f));
          }
        }
        if (!out.frames.empty() || out.close) outs.push_back(std::move(out));
      }
    }
    for (Out& out : outs) {
      std::error_code ec;
      if (out.close) {
        ws.close(out.h, websocketpp::close::status::policy_violation, "client reads nothing, not even control messages", ec);
        continue;
      }
      for (const Frame& f : out.frames) {
        ws.send(out.h, f.bytes, f.binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text, ec);
        if (ec) break;
      }
    }
  }

  void request_pump() {
    if (!pump_posted.exchange(true)) asio::post(io, [this] { pump(); });
  }

  // ---- topics ----

  void topic_event(const pbd::raw::Endpoint& w, bool alive) {
    if (closed) return;
    std::lock_guard<std::mutex> lk(topics_mu);
    if (alive) {
      if (topics.count(w.topic)) return;
      Topic t;
      t.name = w.topic;
      t.type = w.type;
      t.writer = w;
      t.src = views ? source_of(w.topic, w.type) : Src::None;
      if (selected(w.topic)) {
        const char* schema = pbd::idl::idl_text(w.type);
        if (schema) {
          Channel c{0, w.topic, "cdr", w.type, schema, "omgidl"};
          std::lock_guard<std::mutex> lc(core_mu);
          t.channel = core.add_channel(c, w.qos.transient_local);
          channel_topic[t.channel] = w.topic;
        } else if (unknown_logged.insert(w.topic).second) {
          log("view server: `" + w.topic + "` not advertised: its type `" + w.type +
              "` is not in this build's IDL contract (no schema for Foxglove)");
        }
      }
      if (t.channel == 0 && t.src == Src::None) {   // kept so that a second writer is not looked at again
        topics.emplace(w.topic, std::move(t));
        return;
      }
      auto& ref = topics.emplace(w.topic, std::move(t)).first->second;
      reconcile(ref);
      request_pump();
    } else {
      const auto it = topics.find(w.topic);
      if (it == topics.end()) return;
      stop_reading(it->second);
      if (it->second.channel) {
        std::lock_guard<std::mutex> lc(core_mu);
        core.remove_channel(it->second.channel);
        core.take_demand_changes();   // the channel is gone: nothing to apply
        channel_topic.erase(it->second.channel);
      }
      topics.erase(it);
      request_pump();
    }
  }

  /// Starts or stops the reader of each changed channel's topic (and of the view sources).
  void apply(const std::vector<ChannelId>& changes) {
    if (changes.empty() || closed) return;
    std::lock_guard<std::mutex> lk(topics_mu);
    bool views_changed = false;
    for (const ChannelId ch : changes) {
      if (view_of_channel.count(ch)) {
        views_changed = true;
        continue;
      }
      const auto t = channel_topic.find(ch);
      if (t == channel_topic.end()) continue;
      const auto it = topics.find(t->second);
      if (it != topics.end()) reconcile(it->second);
    }
    if (views_changed) {
      bool any = false;
      {
        std::lock_guard<std::mutex> lc(core_mu);
        for (const ChannelId ch : view_channel) any = any || core.wanted(ch);
      }
      views_wanted = any;
      for (auto& [name, t] : topics)
        if (t.src != Src::None) reconcile(t);
    }
  }

  /// topics_mu held.
  void reconcile(Topic& t) {
    bool need = t.src != Src::None && views_wanted;
    if (!need && t.channel) {
      std::lock_guard<std::mutex> lc(core_mu);
      need = core.wanted(t.channel);
    }
    if (need && !t.reading) start_reading(t);
    if (!need && t.reading) stop_reading(t);
  }

  void start_reading(Topic& t) {
    auto r = std::make_unique<Reading>();
    try {
      r->reader = domain->reader(t.writer, o.reader_depth);
    } catch (const std::exception& e) {
      log("view server: cannot read `" + t.name + "`: " + e.what());
      return;
    }
    Reading* rp = r.get();
    const std::string topic = t.name;
    const ChannelId ch = t.channel;
    const Src src = t.src;
    r->thread = std::thread([this, rp, ch, src] { read_loop(*rp, ch, src); });
    t.reading = std::move(r);
    log("view server: reading `" + topic + "`");
  }

  void stop_reading(Topic& t) {
    if (!t.reading) return;
    t.reading->stop = true;
    if (t.reading->thread.joinable()) t.reading->thread.join();
    t.reading.reset();   // deletes the DDS reader
    log("view server: stopped reading `" + t.name + "`");
  }

  void read_loop(Reading& r, ChannelId ch, Src src) {
    pbd::raw::Sample s;
    std::vector<ViewMessage> out;
    while (!r.stop) {
      if (!r.reader->wait(std::chrono::milliseconds(50))) continue;
      bool any = false;
      while (!r.stop && r.reader->take(s)) {
        if (s.kind != pbd::raw::Sample::Kind::Data) continue;
        ++samples;
        any = true;
        const int64_t ts = s.reception_time_ns > 0 ? s.reception_time_ns : wall_ns();
        if (ch) {
          std::lock_guard<std::mutex> lc(core_mu);
          core.publish(ch, static_cast<uint64_t>(ts), s.cdr.data(), s.cdr.size(), steady_ns());
        }
        if (src != Src::None && views) {
          out.clear();
          view_sample(src, s, ts, out);
          if (!out.empty()) {
            std::lock_guard<std::mutex> lc(core_mu);
            for (const ViewMessage& m : out) {
              const ChannelId vc = view_channel[static_cast<size_t>(m.view)];
              core.publish(vc, static_cast<uint64_t>(ts), reinterpret_cast<const uint8_t*>(m.json.data()), m.json.size(),
                           steady_ns());
            }
          }
        }
      }
      if (any) request_pump();
    }
  }

  template <class T, class F>
  void decode_into(const pbd::raw::Sample& s, F&& f) {
    T m;
    if (!from_cdr(s.cdr, m)) {
      ++undecodable;
      return;
    }
    f(m);
  }

  void view_sample(Src src, const pbd::raw::Sample& s, int64_t ts, std::vector<ViewMessage>& out) {
    std::lock_guard<std::mutex> lk(views_mu);
    Views& v = *views;
    switch (src) {
      case Src::RobotState: decode_into<pbd::msg::RobotState>(s, [&](const auto& m) { v.robot_state(m, ts, out); }); break;
      case Src::Demonstrations: decode_into<pbd::msg::Demonstration>(s, [&](const auto& m) { v.demonstration(m, ts, out); }); break;
      case Src::Model:
        decode_into<pbd::msg::DsModel>(s, [&](const auto& m) {
          v.model(m, ts, out);
          if (!v.model_note().empty()) log("view server: " + v.model_note());
        });
        break;
      case Src::Target: decode_into<pbd::msg::Target>(s, [&](const auto& m) { v.target(m, ts, out); }); break;
      case Src::Safety: decode_into<pbd::msg::SafetyStatus>(s, [&](const auto& m) { v.safety(m, ts, out); }); break;
      case Src::Executor: decode_into<pbd::msg::ExecutorStatus>(s, [&](const auto& m) { v.executor(m, ts, out); }); break;
      case Src::None: break;
    }
  }

  void close() {
    if (closed.exchange(true)) return;
    if (writer_cb >= 0) domain->remove_callback(writer_cb);
    {
      std::lock_guard<std::mutex> lk(topics_mu);
      for (auto& [name, t] : topics) stop_reading(t);
    }
    if (io_thread.joinable()) {
      asio::post(io, [this] {
        std::error_code ec;
        ws.stop_listening(ec);
        if (timer) timer->cancel();
        std::vector<Hdl> hs;
        {
          std::lock_guard<std::mutex> lk(core_mu);
          for (const auto& [id, h] : order) hs.push_back(h);
        }
        for (const Hdl& h : hs) {
          std::error_code e2;
          auto con = ws.get_con_from_hdl(h, e2);
          if (!e2) con->terminate(e2);   // no closing handshake: a client that reads nothing would hold it up
        }
      });
      // give the posted shutdown a moment, then stop the loop whatever is pending
      const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      while (!io.stopped() && std::chrono::steady_clock::now() < end) {
        bool idle = false;
        {
          std::lock_guard<std::mutex> lk(core_mu);
          idle = conns.empty();
        }
        if (idle) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      io.stop();
      io_thread.join();
    }
  }
};

ViewServer::ViewServer(std::shared_ptr<pbd::raw::Domain> domain, ServerOptions options)
    : impl_(std::make_unique<Impl>(std::move(domain), std::move(options))) {
  impl_->start();
}

ViewServer::~ViewServer() { close(); }

void ViewServer::close() {
  if (impl_) impl_->close();
}

uint16_t ViewServer::port() const { return impl_->bound_port; }

ServerStats ViewServer::stats() const {
  ServerStats s;
  {
    std::lock_guard<std::mutex> lk(impl_->core_mu);
    s.core = impl_->core.stats();
  }
  {
    std::lock_guard<std::mutex> lk(impl_->topics_mu);
    for (const auto& [name, t] : impl_->topics)
      if (t.reading) s.reading.push_back(name);
  }
  s.readers = s.reading.size();
  s.samples = impl_->samples;
  s.undecodable = impl_->undecodable;
  return s;
}

std::vector<ClientStats> ViewServer::client_stats() const {
  std::lock_guard<std::mutex> lk(impl_->core_mu);
  std::vector<ClientStats> out;
  for (const auto& [id, h] : impl_->order) out.push_back(impl_->core.client_stats(id));
  return out;
}

}  // namespace pbd::view
