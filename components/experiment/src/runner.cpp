// pbd::experiment — one cell, its results' formats, and the local runner (worker processes, resumable).
#include "pbd/experiment/runner.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <thread>

#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace pbd::experiment {

namespace fs = std::filesystem;
using seds::Error;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"') o += "\\\"";
    else if (c == '\\') o += "\\\\";
    else if (c < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else o += static_cast<char>(c);
  }
  return o + "\"";
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

std::string csv_number(double v) {
  if (std::isnan(v)) return "";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

/// The metrics of one fit on its test demos and training demos.
void put_metrics(std::map<std::string, double>& m, const seds::MetricsReport& train, const seds::MetricsReport& test,
                 int n_train, int n_test) {
  m["test_vrmse"] = test.mean.vrmse;
  m["test_sea"] = test.mean.swept_area;
  m["test_dtw"] = test.mean.dtw_per_length;
  m["test_frechet"] = test.mean.frechet;
  m["test_final_error"] = test.mean.final_error;
  m["test_direction_error"] = test.mean.direction_error;
  m["test_reached"] = n_test > 0 ? static_cast<double>(test.reached) / n_test : kNaN;
  m["train_vrmse"] = train.mean.vrmse;
  m["train_sea"] = train.mean.swept_area;
  m["train_reached"] = n_train > 0 ? static_cast<double>(train.reached) / n_train : kNaN;
}

seds::DemoSet subset(const seds::DemoSet& all, const std::vector<int>& idx) {
  seds::DemoSet s = all;
  s.demos.clear();
  for (int i : idx) s.demos.push_back(all.demos[static_cast<size_t>(i)]);
  return s;
}

std::string time_text(double s) {
  std::ostringstream o;
  if (s < 60) o << static_cast<int>(std::ceil(s)) << " s";
  else if (s < 3600) o << static_cast<int>(s / 60) << " min " << static_cast<int>(std::fmod(s, 60.0)) << " s";
  else o << static_cast<int>(s / 3600) << " h " << static_cast<int>(std::fmod(s, 3600.0) / 60) << " min";
  return o.str();
}

void write_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(tmp.string() + ": cannot write");
    out << text;
    out.flush();
    if (!out) throw Error(tmp.string() + ": cannot write");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw Error(path.string() + ": cannot rename the result into place: " + ec.message());
}

CellResult base_result(const Experiment& e, const Cell& cell) {
  CellResult r;
  r.index = cell.index;
  r.dataset = e.datasets[static_cast<size_t>(cell.dataset)].name;
  r.motion = cell.motion;
  const Setting& s = e.settings[static_cast<size_t>(cell.setting)];
  r.setting = s.label;
  r.settings = e.fixed;
  for (const auto& [k, v] : s.values) r.settings[k] = v;
  for (const auto& m : known_metrics()) r.metrics[m.name] = kNaN;
  r.status = "failed";
  return r;
}

}  // namespace

std::string cell_result_hash(const Experiment& e, const Cell& cell) {
  const Dataset& d = e.datasets.at(static_cast<size_t>(cell.dataset));
  if (d.kind == DatasetKind::Synthetic) return cell.hash;
  const std::string ext = d.kind == DatasetKind::Lasa ? ".mat" : ".csv";
  const std::string bytes = read_bytes((fs::path(d.path) / (cell.motion + ext)).string());
  return fnv1a_hex(cell.key + "data=" + fnv1a_hex(bytes) + "\n");
}

CellResult run_cell(const Experiment& e, const Cell& cell) {
  const auto t0 = std::chrono::steady_clock::now();
  CellResult r = base_result(e, cell);
  try {
    r.hash = cell_result_hash(e, cell);
    const seds::TrainConfig config = cell_config(e, cell);
    const seds::DemoSet all = load_motion(e.datasets[static_cast<size_t>(cell.dataset)], cell.motion);
    const int n = static_cast<int>(all.demos.size());
    const Protocol& p = e.datasets[static_cast<size_t>(cell.dataset)].protocol;
    // The folds: (training demos, test demos); "all": the training demos are the test demos.
    std::vector<std::pair<std::vector<int>, std::vector<int>>> folds;
    if (p.kind == ProtocolKind::All) {
      std::vector<int> idx(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) idx[static_cast<size_t>(i)] = i;
      folds.push_back({idx, {}});
    } else if (p.kind == ProtocolKind::Split) {
      if (n < p.train + p.test)
        throw Error(std::to_string(n) + " demos, the protocol " + to_string(p) + " needs " + std::to_string(p.train + p.test));
      std::vector<int> tr, te;
      for (int i = 0; i < p.train; ++i) tr.push_back(i);
      for (int i = p.train; i < p.train + p.test; ++i) te.push_back(i);
      folds.push_back({tr, te});
    } else {
      if (n < 2) throw Error(std::to_string(n) + " demo: leave-one-demo-out needs at least 2");
      for (int out = 0; out < n; ++out) {
        std::vector<int> tr;
        for (int i = 0; i < n; ++i)
          if (i != out) tr.push_back(i);
        folds.push_back({tr, {out}});
      }
    }
    // Each fold's metrics; the cell's figure is the mean over folds (test_reached: the fraction of all test demos).
    std::map<std::string, double> sum;
    double seconds = 0, evaluations = 0, margin = -std::numeric_limits<double>::infinity(), k_sum = 0;
    int reached = 0, tested = 0, train_reached = 0, trained = 0;
    std::string notes;
    for (const auto& [tr, te] : folds) {
      const seds::DemoSet train = subset(all, tr);
      const seds::TrainOutcome out = seds::train_motion(train, config);
      seconds += out.seconds;
      evaluations += out.result.evaluations;
      if (out.result.status == seds::TrainStatus::Failed || out.result.model.k() == 0)
        throw Error(std::string("training failed (") + seds::to_string(out.result.status) + "): " + out.result.message);
      const seds::DsModel& m = out.result.model;
      const seds::MetricsReport trm = seds::evaluate(m, out.prepared);
      const seds::MetricsReport tem =
          te.empty() ? trm : seds::evaluate(m, seds::prepare_like_training(subset(all, te), config, m.target));
      std::map<std::string, double> f;
      put_metrics(f, trm, tem, static_cast<int>(tr.size()), te.empty() ? static_cast<int>(tr.size()) : static_cast<int>(te.size()));
      for (const auto& [k, v] : f) sum[k] += v;
      reached += tem.reached;
      tested += te.empty() ? static_cast<int>(tr.size()) : static_cast<int>(te.size());
      train_reached += trm.reached;
      trained += static_cast<int>(tr.size());
      margin = std::max(margin, out.result.stability_margin);
      k_sum += out.k;
      const std::string st = seds::to_string(out.result.status);
      if (notes.find(st) == std::string::npos) notes += (notes.empty() ? "" : ", ") + st;
    }
    const double nf = static_cast<double>(folds.size());
    for (const auto& [k, v] : sum) r.metrics[k] = v / nf;
    r.metrics["test_reached"] = tested > 0 ? static_cast<double>(reached) / tested : kNaN;
    r.metrics["train_reached"] = trained > 0 ? static_cast<double>(train_reached) / trained : kNaN;
    r.metrics["k_used"] = k_sum / nf;
    r.metrics["seconds"] = seconds;
    r.metrics["evaluations"] = evaluations;
    r.metrics["stability_margin"] = margin;
    r.ok = true;
    r.status = "ok";
    r.reason = notes;
  } catch (const std::exception& ex) {
    r.reason = ex.what();
  } catch (...) {
    r.reason = "unknown exception";
  }
  if (r.hash.empty()) r.hash = cell.hash;
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

std::string to_json_line(const CellResult& r) {
  std::ostringstream o;
  o << "{\"hash\":" << json_string(r.hash) << ",\"index\":" << r.index << ",\"dataset\":" << json_string(r.dataset)
    << ",\"motion\":" << json_string(r.motion) << ",\"setting\":" << json_string(r.setting) << ",\"settings\":{";
  bool first = true;
  for (const auto& [k, v] : r.settings) {
    o << (first ? "" : ",") << json_string(k) << ":" << json_string(v);
    first = false;
  }
  o << "},\"status\":" << json_string(r.status) << ",\"reason\":" << json_string(r.reason) << ",\"metrics\":{";
  first = true;
  for (const auto& [k, v] : r.metrics) {
    o << (first ? "" : ",") << json_string(k) << ":" << json_number(v);
    first = false;
  }
  o << "},\"wall_seconds\":" << json_number(r.wall_seconds) << "}";
  return o.str();
}

CellResult parse_json_line(const std::string& line) {
  CellResult r;
  try {
    const YAML::Node n = YAML::Load(line);
    if (!n.IsMap()) throw Error("not a JSON object");
    r.hash = n["hash"].as<std::string>();
    r.index = n["index"].as<int>();
    r.dataset = n["dataset"].as<std::string>();
    r.motion = n["motion"].as<std::string>();
    r.setting = n["setting"].as<std::string>();
    for (const auto& kv : n["settings"]) r.settings[kv.first.as<std::string>()] = kv.second.as<std::string>();
    r.status = n["status"].as<std::string>();
    r.ok = r.status == "ok";
    r.reason = n["reason"].as<std::string>();
    for (const auto& kv : n["metrics"])
      r.metrics[kv.first.as<std::string>()] = kv.second.IsNull() ? kNaN : kv.second.as<double>();
    r.wall_seconds = n["wall_seconds"].IsNull() ? kNaN : n["wall_seconds"].as<double>();
  } catch (const YAML::Exception& e) {
    throw Error(std::string("not a cell result: ") + e.what());
  }
  return r;
}

std::string results_jsonl(const std::vector<CellResult>& results) {
  std::string o;
  for (const auto& r : results) o += to_json_line(r) + "\n";
  return o;
}

std::string results_csv(const Experiment& e, const std::vector<CellResult>& results) {
  std::vector<std::string> settings;
  for (const auto& [k, v] : e.fixed) settings.push_back(k);
  for (const auto& k : e.swept)
    if (std::find(settings.begin(), settings.end(), k) == settings.end()) settings.push_back(k);
  std::ostringstream o;
  o << "index,hash,dataset,motion";
  for (const auto& s : settings) o << "," << s;
  o << ",status";
  for (const auto& m : known_metrics()) o << "," << m.name;
  o << ",wall_seconds,reason\n";
  for (const auto& r : results) {
    o << r.index << "," << r.hash << "," << csv_field(r.dataset) << "," << csv_field(r.motion);
    for (const auto& s : settings) {
      const auto it = r.settings.find(s);
      o << "," << csv_field(it == r.settings.end() ? "" : it->second);
    }
    o << "," << r.status;
    for (const auto& m : known_metrics()) {
      const auto it = r.metrics.find(m.name);
      o << "," << csv_number(it == r.metrics.end() ? kNaN : it->second);
    }
    o << "," << csv_number(r.wall_seconds) << "," << csv_field(r.reason) << "\n";
  }
  return o.str();
}

std::string RunProgress::line() const {
  std::ostringstream o;
  o << done << "/" << total << " done";
  if (resumed > 0) o << " (" << resumed << " resumed)";
  o << ", " << running << " running, " << failed << " failed";
  if (done < total) o << ", ETA " << (eta_s < 0 ? std::string("unknown") : time_text(eta_s));
  return o.str();
}

std::vector<CellResult> read_results(const Experiment& e, const std::string& out_dir) {
  std::vector<CellResult> out;
  for (const Cell& c : e.cells) {
    const fs::path p = fs::path(out_dir) / "cells" / (cell_result_hash(e, c) + ".json");
    if (!fs::exists(p)) continue;
    std::string text = read_bytes(p.string());
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    try {
      CellResult r = parse_json_line(text);
      r.index = c.index;
      out.push_back(std::move(r));
    } catch (const Error& err) {
      throw Error(p.string() + ": " + err.what() + " (delete it to recompute the cell)");
    }
  }
  return out;
}

std::vector<CellResult> run_local(const Experiment& e, const RunOptions& o, const std::vector<int>& which) {
  const fs::path cells_dir = fs::path(o.out_dir) / "cells";
  std::error_code ec;
  fs::create_directories(cells_dir, ec);
  if (ec) throw Error(cells_dir.string() + ": cannot create the results folder: " + ec.message());
  std::vector<int> todo_all = which;
  if (todo_all.empty())
    for (const Cell& c : e.cells) todo_all.push_back(c.index);

  RunProgress prog;
  prog.total = static_cast<int>(todo_all.size());
  std::vector<std::pair<int, std::string>> todo;  // cell index, result hash
  std::map<int, CellResult> results;
  for (int i : todo_all) {
    const Cell& c = e.cells.at(static_cast<size_t>(i));
    const std::string h = cell_result_hash(e, c);
    const fs::path p = cells_dir / (h + ".json");
    if (!o.force && fs::exists(p)) {
      std::string text = read_bytes(p.string());
      while (!text.empty() && text.back() == '\n') text.pop_back();
      CellResult r;
      try {
        r = parse_json_line(text);
      } catch (const Error& err) {
        throw Error(p.string() + ": " + err.what() + " (delete it to recompute the cell)");
      }
      if (!(o.retry_failed && !r.ok)) {
        r.index = c.index;
        r.resumed = true;
        ++prog.done;
        ++prog.resumed;
        if (!r.ok) ++prog.failed;
        results[i] = std::move(r);
        continue;
      }
    }
    todo.emplace_back(i, h);
  }
  int workers = o.workers > 0 ? o.workers : e.workers > 0 ? e.workers : static_cast<int>(std::thread::hardware_concurrency());
  workers = std::max(1, workers);

  struct Running {
    int cell;
    std::string hash;
    std::chrono::steady_clock::time_point start;
  };
  std::map<pid_t, Running> running;
  size_t next = 0;
  double computed_seconds = 0;
  int computed = 0;
  const auto report = [&](const CellResult* r) {
    prog.running = static_cast<int>(running.size());
    const int left = prog.total - prog.done;
    prog.eta_s = computed > 0 ? computed_seconds / computed * std::ceil(static_cast<double>(left) / workers) : -1.0;
    if (o.on_progress) o.on_progress(prog, r);
  };
  report(nullptr);
  const auto record = [&](CellResult r, int cell, const std::string& hash) {
    const fs::path p = cells_dir / (hash + ".json");
    if (!fs::exists(p)) write_atomically(p, to_json_line(r) + "\n");  // the worker's own record, if it wrote one, wins
    else {
      std::string text = read_bytes(p.string());
      while (!text.empty() && text.back() == '\n') text.pop_back();
      r = parse_json_line(text);
    }
    r.index = cell;
    ++prog.done;
    ++computed;
    computed_seconds += r.wall_seconds;
    if (!r.ok) ++prog.failed;
    results[cell] = r;
    report(&results[cell]);
    if (o.after_record) o.after_record(computed);
  };
  std::fflush(nullptr);
  while (next < todo.size() || !running.empty()) {
    while (next < todo.size() && static_cast<int>(running.size()) < workers) {
      const auto [cell, hash] = todo[next++];
      const fs::path p = cells_dir / (hash + ".json");
      fs::remove(p, ec);  // --force / --retry-failed: the old record goes
      const pid_t parent = ::getpid();
      const pid_t pid = ::fork();
      if (pid < 0) {
        CellResult r = base_result(e, e.cells[static_cast<size_t>(cell)]);
        r.hash = hash;
        r.reason = std::string("cannot start a worker process: ") + std::strerror(errno);
        record(r, cell, hash);
        continue;
      }
      if (pid == 0) {
        // The worker: one cell, its result written atomically, then _exit (no destructors of the parent's state).
        int code = 0;
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a killed run takes its workers with it (their cells are redone)
        if (::getppid() != parent) ::_exit(4);  // the run died before prctl
        try {
          const char* crash = std::getenv("PBD_EXPERIMENT_TEST_CRASH_MOTION");  // test hook: a crashing worker
          if (crash && e.cells[static_cast<size_t>(cell)].motion == crash) {
            const rlimit no_core{0, 0};
            ::setrlimit(RLIMIT_CORE, &no_core);  // no core file from the test's crash
            std::abort();
          }
          CellResult r = run_cell(e, e.cells[static_cast<size_t>(cell)]);
          r.hash = hash;
          write_atomically(p, to_json_line(r) + "\n");
        } catch (...) {
          code = 3;
        }
        std::fflush(nullptr);
        ::_exit(code);
      }
      running[pid] = {cell, hash, std::chrono::steady_clock::now()};
      report(nullptr);
    }
    int st = 0;
    pid_t pid = 0;
    if (e.cell_timeout_s > 0) {
      pid = ::waitpid(-1, &st, WNOHANG);
      if (pid == 0) {
        const auto now = std::chrono::steady_clock::now();
        for (auto& [wp, w] : running)
          if (std::chrono::duration<double>(now - w.start).count() > e.cell_timeout_s) ::kill(wp, SIGKILL);
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        continue;
      }
    } else {
      pid = ::waitpid(-1, &st, 0);
    }
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const Running w = it->second;
    running.erase(it);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w.start).count();
    const fs::path p = cells_dir / (w.hash + ".json");
    CellResult r = base_result(e, e.cells[static_cast<size_t>(w.cell)]);
    r.hash = w.hash;
    r.wall_seconds = wall;
    if (!fs::exists(p)) {
      if (WIFSIGNALED(st)) {
        const int sig = WTERMSIG(st);
        const bool timed_out = e.cell_timeout_s > 0 && sig == SIGKILL && wall >= e.cell_timeout_s;
        r.reason = timed_out ? "timed out after " + time_text(e.cell_timeout_s)
                             : "worker crashed: signal " + std::to_string(sig) + " (" + strsignal(sig) + ")";
      } else {
        r.reason = "worker ended with exit code " + std::to_string(WIFEXITED(st) ? WEXITSTATUS(st) : -1) + " and no result";
      }
    }
    record(r, w.cell, w.hash);
  }
  std::vector<CellResult> out;
  for (auto& [i, r] : results) out.push_back(std::move(r));
  return out;
}

}  // namespace pbd::experiment
