// pbd::bag — the recorder's core (recorder_core.hpp): bounded hand-off queue, one writer thread, MCAP files
// per conventions.hpp.
#include <pbd/bag/recorder_core.hpp>

#include <pbd/idl/idl_text.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <sstream>

#include <sys/stat.h>
#include <unistd.h>

namespace pbd::bag {

// ---------------------------------------------------------------------------------------------------------
// Selection

TopicFilter::TopicFilter(const TopicSelection& s) : s_(s) {
  auto compile = [](const std::string& p, const char* what) {
    try {
      return std::regex(p, std::regex::ECMAScript);
    } catch (const std::regex_error& e) {
      throw Error(std::string(what) + " pattern `" + p + "` is not a valid regular expression: " + e.what());
    }
  };
  for (const auto& p : s.include) include_.push_back(compile(p, "include"));
  for (const auto& p : s.exclude) exclude_.push_back(compile(p, "exclude"));
}

bool TopicFilter::matches(const std::string& topic) const {
  bool in = s_.topics.empty() && include_.empty();
  if (!in) in = std::find(s_.topics.begin(), s_.topics.end(), topic) != s_.topics.end();
  for (size_t i = 0; !in && i < include_.size(); ++i) in = std::regex_match(topic, include_[i]);
  if (!in) return false;
  if (std::find(s_.exclude_topics.begin(), s_.exclude_topics.end(), topic) != s_.exclude_topics.end()) return false;
  for (const auto& r : exclude_) {
    if (std::regex_match(topic, r)) return false;
  }
  return true;
}

const char* to_string(RecorderState s) {
  switch (s) {
    case RecorderState::Recording: return "recording";
    case RecorderState::Paused: return "paused";
    case RecorderState::Stopped: return "stopped";
    case RecorderState::Snapshot: return "snapshot";
  }
  return "?";
}

const char* to_string(Command c) {
  switch (c) {
    case Command::Start: return "start";
    case Command::Pause: return "pause";
    case Command::Stop: return "stop";
    case Command::Snapshot: return "snapshot";
    case Command::Split: return "split";
  }
  return "?";
}

std::string file_name(const RecorderOptions& o, uint32_t index) {
  const bool numbered = o.snapshot || o.split_bytes > 0 || o.split_duration_ns > 0;
  if (!numbered && index == 0) return o.output;
  std::string stem = o.output, ext;
  const size_t slash = stem.find_last_of('/');
  const size_t dot = stem.find_last_of('.');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash + 1)) {
    ext = stem.substr(dot);
    stem.resize(dot);
  }
  char n[16];
  std::snprintf(n, sizeof n, "_%03u", index);
  return stem + n + ext;
}

std::string summary_text(const RecorderStatus& s) {
  std::ostringstream o;
  o << "recorder " << to_string(s.state) << ": " << s.messages << " messages, " << s.bytes << " bytes, "
    << s.dropped << " dropped, in " << s.files.size() << " file" << (s.files.size() == 1 ? "" : "s") << "\n";
  for (const auto& f : s.files) o << "  file " << f << "\n";
  if (!s.file.empty()) o << "  open file " << s.file << "\n";
  if (!s.error.empty()) o << "  error: " << s.error << "\n";
  size_t w = 5;
  for (const auto& t : s.topics) w = std::max(w, t.topic.size());
  char line[512];
  std::snprintf(line, sizeof line, "  %-*s %10s %10s %8s %8s %8s  %s\n", static_cast<int>(w), "topic", "received",
                "written", "lost", "queue", "paused", "type");
  o << line;
  for (const auto& t : s.topics) {
    std::snprintf(line, sizeof line, "  %-*s %10llu %10llu %8llu %8llu %8llu  %s%s\n", static_cast<int>(w),
                  t.topic.c_str(), static_cast<unsigned long long>(t.received),
                  static_cast<unsigned long long>(t.written), static_cast<unsigned long long>(t.dropped_reader),
                  static_cast<unsigned long long>(t.dropped_queue), static_cast<unsigned long long>(t.paused),
                  t.type.c_str(), t.has_schema ? "" : " (no schema: unknown to this build)");
    o << line;
  }
  o << "  (lost: before the recorder took them — DDS sequence gaps, reader history overflow; queue: the writer "
       "thread's queue was full)\n";
  return o.str();
}

// ---------------------------------------------------------------------------------------------------------
// Core

struct RecorderCore::Topic {
  TopicInfo info;
  const char* schema = nullptr;
  std::atomic<uint64_t> received{0}, written{0}, bytes{0}, dropped_reader{0}, dropped_queue{0}, paused{0};
};

struct RecorderCore::Item {
  enum class Kind { Sample, Command } kind = Kind::Sample;
  int topic = 0;
  raw::Sample sample;
  int64_t log_time = 0;
  Command command = Command::Start;
  std::string request_id;
};

struct RecorderCore::File {
  std::unique_ptr<mcap::Writer> w;
  std::string path;
  uint32_t index = 0;
  std::map<std::string, uint16_t> schemas;        // type -> schema id
  std::vector<uint16_t> channel, instance;        // per topic index (0: none yet)
  std::vector<uint32_t> sequence;                 // per topic index
  std::vector<uint64_t> reader0, queue0;          // drop counts when the file opened
  int64_t first_log = -1;
  uint64_t messages = 0;
  std::chrono::steady_clock::time_point last_chunk = std::chrono::steady_clock::now();
};

RecorderCore::RecorderCore(RecorderOptions o) : o_(std::move(o)) {
  if (!o_.schema_text) o_.schema_text = [](const std::string& t) { return pbd::idl::idl_text(t); };
  if (o_.host.empty()) {
    char h[256] = {0};
    if (::gethostname(h, sizeof h - 1) == 0) o_.host = h;
  }
  if (o_.output.empty()) throw Error("recorder: no output file name");
  if (o_.queue_messages == 0) throw Error("recorder: queue_messages must be > 0");
  state_ = o_.start_stopped ? RecorderState::Stopped : o_.snapshot ? RecorderState::Snapshot : RecorderState::Recording;
  if (state_ == RecorderState::Recording) open_file();   // throws (existing file, I/O) before the thread starts
  thread_ = std::thread([this] { run(); });
}

RecorderCore::~RecorderCore() {
  try {
    close();
  } catch (...) {
  }
}

int64_t RecorderCore::now() const {
  if (o_.clock) return o_.clock();
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void RecorderCore::on_change(std::function<void()> fn) {
  std::lock_guard<std::mutex> l(mu_);
  on_change_ = std::move(fn);
}

void RecorderCore::changed() {
  std::function<void()> fn;
  {
    std::lock_guard<std::mutex> l(mu_);
    fn = on_change_;
  }
  if (fn) fn();
}

int RecorderCore::add_topic(const TopicInfo& t) {
  std::lock_guard<std::mutex> l(mu_);
  for (size_t i = 0; i < topics_.size(); ++i) {
    if (topics_[i]->info.topic != t.topic) continue;
    if (topics_[i]->info.type != t.type) {
      throw Error("topic `" + t.topic + "` is recorded with type `" + topics_[i]->info.type + "`; a writer offers `" +
                  t.type + "` (not recorded)");
    }
    return static_cast<int>(i);
  }
  auto tp = std::make_unique<Topic>();
  tp->info = t;
  tp->schema = o_.schema_text(t.type);
  topics_.push_back(std::move(tp));
  return static_cast<int>(topics_.size() - 1);
}

void RecorderCore::add_writer(const WriterInfo& w) {
  std::lock_guard<std::mutex> l(mu_);
  writers_.push_back(w);
  new_writers_.push_back(w);
}

bool RecorderCore::push(int topic, raw::Sample&& s) {
  std::unique_lock<std::mutex> l(mu_);
  if (topic < 0 || static_cast<size_t>(topic) >= topics_.size()) return false;
  Topic& t = *topics_[static_cast<size_t>(topic)];
  t.received.fetch_add(1, std::memory_order_relaxed);
  if (closing_ || queue_.size() >= o_.queue_messages || queued_bytes_ + s.cdr.size() > o_.queue_bytes) {
    t.dropped_queue.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  Item it;
  it.topic = topic;
  it.log_time = s.reception_time_ns > 0 ? s.reception_time_ns : now();
  queued_bytes_ += s.cdr.size();
  it.sample = std::move(s);
  queue_.push_back(std::move(it));
  queue_peak_ = std::max(queue_peak_, queue_.size());
  ++pushed_;
  l.unlock();
  cv_.notify_one();
  return true;
}

void RecorderCore::set_dropped_reader(int topic, uint64_t total) {
  std::lock_guard<std::mutex> l(mu_);
  if (topic < 0 || static_cast<size_t>(topic) >= topics_.size()) return;
  auto& d = topics_[static_cast<size_t>(topic)]->dropped_reader;
  if (total > d.load()) d.store(total);
}

void RecorderCore::command(Command c, const std::string& request_id) {
  {
    std::lock_guard<std::mutex> l(mu_);
    if (closing_) return;
    Item it;
    it.kind = Item::Kind::Command;
    it.command = c;
    it.request_id = request_id;
    queue_.push_back(std::move(it));   // commands are never refused by the queue bound
    ++pushed_;
  }
  cv_.notify_one();
}

void RecorderCore::drain() {
  std::unique_lock<std::mutex> l(mu_);
  const uint64_t target = pushed_;
  drained_cv_.wait(l, [&] { return handled_ >= target || closed_; });
}

void RecorderCore::close() {
  {
    std::lock_guard<std::mutex> l(mu_);
    if (closing_) {
      // second call: wait for the thread below
    }
    closing_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

RecorderStatus RecorderCore::status() const {
  std::lock_guard<std::mutex> l(mu_);
  RecorderStatus s;
  s.state = state_;
  s.file = file_name_;
  s.files = files_;
  s.bytes = closed_bytes_;
  s.error = error_;
  s.last_request_id = last_request_;
  s.queue_peak = queue_peak_;
  for (const auto& tp : topics_) {
    TopicStats t;
    t.topic = tp->info.topic;
    t.type = tp->info.type;
    t.keyed = tp->info.keyed;
    t.has_schema = tp->schema != nullptr;
    t.received = tp->received.load();
    t.written = tp->written.load();
    t.bytes = tp->bytes.load();
    t.dropped_reader = tp->dropped_reader.load();
    t.dropped_queue = tp->dropped_queue.load();
    t.paused = tp->paused.load();
    s.messages += t.written;
    s.dropped += t.dropped_reader + t.dropped_queue;
    s.topics.push_back(std::move(t));
  }
  std::sort(s.topics.begin(), s.topics.end(), [](const TopicStats& a, const TopicStats& b) { return a.topic < b.topic; });
  return s;
}

RecorderCore::Topic& RecorderCore::topic_at(int i) {
  std::lock_guard<std::mutex> l(mu_);   // topics_ may grow concurrently; the Topic objects stay put
  return *topics_[static_cast<size_t>(i)];
}

void RecorderCore::run() {
  std::deque<Item> batch;
  for (;;) {
    bool closing = false;
    if (o_.writer_hook) o_.writer_hook();
    {
      std::unique_lock<std::mutex> l(mu_);
      cv_.wait_for(l, std::chrono::milliseconds(100), [&] { return closing_ || !queue_.empty(); });
      batch.swap(queue_);
      queued_bytes_ = 0;
      closing = closing_;
    }
    const size_t n = batch.size();
    for (auto& it : batch) handle(it);
    batch.clear();
    // An open chunk is closed after chunk_duration of idle wall time, so a kill loses at most that much.
    if (file_ && o_.chunk_duration_ns > 0 &&
        std::chrono::steady_clock::now() - file_->last_chunk > std::chrono::nanoseconds(o_.chunk_duration_ns)) {
      try {
        file_->w->close_chunk();
        file_->last_chunk = std::chrono::steady_clock::now();
      } catch (const std::exception& e) {
        fail("writing " + file_->path + ": " + e.what());
      }
    }
    {
      std::lock_guard<std::mutex> l(mu_);
      handled_ += n;
      if (closing && queue_.empty()) {
        // fall through to the end below
      } else {
        drained_cv_.notify_all();
        continue;
      }
    }
    close_file();
    {
      std::lock_guard<std::mutex> l(mu_);
      state_ = RecorderState::Stopped;
      closed_ = true;
    }
    drained_cv_.notify_all();
    changed();
    return;
  }
}

void RecorderCore::fail(const std::string& what) {
  {
    std::lock_guard<std::mutex> l(mu_);
    error_ = what;
  }
  if (file_) {
    try {
      file_->w->close();
    } catch (...) {
    }
    std::lock_guard<std::mutex> l(mu_);
    files_.push_back(file_->path);
    closed_bytes_ += file_->w->bytes_written();
    file_name_.clear();
  }
  file_.reset();
  {
    std::lock_guard<std::mutex> l(mu_);
    state_ = RecorderState::Stopped;
  }
  changed();
}

void RecorderCore::handle(Item& it) {
  if (it.kind == Item::Kind::Sample) {
    Topic& t = topic_at(it.topic);
    switch (state_) {
      case RecorderState::Recording:
        try {
          // Split by duration: a file spans [first log time, + split_duration); the sample that reaches the end
          // starts the next file. After a split the next file opens with its first sample (no empty files).
          if (file_ && o_.split_duration_ns > 0 && file_->first_log >= 0 &&
              it.log_time - file_->first_log >= o_.split_duration_ns) {
            close_file();
            changed();
          }
          if (!file_) open_file();
          write_sample(it.topic, it.sample, it.log_time);
        } catch (const std::exception& e) {
          t.dropped_queue.fetch_add(1);
          fail(std::string("writing ") + (file_ ? file_->path : std::string("?")) + ": " + e.what());
        }
        return;
      case RecorderState::Snapshot: {
        ring_bytes_ += it.sample.cdr.size();
        ring_.push_back(std::move(it));
        const int64_t newest = ring_.back().log_time;
        while (!ring_.empty() && (ring_bytes_ > o_.snapshot_bytes || newest - ring_.front().log_time > o_.snapshot_duration_ns)) {
          ring_bytes_ -= ring_.front().sample.cdr.size();
          topic_at(ring_.front().topic).paused.fetch_add(1);
          ring_.pop_front();
        }
        return;
      }
      default:
        t.paused.fetch_add(1);
        return;
    }
  }
  // Commands
  {
    std::lock_guard<std::mutex> l(mu_);
    last_request_ = it.request_id;
    if (it.command != Command::Snapshot) error_.clear();
  }
  try {
    switch (it.command) {
      case Command::Start:
        if (o_.snapshot) {
          if (state_ == RecorderState::Stopped || state_ == RecorderState::Paused) state_ = RecorderState::Snapshot;
        } else if (!file_) {
          open_file();
          state_ = RecorderState::Recording;
        } else {
          state_ = RecorderState::Recording;
        }
        break;
      case Command::Pause:
        if (state_ == RecorderState::Recording || state_ == RecorderState::Snapshot) state_ = RecorderState::Paused;
        break;
      case Command::Stop:
        close_file();
        for (auto& r : ring_) topic_at(r.topic).paused.fetch_add(1);
        ring_.clear();
        ring_bytes_ = 0;
        state_ = RecorderState::Stopped;
        break;
      case Command::Snapshot:
        if (!o_.snapshot) {
          std::lock_guard<std::mutex> l(mu_);
          error_ = "snapshot command ignored: the recorder is not in snapshot mode";
        } else {
          do_snapshot();
        }
        break;
      case Command::Split:
        if (file_) {
          close_file();
          open_file();
        }
        break;
    }
  } catch (const std::exception& e) {
    fail(std::string(to_string(it.command)) + ": " + e.what());
    return;
  }
  changed();
}

void RecorderCore::open_file() {
  auto f = std::make_unique<File>();
  f->index = next_index_;
  f->path = file_name(o_, f->index);
  struct stat st;
  if (!o_.overwrite && ::stat(f->path.c_str(), &st) == 0) {
    throw Error("recorder: " + f->path + " exists (choose another name, or overwrite)");
  }
  mcap::WriterOptions wo;
  wo.compression = o_.compression;
  wo.compression_level = o_.compression_level;
  wo.chunk_size = o_.chunk_size;
  wo.chunk_duration_ns = o_.chunk_duration_ns > 0 ? static_cast<uint64_t>(o_.chunk_duration_ns) : 0;
  wo.durability = o_.durability;
  wo.profile = kProfile;
  f->w = std::make_unique<mcap::Writer>(f->path, wo);
  ++next_index_;
  {
    std::lock_guard<std::mutex> l(mu_);
    const size_t n = topics_.size();
    f->channel.assign(n, 0);
    f->instance.assign(n, 0);
    f->sequence.assign(n, 0);
    f->reader0.resize(n);
    f->queue0.resize(n);
    for (size_t i = 0; i < n; ++i) {
      f->reader0[i] = topics_[i]->dropped_reader.load();
      f->queue0[i] = topics_[i]->dropped_queue.load();
    }
    new_writers_ = writers_;   // every writer known goes into each file
    file_name_ = f->path;
  }
  mcap::Metadata m;
  m.name = kMetaRecording;
  m.metadata = {{"recorder", o_.recorder_name},
                {"host", o_.host},
                {"pid", std::to_string(::getpid())},
                {"file_index", std::to_string(f->index)},
                {"started_ns", std::to_string(now())},
                {"compression", mcap::compression_name(o_.compression)},
                {"durability", o_.durability == mcap::Durability::None    ? "none"
                               : o_.durability == mcap::Durability::Flush ? "flush"
                                                                          : "flush_and_sync"},
                {"mode", o_.snapshot ? "snapshot" : "continuous"}};
  f->w->add_metadata(m);
  file_ = std::move(f);
}

void RecorderCore::close_file() {
  if (!file_) return;
  File& f = *file_;
  try {
    mcap::Metadata d;
    d.name = kMetaDropped;
    uint64_t total = 0;
    {
      std::lock_guard<std::mutex> l(mu_);
      for (size_t i = 0; i < topics_.size(); ++i) {
        const uint64_t r0 = i < f.reader0.size() ? f.reader0[i] : 0, q0 = i < f.queue0.size() ? f.queue0[i] : 0;
        const uint64_t r = topics_[i]->dropped_reader.load() - r0, q = topics_[i]->dropped_queue.load() - q0;
        total += r + q;
        d.metadata[topics_[i]->info.topic] = dropped_value(r, q);
      }
    }
    f.w->add_metadata(d);
    mcap::Metadata e;
    e.name = kMetaRecordingEnd;
    e.metadata = {{"messages", std::to_string(f.messages)},
                  {"stopped_ns", std::to_string(now())},
                  {"dropped_total", std::to_string(total)}};
    f.w->add_metadata(e);
    f.w->close();
  } catch (const std::exception& ex) {
    std::lock_guard<std::mutex> l(mu_);
    error_ = "closing " + f.path + ": " + ex.what();
  }
  {
    std::lock_guard<std::mutex> l(mu_);
    files_.push_back(f.path);
    closed_bytes_ += f.w->bytes_written();
    file_name_.clear();
  }
  file_.reset();
}

void RecorderCore::write_sample(int topic, raw::Sample& s, int64_t log_time) {
  File& f = *file_;
  Topic& t = topic_at(topic);
  const size_t ti = static_cast<size_t>(topic);
  {
    std::lock_guard<std::mutex> l(mu_);
    if (f.channel.size() <= ti) {
      const size_t n = topics_.size();
      f.channel.resize(n, 0);
      f.instance.resize(n, 0);
      f.sequence.resize(n, 0);
      for (size_t i = f.reader0.size(); i < n; ++i) {
        f.reader0.push_back(0);
        f.queue0.push_back(0);
      }
    }
  }
  // Writers not in this file yet.
  std::vector<WriterInfo> ws;
  {
    std::lock_guard<std::mutex> l(mu_);
    ws.swap(new_writers_);
  }
  for (const auto& w : ws) {
    mcap::Metadata m;
    m.name = kMetaWriter;
    m.metadata = {{"topic", w.topic},       {"type", w.type},   {"guid", w.guid},
                  {"participant", w.participant}, {"participant_name", w.participant_name},
                  {"host", w.host},         {"pid", w.pid},     {"machine", w.machine},
                  {"qos", w.qos.describe()}};
    f.w->add_metadata(m);
  }
  if (f.channel[ti] == 0) {
    uint16_t schema = 0;
    if (t.schema) {
      auto it = f.schemas.find(t.info.type);
      if (it == f.schemas.end()) it = f.schemas.emplace(t.info.type, f.w->add_schema(t.info.type, kSchemaEncoding, t.schema)).first;
      schema = it->second;
    }
    if (t.info.keyed) {
      f.instance[ti] = f.w->add_channel(0, instance_topic(t.info.topic), kInstanceEncoding,
                                        {{kKeyInstanceOf, t.info.topic}});
    }
    f.channel[ti] = f.w->add_channel(schema, t.info.topic, kMessageEncoding, channel_metadata(t.info));
  }
  const uint32_t seq = ++f.sequence[ti];
  const uint64_t lt = static_cast<uint64_t>(std::max<int64_t>(log_time, 0));
  const uint64_t pt = static_cast<uint64_t>(std::max<int64_t>(s.source_time_ns, 0));
  if (t.info.keyed) {
    InstanceRecord r;
    r.kind = s.kind;
    if (s.has_key) r.key = s.key;
    const auto rec = encode_instance(r);
    f.w->add_message(f.instance[ti], seq, lt, pt, rec.data(), rec.size());
  }
  if (s.kind == raw::Sample::Kind::Data) f.w->add_message(f.channel[ti], seq, lt, pt, s.cdr.data(), s.cdr.size());
  ++f.messages;
  t.written.fetch_add(1, std::memory_order_relaxed);
  t.bytes.fetch_add(s.cdr.size(), std::memory_order_relaxed);
  if (f.first_log < 0) f.first_log = log_time;
  f.last_chunk = std::chrono::steady_clock::now();   // the idle timer of run()
  const bool split = o_.split_bytes > 0 && f.w->bytes_written() >= o_.split_bytes;
  if (split && state_ == RecorderState::Recording) {
    close_file();   // the next one opens with the next sample (no empty last file)
    changed();
  }
}

void RecorderCore::do_snapshot() {
  const RecorderState before = state_;
  open_file();
  state_ = RecorderState::Recording;
  std::deque<Item> ring;
  ring.swap(ring_);
  ring_bytes_ = 0;
  for (auto& it : ring) {
    if (!file_) open_file();
    write_sample(it.topic, it.sample, it.log_time);
  }
  close_file();
  state_ = before == RecorderState::Paused ? RecorderState::Paused : RecorderState::Snapshot;
}

}  // namespace pbd::bag
