// pbd train --watch [REQUEST_ID] — the live view of a trainer: trainer/progress (phase, K, iteration, cost,
// constraint violation, elapsed) as it comes, the request it belongs to (trainer/request, latched) and the model the
// trainer publishes (models/ds, latched), until the request is done (exit 0 once its model is on models/ds), failed or
// cancelled (exit 1), or Ctrl-C (exit 130). No writer of trainer/progress within --wait: no trainer, exit 1.
// Without REQUEST_ID it follows the first request that reports progress (or the latest on trainer/request).
// On a terminal the progress line is rewritten in place; otherwise each report is one line.
#include "common.hpp"
#include "train_watch.hpp"

#include <pbd/component.hpp>
#include <pbd/msg/Training.h>
#include <pbd/runtime.hpp>

#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <thread>
#include <unistd.h>

namespace {

struct TrainWatchParams {};

/// Collects what the watch shows (the callbacks run on the runtime's threads; the command reads a copy).
class CliTrainWatch : public pbd::ComponentWith<TrainWatchParams> {
public:
  static void declare(pbd::Declare<CliTrainWatch>& d) {
    d.type("cli_train_watch", "`pbd train --watch`: reads trainer/progress, trainer/request and models/ds")
        .read("progress", &CliTrainWatch::progress_in_, "trainer/progress", pbd::QosSpec::event(), "progress reports")
        .read("request", &CliTrainWatch::request_in_, "trainer/request", pbd::QosSpec::latched(), "train requests")
        .read("model", &CliTrainWatch::model_in_, "models/ds", pbd::QosSpec::latched(), "published models");
  }
  void on_configure() override {
    progress_in_.on_sample([this](const pbd::msg::TrainProgress& p, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      progress_.push_back(p);
    });
    request_in_.on_sample([this](const pbd::msg::TrainRequest& r, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      if (r.cancel()) {
        cancels_.push_back(r.request_id());
        return;
      }
      requests_[r.request_id()] = r;
      latest_request_ = r.request_id();
    });
    model_in_.on_sample([this](const pbd::msg::DsModel& m, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      models_[m.name()] = m;
    });
  }
  struct Snapshot {
    std::vector<pbd::msg::TrainProgress> progress;   ///< new since the last snapshot
    std::map<std::string, pbd::msg::TrainRequest> requests;
    std::vector<std::string> cancels;
    std::string latest_request;
    std::map<std::string, pbd::msg::DsModel> models;
    int trainers = 0;   ///< matched writers of trainer/progress
  };
  Snapshot take() {
    std::lock_guard<std::mutex> l(mu_);
    Snapshot s;
    s.progress.swap(progress_);
    s.requests = requests_;
    s.cancels = cancels_;
    s.latest_request = latest_request_;
    s.models = models_;
    s.trainers = progress_in_.matched();
    return s;
  }

private:
  pbd::Input<pbd::msg::TrainProgress> progress_in_;
  pbd::Input<pbd::msg::TrainRequest> request_in_;
  pbd::Input<pbd::msg::DsModel> model_in_;
  std::mutex mu_;
  std::vector<pbd::msg::TrainProgress> progress_;
  std::map<std::string, pbd::msg::TrainRequest> requests_;
  std::vector<std::string> cancels_;
  std::string latest_request_;
  std::map<std::string, pbd::msg::DsModel> models_;
};
PBD_REGISTER_COMPONENT(CliTrainWatch)

const char* phase_name(pbd::msg::TrainPhase p) {
  switch (p) {
    case pbd::msg::TRAIN_QUEUED: return "queued";
    case pbd::msg::TRAIN_INITIALISING: return "initialising";
    case pbd::msg::TRAIN_OPTIMISING: return "optimising";
    case pbd::msg::TRAIN_DONE: return "done";
    case pbd::msg::TRAIN_FAILED: return "failed";
    case pbd::msg::TRAIN_CANCELLED: return "cancelled";
  }
  return "?";
}

std::string progress_line(const pbd::msg::TrainProgress& p) {
  char b[400];
  std::snprintf(b, sizeof b, "[%s] %-12s K %u  iteration %u/%u  cost %.6g  violation %.3g  elapsed %.2f s%s%s",
                p.request_id().c_str(), phase_name(p.phase()), p.k(), p.iteration(), p.max_iterations(), p.cost(),
                p.constraint_violation(), p.elapsed_s(), p.message().empty() ? "" : "  ", p.message().c_str());
  return b;
}

std::string request_line(const pbd::msg::TrainRequest& r) {
  std::string s = "request " + r.request_id() + ": dataset " + r.dataset() + ", model " +
                  (r.model_name().empty() ? r.dataset() : r.model_name()) + ", K " +
                  (r.k() == 0 ? std::string("auto") : std::to_string(r.k())) + ", objective " +
                  (r.objective() == pbd::msg::OBJECTIVE_MSE ? "mse" : "likelihood/default") + ", solver " +
                  (r.solver().empty() ? std::string("default") : r.solver()) + ", stability " +
                  (r.stability().empty() ? std::string("default") : r.stability());
  return s;
}

std::string model_line(const pbd::msg::DsModel& m) {
  char b[400];
  std::snprintf(b, sizeof b, "model %s published on models/ds: d = %u, K = %u, frame %s, units %s, stability margin %.4g (%s), "
                "velocity RMSE %.4g %s/s, solver %s",
                m.name().c_str(), m.dim(), m.k(), m.frame().c_str(), m.units().c_str(), m.stability_margin(),
                m.stability_margin() > 0 ? "stable" : "NOT stable", m.fit().velocity_rmse(), m.units().c_str(),
                m.solver().c_str());
  return b;
}

}  // namespace

namespace pbd::cli::fw {

const char* const train_watch_usage =
    "  pbd train --watch [REQUEST_ID] [--wait S] [--domain N | --composition FILE [--machine M] [--identity ID]]\n"
    "    live view of a trainer over DDS: trainer/progress (phase, K, iteration, cost, constraint violation, elapsed),\n"
    "    the request (trainer/request) and the model it publishes (models/ds); ends when the request is done and its\n"
    "    model is published (exit 0), failed or cancelled (1), on Ctrl-C (130). No REQUEST_ID: the first request that\n"
    "    reports progress. --wait S: no trainer (writer of trainer/progress) within S s is an error (default 5)\n";

int train_watch(const Command& cmd, const Args& all) {
  inspect::Target target;
  Args args;
  int rc = 0;
  if (!target_options(cmd, all, target, args, rc)) return rc;
  std::string id;
  double wait = 5.0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--watch") continue;
    if (a == "--wait") {
      auto v = value(cmd, args, i, rc);
      if (!v || !seconds(cmd, "--wait", *v, wait, rc)) return rc;
    } else if (!a.empty() && a[0] == '-') {
      return usage_error(cmd, "unknown option " + a + " with --watch");
    } else if (id.empty()) {
      id = a;
    } else {
      return usage_error(cmd, "--watch follows one request, got " + id + " and " + a);
    }
  }
  pbd::ComponentInstance ci;
  ci.type = "cli_train_watch";
  ci.name = "pbd_cli_train_watch";
  const pbd::Composition c = cli_composition(target, ci);
  const bool tty = ::isatty(STDOUT_FILENO) == 1;
  InterruptFlag interrupt;
  try {
    pbd::HostOptions o;
    o.min_level = pbd::Logger::Level::Warn;
    pbd::ProcessHost host(c, c.processes.front().name, o);
    const pbd::StartReport r = host.start();
    if (!r.ok) {
      std::cerr << "pbd train --watch: " << r.str() << "\n";
      host.shutdown();
      return 1;
    }
    auto* w = dynamic_cast<CliTrainWatch*>(host.component(ci.name));
    std::cout << "watching the trainer on " << target.describe() << (id.empty() ? "" : " for request " + id)
              << " (Ctrl-C to stop)\n"
              << std::flush;
    const auto t0 = std::chrono::steady_clock::now();
    auto since = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    bool trainer_seen = false, request_shown = false, line_open = false;
    std::string finished;   // "done", "failed", "cancelled"
    double done_at = 0;
    std::string fail_message;
    rc = -1;
    while (rc < 0) {
      if (interrupt.interrupted()) {
        if (line_open) std::cout << "\n";
        std::cout << "interrupted (" << (interrupt.signal() == SIGINT ? "Ctrl-C" : "signal " + std::to_string(interrupt.signal()))
                  << ")" << (finished.empty() ? "; the training goes on" : "") << "\n";
        rc = 130;
        break;
      }
      CliTrainWatch::Snapshot s = w->take();
      if (!trainer_seen && s.trainers > 0) {
        trainer_seen = true;
        std::cout << "trainer: " << s.trainers << " writer" << (s.trainers == 1 ? "" : "s") << " of trainer/progress matched\n"
                  << std::flush;
      }
      if (!trainer_seen && since() > wait) {
        std::cerr << "pbd train --watch: no trainer on " << target.describe() << " within " << wait
                  << " s (nothing writes trainer/progress)\n";
        rc = 1;
        break;
      }
      for (const auto& p : s.progress) {
        if (id.empty()) id = p.request_id();
        if (p.request_id() != id || !finished.empty()) continue;
        if (!request_shown && s.requests.count(id)) {
          if (line_open) std::cout << "\n";
          line_open = false;
          std::cout << request_line(s.requests.at(id)) << "\n";
          request_shown = true;
        }
        const std::string line = progress_line(p);
        const bool end = p.phase() == pbd::msg::TRAIN_DONE || p.phase() == pbd::msg::TRAIN_FAILED ||
                         p.phase() == pbd::msg::TRAIN_CANCELLED;
        if (tty) {
          std::cout << "\r\033[K" << line << (end ? "\n" : "");
          line_open = !end;
        } else {
          std::cout << line << "\n";
        }
        if (end) {
          finished = phase_name(p.phase());
          done_at = since();
          fail_message = p.message();
        }
      }
      std::cout << std::flush;
      // a request already finished before the watch began: its model is on models/ds (latched)
      if (id.empty() && !s.latest_request.empty() && trainer_seen && since() > 1.0) id = s.latest_request;
      if (!id.empty() && !request_shown && s.requests.count(id)) {
        std::cout << request_line(s.requests.at(id)) << "\n";
        request_shown = true;
      }
      const pbd::msg::TrainRequest* req = s.requests.count(id) ? &s.requests.at(id) : nullptr;
      const std::string model_name = req ? (req->model_name().empty() ? req->dataset() : req->model_name()) : std::string();
      const pbd::msg::DsModel* model =
          !model_name.empty() && s.models.count(model_name) ? &s.models.at(model_name) : nullptr;
      const bool model_fresh = model && (req->stamp_ns() == 0 || model->stamp_ns() >= req->stamp_ns());
      for (const auto& cid : s.cancels)
        if (cid == id && finished.empty() && !model_fresh) {
          finished = "cancelled";
          done_at = since();
        }
      if (finished == "done" || (finished.empty() && model_fresh && s.progress.empty() && since() > 1.0)) {
        if (model_fresh) {
          if (line_open) std::cout << "\n";
          if (finished.empty()) std::cout << "request " << id << " was already done\n";
          std::cout << model_line(*model) << "\n";
          rc = 0;
        } else if (since() - done_at > wait) {
          std::cerr << "pbd train --watch: request " << id << " is done but no model " << model_name
                    << " appeared on models/ds within " << wait << " s (not verified?) " << fail_message << "\n";
          rc = 1;
        }
      } else if (finished == "failed" || finished == "cancelled") {
        if (line_open) std::cout << "\n";
        std::cerr << "pbd train --watch: request " << id << " " << finished
                  << (fail_message.empty() ? std::string() : ": " + fail_message) << "\n";
        rc = 1;
      }
      if (rc < 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    std::cout << std::flush;
    host.shutdown();
    return rc;
  } catch (const std::exception& e) {
    std::cerr << "pbd train --watch: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace pbd::cli::fw
