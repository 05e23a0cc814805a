// pbd::experiment — reports over the results of an experiment (issue 12 item 4): Markdown tables (the best setting
// per metric, each metric's ranking of the settings with the file's aggregations over motions, per-motion tables,
// the failed cells with their reasons) and the comparison of two result sets with the differences flagged.
#pragma once

#include "pbd/experiment/runner.hpp"

#include <string>
#include <vector>

namespace pbd::experiment {

/// The aggregate of values (NaN ignored; NaN if none). Worst: the largest when lower is better, else the smallest.
/// PerMotion is not a summary: NaN.
double aggregate(std::vector<double> values, Aggregate how, bool lower_is_better);

/// The Markdown report: header (experiment, protocol, datasets, cells ok / failed), "Best setting per metric",
/// one ranking per metric of `e.metrics` (settings by the first summary of `e.aggregates`, mean if none; a setting
/// with a failed cell ranks after those without), per-motion tables when `per_motion` is asked, failed cells.
std::string report_markdown(const Experiment& e, const std::vector<CellResult>& results);

/// How two result sets are compared.
struct CompareOptions {
  double relative_tolerance = 0.01;    ///< a metric differs when |b − a| > tol × max(|a|, |b|) (and > absolute)
  double absolute_tolerance = 1e-12;   ///< below this the difference is noise
  bool include_times = false;          ///< compare `seconds` too (off: times differ from run to run)
};

/// The outcome of a comparison.
struct Comparison {
  int matched = 0;                     ///< cells in both (by hash, else by dataset, motion and setting)
  int only_a = 0, only_b = 0;          ///< cells in one set only
  int status_changed = 0;              ///< ok in one, failed in the other
  int differing = 0;                   ///< matched cells with a metric beyond the tolerance
  int better = 0, worse = 0;           ///< metric differences of B against A, by each metric's direction
  std::string markdown;                ///< summary and one row per difference (flagged better / worse)
  bool same() const { return only_a == 0 && only_b == 0 && status_changed == 0 && differing == 0; }
};
Comparison compare_results(const std::vector<CellResult>& a, const std::vector<CellResult>& b,
                           const CompareOptions& options = {}, const std::string& name_a = "A",
                           const std::string& name_b = "B");

/// Reads results.jsonl text (one CellResult per line; blank lines skipped). Throws seds::Error naming the line.
std::vector<CellResult> parse_results_jsonl(const std::string& text, const std::string& source);

}  // namespace pbd::experiment
