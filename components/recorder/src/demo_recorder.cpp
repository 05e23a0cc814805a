#include "pbd/recorder/demo_recorder.hpp"

#include <pbd/seds/io.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace pbd::recorder {

namespace {

std::string num(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

[[noreturn]] void bad(const char* field, double value, const std::string& limit) {
  throw std::invalid_argument(std::string("recorder parameter ") + field + " = " + num(value) + ": must be " + limit);
}

bool finite(const std::array<double, 6>& a) {
  for (double v : a)
    if (!std::isfinite(v)) return false;
  return true;
}

std::string take_name(const std::string& dataset, int32_t index) {
  return "demo " + std::to_string(index) + " of " + dataset;
}

// Writes `text` to `path` through a temporary file and a rename.
void write_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw pbd::seds::Error(tmp.string() + ": cannot write the file");
    f << text;
    f.flush();
    if (!f) throw pbd::seds::Error(tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw pbd::seds::Error(path.string() + ": cannot rename the temporary file: " + ec.message());
}

}  // namespace

const char* to_string(Segmentation s) {
  switch (s) {
    case Segmentation::Manual: return "manual";
    case Segmentation::TeachButton: return "teach_button";
    case Segmentation::Motion: return "motion";
  }
  return "?";
}

Segmentation parse_segmentation(const std::string& name) {
  if (name == "manual") return Segmentation::Manual;
  if (name == "teach_button") return Segmentation::TeachButton;
  if (name == "motion") return Segmentation::Motion;
  throw std::invalid_argument("recorder parameter segmentation = '" + name +
                              "': must be one of manual, teach_button, motion");
}

RecorderConfig recorder_config(const SegmentationParams& p, RecorderConfig c) {
  c.dataset = p.dataset;
  c.dataset_dir = p.dataset_dir;
  c.segmentation = parse_segmentation(p.segmentation);
  c.auto_save = p.auto_save;
  c.min_samples = static_cast<int>(std::clamp<int64_t>(p.min_samples, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
  c.min_duration_s = p.min_duration_s;
  c.max_duration_s = p.max_duration_s;
  c.max_gap_s = p.max_gap_s;
  c.onset_speed = p.onset_speed;
  c.onset_time_s = p.onset_time_s;
  c.still_speed = p.still_speed;
  c.still_time_s = p.still_time_s;
  c.speed_filter_s = p.speed_filter_s;
  c.return_distance = p.return_distance;
  return c;
}

const char* to_string(Refusal r) {
  switch (r) {
    case Refusal::None: return "none";
    case Refusal::TooShort: return "too short";
    case Refusal::TooLong: return "too long";
    case Refusal::Gap: return "gap in the state stream";
    case Refusal::TimeNotIncreasing: return "time not increasing";
    case Refusal::OutsideFreedrive: return "outside freedrive";
    case Refusal::NonFinite: return "non-finite value";
    case Refusal::ProtectiveStop: return "protective stop";
    case Refusal::ReturnMove: return "return move";
  }
  return "?";
}

const char* to_string(OutcomeKind k) {
  switch (k) {
    case OutcomeKind::Accepted: return "accepted";
    case OutcomeKind::Saved: return "saved";
    case OutcomeKind::Refused: return "refused";
    case OutcomeKind::Discarded: return "discarded";
  }
  return "?";
}

const char* to_string(Action a) {
  switch (a) {
    case Action::Start: return "start";
    case Action::Stop: return "stop";
    case Action::Discard: return "discard";
    case Action::Save: return "save";
  }
  return "?";
}

Action parse_action(const std::string& name) {
  for (Action a : {Action::Start, Action::Stop, Action::Discard, Action::Save})
    if (name == to_string(a)) return a;
  throw std::invalid_argument("recorder action '" + name + "': must be one of start, stop, discard, save");
}

void validate(const RecorderConfig& c) {
  if (c.dataset.empty()) throw std::invalid_argument("recorder parameter dataset = '': must be non-empty");
  if (c.dataset.find('/') != std::string::npos || c.dataset == "." || c.dataset == "..")
    throw std::invalid_argument("recorder parameter dataset = '" + c.dataset + "': must be a plain folder name");
  if (c.min_samples < 3) bad("min_samples", c.min_samples, ">= 3");
  if (!(c.min_duration_s >= 0) || !std::isfinite(c.min_duration_s)) bad("min_duration_s", c.min_duration_s, ">= 0");
  if (!(c.max_duration_s > c.min_duration_s) || !std::isfinite(c.max_duration_s))
    bad("max_duration_s", c.max_duration_s, "> min_duration_s " + num(c.min_duration_s));
  if (!(c.max_gap_s > 0) || !std::isfinite(c.max_gap_s)) bad("max_gap_s", c.max_gap_s, "> 0");
  if (!(c.expected_rate_hz > 0) || !(c.expected_rate_hz <= 100000)) bad("expected_rate_hz", c.expected_rate_hz, "in (0, 100000]");
  if (c.teach_button_bit < 0 || c.teach_button_bit > 31) bad("teach_button_bit", c.teach_button_bit, "in 0..31");
  if (!(c.button_debounce_s >= 0) || !std::isfinite(c.button_debounce_s)) bad("button_debounce_s", c.button_debounce_s, ">= 0");
  if (!(c.still_speed > 0) || !std::isfinite(c.still_speed)) bad("still_speed", c.still_speed, "> 0");
  if (!(c.onset_speed > c.still_speed) || !std::isfinite(c.onset_speed))
    bad("onset_speed", c.onset_speed, "> still_speed " + num(c.still_speed) + " (hysteresis)");
  if (!(c.onset_time_s >= 0) || !std::isfinite(c.onset_time_s)) bad("onset_time_s", c.onset_time_s, ">= 0");
  if (!(c.still_time_s > 0) || !std::isfinite(c.still_time_s)) bad("still_time_s", c.still_time_s, "> 0");
  if (!(c.speed_filter_s >= 0) || !std::isfinite(c.speed_filter_s)) bad("speed_filter_s", c.speed_filter_s, ">= 0");
  if (!(c.return_distance >= 0) || !std::isfinite(c.return_distance)) bad("return_distance", c.return_distance, ">= 0");
}

pbd::seds::Demo to_seds_demo(const Demonstration& d, Space space) {
  const int dim = space == Space::Tcp ? 3 : 6;
  const std::vector<double>& src = space == Space::Tcp ? d.positions : d.joints;
  const Eigen::Index n = static_cast<Eigen::Index>(d.length());
  pbd::seds::Demo out;
  out.t = d.time_s;
  out.pos.resize(dim, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (int i = 0; i < dim; ++i) out.pos(i, j) = src[static_cast<size_t>(j * dim + i)];
  out.source = (d.robot_id.empty() ? std::string("robot") : "robot " + d.robot_id) + " " + take_name(d.dataset, d.index);
  return out;
}

std::string demo_file_name(int32_t index) {
  char b[32];
  std::snprintf(b, sizeof b, "demo_%04d.csv", static_cast<int>(index));
  return b;
}

std::vector<std::string> write_demonstration(const std::string& dir, const Demonstration& d) {
  const fs::path root = fs::path(dir) / d.dataset;
  std::error_code ec;
  for (const fs::path& p : {root, root / "joints", root / "orientation"}) {
    fs::create_directories(p, ec);
    if (ec) throw pbd::seds::Error(p.string() + ": cannot create the folder: " + ec.message());
  }
  std::ostringstream head;
  head << "dataset=" << d.dataset << " index=" << d.index << " robot_id=" << d.robot_id
       << " start_stamp_ns=" << d.start_stamp_ns << " frame=" << d.frame << " source=" << d.source;
  struct Part {
    fs::path path;
    Space space;
    bool orientation;
    const char* what;
  };
  const std::string name = demo_file_name(d.index);
  const Part parts[] = {{root / name, Space::Tcp, false, "TCP position [m]"},
                        {root / "joints" / name, Space::Joints, false, "joint positions [rad]"},
                        {root / "orientation" / name, Space::Tcp, true, "TCP rotation vector [rad]"}};
  std::vector<std::string> files;
  for (const Part& p : parts) {
    pbd::seds::DemoSet set;
    set.name = d.dataset;
    pbd::seds::Demo demo;
    if (p.orientation) {
      Demonstration o;
      o.time_s = d.time_s;
      o.positions = d.orientations;
      demo = to_seds_demo(o, Space::Tcp);
    } else {
      demo = to_seds_demo(d, p.space);
    }
    set.demos.push_back(std::move(demo));
    const std::string text = "# pbdds demo_recorder: " + std::string(p.what) + "; " + head.str() + "\n" +
                             pbd::seds::format_csv(set, false, !p.orientation && p.space == Space::Tcp);
    write_atomically(p.path, text);
    files.push_back(p.path.string());
  }
  return files;
}

// ------------------------------------------------------------------------------------------------ DemoRecorder

DemoRecorder::DemoRecorder(RecorderConfig config) : cfg_(std::move(config)) {
  validate(cfg_);
  reserve_ = static_cast<size_t>(std::ceil(cfg_.max_duration_s * cfg_.expected_rate_hz)) + 16;
  reserve_ = std::min<size_t>(reserve_, 2000000);
  active_dataset_ = cfg_.dataset;
}

void DemoRecorder::scan_dataset(const std::string& dataset) {
  if (next_index_.count(dataset)) return;
  int32_t next = 0;
  if (!cfg_.dataset_dir.empty()) {
    const fs::path root = fs::path(cfg_.dataset_dir) / dataset;
    std::error_code ec;
    if (fs::is_directory(root, ec)) {
      for (const auto& e : fs::directory_iterator(root, ec)) {
        const std::string f = e.path().filename().string();
        int idx = -1;
        char tail[8] = {0};
        if (std::sscanf(f.c_str(), "demo_%d.%4s", &idx, tail) == 2 && std::string(tail) == "csv" && idx >= 0 &&
            demo_file_name(idx) == f) {
          next = std::max(next, idx + 1);
          try {   // its end point, for the return-move test
            const pbd::seds::DemoSet s = pbd::seds::read_csv(e.path().string());
            if (s.dim() == 3 && !s.demos.empty()) {
              const auto& pos = s.demos.back().pos;
              end_points_[dataset].push_back({pos(0, pos.cols() - 1), pos(1, pos.cols() - 1), pos(2, pos.cols() - 1)});
            }
          } catch (const std::exception&) {
          }
        }
      }
    }
  }
  next_index_[dataset] = next;
}

int32_t DemoRecorder::next_free_index(const std::string& dataset) {
  try {
    scan_dataset(dataset);
  } catch (const std::exception&) {
    next_index_[dataset] = 0;
  }
  return next_index_[dataset];
}

std::vector<Outcome> DemoRecorder::take_outcomes() {
  std::vector<Outcome> o;
  o.swap(out_);
  return o;
}

void DemoRecorder::begin(const std::string& dataset, int32_t index, Trigger trigger, bool tentative) noexcept {
  recording_ = true;
  tentative_ = tentative;
  trigger_ = trigger;
  rec_dataset_ = dataset;
  rec_index_ = index;
  take_ = Demonstration{};
  take_.dataset = dataset;
  take_.index = index;
  take_.robot_id = cfg_.robot_id;
  try {
    take_.time_s.reserve(reserve_);
    take_.positions.reserve(3 * reserve_);
    take_.orientations.reserve(3 * reserve_);
    take_.joints.reserve(6 * reserve_);
    take_freedrive_.reserve(reserve_);
  } catch (const std::exception&) {
  }
  take_freedrive_.clear();
  bad_time_ = false;
  protective_stop_seen_ = false;
  still_since_ = -1;
  button_released_ = false;
}

void DemoRecorder::append(const StateSample& s, bool in_freedrive) noexcept {
  const size_t n = take_.length();
  if (n == 0) {
    take_start_time_ = s.time_s;
    take_.start_stamp_ns = s.stamp_ns;
  } else if (!(s.time_s > last_time_)) {
    if (!bad_time_) bad_time_sample_ = n;
    bad_time_ = true;
    return;
  }
  last_time_ = s.time_s;
  try {
    take_.time_s.push_back(s.time_s - take_start_time_);
    for (int i = 0; i < 3; ++i) take_.positions.push_back(s.tcp_pose[i]);
    for (int i = 3; i < 6; ++i) take_.orientations.push_back(s.tcp_pose[i]);
    for (int i = 0; i < 6; ++i) take_.joints.push_back(s.q[i]);
    take_freedrive_.push_back(in_freedrive ? 1 : 0);
  } catch (const std::exception&) {
    truncate(n);
  }
}

void DemoRecorder::truncate(size_t n) noexcept {
  if (n >= take_.length()) return;
  take_.time_s.resize(n);
  take_.positions.resize(3 * n);
  take_.orientations.resize(3 * n);
  take_.joints.resize(6 * n);
  take_freedrive_.resize(n);
}

void DemoRecorder::drop() noexcept {
  recording_ = false;
  tentative_ = false;
  take_.time_s.clear();
  take_.positions.clear();
  take_.orientations.clear();
  take_.joints.clear();
  take_freedrive_.clear();
}

Outcome DemoRecorder::check(Demonstration&& demo, Trigger trigger) const {
  Outcome o;
  o.dataset = demo.dataset;
  o.index = demo.index;
  const std::string who = take_name(demo.dataset, demo.index) + " refused: ";
  const size_t n = demo.length();
  auto refuse = [&](Refusal r, const std::string& why) {
    o.kind = OutcomeKind::Refused;
    o.reason = r;
    o.detail = who + to_string(r) + ": " + why;
  };
  const double duration = n ? demo.time_s.back() : 0.0;
  if (bad_time_) {
    refuse(Refusal::TimeNotIncreasing, "sample " + std::to_string(bad_time_sample_) +
                                           " is not later than the one before it");
  } else if (n < static_cast<size_t>(cfg_.min_samples)) {
    refuse(Refusal::TooShort, std::to_string(n) + " samples < min_samples " + std::to_string(cfg_.min_samples));
  } else if (duration < cfg_.min_duration_s) {
    refuse(Refusal::TooShort, num(duration) + " s < min_duration_s " + num(cfg_.min_duration_s) + " s");
  } else if (duration > cfg_.max_duration_s) {
    refuse(Refusal::TooLong, num(duration) + " s > max_duration_s " + num(cfg_.max_duration_s) + " s");
  }
  if (o.reason == Refusal::None) {
    for (size_t i = 1; i < n; ++i) {
      const double dt = demo.time_s[i] - demo.time_s[i - 1];
      if (dt > cfg_.max_gap_s) {
        refuse(Refusal::Gap, "gap of " + num(dt) + " s > max_gap_s " + num(cfg_.max_gap_s) + " s before sample " +
                                 std::to_string(i) + " (t = " + num(demo.time_s[i]) + " s)");
        break;
      }
    }
  }
  if (o.reason == Refusal::None) {
    const std::vector<double>* arrays[] = {&demo.positions, &demo.orientations, &demo.joints};
    const char* names[] = {"tcp_pose position", "tcp_pose rotation", "q"};
    const size_t dims[] = {3, 3, 6};
    for (int a = 0; a < 3 && o.reason == Refusal::None; ++a)
      for (size_t k = 0; k < arrays[a]->size(); ++k)
        if (!std::isfinite((*arrays[a])[k])) {
          refuse(Refusal::NonFinite, std::string(names[a]) + "[" + std::to_string(k % dims[a]) + "] = " +
                                         num((*arrays[a])[k]) + " at sample " + std::to_string(k / dims[a]));
          break;
        }
  }
  if (o.reason == Refusal::None && !cfg_.allow_outside_freedrive) {
    size_t outside = 0, first = n;
    for (size_t i = 0; i < n; ++i)
      if (!take_freedrive_[i]) {
        if (!outside) first = i;
        ++outside;
      }
    if (outside)
      refuse(Refusal::OutsideFreedrive, std::to_string(outside) + " of " + std::to_string(n) +
                                            " samples outside freedrive, the first at sample " + std::to_string(first) +
                                            " (allow_outside_freedrive is off)");
  }
  if (o.reason == Refusal::None && trigger == Trigger::Motion && cfg_.return_distance > 0) {
    auto it = end_points_.find(demo.dataset);
    if (it != end_points_.end() && !it->second.empty()) {
      double m[3] = {0, 0, 0};
      for (const auto& p : it->second)
        for (int i = 0; i < 3; ++i) m[i] += p[i] / static_cast<double>(it->second.size());
      double d2 = 0;
      for (int i = 0; i < 3; ++i) d2 += std::pow(demo.positions[3 * (n - 1) + i] - m[i], 2);
      if (std::sqrt(d2) > cfg_.return_distance)
        refuse(Refusal::ReturnMove, "ends " + num(std::sqrt(d2)) + " m from the mean end of the accepted demonstrations"
                                        " > return_distance " + num(cfg_.return_distance) + " m (moving back to the start)");
    }
  }
  if (o.reason == Refusal::None) o.kind = OutcomeKind::Accepted;
  o.demo = std::move(demo);
  return o;
}

void DemoRecorder::save(Outcome& o) noexcept {
  o.kind = OutcomeKind::Saved;
  if (!cfg_.dataset_dir.empty()) {
    try {
      o.files = write_demonstration(cfg_.dataset_dir, o.demo);
    } catch (const std::exception& e) {
      o.write_error = e.what();
    }
  }
  o.detail = take_name(o.dataset, o.index) + " saved: " + std::to_string(o.demo.length()) + " samples, " +
             num(o.demo.length() ? o.demo.time_s.back() : 0.0) + " s" +
             (o.files.empty() ? std::string() : ", " + o.files.front()) +
             (o.write_error.empty() ? std::string() : "; NOT written: " + o.write_error);
  have_last_saved_ = true;
  last_saved_dataset_ = o.dataset;
  last_saved_index_ = o.index;
}

void DemoRecorder::finish(Refusal forced, const std::string& forced_detail) noexcept {
  if (!recording_) return;
  const Trigger trigger = trigger_;
  recording_ = false;
  tentative_ = false;
  rearm_needed_ = true;
  try {
    Outcome o = check(std::move(take_), trigger);
    if (forced != Refusal::None) {
      o.kind = OutcomeKind::Refused;
      o.reason = forced;
      o.detail = take_name(o.dataset, o.index) + " refused: " + to_string(forced) + ": " + forced_detail;
    }
    if (o.kind == OutcomeKind::Accepted) {
      int32_t& next = next_index_[o.dataset];
      next = std::max(next, o.index + 1);
      const size_t n = o.demo.length();
      auto& ends = end_points_[o.dataset];
      ends.push_back({o.demo.positions[3 * (n - 1)], o.demo.positions[3 * (n - 1) + 1], o.demo.positions[3 * (n - 1) + 2]});
      if (cfg_.auto_save) {
        save(o);
      } else {
        o.detail = take_name(o.dataset, o.index) + " accepted: " + std::to_string(n) + " samples; waiting for save";
        pending_.push_back(o);
      }
    }
    out_.push_back(std::move(o));
  } catch (const std::exception&) {
    // out of memory while building the outcome: nothing sensible left to do but drop the take
  }
  take_ = Demonstration{};
  take_freedrive_.clear();
}

FeedResult DemoRecorder::feed(const StateSample& s) noexcept {
  FeedResult r;
  const bool teach_bit = ((s.robot_status_bits >> cfg_.teach_button_bit) & 1u) != 0;
  const bool in_freedrive = s.freedrive || teach_bit;

  // speed estimate: the norm of the low-passed velocity vector Δp/Δt (noise averages out in the vector, not in
  // its norm); reset over a gap or a bad sample
  const bool pos_finite = finite(s.tcp_pose) && std::isfinite(s.time_s);
  if (have_last_ && pos_finite && s.time_s > last_.time_s && s.time_s - last_.time_s <= cfg_.max_gap_s) {
    const double dt = s.time_s - last_.time_s;
    const double a = cfg_.speed_filter_s > 0 ? 1.0 - std::exp(-dt / cfg_.speed_filter_s) : 1.0;
    double v2 = 0;
    for (int i = 0; i < 3; ++i) {
      vel_[i] += a * ((s.tcp_pose[i] - last_.tcp_pose[i]) / dt - vel_[i]);
      v2 += vel_[i] * vel_[i];
    }
    speed_ = std::sqrt(v2);
  } else if (!have_last_ || !pos_finite || s.time_s - last_.time_s > cfg_.max_gap_s) {
    speed_ = 0;
    vel_ = {0, 0, 0};
  }
  if (pos_finite) {
    last_ = s;
    have_last_ = true;
  }

  // teach button (debounced)
  if (teach_bit != button_raw_) {
    button_raw_ = teach_bit;
    button_change_time_ = s.time_s;
  }
  bool button_edge_down = false, button_edge_up = false;
  if (button_raw_ != button_ && s.time_s - button_change_time_ >= cfg_.button_debounce_s) {
    button_ = button_raw_;
    (button_ ? button_edge_up : button_edge_down) = true;
  }

  const bool was_recording = recording();

  if (recording_) {
    if (s.protective_stop) {
      append(s, in_freedrive);
      if (tentative_) {
        drop();
        rearm_needed_ = true;
      } else {
        finish(Refusal::ProtectiveStop, "a protective stop at t = " + num(s.time_s - take_start_time_) +
                                            " s of the take");
        r.finished = true;
      }
    } else {
      append(s, in_freedrive);
      if (take_.length() > 0 && s.time_s - take_start_time_ > cfg_.max_duration_s) {
        finish(Refusal::None, "");
        r.finished = true;
      } else if (trigger_ == Trigger::Button) {
        if (!teach_bit && !button_released_) {
          button_released_ = true;
          button_release_sample_ = take_.length() - 1;   // the first low sample is not kept
        } else if (teach_bit) {
          button_released_ = false;
        }
        if (tentative_) {
          if (button_edge_up) tentative_ = false;
          else if (!teach_bit) drop();
        } else if (button_edge_down) {
          truncate(button_release_sample_);
          finish(Refusal::None, "");
          r.finished = true;
        }
      } else if (trigger_ == Trigger::Motion) {
        if (tentative_) {
          if (!(speed_ > cfg_.onset_speed) || !in_freedrive) drop();
          else if (s.time_s - take_start_time_ >= cfg_.onset_time_s) tentative_ = false;
        } else if (speed_ < cfg_.still_speed) {
          if (still_since_ < 0) {
            still_since_ = s.time_s;
            still_sample_ = take_.length();
          }
          if (s.time_s - still_since_ >= cfg_.still_time_s) {
            truncate(still_sample_);
            finish(Refusal::None, "");
            r.finished = true;
          }
        } else {
          still_since_ = -1;
        }
      }
    }
  } else {
    // hands-free start
    if (rearm_needed_) {
      if (cfg_.segmentation == Segmentation::TeachButton && !teach_bit && !button_) rearm_needed_ = false;
      if (cfg_.segmentation == Segmentation::Motion && speed_ < cfg_.still_speed) rearm_needed_ = false;
      if (cfg_.segmentation == Segmentation::Manual) rearm_needed_ = false;
    }
    if (!rearm_needed_ && !s.protective_stop) {
      if (cfg_.segmentation == Segmentation::TeachButton && teach_bit) {
        begin(active_dataset_, next_free_index(active_dataset_), Trigger::Button, !button_);
        append(s, in_freedrive);
        if (cfg_.button_debounce_s <= 0) tentative_ = false;
      } else if (cfg_.segmentation == Segmentation::Motion && speed_ > cfg_.onset_speed &&
                 (in_freedrive || cfg_.allow_outside_freedrive)) {
        begin(active_dataset_, next_free_index(active_dataset_), Trigger::Motion, cfg_.onset_time_s > 0);
        append(s, in_freedrive);
      }
    }
  }
  r.recording = recording();
  r.started = r.recording && !was_recording;
  return r;
}

ControlResult DemoRecorder::control(const Control& c) noexcept {
  ControlResult r;
  try {
    const std::string dataset = c.dataset.empty() ? active_dataset_ : c.dataset;
    if (dataset.find('/') != std::string::npos || dataset == "." || dataset == "..") {
      r.message = "dataset '" + dataset + "' is not a plain folder name";
      return r;
    }
    switch (c.action) {
      case Action::Start: {
        if (recording()) {
          r.message = "already recording " + take_name(rec_dataset_, rec_index_);
          return r;
        }
        if (recording_) drop();   // a take that was not confirmed yet gives way
        active_dataset_ = dataset;
        const int32_t index = c.demo_index >= 0 ? c.demo_index : next_free_index(dataset);
        begin(dataset, index, Trigger::Control, false);
        r.ok = true;
        r.message = "recording " + take_name(dataset, index);
        return r;
      }
      case Action::Stop: {
        if (!recording()) {
          if (recording_) drop();
          r.message = "not recording";
          return r;
        }
        finish(Refusal::None, "");
        r.ok = true;
        r.message = out_.empty() ? "stopped" : out_.back().detail;
        return r;
      }
      case Action::Discard: {
        if (recording()) {
          Outcome o;
          o.kind = OutcomeKind::Discarded;
          o.dataset = rec_dataset_;
          o.index = rec_index_;
          o.detail = take_name(rec_dataset_, rec_index_) + " discarded while recording";
          drop();
          rearm_needed_ = true;
          out_.push_back(std::move(o));
          r.ok = true;
          r.message = out_.back().detail;
          return r;
        }
        if (recording_) drop();
        if (!pending_.empty()) {
          Outcome o = std::move(pending_.back());
          pending_.pop_back();
          o.kind = OutcomeKind::Discarded;
          o.detail = take_name(o.dataset, o.index) + " discarded (it was not saved)";
          auto& ends = end_points_[o.dataset];
          if (!ends.empty()) ends.pop_back();
          int32_t& next = next_index_[o.dataset];
          if (next == o.index + 1) next = o.index;
          out_.push_back(std::move(o));
          r.ok = true;
          r.message = out_.back().detail;
          return r;
        }
        if (have_last_saved_) {
          have_last_saved_ = false;
          Outcome o;
          o.kind = OutcomeKind::Discarded;
          o.dataset = last_saved_dataset_;
          o.index = last_saved_index_;
          o.was_saved = true;
          std::string moved;
          if (!cfg_.dataset_dir.empty()) {
            const fs::path root = fs::path(cfg_.dataset_dir) / o.dataset;
            const std::string name = demo_file_name(o.index);
            for (const fs::path& sub : {fs::path(), fs::path("joints"), fs::path("orientation")}) {
              const fs::path from = root / sub / name;
              const fs::path to_dir = root / "discarded" / sub;
              std::error_code ec;
              if (!fs::exists(from, ec)) continue;
              fs::create_directories(to_dir, ec);
              fs::rename(from, to_dir / name, ec);
              if (ec) moved += "; could not move " + from.string() + ": " + ec.message();
              else o.files.push_back((to_dir / name).string());
            }
          }
          auto& ends = end_points_[o.dataset];
          if (!ends.empty()) ends.pop_back();
          int32_t& next = next_index_[o.dataset];
          if (next == o.index + 1) next = o.index;
          o.detail = take_name(o.dataset, o.index) + " discarded (its files moved to discarded/)" + moved;
          out_.push_back(std::move(o));
          r.ok = true;
          r.message = out_.back().detail;
          return r;
        }
        r.message = "nothing to discard";
        return r;
      }
      case Action::Save: {
        size_t saved = 0;
        std::vector<Outcome> keep;
        for (Outcome& p : pending_) {
          if (!c.dataset.empty() && p.dataset != c.dataset) {
            keep.push_back(std::move(p));
            continue;
          }
          save(p);
          out_.push_back(std::move(p));
          ++saved;
        }
        pending_.swap(keep);
        r.ok = saved > 0;
        r.message = saved ? "saved " + std::to_string(saved) + " demonstration(s)" : "nothing to save";
        return r;
      }
    }
  } catch (const std::exception& e) {
    r.ok = false;
    r.message = std::string("control failed: ") + e.what();
  }
  return r;
}

}  // namespace pbd::recorder
