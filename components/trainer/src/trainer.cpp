#include "pbd/trainer/trainer.hpp"

#include <pbd/seds/io.hpp>
#include <pbd/seds/metrics.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace pbd::trainer {

namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string num(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string exact(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

[[noreturn]] void bad(const char* field, double value, const std::string& limit) {
  throw std::invalid_argument(std::string("trainer parameter ") + field + " = " + num(value) + ": must be " + limit);
}

bool valid_id(const std::string& id) {
  if (id.empty() || id.size() > 128 || id[0] == '.') return false;
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  return true;
}

// Single-line text for key=value files.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

void write_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error(tmp.string() + ": cannot write the file");
    f << text;
    f.flush();
    if (!f) throw std::runtime_error(tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path.string() + ": cannot rename the temporary file: " + ec.message());
}

std::map<std::string, std::string> read_key_values(const fs::path& path) {
  std::map<std::string, std::string> kv;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    const size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    kv[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return kv;
}

}  // namespace

const char* to_string(Phase p) {
  switch (p) {
    case Phase::Queued: return "queued";
    case Phase::Initialising: return "initialising";
    case Phase::Optimising: return "optimising";
    case Phase::Done: return "done";
    case Phase::Failed: return "failed";
    case Phase::Cancelled: return "cancelled";
  }
  return "?";
}

void validate(const TrainerConfig& c) {
  if (!(c.progress_period_s > 0 && c.progress_period_s <= 1)) bad("progress_period_s", c.progress_period_s, "in (0, 1]");
  if (!(c.min_stability_margin >= 0) || !std::isfinite(c.min_stability_margin))
    bad("min_stability_margin", c.min_stability_margin, ">= 0");
  if (c.max_queue < 1) bad("max_queue", static_cast<double>(c.max_queue), ">= 1");
  if (c.defaults.k < 0) bad("k", c.defaults.k, ">= 0");
  if (c.defaults.k_min < 1) bad("k_min", c.defaults.k_min, ">= 1");
  if (c.defaults.k_max < c.defaults.k_min) bad("k_max", c.defaults.k_max, ">= k_min " + std::to_string(c.defaults.k_min));
  if (c.defaults.seds.max_iterations < 1) bad("max_iterations", c.defaults.seds.max_iterations, ">= 1");
  if (!(c.defaults.seds.tolerance > 0)) bad("tolerance", c.defaults.seds.tolerance, "> 0");
  if (!(c.defaults.seds.margin > 0)) bad("stability_margin", c.defaults.seds.margin, "> 0");
}

pbd::seds::TrainConfig resolve(const TrainRequest& r, const pbd::seds::TrainConfig& defaults) {
  pbd::seds::TrainConfig c = defaults;
  auto field_error = [](const std::string& field, const std::string& value, const std::string& what) {
    return std::invalid_argument("train request field " + field + " = '" + value + "': " + what);
  };
  if (!r.objective.empty()) {
    try {
      c.seds.objective = pbd::seds::parse_objective(r.objective);
    } catch (const pbd::seds::Error&) {
      throw field_error("objective", r.objective, "must be likelihood or mse");
    }
  }
  if (!r.solver.empty()) {
    try {
      c.seds.solver = pbd::seds::solver_from_string(r.solver);
    } catch (const pbd::seds::Error& e) {
      throw field_error("solver", r.solver, e.what());
    }
  }
  if (r.k > 0) c.k = static_cast<int>(r.k);
  if (r.k_max > 0) {
    c.k_max = static_cast<int>(r.k_max);
    if (c.k_min > c.k_max) c.k_min = c.k_max;
  }
  if (r.max_iterations > 0) c.seds.max_iterations = static_cast<int>(r.max_iterations);
  if (r.tolerance != 0) {
    if (!(r.tolerance > 0) || !std::isfinite(r.tolerance)) throw field_error("tolerance", num(r.tolerance), "must be > 0");
    c.seds.tolerance = r.tolerance;
  }
  if (r.stability_margin != 0) {
    if (!(r.stability_margin > 0) || !std::isfinite(r.stability_margin))
      throw field_error("stability_margin", num(r.stability_margin), "must be > 0");
    c.seds.margin = r.stability_margin;
  }
  if (r.seed != 0) c.seed = static_cast<unsigned>(r.seed);
  for (const auto& [key, value] : r.options) {
    try {
      if (key == "stability") {
        c.seds.stability = pbd::seds::parse_stability_mode(value);
        c.stability_candidates = {c.seds.stability};
      } else if (key == "restarts") {
        c.seds.restarts = std::stoi(value);
        if (c.seds.restarts < 0) throw std::invalid_argument("negative");
      } else if (key == "selection") {
        c.selection = pbd::seds::parse_selection(value);
      } else if (key == "threads") {
        c.threads = std::stoi(value);
        if (c.threads < 0) throw std::invalid_argument("negative");
      } else if (key == "max_training_points") {
        c.max_training_points = std::stoi(value);
        if (c.max_training_points < 0) throw std::invalid_argument("negative");
      } else {
        throw field_error("options." + key, value,
                          "unknown option (known: stability, restarts, selection, threads, max_training_points)");
      }
    } catch (const std::invalid_argument& e) {
      if (std::string(e.what()).rfind("train request field", 0) == 0) throw;
      throw field_error("options." + key, value, "not a valid value");
    } catch (const std::exception&) {
      throw field_error("options." + key, value, "not a valid value");
    }
  }
  return c;
}

// ------------------------------------------------------------------------------------------------ TrainerCore

TrainerCore::TrainerCore(TrainerConfig config, ProgressSink on_progress, ResultSink on_result, TrainFunction train)
    : cfg_(std::move(config)), on_progress_(std::move(on_progress)), on_result_(std::move(on_result)),
      train_(std::move(train)) {
  validate(cfg_);
  if (!train_) train_ = [](const pbd::seds::DemoSet& d, const pbd::seds::TrainConfig& c,
                           const pbd::seds::ProgressCallback& p) { return pbd::seds::train_motion(d, c, p); };
  for (const std::string& dir : {cfg_.model_dir, cfg_.journal_dir}) {
    if (dir.empty()) continue;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw std::invalid_argument("trainer parameter folder '" + dir + "': cannot be created: " + ec.message());
  }
  worker_ = std::thread([this] { worker(); });
  reporter_ = std::thread([this] { reporter(); });
}

TrainerCore::~TrainerCore() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    quit_ = true;
    queue_.clear();
    if (running_cancel_) running_cancel_->store(true);
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  if (reporter_.joinable()) reporter_.join();
}

void TrainerCore::emit(const Progress& p) {
  if (on_progress_) on_progress_(p);
}

void TrainerCore::deliver(const JobResult& r) {
  if (on_result_) on_result_(r);
}

void TrainerCore::journal_request(const Job& job) {
  if (cfg_.journal_dir.empty()) return;
  const TrainRequest& r = job.request;
  std::ostringstream os;
  os << "request_id=" << r.request_id << "\ndataset=" << one_line(r.dataset) << "\nmodel_name=" << one_line(r.model_name)
     << "\nobjective=" << one_line(r.objective) << "\nsolver=" << one_line(r.solver) << "\nk=" << r.k
     << "\nk_max=" << r.k_max << "\nmax_iterations=" << r.max_iterations << "\ntolerance=" << exact(r.tolerance)
     << "\nstability_margin=" << exact(r.stability_margin) << "\nseed=" << r.seed << "\nstamp_ns=" << r.stamp_ns
     << "\nunits=" << one_line(job.demos.units) << "\nframe=" << one_line(job.demos.frame)
     << "\nset_name=" << one_line(job.demos.name) << "\ntarget=";
  for (Eigen::Index i = 0; i < job.config.preprocess.target.size(); ++i)
    os << (i ? "," : "") << exact(job.config.preprocess.target[i]);
  os << '\n';
  for (const auto& [k, v] : r.options) os << "option." << one_line(k) << "=" << one_line(v) << '\n';
  const fs::path dir(cfg_.journal_dir);
  // the data first, then the request: a request file is only there with its data
  write_atomically(dir / (r.request_id + ".csv"), pbd::seds::format_csv(job.demos, true, false));
  write_atomically(dir / (r.request_id + ".request"), os.str());
}

void TrainerCore::journal_done(const JobResult& r) {
  if (cfg_.journal_dir.empty()) return;
  std::ostringstream os;
  os << "phase=" << to_string(r.phase) << "\npublishable=" << (r.publishable ? 1 : 0) << "\nmodel_path=" << r.model_path
     << "\nmessage=" << one_line(r.message) << '\n';
  try {
    write_atomically(fs::path(cfg_.journal_dir) / (r.request_id + ".done"), os.str());
  } catch (const std::exception&) {
  }
}

SubmitResult TrainerCore::enqueue(Job job, bool journal) {
  SubmitResult s;
  const std::string id = job.request.request_id;   // a copy: `job` is moved into the queue below
  std::lock_guard<std::mutex> lk(mu_);
  if (running_ && running_id_ == id) {
    s.message = "request '" + id + "' is already running";
    return s;
  }
  for (const Job& q : queue_)
    if (q.request.request_id == id) {
      s.message = "request '" + id + "' is already queued";
      return s;
    }
  if (queue_.size() >= cfg_.max_queue) {
    s.message = "request '" + id + "' refused: the queue is full (max_queue " + std::to_string(cfg_.max_queue) + ")";
    return s;
  }
  if (journal) {
    try {
      journal_request(job);
    } catch (const std::exception& e) {
      s.message = "request '" + id + "' refused: cannot journal it: " + e.what();
      return s;
    }
  }
  Progress p;
  p.request_id = id;
  p.model_name = job.request.model_name.empty() ? job.request.dataset : job.request.model_name;
  p.phase = Phase::Queued;
  p.max_iterations = static_cast<uint32_t>(job.config.seds.max_iterations);
  p.k = static_cast<uint32_t>(job.config.k);
  finished_.erase(id);
  finished_[id] = p;   // "known" while queued
  queue_.push_back(std::move(job));
  cv_.notify_all();
  s.accepted = true;
  s.message = "request '" + id + "' queued (" + std::to_string(queue_.size()) + " in the queue)";
  return s;
}

SubmitResult TrainerCore::submit(const TrainRequest& request, const pbd::seds::DemoSet& demos) {
  SubmitResult s;
  if (!valid_id(request.request_id)) {
    s.message = "train request field request_id = '" + request.request_id +
                "': must be 1..128 characters of [A-Za-z0-9_.-], not starting with '.'";
    return s;
  }
  // an id that is already done: its stored outcome again
  if (!cfg_.journal_dir.empty()) {
    const fs::path done = fs::path(cfg_.journal_dir) / (request.request_id + ".done");
    std::error_code ec;
    if (fs::exists(done, ec)) {
      auto kv = read_key_values(done);
      JobResult r;
      r.request_id = request.request_id;
      r.from_journal = true;
      r.phase = kv["phase"] == "done" ? Phase::Done : kv["phase"] == "cancelled" ? Phase::Cancelled : Phase::Failed;
      r.message = kv["message"];
      r.model_path = kv["model_path"];
      if (kv["publishable"] == "1" && !r.model_path.empty()) {
        try {
          r.model = pbd::seds::load_model(r.model_path);
          r.publishable = true;
        } catch (const std::exception& e) {
          r.message = "the stored model cannot be loaded: " + std::string(e.what());
        }
      }
      {
        std::lock_guard<std::mutex> sk(sink_mu_);
        deliver(r);
      }
      s.accepted = true;
      s.message = "request '" + request.request_id + "' was already served: " + to_string(r.phase);
      return s;
    }
  }
  if (demos.demos.empty()) {
    s.message = "request '" + request.request_id + "' refused: the training set of '" + request.dataset + "' is empty";
    return s;
  }
  Job job;
  job.request = request;
  try {
    job.config = resolve(request, cfg_.defaults);
  } catch (const std::invalid_argument& e) {
    s.message = "request '" + request.request_id + "' refused: " + e.what();
    return s;
  }
  // the demos come preprocessed: velocities as recorded, no second trimming or resampling
  bool all_vel = true;
  for (const auto& d : demos.demos) all_vel = all_vel && d.vel.cols() == d.pos.cols() && d.vel.rows() == d.pos.rows();
  pbd::seds::PreprocessOptions pre;
  pre.velocity = all_vel ? pbd::seds::VelocityMethod::Recorded : pbd::seds::VelocityMethod::ForwardDifference;
  pre.end_tolerance = 0.0;
  pre.scale_mode = cfg_.defaults.preprocess.scale_mode;
  pre.fixed_scale = cfg_.defaults.preprocess.fixed_scale;
  pre.target = cfg_.defaults.preprocess.target;
  job.config.preprocess = pre;
  job.demos = demos;
  if (job.request.model_name.empty()) job.request.model_name = request.dataset.empty() ? demos.name : request.dataset;
  return enqueue(std::move(job), true);
}

bool TrainerCore::cancel(const std::string& id) {
  std::lock_guard<std::mutex> lk(mu_);
  if (running_ && running_id_ == id) {
    running_cancel_->store(true);
    return true;
  }
  for (auto it = queue_.begin(); it != queue_.end(); ++it)
    if (it->request.request_id == id) {
      it->cancel->store(true);   // the worker reports it cancelled when it takes it
      return true;
    }
  return false;
}

std::vector<std::string> TrainerCore::recover() {
  std::vector<std::string> ids;
  if (cfg_.journal_dir.empty()) return ids;
  std::vector<fs::path> requests;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(cfg_.journal_dir, ec))
    if (e.path().extension() == ".request") requests.push_back(e.path());
  std::sort(requests.begin(), requests.end());
  for (const fs::path& p : requests) {
    const std::string id = p.stem().string();
    if (fs::exists(p.parent_path() / (id + ".done"), ec)) continue;
    auto kv = read_key_values(p);
    Job job;
    TrainRequest& r = job.request;
    try {
      r.request_id = id;
      r.dataset = kv["dataset"];
      r.model_name = kv["model_name"];
      r.objective = kv["objective"];
      r.solver = kv["solver"];
      r.k = static_cast<uint32_t>(std::stoul(kv["k"]));
      r.k_max = static_cast<uint32_t>(std::stoul(kv["k_max"]));
      r.max_iterations = static_cast<uint32_t>(std::stoul(kv["max_iterations"]));
      r.tolerance = std::stod(kv["tolerance"]);
      r.stability_margin = std::stod(kv["stability_margin"]);
      r.seed = std::stoull(kv["seed"]);
      r.stamp_ns = std::stoll(kv["stamp_ns"]);
      for (const auto& [k, v] : kv)
        if (k.rfind("option.", 0) == 0) r.options.emplace_back(k.substr(7), v);
      job.demos = pbd::seds::read_csv((p.parent_path() / (id + ".csv")).string());
      job.demos.units = kv["units"];
      job.demos.frame = kv["frame"];
      job.demos.name = kv["set_name"];
      job.config = resolve(r, cfg_.defaults);
      pbd::seds::PreprocessOptions pre;
      bool all_vel = true;
      for (const auto& d : job.demos.demos) all_vel = all_vel && d.vel.cols() == d.pos.cols();
      pre.velocity = all_vel ? pbd::seds::VelocityMethod::Recorded : pbd::seds::VelocityMethod::ForwardDifference;
      pre.end_tolerance = 0.0;
      pre.scale_mode = cfg_.defaults.preprocess.scale_mode;
      pre.fixed_scale = cfg_.defaults.preprocess.fixed_scale;
      std::vector<double> t;
      std::stringstream ts(kv["target"]);
      std::string item;
      while (std::getline(ts, item, ',')) t.push_back(std::stod(item));
      if (!t.empty()) pre.target = Eigen::Map<Eigen::VectorXd>(t.data(), static_cast<Eigen::Index>(t.size()));
      job.config.preprocess = pre;
    } catch (const std::exception& e) {
      JobResult bad_job;
      bad_job.request_id = id;
      bad_job.phase = Phase::Failed;
      bad_job.message = "the journaled request cannot be read: " + std::string(e.what());
      journal_done(bad_job);
      std::lock_guard<std::mutex> sk(sink_mu_);
      deliver(bad_job);
      continue;
    }
    if (enqueue(std::move(job), false).accepted) ids.push_back(id);
  }
  return ids;
}

bool TrainerCore::status(const std::string& id, Progress& out) const {
  std::lock_guard<std::mutex> lk(mu_);
  if (running_ && running_id_ == id) {
    out = latest_;
    out.elapsed_s = now_s() - job_start_;
    return true;
  }
  auto it = finished_.find(id);
  if (it == finished_.end()) return false;
  out = it->second;
  return true;
}

void TrainerCore::wait_idle() {
  std::unique_lock<std::mutex> lk(mu_);
  cv_.wait(lk, [this] { return quit_ || (queue_.empty() && !running_); });
}

void TrainerCore::worker() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lk(mu_);
      cv_.wait(lk, [this] { return quit_ || !queue_.empty(); });
      if (quit_) return;
      job = std::move(queue_.front());
      queue_.pop_front();
      running_ = true;
      running_id_ = job.request.request_id;
      running_cancel_ = job.cancel;
      job_start_ = now_s();
      latest_ = finished_[running_id_];
      latest_.phase = Phase::Initialising;
      latest_.elapsed_s = 0;
      latest_.message = "k-means / EM initialisation";
    }
    run(job);
    cv_.notify_all();
  }
}

void TrainerCore::reporter() {
  std::unique_lock<std::mutex> lk(mu_);
  while (!quit_) {
    cv_.wait_for(lk, std::chrono::duration<double>(cfg_.progress_period_s));
    if (quit_ || !running_) continue;
    lk.unlock();
    {
      std::lock_guard<std::mutex> sk(sink_mu_);
      Progress p;
      bool have = false;
      {
        std::lock_guard<std::mutex> l2(mu_);
        if (running_) {
          p = latest_;
          p.elapsed_s = now_s() - job_start_;
          have = true;
        }
      }
      if (have) emit(p);
    }
    lk.lock();
  }
}

void TrainerCore::run(Job& job) {
  const std::string id = job.request.request_id;
  JobResult res;
  res.request_id = id;
  res.phase = Phase::Failed;
  {
    std::lock_guard<std::mutex> sk(sink_mu_);
    Progress p;
    {
      std::lock_guard<std::mutex> lk(mu_);
      p = latest_;
      p.elapsed_s = now_s() - job_start_;   // every report takes its time inside sink_mu_: monotonic
    }
    emit(p);
  }
  const double t0 = now_s();
  auto cancel = job.cancel;
  const uint32_t k_fixed = static_cast<uint32_t>(job.config.k);
  pbd::seds::ProgressCallback cb = [this, cancel, k_fixed](const pbd::seds::SedsProgress& sp) {
    std::lock_guard<std::mutex> lk(mu_);
    latest_.phase = Phase::Optimising;
    latest_.k = k_fixed;
    latest_.iteration = static_cast<uint32_t>(sp.iteration);
    latest_.cost = sp.cost;
    latest_.constraint_violation = sp.max_violation;
    latest_.message = k_fixed ? "optimising" : "optimising (choosing K)";
    return !cancel->load();
  };
  pbd::seds::TrainOutcome outcome;
  bool trained = false;
  if (cancel->load()) {
    res.phase = Phase::Cancelled;
    res.message = "cancelled before it started";
  } else {
    try {
      outcome = train_(job.demos, job.config, cb);
      trained = true;
    } catch (const std::exception& e) {
      res.phase = Phase::Failed;
      res.message = std::string("training failed: ") + e.what();
    }
  }
  if (trained) {
    const pbd::seds::SedsResult& sr = outcome.result;
    if (cancel->load() || sr.status == pbd::seds::TrainStatus::Cancelled) {
      res.phase = Phase::Cancelled;
      res.message = "cancelled after " + std::to_string(sr.iterations) + " iterations";
    } else if (sr.status == pbd::seds::TrainStatus::Failed || sr.model.k() == 0) {
      res.phase = Phase::Failed;
      res.message = "no stable model: " + sr.message;
    } else {
      res.phase = Phase::Done;
      // verification
      std::string why;
      try {
        pbd::seds::DsModel model = sr.model;
        model.name = job.request.model_name;
        const double margin = pbd::seds::stability_margin(model);
        if (!(margin < 0) || !(margin <= -cfg_.min_stability_margin)) {
          why = "stability margin " + num(margin) + " is not <= -" + num(cfg_.min_stability_margin);
        } else {
          outcome.result.model = model;
          pbd::seds::ModelFile mf = pbd::seds::model_file(outcome, job.config, nullptr,
                                                           {{"request_id", id}, {"dataset", job.request.dataset}});
          const pbd::seds::ModelFile back = pbd::seds::parse_model(pbd::seds::format_model(mf), id);
          if (cfg_.verify_reach) {
            const pbd::seds::MetricsReport rep = pbd::seds::evaluate(back.model, outcome.prepared);
            mf.metrics = pbd::seds::metrics_map(rep);
            if (rep.reached != static_cast<int>(outcome.prepared.demos.size())) {
              std::string missing;
              for (size_t n = 0; n < rep.per_demo.size(); ++n)
                if (!rep.per_demo[n].reached) missing += (missing.empty() ? "" : ", ") + std::to_string(n);
              why = "the reproductions of training demo(s) " + missing + " do not reach the target in time";
            }
          }
          res.model = mf;
          if (why.empty()) {
            res.publishable = true;
            if (!cfg_.model_dir.empty()) {
              const fs::path path = fs::path(cfg_.model_dir) / (model.name + ".yaml");
              write_atomically(path, pbd::seds::format_model(mf));
              res.model_path = path.string();
            }
          }
        }
      } catch (const std::exception& e) {
        why = std::string("verification failed: ") + e.what();
      }
      res.message = why.empty() ? "K = " + std::to_string(outcome.k) + ", " + pbd::seds::to_string(sr.status) +
                                      ", stability margin " + num(sr.stability_margin) + ", cost " + num(sr.final_cost)
                                : "trained but not publishable: " + why;
      if (!why.empty()) res.phase = Phase::Failed;   // TRAIN_DONE means published: a refused model is a failure
    }
  }
  res.seconds = now_s() - t0;
  bool shutting_down;
  {
    std::lock_guard<std::mutex> lk(mu_);
    shutting_down = quit_;
  }
  if (shutting_down) {
    // stopped by the trainer's own shutdown, not by a request: the journal keeps it for recover()
    std::lock_guard<std::mutex> lk(mu_);
    running_ = false;
    running_id_.clear();
    running_cancel_.reset();
    return;
  }
  journal_done(res);
  std::lock_guard<std::mutex> sk(sink_mu_);
  Progress fin;
  {
    std::lock_guard<std::mutex> lk(mu_);
    fin = latest_;
    fin.phase = res.phase;
    fin.elapsed_s = now_s() - job_start_;
    fin.message = res.message;
    if (trained) fin.k = static_cast<uint32_t>(outcome.k);
    finished_[id] = fin;
    running_ = false;
    running_id_.clear();
    running_cancel_.reset();
  }
  emit(fin);
  deliver(res);
}

}  // namespace pbd::trainer
