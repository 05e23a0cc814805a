// pbd::view — the live view server's bookkeeping, without sockets, threads or DDS: channels, clients, their
// subscriptions, per-client bounded queues with counted drops, which channels anybody watches (so the adapter
// reads only those), and the protocol replies. The socket adapter (server.hpp) calls it under one lock and
// sends what pop() hands out; tests drive it directly with a made-up clock (`now_ns` arguments).
//
// Rules:
//  - connect(): serverInfo, then one advertise of every channel, are queued for the client.
//  - add_channel(): advertised to every client; remove_channel(): unadvertised, its subscriptions dropped.
//  - A client's text message is decoded (protocol.hpp); anything wrong (malformed JSON, an unknown or
//    unsupported operation, an oversized message, an unknown channel, a duplicate subscription id, a binary
//    message) is answered with a status message naming the problem; the client stays connected.
//  - publish(): a message data frame for every subscription of the channel, appended to the client's queue
//    if it holds fewer than `queue_messages` frames and `queue_bytes` bytes; otherwise dropped and counted
//    (per client and channel). A client with drops gets at most one status warning per `report_period_ns`
//    saying how many. Control text is queued beyond the limits, up to `max_text_queued`; a client that
//    lets even that fill is marked for closing (should_close).
//  - A latched channel keeps its last message; a new subscription gets it first (views, transient-local
//    topics: a late client sees the demonstrations and the model).
//  - Demand: wanted(channel) is true while some client subscribes it; take_demand_changes() lists the
//    channels whose demand changed since the last call, in order, so the adapter starts / stops reading.
#pragma once

#include <pbd/view/protocol.hpp>

#include <cstdint>
#include <deque>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace pbd::view {

using ClientId = uint64_t;

struct CoreOptions {
  std::string name = "pbd view";             ///< serverInfo name
  std::map<std::string, std::string> metadata;   ///< serverInfo metadata
  std::string session_id;                    ///< serverInfo sessionId (a new one per server start)
  size_t queue_messages = 256;               ///< per client: queued message data frames, then drops [frames]
  size_t queue_bytes = 8u << 20;             ///< per client: queued message data bytes, then drops [bytes]
  size_t max_text_queued = 1024;             ///< per client: queued control messages, then should_close
  int64_t report_period_ns = 1000000000;     ///< at most one drop warning per client per period [ns]
  DecodeLimits limits;                       ///< of client text messages
};

/// One frame to send.
struct Frame {
  bool binary = false;                       ///< message data (else JSON text)
  std::string bytes;                         ///< the frame's bytes
  ChannelId channel = 0;                     ///< binary: the channel it belongs to
};

struct ClientStats {
  uint64_t sent = 0;                         ///< message data frames handed out by pop()
  uint64_t dropped = 0;                      ///< message data frames dropped (queue full)
  uint64_t refused = 0;                      ///< client messages answered with an error status
  size_t queued = 0;                         ///< message data frames queued now
  size_t queued_bytes = 0;                   ///< message data bytes queued now
  size_t subscriptions = 0;                  ///< subscriptions now
};

struct CoreStats {
  size_t clients = 0;                        ///< connected now
  size_t channels = 0;                       ///< advertised now
  uint64_t connections = 0;                  ///< clients connected since the start
  uint64_t published = 0;                    ///< publish() calls with at least one subscriber
  uint64_t sent = 0;                         ///< message data frames handed out (all clients, ever)
  uint64_t dropped = 0;                      ///< message data frames dropped (all clients, ever)
  uint64_t refused = 0;                      ///< client messages refused (all clients, ever)
};

class ServerCore {
public:
  explicit ServerCore(CoreOptions options = {});

  /// Adds a channel (its `id` is assigned and returned) and advertises it to every client.
  ChannelId add_channel(Channel channel, bool latched = false);
  /// Unadvertises it, drops its subscriptions (and its demand). False if unknown.
  bool remove_channel(ChannelId id);
  /// The channel of `id`, nullptr if unknown.
  const Channel* channel(ChannelId id) const;
  std::vector<Channel> channels() const;

  void connect(ClientId client);
  /// Forgets the client, its queue and subscriptions (their demand goes).
  void disconnect(ClientId client);
  /// A text message of the client (any bytes).
  void on_text(ClientId client, std::string_view text, int64_t now_ns);
  /// A binary message of the client: refused (no client publishing).
  void on_binary(ClientId client, const uint8_t* data, size_t size, int64_t now_ns);
  /// A message of `channel`: queued for its subscribers. Returns how many got it queued (0: nobody watches
  /// or every watcher's queue was full).
  size_t publish(ChannelId channel, uint64_t timestamp_ns, const uint8_t* data, size_t size, int64_t now_ns);

  /// Takes the client's next frame (false: nothing queued).
  bool pop(ClientId client, Frame& out);
  /// True when the client's control queue overflowed: close its connection.
  bool should_close(ClientId client) const;

  bool wanted(ChannelId channel) const;
  /// Channels whose demand changed since the last call (each once, in the order they changed).
  std::vector<ChannelId> take_demand_changes();

  ClientStats client_stats(ClientId client) const;
  CoreStats stats() const;
  std::vector<ClientId> clients() const;

private:
  struct Client {
    std::deque<Frame> queue;
    size_t data_frames = 0, data_bytes = 0, text_frames = 0;
    std::map<SubscriptionId, ChannelId> subs;
    std::map<ChannelId, SubscriptionId> by_channel;
    std::map<ChannelId, uint64_t> dropped_by_channel;   // since the last report
    uint64_t unreported = 0;
    int64_t last_report_ns = 0;
    bool reported_once = false;
    bool close = false;
    ClientStats stats;
  };
  struct ChannelState {
    Channel channel;
    bool latched = false;
    bool has_last = false;
    uint64_t last_timestamp_ns = 0;
    std::string last;
    size_t watchers = 0;
  };
  void text(Client& c, std::string bytes);
  void refuse(Client& c, const std::string& message, StatusLevel level = StatusLevel::Error);
  bool queue_data(Client& c, ChannelId channel, SubscriptionId sub, uint64_t ts, const uint8_t* data, size_t size);
  void report_drops(Client& c, int64_t now_ns);
  void watch(ChannelId channel, int delta);
  void subscribe(Client& c, const std::vector<Subscription>& subs, int64_t now_ns);
  void unsubscribe(Client& c, const std::vector<SubscriptionId>& ids);

  CoreOptions o_;
  ChannelId next_channel_ = 1;
  std::map<ChannelId, ChannelState> channels_;
  std::map<ClientId, Client> clients_;
  std::vector<ChannelId> demand_changes_;
  std::set<ChannelId> demand_pending_;
  CoreStats stats_;
  std::vector<uint8_t> scratch_;
};

}  // namespace pbd::view
