// pbd::view — the live view server's bookkeeping (see server_core.hpp).
#include <pbd/view/server_core.hpp>

#include <algorithm>

namespace pbd::view {

ServerCore::ServerCore(CoreOptions options) : o_(std::move(options)) {}

ChannelId ServerCore::add_channel(Channel channel, bool latched) {
  const ChannelId id = next_channel_++;
  channel.id = id;
  ChannelState& st = channels_[id];
  st.channel = std::move(channel);
  st.latched = latched;
  const std::string adv = encode_advertise({st.channel});
  for (auto& [cid, c] : clients_) text(c, adv);
  ++stats_.channels;
  return id;
}

bool ServerCore::remove_channel(ChannelId id) {
  const auto it = channels_.find(id);
  if (it == channels_.end()) return false;
  const std::string unadv = encode_unadvertise({id});
  for (auto& [cid, c] : clients_) {
    const auto s = c.by_channel.find(id);
    if (s != c.by_channel.end()) {
      c.subs.erase(s->second);
      c.by_channel.erase(s);
      c.stats.subscriptions = c.subs.size();
    }
    c.dropped_by_channel.erase(id);
    text(c, unadv);
  }
  const bool watched = it->second.watchers > 0;
  channels_.erase(it);
  --stats_.channels;
  if (watched && demand_pending_.insert(id).second) demand_changes_.push_back(id);
  return true;
}

const Channel* ServerCore::channel(ChannelId id) const {
  const auto it = channels_.find(id);
  return it == channels_.end() ? nullptr : &it->second.channel;
}

std::vector<Channel> ServerCore::channels() const {
  std::vector<Channel> out;
  for (const auto& [id, st] : channels_) out.push_back(st.channel);
  return out;
}

void ServerCore::connect(ClientId client) {
  disconnect(client);   // a reused id starts afresh
  Client& c = clients_[client];
  text(c, encode_server_info(o_.name, {}, {}, o_.metadata, o_.session_id));
  if (!channels_.empty()) text(c, encode_advertise(channels()));
  ++stats_.clients;
  ++stats_.connections;
}

void ServerCore::disconnect(ClientId client) {
  const auto it = clients_.find(client);
  if (it == clients_.end()) return;
  for (const auto& [sub, ch] : it->second.subs) watch(ch, -1);
  clients_.erase(it);
  --stats_.clients;
}

void ServerCore::text(Client& c, std::string bytes) {
  if (c.text_frames >= o_.max_text_queued) {
    c.close = true;   // it reads nothing, not even control messages
    return;
  }
  Frame f;
  f.binary = false;
  f.bytes = std::move(bytes);
  c.queue.push_back(std::move(f));
  ++c.text_frames;
  c.stats.queued = c.data_frames;
}

void ServerCore::refuse(Client& c, const std::string& message, StatusLevel level) {
  ++c.stats.refused;
  ++stats_.refused;
  text(c, encode_status(level, message));
}

void ServerCore::watch(ChannelId channel, int delta) {
  const auto it = channels_.find(channel);
  if (it == channels_.end()) return;
  const bool before = it->second.watchers > 0;
  it->second.watchers = static_cast<size_t>(static_cast<long>(it->second.watchers) + delta);
  const bool after = it->second.watchers > 0;
  if (before != after && demand_pending_.insert(channel).second) demand_changes_.push_back(channel);
}

void ServerCore::on_text(ClientId client, std::string_view bytes, int64_t now_ns) {
  const auto it = clients_.find(client);
  if (it == clients_.end()) return;
  Client& c = it->second;
  ClientMessage m;
  std::string error;
  if (!decode_client_text(bytes, m, error, o_.limits)) {
    refuse(c, "refused a client message: " + error);
    return;
  }
  switch (m.op) {
    case ClientMessage::Op::Subscribe: subscribe(c, m.subscribe, now_ns); return;
    case ClientMessage::Op::Unsubscribe: unsubscribe(c, m.unsubscribe); return;
    case ClientMessage::Op::Other: break;
  }
  static const char* const kKnown[] = {"advertise", "unadvertise", "getParameters", "setParameters",
                                       "subscribeParameterUpdates", "unsubscribeParameterUpdates",
                                       "subscribeConnectionGraph", "unsubscribeConnectionGraph", "fetchAsset"};
  std::string shown = m.name.size() > 64 ? m.name.substr(0, 64) + "..." : m.name;
  if (std::find(std::begin(kKnown), std::end(kKnown), m.name) != std::end(kKnown)) {
    refuse(c, "operation `" + shown + "` is not supported by this server (it announced no capability for it; it "
              "serves subscribe and unsubscribe)");
  } else {
    refuse(c, "unknown operation `" + shown + "` (this server serves subscribe and unsubscribe)");
  }
}

void ServerCore::on_binary(ClientId client, const uint8_t* data, size_t size, int64_t) {
  const auto it = clients_.find(client);
  if (it == clients_.end()) return;
  refuse(it->second, "refused a binary client message (" + std::to_string(size) + " bytes, opcode " +
                         (size ? std::to_string(data[0]) : std::string("none")) +
                         "): this server announced no clientPublish or services capability");
}

void ServerCore::subscribe(Client& c, const std::vector<Subscription>& subs, int64_t now_ns) {
  for (const Subscription& s : subs) {
    const auto ch = channels_.find(s.channel);
    if (ch == channels_.end()) {
      refuse(c, "subscription " + std::to_string(s.id) + ": channel " + std::to_string(s.channel) +
                    " is not advertised (unknown or gone)");
      continue;
    }
    if (c.subs.count(s.id)) {
      refuse(c, "subscription id " + std::to_string(s.id) + " is already in use (channel " +
                    std::to_string(c.subs[s.id]) + ")");
      continue;
    }
    if (c.by_channel.count(s.channel)) {
      refuse(c, "channel " + std::to_string(s.channel) + " (`" + ch->second.channel.topic +
                    "`) is already subscribed as subscription " + std::to_string(c.by_channel[s.channel]),
             StatusLevel::Warning);
      continue;
    }
    c.subs[s.id] = s.channel;
    c.by_channel[s.channel] = s.id;
    c.stats.subscriptions = c.subs.size();
    watch(s.channel, +1);
    const ChannelState& st = ch->second;
    if (st.latched && st.has_last) {
      queue_data(c, s.channel, s.id, st.last_timestamp_ns, reinterpret_cast<const uint8_t*>(st.last.data()),
                 st.last.size());
    }
  }
  (void)now_ns;
}

void ServerCore::unsubscribe(Client& c, const std::vector<SubscriptionId>& ids) {
  for (const SubscriptionId id : ids) {
    const auto it = c.subs.find(id);
    if (it == c.subs.end()) {
      refuse(c, "unsubscribe: subscription " + std::to_string(id) + " is unknown", StatusLevel::Warning);
      continue;
    }
    const ChannelId ch = it->second;
    c.by_channel.erase(ch);
    c.subs.erase(it);
    c.stats.subscriptions = c.subs.size();
    watch(ch, -1);
  }
}

bool ServerCore::queue_data(Client& c, ChannelId channel, SubscriptionId sub, uint64_t ts, const uint8_t* data,
                            size_t size) {
  const size_t frame = kMessageDataHeader + size;
  if (c.data_frames >= o_.queue_messages || (c.data_frames > 0 && c.data_bytes + frame > o_.queue_bytes)) {
    ++c.stats.dropped;
    ++stats_.dropped;
    ++c.dropped_by_channel[channel];
    ++c.unreported;
    return false;
  }
  encode_message_data(sub, ts, data, size, scratch_);
  Frame f;
  f.binary = true;
  f.channel = channel;
  f.bytes.assign(reinterpret_cast<const char*>(scratch_.data()), scratch_.size());
  c.queue.push_back(std::move(f));
  ++c.data_frames;
  c.data_bytes += frame;
  c.stats.queued = c.data_frames;
  c.stats.queued_bytes = c.data_bytes;
  return true;
}

void ServerCore::report_drops(Client& c, int64_t now_ns) {
  if (c.unreported == 0) return;
  if (c.reported_once && now_ns - c.last_report_ns < o_.report_period_ns) return;
  std::string detail;
  for (const auto& [ch, n] : c.dropped_by_channel) {
    const auto it = channels_.find(ch);
    if (!detail.empty()) detail += ", ";
    detail += std::to_string(n) + " of `" + (it != channels_.end() ? it->second.channel.topic : std::to_string(ch)) + "`";
  }
  text(c, encode_status(StatusLevel::Warning,
                        "this client reads too slowly: dropped " + std::to_string(c.unreported) + " messages (" + detail +
                            "; queue limit " + std::to_string(o_.queue_messages) + " messages / " +
                            std::to_string(o_.queue_bytes) + " bytes), " + std::to_string(c.stats.dropped) +
                            " in all",
                        "pbd.view.dropped"));
  c.unreported = 0;
  c.dropped_by_channel.clear();
  c.last_report_ns = now_ns;
  c.reported_once = true;
}

size_t ServerCore::publish(ChannelId channel, uint64_t timestamp_ns, const uint8_t* data, size_t size, int64_t now_ns) {
  const auto ch = channels_.find(channel);
  if (ch == channels_.end()) return 0;
  ChannelState& st = ch->second;
  if (st.latched) {
    st.last.assign(reinterpret_cast<const char*>(data), size);
    st.last_timestamp_ns = timestamp_ns;
    st.has_last = true;
  }
  if (st.watchers == 0) return 0;
  ++stats_.published;
  size_t queued = 0;
  for (auto& [cid, c] : clients_) {
    const auto s = c.by_channel.find(channel);
    if (s == c.by_channel.end()) continue;
    if (queue_data(c, channel, s->second, timestamp_ns, data, size)) ++queued;
    report_drops(c, now_ns);
  }
  return queued;
}

bool ServerCore::pop(ClientId client, Frame& out) {
  const auto it = clients_.find(client);
  if (it == clients_.end() || it->second.queue.empty()) return false;
  Client& c = it->second;
  out = std::move(c.queue.front());
  c.queue.pop_front();
  if (out.binary) {
    --c.data_frames;
    c.data_bytes -= out.bytes.size();
    ++c.stats.sent;
    ++stats_.sent;
  } else {
    --c.text_frames;
  }
  c.stats.queued = c.data_frames;
  c.stats.queued_bytes = c.data_bytes;
  return true;
}

bool ServerCore::should_close(ClientId client) const {
  const auto it = clients_.find(client);
  return it != clients_.end() && it->second.close;
}

bool ServerCore::wanted(ChannelId channel) const {
  const auto it = channels_.find(channel);
  return it != channels_.end() && it->second.watchers > 0;
}

std::vector<ChannelId> ServerCore::take_demand_changes() {
  std::vector<ChannelId> out;
  out.swap(demand_changes_);
  demand_pending_.clear();
  return out;
}

ClientStats ServerCore::client_stats(ClientId client) const {
  const auto it = clients_.find(client);
  return it == clients_.end() ? ClientStats{} : it->second.stats;
}

CoreStats ServerCore::stats() const { return stats_; }

std::vector<ClientId> ServerCore::clients() const {
  std::vector<ClientId> out;
  for (const auto& [id, c] : clients_) out.push_back(id);
  return out;
}

}  // namespace pbd::view
