// pbd::experiment — Markdown reports and comparisons of result sets.
#include "pbd/experiment/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <sstream>

namespace pbd::experiment {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const MetricInfo* metric_info(const std::string& name) {
  for (const auto& m : known_metrics())
    if (name == m.name) return &m;
  return nullptr;
}

std::string num(double v) {
  if (std::isnan(v)) return "–";
  if (std::isinf(v)) return v > 0 ? "∞" : "−∞";
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

std::string cell_name(const CellResult& r) { return r.dataset + "/" + r.motion; }

std::string escape(std::string s) {
  for (size_t i = 0; (i = s.find('|', i)) != std::string::npos; i += 2) s.replace(i, 1, "\\|");
  for (auto& c : s)
    if (c == '\n') c = ' ';
  return s;
}

}  // namespace

double aggregate(std::vector<double> v, Aggregate how, bool lower_is_better) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty() || how == Aggregate::PerMotion) return kNaN;
  switch (how) {
    case Aggregate::Mean: {
      double s = 0;
      for (double x : v) s += x;
      return s / static_cast<double>(v.size());
    }
    case Aggregate::Median: {
      std::sort(v.begin(), v.end());
      const size_t n = v.size();
      return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    }
    case Aggregate::Worst:
      return lower_is_better ? *std::max_element(v.begin(), v.end()) : *std::min_element(v.begin(), v.end());
    case Aggregate::PerMotion: break;
  }
  return kNaN;
}

std::string report_markdown(const Experiment& e, const std::vector<CellResult>& results) {
  std::ostringstream o;
  int ok = 0;
  for (const auto& r : results) ok += r.ok ? 1 : 0;
  o << "# Experiment " << e.name << "\n\n";
  if (!e.description.empty()) o << e.description << "\n\n";
  o << "Protocol " << to_string(e.protocol) << "; datasets: ";
  for (size_t i = 0; i < e.datasets.size(); ++i)
    o << (i ? ", " : "") << e.datasets[i].name << " (" << to_string(e.datasets[i].kind) << ", " << e.datasets[i].motions.size()
      << " motions)";
  o << "; " << e.settings.size() << " settings; " << results.size() << " of " << e.cells.size() << " cells with results, "
    << ok << " ok, " << results.size() - static_cast<size_t>(ok) << " failed.";
  if (!e.fixed.empty()) {
    o << " Fixed:";
    for (const auto& [k, v] : e.fixed) o << " " << k << "=" << v;
    o << ".";
  }
  o << "\n\n";
  // Per setting: its cells' results.
  std::map<int, std::vector<const CellResult*>> by_setting;
  std::map<std::string, int> setting_index;
  for (size_t s = 0; s < e.settings.size(); ++s) setting_index[e.settings[s].label] = static_cast<int>(s);
  for (const auto& r : results) {
    const auto it = setting_index.find(r.setting);
    if (it != setting_index.end()) by_setting[it->second].push_back(&r);
  }
  std::vector<Aggregate> summaries;
  for (Aggregate a : e.aggregates)
    if (a != Aggregate::PerMotion) summaries.push_back(a);
  if (summaries.empty()) summaries.push_back(Aggregate::Mean);
  const bool per_motion = std::find(e.aggregates.begin(), e.aggregates.end(), Aggregate::PerMotion) != e.aggregates.end();

  struct Rank {
    int setting;
    int failed;
    std::vector<double> values;  // one per summary
  };
  std::map<std::string, std::vector<Rank>> rankings;
  for (const auto& name : e.metrics) {
    const MetricInfo* mi = metric_info(name);
    const bool lower = mi ? mi->lower_is_better : true;
    std::vector<Rank> ranks;
    for (size_t s = 0; s < e.settings.size(); ++s) {
      Rank rk{static_cast<int>(s), 0, {}};
      std::vector<double> v;
      for (const CellResult* r : by_setting[static_cast<int>(s)]) {
        if (!r->ok) {
          ++rk.failed;
          continue;
        }
        const auto it = r->metrics.find(name);
        v.push_back(it == r->metrics.end() ? kNaN : it->second);
      }
      for (Aggregate a : summaries) rk.values.push_back(aggregate(v, a, lower));
      if (!by_setting[static_cast<int>(s)].empty()) ranks.push_back(rk);
    }
    std::stable_sort(ranks.begin(), ranks.end(), [lower](const Rank& a, const Rank& b) {
      if ((a.failed > 0) != (b.failed > 0)) return a.failed == 0;
      const double x = a.values[0], y = b.values[0];
      if (std::isnan(x) != std::isnan(y)) return !std::isnan(x);
      return lower ? x < y : x > y;
    });
    rankings[name] = ranks;
  }
  o << "## Best setting per metric\n\n| metric | better | best setting | " << to_string(summaries[0]) << " | runner-up | "
    << to_string(summaries[0]) << " |\n|---|---|---|---|---|---|\n";
  for (const auto& name : e.metrics) {
    const MetricInfo* mi = metric_info(name);
    const auto& ranks = rankings[name];
    o << "| " << name << " | " << (mi && !mi->lower_is_better ? "higher" : "lower") << " | ";
    if (ranks.empty()) o << "– | – | – | – |\n";
    else {
      o << escape(e.settings[static_cast<size_t>(ranks[0].setting)].label) << " | " << num(ranks[0].values[0]) << " | ";
      if (ranks.size() > 1)
        o << escape(e.settings[static_cast<size_t>(ranks[1].setting)].label) << " | " << num(ranks[1].values[0]) << " |\n";
      else o << "– | – |\n";
    }
  }
  o << "\n";
  for (const auto& name : e.metrics) {
    const MetricInfo* mi = metric_info(name);
    o << "## Ranking by " << name << "\n\n" << (mi ? mi->description : "") << "; over the motions of each setting.\n\n";
    o << "| rank | setting |";
    for (Aggregate a : summaries) o << " " << to_string(a) << " |";
    o << " failed |\n|---|---|";
    for (size_t i = 0; i < summaries.size(); ++i) o << "---|";
    o << "---|\n";
    int rank = 1;
    for (const auto& rk : rankings[name]) {
      o << "| " << rank++ << " | " << escape(e.settings[static_cast<size_t>(rk.setting)].label) << " |";
      for (double v : rk.values) o << " " << num(v) << " |";
      o << " " << rk.failed << " |\n";
    }
    o << "\n";
  }
  if (per_motion) {
    std::vector<std::string> motions;
    for (const auto& d : e.datasets)
      for (const auto& m : d.motions) motions.push_back(d.name + "/" + m);
    std::map<std::pair<int, std::string>, const CellResult*> cell;
    for (const auto& [s, rs] : by_setting)
      for (const CellResult* r : rs) cell[{s, cell_name(*r)}] = r;
    for (const auto& name : e.metrics) {
      o << "## " << name << " per motion\n\n| setting |";
      for (const auto& m : motions) o << " " << escape(m) << " |";
      o << "\n|---|";
      for (size_t i = 0; i < motions.size(); ++i) o << "---|";
      o << "\n";
      for (size_t s = 0; s < e.settings.size(); ++s) {
        o << "| " << escape(e.settings[s].label) << " |";
        for (const auto& m : motions) {
          const auto it = cell.find({static_cast<int>(s), m});
          if (it == cell.end()) o << " |";
          else if (!it->second->ok) o << " failed |";
          else {
            const auto mv = it->second->metrics.find(name);
            o << " " << num(mv == it->second->metrics.end() ? kNaN : mv->second) << " |";
          }
        }
        o << "\n";
      }
      o << "\n";
    }
  }
  if (static_cast<size_t>(ok) < results.size()) {
    o << "## Failed cells\n\n| cell | motion | setting | reason |\n|---|---|---|---|\n";
    for (const auto& r : results)
      if (!r.ok) o << "| " << r.index << " | " << escape(cell_name(r)) << " | " << escape(r.setting) << " | " << escape(r.reason) << " |\n";
    o << "\n";
  }
  return o.str();
}

std::vector<CellResult> parse_results_jsonl(const std::string& text, const std::string& source) {
  std::vector<CellResult> out;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      out.push_back(parse_json_line(line));
    } catch (const seds::Error& e) {
      throw seds::Error(source + ":" + std::to_string(n) + ": " + e.what());
    }
  }
  return out;
}

Comparison compare_results(const std::vector<CellResult>& a, const std::vector<CellResult>& b, const CompareOptions& opt,
                           const std::string& name_a, const std::string& name_b) {
  Comparison c;
  std::map<std::string, const CellResult*> bh, bn;
  for (const auto& r : b) {
    bh[r.hash] = &r;
    bn[cell_name(r) + " " + r.setting] = &r;
  }
  std::set<const CellResult*> used;
  std::ostringstream rows;
  for (const auto& ra : a) {
    const CellResult* rb = nullptr;
    if (auto it = bh.find(ra.hash); it != bh.end() && !used.count(it->second)) rb = it->second;
    else if (auto jt = bn.find(cell_name(ra) + " " + ra.setting); jt != bn.end() && !used.count(jt->second)) rb = jt->second;
    if (!rb) {
      ++c.only_a;
      rows << "| " << escape(cell_name(ra)) << " | " << escape(ra.setting) << " | – | only in " << name_a << " | | |\n";
      continue;
    }
    used.insert(rb);
    ++c.matched;
    if (ra.ok != rb->ok) {
      ++c.status_changed;
      rows << "| " << escape(cell_name(ra)) << " | " << escape(ra.setting) << " | status | " << ra.status << " → " << rb->status
           << " | | **" << (rb->ok ? "better" : "worse") << "**" << (rb->ok ? "" : ": " + escape(rb->reason)) << " |\n";
      if (rb->ok) ++c.better;
      else ++c.worse;
      continue;
    }
    bool differs = false;
    for (const auto& [k, va] : ra.metrics) {
      if (k == "seconds" && !opt.include_times) continue;
      const auto it = rb->metrics.find(k);
      const double vb = it == rb->metrics.end() ? kNaN : it->second;
      if (std::isnan(va) && std::isnan(vb)) continue;
      const double d = std::fabs(vb - va);
      const bool nan_changed = std::isnan(va) != std::isnan(vb);
      const bool inf_changed = std::isinf(va) != std::isinf(vb) || (std::isinf(va) && va != vb);
      if (!nan_changed && !inf_changed &&
          (std::isinf(va) || d <= opt.absolute_tolerance || d <= opt.relative_tolerance * std::max(std::fabs(va), std::fabs(vb))))
        continue;
      differs = true;
      const MetricInfo* mi = metric_info(k);
      const bool lower = mi ? mi->lower_is_better : true;
      const bool better = !nan_changed && (lower ? vb < va : vb > va);
      if (!nan_changed) (better ? c.better : c.worse) += 1;
      std::string rel = "";
      if (!nan_changed && !inf_changed && va != 0) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%+.1f %%", 100.0 * (vb - va) / std::fabs(va));
        rel = buf;
      }
      rows << "| " << escape(cell_name(ra)) << " | " << escape(ra.setting) << " | " << k << " | " << num(va) << " → " << num(vb)
           << " | " << rel << " | **" << (nan_changed ? "changed" : better ? "better" : "worse") << "** |\n";
    }
    if (differs) ++c.differing;
  }
  for (const auto& rb : b)
    if (!used.count(&rb)) {
      ++c.only_b;
      rows << "| " << escape(cell_name(rb)) << " | " << escape(rb.setting) << " | – | only in " << name_b << " | | |\n";
    }
  std::ostringstream o;
  char tol[32];
  std::snprintf(tol, sizeof tol, "%g %%", 100 * opt.relative_tolerance);
  o << "# " << name_a << " → " << name_b << "\n\n" << c.matched << " cells in both, " << c.only_a << " only in " << name_a << ", "
    << c.only_b << " only in " << name_b << "; " << c.status_changed << " changed status, " << c.differing
    << " with a metric beyond " << tol << (opt.include_times ? "" : " (times not compared)") << ": " << c.better << " better, "
    << c.worse << " worse.\n\n";
  if (!c.same()) o << "| motion | setting | metric | " << name_a << " → " << name_b << " | change | flag |\n|---|---|---|---|---|---|\n" << rows.str();
  c.markdown = o.str();
  return c;
}

}  // namespace pbd::experiment
