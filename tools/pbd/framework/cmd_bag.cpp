// pbd bag info|cat|export|recover FILE — reads recordings (pbd::mcap, layout of pbd::bag). Samples are decoded
// with the file's own omgidl schema by pbd::idl_introspect (the decoder of `pbd echo`), so types this build does
// not have (or has in another version) decode too.
#include "common.hpp"

#include <pbd/bag/conventions.hpp>
#include <pbd/idl/introspect.hpp>
#include <pbd/mcap/mcap.hpp>

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

namespace {

int run(const pbd::cli::Args& args);
const pbd::cli::Command cmd{
    "bag", "inspect, print, export and recover MCAP recordings (pbd record)",
    "  pbd bag info FILE                     topics, types, counts, rates, time span, drops, compression, chunks\n"
    "  pbd bag cat FILE [--topic T]... [--count N] [--start S] [--end S] [--hex] [--all-items]\n"
    "                                        decoded samples as text (the file's own IDL schemas); S: seconds\n"
    "                                        from the first message\n"
    "  pbd bag export FILE --topic T -o OUT.csv [--max-list N]\n"
    "                                        one CSV row per sample: log/publish time, sequence, every field\n"
    "                                        flattened (a.b, list[i]; lists longer than N (default 64): their length)\n"
    "  pbd bag recover FILE -o OUT           rewrites every complete record of a cut or killed recording into a\n"
    "                                        complete, indexed file",
    &run};

std::string iso_time(uint64_t ns) {
  const time_t s = static_cast<time_t>(ns / 1'000'000'000ull);
  struct tm tm;
  gmtime_r(&s, &tm);
  char b[64];
  std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%03uZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<unsigned>((ns / 1'000'000ull) % 1000));
  return b;
}

std::string hex(const uint8_t* p, size_t n, size_t max = 64) {
  std::string s;
  char b[4];
  for (size_t i = 0; i < n && i < max; ++i) {
    std::snprintf(b, sizeof b, "%02x", p[i]);
    s += b;
  }
  if (n > max) s += "... (" + std::to_string(n) + " bytes)";
  return s;
}

/// Types parsed from a file's schemas (one library per schema id).
class Schemas {
public:
  explicit Schemas(std::string file) : file_(std::move(file)) {}
  /// The type of a message's schema, or nullptr (no schema, not omgidl); a schema that does not parse
  /// throws naming the file and schema.
  const pbd::idl::Type* type(const pbd::mcap::Schema* s) {
    if (!s || s->encoding != pbd::bag::kSchemaEncoding) return nullptr;
    auto& e = libs_[s->id];
    if (!e) {
      e = std::make_unique<pbd::idl::TypeLibrary>();
      const std::string origin = file_ + " schema " + std::to_string(s->id) + " `" + s->name + "`";
      try {
        e->parse_string(std::string(s->data.begin(), s->data.end()), origin);
      } catch (const std::exception& ex) {
        throw std::runtime_error(std::string(ex.what()));
      }
      if (!e->find(s->name)) throw std::runtime_error(origin + ": the IDL text does not define `" + s->name + "`");
    }
    return e->find(s->name);
  }

private:
  std::string file_;
  std::map<uint16_t, std::unique_ptr<pbd::idl::TypeLibrary>> libs_;
};

// ---------------------------------------------------------------------------------------------------------
// info

struct ChannelInfo {
  uint64_t count = 0, first = UINT64_MAX, last = 0;
};

int info(const std::string& file) {
  pbd::mcap::Reader r(file);
  std::map<uint16_t, pbd::mcap::Channel> channels;
  std::map<uint16_t, pbd::mcap::Schema> schemas;
  std::map<uint16_t, ChannelInfo> per;
  std::vector<pbd::mcap::Metadata> metadata;
  std::set<std::string> compressions;
  uint64_t chunks = 0, messages = 0, start = UINT64_MAX, end = 0;
  std::string note;
  if (r.has_summary()) {
    const auto& s = r.summary();
    channels = s.channels;
    schemas = s.schemas;
    chunks = s.chunk_indexes.size();
    for (const auto& c : s.chunk_indexes) compressions.insert(c.compression.empty() ? "none" : c.compression);
    if (s.statistics) {
      messages = s.statistics->message_count;
      start = s.statistics->message_start_time;
      end = s.statistics->message_end_time;
      for (const auto& [id, n] : s.statistics->channel_message_counts) per[id].count = n;
    }
    metadata = r.read_metadata();
  } else {
    note = "no usable summary (" + r.summary_problem() + "): scanned the file; `pbd bag recover` rewrites it";
    pbd::mcap::RecordVisitor v;
    v.schema = [&](const pbd::mcap::Schema& s) { schemas[s.id] = s; };
    v.channel = [&](const pbd::mcap::Channel& c) { channels[c.id] = c; };
    v.message = [&](const pbd::mcap::MessageView& m) {
      auto& c = per[m.channel_id];
      ++c.count;
      ++messages;
      start = std::min(start, m.log_time);
      end = std::max(end, m.log_time);
    };
    v.metadata = [&](const pbd::mcap::Metadata& m, uint64_t) { metadata.push_back(m); };
    v.record_end = [&](uint8_t op, uint64_t, uint64_t) { chunks += op == static_cast<uint8_t>(pbd::mcap::Op::Chunk); };
    const auto rep = r.scan(v, true);
    if (rep.error) note += "\n             the scan stopped: " + std::string(rep.error->what());
  }
  const double span_s = messages > 0 && end >= start ? static_cast<double>(end - start) * 1e-9 : 0.0;
  std::map<std::string, std::pair<uint64_t, uint64_t>> dropped;   // topic -> reader, queue
  bool have_drops = false;
  std::vector<const pbd::mcap::Metadata*> writers;
  const pbd::mcap::Metadata* rec = nullptr;
  for (const auto& m : metadata) {
    if (m.name == pbd::bag::kMetaDropped) {
      have_drops = true;
      for (const auto& [t, v] : m.metadata) {
        uint64_t a = 0, b = 0;
        if (pbd::bag::parse_dropped_value(v, a, b)) {
          dropped[t].first += a;
          dropped[t].second += b;
        }
      }
    } else if (m.name == pbd::bag::kMetaWriter) {
      writers.push_back(&m);
    } else if (m.name == pbd::bag::kMetaRecording && !rec) {
      rec = &m;
    }
  }
  uint64_t drop_total = 0;
  for (const auto& [t, d] : dropped) drop_total += d.first + d.second;
  std::string comp;
  for (const auto& c : compressions) comp += (comp.empty() ? "" : ", ") + c;
  std::cout << "file:        " << file << " (" << r.file_size() << " bytes, profile `" << r.header().profile
            << "`, library `" << r.header().library << "`)\n";
  if (!note.empty()) std::cout << "note:        " << note << "\n";
  if (rec) {
    auto g = [&](const char* k) {
      auto it = rec->metadata.find(k);
      return it == rec->metadata.end() ? std::string("?") : it->second;
    };
    std::cout << "recorder:    " << g("recorder") << " on host " << g("host") << " (pid " << g("pid") << "), file index "
              << g("file_index") << ", " << g("mode") << ", durability " << g("durability") << "\n";
  }
  if (messages > 0) {
    std::cout << "time span:   " << iso_time(start) << " .. " << iso_time(end) << " (" << span_s << " s, log time)\n";
  }
  uint64_t samples = 0;
  for (const auto& [id, c] : channels) {
    if (!pbd::bag::is_instance_channel(c.topic, c.message_encoding) && per.count(id)) samples += per[id].count;
  }
  std::cout << "messages:    " << samples << " (+" << (messages - std::min(messages, samples))
            << " instance records) in " << chunks << " chunks (compression " << (comp.empty() ? "-" : comp) << ")\n";
  std::cout << "dropped:     " << (have_drops ? std::to_string(drop_total) : std::string("unknown (no pbd.dropped record: the recorder did not close this file)")) << "\n";
  std::cout << "topics:\n";
  size_t w = 5;
  for (const auto& [id, c] : channels) {
    if (!pbd::bag::is_instance_channel(c.topic, c.message_encoding)) w = std::max(w, c.topic.size());
  }
  char line[1024];
  std::snprintf(line, sizeof line, "  %-*s %10s %9s %6s %8s %6s  %s\n", static_cast<int>(w), "topic", "messages", "rate_hz",
                "keyed", "dropped", "schema", "type / qos");
  std::cout << line;
  for (const auto& [id, c] : channels) {
    if (pbd::bag::is_instance_channel(c.topic, c.message_encoding)) continue;
    std::string type = "?", qos;
    bool keyed = false;
    try {
      const auto t = pbd::bag::topic_info(c.topic, c.metadata, file + " channel " + std::to_string(id));
      type = t.type;
      keyed = t.keyed;
      qos = t.qos.describe();
    } catch (const std::exception& e) {
      qos = e.what();
    }
    const uint64_t n = per.count(id) ? per[id].count : 0;
    const double rate = span_s > 0 ? static_cast<double>(n) / span_s : 0.0;
    const auto d = dropped.count(c.topic) ? dropped[c.topic] : std::pair<uint64_t, uint64_t>{0, 0};
    std::snprintf(line, sizeof line, "  %-*s %10" PRIu64 " %9.2f %6s %8s %6s  %s, %s\n", static_cast<int>(w), c.topic.c_str(), n,
                  rate, keyed ? "yes" : "no", have_drops ? std::to_string(d.first + d.second).c_str() : "?",
                  c.schema_id ? "omgidl" : "none", type.c_str(), qos.c_str());
    std::cout << line;
  }
  if (!writers.empty()) {
    std::cout << "writers:\n";
    std::set<std::string> seen;
    for (const auto* m : writers) {
      auto g = [&](const char* k) {
        auto it = m->metadata.find(k);
        return it == m->metadata.end() ? std::string() : it->second;
      };
      if (!seen.insert(g("guid")).second) continue;
      std::cout << "  " << g("topic") << "  " << g("guid") << "  participant `" << g("participant_name") << "` host `"
                << g("host") << "` pid " << (g("pid").empty() ? "?" : g("pid")) << "  (" << g("qos") << ")\n";
    }
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------------------
// cat

int cat(const std::string& file, const pbd::cli::Args& args) {
  pbd::mcap::ReadOptions q;
  int64_t count = 0;
  bool show_hex = false;
  double start_s = -1, end_s = -1;
  pbd::idl::TextOptions to;
  int rc = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--topic" || a == "--count" || a == "--start" || a == "--end") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v) return rc;
      double d = 0;
      if (a == "--topic") {
        q.topics.push_back(*v);
      } else if (!pbd::cli::fw::to_double(*v, d) || d < 0) {
        return pbd::cli::usage_error(cmd, a + " needs a number >= 0, got " + *v);
      } else if (a == "--count") {
        count = static_cast<int64_t>(d);
      } else {
        (a == "--start" ? start_s : end_s) = d;
      }
    } else if (a == "--hex") {
      show_hex = true;
    } else if (a == "--all-items") {
      to.max_items = 0;
    } else {
      return pbd::cli::usage_error(cmd, "bag cat: unknown argument " + a);
    }
  }
  pbd::mcap::Reader r(file);
  if (start_s >= 0 || end_s >= 0) {
    uint64_t t0 = 0;
    if (r.has_summary() && r.summary().statistics) {
      t0 = r.summary().statistics->message_start_time;
    } else {
      r.read_messages({}, [&](const pbd::mcap::MessageView& m) { t0 = t0 == 0 ? m.log_time : std::min(t0, m.log_time); });
    }
    if (start_s >= 0) q.start_time = t0 + static_cast<uint64_t>(start_s * 1e9);
    if (end_s >= 0) q.end_time = t0 + static_cast<uint64_t>(end_s * 1e9);
  }
  // Instance channels of the selected topics too (dispose / unregister are only there).
  const std::vector<std::string> selected = q.topics;
  for (const auto& t : selected) q.topics.push_back(pbd::bag::instance_topic(t));
  if (!r.has_summary()) {
    std::cerr << "pbd bag cat: " << file << ": no usable summary (" << r.summary_problem() << "): reading it in file order\n";
    q.tolerate_errors = true;
  }
  Schemas schemas(file);
  int64_t shown = 0;
  bool stop = false;
  std::string error;
  const auto rep = r.read_messages(q, [&](const pbd::mcap::MessageView& m) {
    if (stop) return;
    const auto& c = *m.channel;
    std::ostringstream o;
    if (pbd::bag::is_instance_channel(c.topic, c.message_encoding)) {
      pbd::bag::InstanceRecord ir;
      if (!pbd::bag::decode_instance(m.data, m.size, ir) || ir.kind == pbd::raw::Sample::Kind::Data) return;
      auto it = c.metadata.find(pbd::bag::kKeyInstanceOf);
      o << "--- " << (it == c.metadata.end() ? c.topic : it->second) << "  seq " << m.sequence << "  log " << m.log_time
        << "  publish " << m.publish_time << "\n"
        << (ir.kind == pbd::raw::Sample::Kind::Disposed ? "(disposed" : "(unregistered") << " instance "
        << hex(ir.key.data(), ir.key.size()) << ")\n";
    } else {
      o << "--- " << c.topic << "  seq " << m.sequence << "  log " << m.log_time << "  publish " << m.publish_time << "\n";
      const pbd::idl::Type* t = nullptr;
      try {
        t = schemas.type(m.schema);
      } catch (const std::exception& e) {
        error = e.what();
        stop = true;
        return;
      }
      if (!t) {
        o << "(no omgidl schema: type `" << (c.metadata.count(pbd::bag::kKeyType) ? c.metadata.at(pbd::bag::kKeyType) : "?")
          << "` unknown to the recorder; " << m.size << " bytes) " << hex(m.data, m.size) << "\n";
      } else {
        try {
          const std::string text = pbd::idl::decode_to_text(*t, m.data, m.size, to);
          o << text << (text.empty() || text.back() != '\n' ? "\n" : "");
        } catch (const std::exception& e) {
          o << "(does not decode as " << m.schema->name << ": " << e.what() << ") " << hex(m.data, m.size) << "\n";
        }
        if (show_hex) o << "hex: " << hex(m.data, m.size, SIZE_MAX) << "\n";
      }
    }
    std::cout << o.str();
    if (count > 0 && ++shown >= count) stop = true;
  });
  if (!error.empty()) {
    std::cerr << "pbd bag cat: " << error << "\n";
    return 1;
  }
  if (rep.error) std::cerr << "pbd bag cat: " << file << ": reading stopped: " << rep.error->what() << "\n";
  return 0;
}

// ---------------------------------------------------------------------------------------------------------
// export

void flatten(const pbd::idl::Value& v, const std::string& path, size_t max_list, std::vector<std::pair<std::string, std::string>>& out) {
  using Tag = pbd::idl::Value::Tag;
  switch (v.tag) {
    case Tag::Struct:
      for (const auto& [n, f] : v.fields) flatten(f, path.empty() ? n : path + "." + n, max_list, out);
      return;
    case Tag::List:
      if (v.count > max_list || v.items.size() != v.count) {
        out.emplace_back(path + ".length", std::to_string(v.count));
        return;
      }
      for (size_t i = 0; i < v.items.size(); ++i) flatten(v.items[i], path + "[" + std::to_string(i) + "]", max_list, out);
      return;
    case Tag::String:
      out.emplace_back(path, v.s);
      return;
    case Tag::Enum:
      out.emplace_back(path, v.s.empty() ? std::to_string(v.i) : v.s);
      return;
    default:
      out.emplace_back(path, pbd::idl::scalar_text(v));
      return;
  }
}

std::string csv(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) {
    if (c == '"') o += '"';
    o += c;
  }
  return o + "\"";
}

int export_csv(const std::string& file, const pbd::cli::Args& args) {
  std::string topic, out_path;
  size_t max_list = 64;
  int rc = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--topic" || a == "-o" || a == "--max-list") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v) return rc;
      double d = 0;
      if (a == "--topic") topic = *v;
      else if (a == "-o") out_path = *v;
      else if (!pbd::cli::fw::to_double(*v, d) || d < 0) return pbd::cli::usage_error(cmd, "--max-list needs a number >= 0");
      else max_list = static_cast<size_t>(d);
    } else {
      return pbd::cli::usage_error(cmd, "bag export: unknown argument " + a);
    }
  }
  if (topic.empty() || out_path.empty()) return pbd::cli::usage_error(cmd, "bag export needs --topic T and -o OUT.csv");
  pbd::mcap::Reader r(file);
  pbd::mcap::ReadOptions q;
  q.topics = {topic};
  q.tolerate_errors = !r.has_summary();
  std::ofstream out(out_path);
  if (!out) {
    std::cerr << "pbd bag export: cannot write " << out_path << "\n";
    return 1;
  }
  Schemas schemas(file);
  std::vector<std::string> header;
  uint64_t rows = 0;
  std::string error;
  std::vector<std::pair<std::string, std::string>> cells;
  std::map<std::string, std::string> byname;
  r.read_messages(q, [&](const pbd::mcap::MessageView& m) {
    if (!error.empty()) return;
    const pbd::idl::Type* t = nullptr;
    try {
      t = schemas.type(m.schema);
      if (!t) {
        error = file + ": topic `" + topic + "` has no omgidl schema (a type unknown to the recorder): nothing to export";
        return;
      }
      pbd::idl::Value v = pbd::idl::decode(*t, m.data, m.size);
      cells.clear();
      flatten(v, "", max_list, cells);
    } catch (const std::exception& e) {
      error = file + ": topic `" + topic + "` sequence " + std::to_string(m.sequence) + " (log_time " +
              std::to_string(m.log_time) + "): " + e.what();
      return;
    }
    if (header.empty()) {
      out << "log_time_ns,publish_time_ns,sequence";
      for (const auto& [k, v] : cells) {
        header.push_back(k);
        out << "," << csv(k);
      }
      out << "\n";
    }
    byname.clear();
    for (auto& [k, v] : cells) byname[k] = v;
    out << m.log_time << "," << m.publish_time << "," << m.sequence;
    for (const auto& h : header) {
      auto it = byname.find(h);
      out << "," << (it == byname.end() ? std::string() : csv(it->second));
    }
    out << "\n";
    ++rows;
  });
  if (!error.empty()) {
    std::cerr << "pbd bag export: " << error << "\n";
    return 1;
  }
  if (rows == 0) {
    std::cerr << "pbd bag export: " << file << ": no messages on topic `" << topic << "`\n";
    return 1;
  }
  std::cout << "wrote " << rows << " rows, " << header.size() + 3 << " columns to " << out_path << "\n";
  return 0;
}

// ---------------------------------------------------------------------------------------------------------

int recover(const std::string& file, const pbd::cli::Args& args) {
  std::string out;
  int rc = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "-o") {
      auto v = pbd::cli::fw::value(cmd, args, i, rc);
      if (!v) return rc;
      out = *v;
    } else {
      return pbd::cli::usage_error(cmd, "bag recover: unknown argument " + args[i]);
    }
  }
  if (out.empty()) return pbd::cli::usage_error(cmd, "bag recover needs -o OUT");
  if (out == file) return pbd::cli::usage_error(cmd, "bag recover: OUT must differ from FILE");
  pbd::mcap::WriterOptions wo;
  wo.profile = pbd::bag::kProfile;
  const auto rep = pbd::mcap::recover(file, out, wo);
  std::cout << "recovered " << rep.messages << " messages, " << rep.chunks << " chunks, " << rep.channels << " channels, "
            << rep.schemas << " schemas, " << rep.metadata << " metadata records from " << file << " ("
            << rep.valid_end << " of " << rep.input_size << " bytes usable) into " << out << "\n";
  if (!rep.input_complete) std::cout << "the input ended early: " << rep.stopped_because << "\n";
  return 0;
}

int run(const pbd::cli::Args& args) {
  if (args.size() < 2) return pbd::cli::usage_error(cmd, "needs a subcommand (info, cat, export, recover) and FILE");
  const std::string& sub = args[0];
  const std::string& file = args[1];
  const pbd::cli::Args rest(args.begin() + 2, args.end());
  try {
    if (sub == "info") return rest.empty() ? info(file) : pbd::cli::usage_error(cmd, "bag info takes only FILE");
    if (sub == "cat") return cat(file, rest);
    if (sub == "export") return export_csv(file, rest);
    if (sub == "recover") return recover(file, rest);
  } catch (const pbd::mcap::Error& e) {
    std::cerr << "pbd bag " << sub << ": " << e.what() << "\n";
    return 1;
  }
  return pbd::cli::usage_error(cmd, "unknown subcommand `" + sub + "` (info, cat, export, recover)");
}

}  // namespace
