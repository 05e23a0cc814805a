// pbd::bag::Player — scheduling core of the MCAP player (see player.hpp). No DDS entities.
#include "pbd/bag/player.hpp"

#include <pbd/mcap/mcap.hpp>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace pbd::bag {

const std::vector<std::string>& command_topic_patterns() {
  static const std::vector<std::string> p{"robot/cmd_*", "robot/control", "executor/control", "sim/hand",
                                          "perturbation/events"};
  return p;
}

bool is_command_topic(const std::string& topic) {
  for (size_t start = 0; start <= topic.size();) {
    const std::string s = topic.substr(start);
    for (const std::string& p : command_topic_patterns()) {
      if (!p.empty() && p.back() == '*') {
        const std::string prefix = p.substr(0, p.size() - 1);
        if (s.compare(0, prefix.size(), prefix) == 0 && s.find('/', prefix.size()) == std::string::npos) return true;
      } else if (s == p) {
        return true;
      }
    }
    const size_t slash = topic.find('/', start);
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return false;
}

namespace {
std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}
void check(bool ok, const std::string& field, double value, const std::string& limit) {
  if (!ok) throw Error("player option " + field + " = " + num(value) + ": must be " + limit);
}
std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}
}  // namespace

void validate(const PlayerOptions& o) {
  check(std::isfinite(o.rate) && o.rate > 0 && o.rate <= 1000, "rate", o.rate, "in (0, 1000]");
  check(std::isfinite(o.start_offset_s) && o.start_offset_s >= 0, "start_offset_s", o.start_offset_s, ">= 0");
  check(std::isfinite(o.duration_s) && o.duration_s >= 0, "duration_s", o.duration_s, ">= 0 (0: to the end)");
  check(std::isfinite(o.clock_period_s) && o.clock_period_s >= 0 && o.clock_period_s <= 3600, "clock_period_s",
        o.clock_period_s, "in [0, 3600] (0: ticks only at samples)");
  check(std::isfinite(o.window_s) && o.window_s > 0 && o.window_s <= 3600, "window_s", o.window_s, "in (0, 3600]");
  for (const auto& [from, to] : o.remap) {
    if (from.empty() || to.empty()) throw Error("player option remap `" + from + "` -> `" + to + "`: empty topic name");
  }
}

void add_remap(PlayerOptions& o, const std::string& spec) {
  const size_t at = spec.find(":=");
  if (at == std::string::npos || at == 0 || at + 2 >= spec.size()) {
    throw Error("remap `" + spec + "`: expected FROM:=TO (recorded topic := published topic)");
  }
  const std::string from = spec.substr(0, at);
  if (!o.remap.emplace(from, spec.substr(at + 2)).second) throw Error("remap `" + spec + "`: `" + from + "` is remapped twice");
}

Player::Player(const std::string& path, PlayerOptions options) : path_(path), opt_(std::move(options)) {
  validate(opt_);
  reader_ = std::make_unique<mcap::Reader>(path_);
  if (!reader_->has_summary()) {
    throw Error(path_ + ": no usable summary (" + reader_->summary_problem() +
                "): the file was not closed (a killed recorder?) or is damaged; `pbd bag recover " + path_ +
                "` rewrites a complete file from it");
  }
  const mcap::Summary& sum = reader_->summary();
  std::set<std::string> requested(opt_.topics.begin(), opt_.topics.end());
  const std::set<std::string> excluded(opt_.exclude.begin(), opt_.exclude.end());
  std::map<std::string, uint16_t> instance_channels;   // data topic → instance channel
  std::set<std::string> recorded;
  std::map<std::string, std::string> out_types;         // published name → type (one type per topic)
  for (const auto& [id, ch] : sum.channels) {
    if (is_instance_channel(ch.topic, ch.message_encoding)) {
      auto it = ch.metadata.find(kKeyInstanceOf);
      instance_channels[it != ch.metadata.end() ? it->second : ch.topic.substr(std::string(kInstanceTopicPrefix).size())] = id;
    }
  }
  for (const auto& [id, ch] : sum.channels) {
    if (is_instance_channel(ch.topic, ch.message_encoding)) continue;
    recorded.insert(ch.topic);
    const std::string where = path_ + " channel " + std::to_string(id) + " `" + ch.topic + "`";
    if (!requested.empty() && !requested.count(ch.topic)) continue;   // not asked for: not listed either
    if (excluded.count(ch.topic)) {
      skipped_.push_back("`" + ch.topic + "`: excluded");
      continue;
    }
    if (ch.message_encoding != kMessageEncoding) {
      skipped_.push_back("`" + ch.topic + "`: message encoding `" + ch.message_encoding + "` is not `cdr`");
      continue;
    }
    ReplayTopic t;
    try {
      t.info = topic_info(ch.topic, ch.metadata, where);
    } catch (const Error& e) {
      skipped_.push_back("`" + ch.topic + "`: " + e.what());
      continue;
    }
    auto rm = opt_.remap.find(ch.topic);
    t.out_topic = rm != opt_.remap.end() ? rm->second : ch.topic;
    if (!opt_.publish_commands && is_command_topic(t.out_topic)) {
      skipped_.push_back("`" + ch.topic + "`: command topic" +
                         (t.out_topic != ch.topic ? " (as `" + t.out_topic + "`)" : std::string()) +
                         ", not published without publish_commands (--publish-commands)");
      continue;
    }
    auto [ot, fresh] = out_types.emplace(t.out_topic, t.info.type);
    if (!fresh && ot->second != t.info.type) {
      skipped_.push_back("`" + ch.topic + "`: published as `" + t.out_topic + "` with type " + t.info.type +
                         ", which another channel publishes with type " + ot->second);
      continue;
    }
    t.channel_id = id;
    if (t.info.keyed) {
      auto ic = instance_channels.find(ch.topic);
      if (ic != instance_channels.end()) t.instance_channel_id = ic->second;
    }
    if (sum.statistics) {
      auto c = sum.statistics->channel_message_counts.find(id);
      if (c != sum.statistics->channel_message_counts.end()) t.recorded = c->second;
    }
    topics_.push_back(std::move(t));
  }
  for (const std::string& r : requested) {
    if (!recorded.count(r)) {
      std::vector<std::string> names(recorded.begin(), recorded.end());
      throw Error(path_ + ": topic `" + r + "` is not in the recording (its topics: " + join(names) + ")");
    }
  }
  if (topics_.empty()) {
    throw Error(path_ + ": nothing to replay" + (skipped_.empty() ? std::string(" (no topics)") : ": " + join(skipped_)));
  }
  for (size_t i = 0; i < topics_.size(); ++i) {
    by_channel_[topics_[i].channel_id] = i;
    read_topics_.push_back(topics_[i].info.topic);
    if (topics_[i].instance_channel_id) {
      by_instance_[topics_[i].instance_channel_id] = i;
      read_topics_.push_back(sum.channels.at(topics_[i].instance_channel_id).topic);
    }
  }
  // The time span: statistics, else the chunk indexes.
  uint64_t first = UINT64_MAX, last = 0;
  if (sum.statistics && sum.statistics->message_count > 0) {
    first = sum.statistics->message_start_time;
    last = sum.statistics->message_end_time;
  } else {
    for (const auto& ci : sum.chunk_indexes) {
      first = std::min(first, ci.message_start_time);
      last = std::max(last, ci.message_end_time);
    }
  }
  if (first == UINT64_MAX || first > static_cast<uint64_t>(INT64_MAX) || last > static_cast<uint64_t>(INT64_MAX) - 1) {
    throw Error(path_ + ": no messages (or log times past the year 2262) to replay");
  }
  begin_ = static_cast<int64_t>(first) + static_cast<int64_t>(std::llround(opt_.start_offset_s * 1e9));
  if (begin_ > static_cast<int64_t>(last)) {
    throw Error(path_ + ": start offset " + num(opt_.start_offset_s) + " s is past the recording's end (it spans " +
                num(static_cast<double>(last - first) * 1e-9) + " s)");
  }
  end_ = opt_.duration_s > 0 ? begin_ + static_cast<int64_t>(std::llround(opt_.duration_s * 1e9))
                             : static_cast<int64_t>(last) + 1;
  key_fn_ = raw::cdr_key_function();
  rewind();
}

Player::~Player() = default;

void Player::rewind() {
  pending_.clear();
  read_until_ = begin_;
  next_grid_ = begin_;
  ticked_ = false;
}

bool Player::fill() {
  const int64_t window = std::max<int64_t>(1, static_cast<int64_t>(std::llround(opt_.window_s * 1e9)));
  while (pending_.empty() && read_until_ < end_) {
    const int64_t from = read_until_;
    const int64_t to = end_ - from > window ? from + window : end_;
    read_until_ = to;
    mcap::ReadOptions ro;
    ro.start_time = static_cast<uint64_t>(from);
    ro.end_time = static_cast<uint64_t>(to);
    ro.topics = read_topics_;
    std::vector<Pending> got;
    struct Rec {
      InstanceRecord r;
      uint64_t order;
      int64_t log_time;
    };
    std::map<std::pair<size_t, uint32_t>, Rec> records;   // (topic, sequence) → instance record
    uint64_t order = 0;
    reader_->read_messages(ro, [&](const mcap::MessageView& m) {
      ++order;
      auto in = by_instance_.find(m.channel_id);
      if (in != by_instance_.end()) {
        InstanceRecord r;
        std::string err;
        if (!decode_instance(m.data, m.size, r, &err)) {
          throw Error(path_ + ": instance channel `" + m.channel->topic + "` message sequence " +
                      std::to_string(m.sequence) + " (log_time " + std::to_string(m.log_time) + "): " + err);
        }
        records[{in->second, m.sequence}] = Rec{r, order, static_cast<int64_t>(m.log_time)};
        return;
      }
      auto dc = by_channel_.find(m.channel_id);
      if (dc == by_channel_.end()) return;
      Pending p;
      p.log_time = static_cast<int64_t>(m.log_time);
      p.order = order;
      p.topic = &topics_[dc->second];
      p.sample.kind = raw::Sample::Kind::Data;
      p.sample.cdr.assign(m.data, m.data + m.size);
      p.sample.source_time_ns = static_cast<int64_t>(std::min<uint64_t>(m.publish_time, INT64_MAX));
      p.sample.writer.clear();
      if (p.topic->info.keyed) {
        auto r = records.find({dc->second, m.sequence});
        if (r != records.end()) {
          p.sample.has_key = true;
          p.sample.key = r->second.r.key;
          records.erase(r);
        } else if (key_fn_ && key_fn_(p.topic->info.type, m.data, m.size, p.sample.key)) {
          p.sample.has_key = true;   // no instance record (another recorder): the key from the bytes
        } else {
          ++stats_.unkeyed;
          return;
        }
      }
      got.push_back(std::move(p));
    });
    for (auto& [k, r] : records) {   // dispose / unregister records have no data message
      if (r.r.kind == raw::Sample::Kind::Data) continue;   // its data message was not in the file
      Pending p;
      p.log_time = r.log_time;
      p.topic = &topics_[k.first];
      p.order = r.order;
      p.sample.kind = r.r.kind;
      p.sample.has_key = true;
      p.sample.key = r.r.key;
      got.push_back(std::move(p));
    }
    std::stable_sort(got.begin(), got.end(), [](const Pending& a, const Pending& b) {
      return a.log_time != b.log_time ? a.log_time < b.log_time : a.order < b.order;
    });
    for (auto& p : got) pending_.push_back(std::move(p));
  }
  return !pending_.empty();
}

int64_t Player::next_time() const {
  const bool have = !pending_.empty();
  const int64_t ts = have ? pending_.front().log_time : kNever;
  if (opt_.clock) {
    if (opt_.clock_period_s > 0 && next_grid_ < end_ && next_grid_ < ts) return next_grid_;
  }
  return have ? ts : end_;   // end_: the end of the pass
}

int64_t Player::replay_time(int64_t now_ns) const {
  if (!started_ || paused_) return r0_;
  return r0_ + static_cast<int64_t>(std::llround(static_cast<double>(now_ns - m0_) * opt_.rate));
}

int64_t Player::next_due() const {
  if (!started_ || paused_ || done_) return kNever;
  const int64_t t = next_time();
  return m0_ + static_cast<int64_t>(std::llround(static_cast<double>(t - r0_) / opt_.rate));
}

void Player::start(int64_t now_ns) {
  started_ = true;
  done_ = false;
  loop_ = 0;
  r0_ = begin_;
  m0_ = now_ns;
  paused_ = opt_.start_paused;
  rewind();
  try {
    fill();
  } catch (...) {
    done_ = true;
    throw;
  }
}

void Player::pause(int64_t now_ns) {
  if (!started_ || paused_) return;
  r0_ = replay_time(now_ns);
  m0_ = now_ns;
  paused_ = true;
}

void Player::resume(int64_t now_ns) {
  if (!started_ || !paused_) return;
  m0_ = now_ns;
  paused_ = false;
}

void Player::tick(int64_t t, PlayerSink& sink) {
  sink.clock(t);
  last_tick_ = t;
  ticked_ = true;
  ++stats_.ticks;
  if (opt_.clock_period_s > 0) {
    const int64_t period = std::max<int64_t>(1, static_cast<int64_t>(std::llround(opt_.clock_period_s * 1e9)));
    if (next_grid_ <= t) next_grid_ += ((t - next_grid_) / period + 1) * period;
  }
}

bool Player::end_pass() {
  if (!opt_.loop) {
    done_ = true;
    return false;
  }
  ++loop_;
  ++stats_.loops;
  rewind();
  fill();
  return true;
}

void Player::emit_next(PlayerSink& sink) {
  const bool grid = opt_.clock && opt_.clock_period_s > 0 && next_grid_ < end_ &&
                    (pending_.empty() || next_grid_ < pending_.front().log_time);
  if (grid) {
    tick(next_grid_, sink);
    return;
  }
  if (!pending_.empty()) {
    const int64_t t = pending_.front().log_time;
    if (opt_.clock && (!ticked_ || last_tick_ < t)) {
      tick(t, sink);   // the sample's own tick: handled with the follower's clock at its log_time
      return;
    }
    Pending p = std::move(pending_.front());
    pending_.pop_front();
    PlayerEvent e;
    e.kind = PlayerEvent::Kind::Sample;
    e.time_ns = p.log_time;
    e.topic = p.topic;
    e.sample = &p.sample;
    e.loop = loop_;
    if (p.sample.kind == raw::Sample::Kind::Disposed) ++stats_.disposes;
    if (p.sample.kind == raw::Sample::Kind::Unregistered) ++stats_.unregisters;
    ++stats_.samples;
    last_sample_ = p.log_time;
    if (!sink.sample(e)) ++stats_.write_failures;
    fill();
    return;
  }
  // the end of the pass: replay time end_; a loop goes on from begin_ at that caller time
  const int64_t due = next_due();
  if (end_pass()) {
    r0_ = begin_;
    m0_ = due;
  }
}

size_t Player::poll(int64_t now_ns, PlayerSink& sink, size_t max_events) {
  size_t n = 0;
  try {
    while (n < max_events && started_ && !paused_ && !done_ && next_due() <= now_ns) {
      emit_next(sink);
      ++n;
    }
  } catch (...) {
    done_ = true;
    throw;
  }
  return n;
}

bool Player::step(int64_t now_ns, PlayerSink& sink) {
  if (!started_ || !paused_ || done_) return false;
  try {
    const uint64_t before = stats_.samples;
    bool looped = false;
    while (stats_.samples == before) {
      if (pending_.empty() && !(opt_.clock && opt_.clock_period_s > 0 && next_grid_ < end_)) {
        if (looped || !end_pass()) {   // done, or a loop whose window holds no sample
          done_ = true;
          return false;
        }
        looped = true;
        continue;
      }
      emit_next(sink);
    }
  } catch (...) {
    done_ = true;
    throw;
  }
  r0_ = last_sample_;   // paused at the sample just emitted
  m0_ = now_ns;
  return true;
}

}  // namespace pbd::bag
