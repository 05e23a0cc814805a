// pbd::experiment — plots of an experiment's results (Cairo PNG, issue 12 item 4): one bar per setting of a metric's
// summary over motions (the first summary of the file's aggregations), with the worst motion as a tick.
#pragma once

#include "pbd/experiment/report.hpp"

#include <string>
#include <vector>

namespace pbd::experiment {

/// Where each bar was drawn (pixels, row 0 at the top), for tests and captions.
struct BarLayout {
  struct Bar {
    int setting = 0;      ///< index into Experiment::settings
    double value = 0.0;   ///< the bar's summary (NaN: no ok cell, no bar)
    double x = 0.0;       ///< centre column
    double top = 0.0;     ///< row of the bar's top
  };
  std::vector<Bar> bars;
  double baseline = 0.0;  ///< row of the value 0
  int width = 0, height = 0;
};

/// A PNG bar chart of `metric` per setting (title: metric and summary; labels: setting indices, a legend below).
/// Throws seds::Error naming the file when it cannot be written, or the metric when it is unknown.
BarLayout plot_setting_bars(const Experiment& e, const std::vector<CellResult>& results, const std::string& metric,
                            const std::string& path);

}  // namespace pbd::experiment
