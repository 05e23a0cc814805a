// pbd::experiment — Cairo bar charts of results.
#include "pbd/experiment/plots.hpp"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

namespace pbd::experiment {

BarLayout plot_setting_bars(const Experiment& e, const std::vector<CellResult>& results, const std::string& metric,
                            const std::string& path) {
  const MetricInfo* mi = nullptr;
  for (const auto& m : known_metrics())
    if (metric == m.name) mi = &m;
  if (!mi) throw seds::Error("plot: unknown metric '" + metric + "'");
  Aggregate summary = Aggregate::Mean;
  for (Aggregate a : e.aggregates)
    if (a != Aggregate::PerMotion) {
      summary = a;
      break;
    }
  BarLayout L;
  const int n = static_cast<int>(e.settings.size());
  L.width = std::max(480, 80 + 36 * n);
  const int legend = 14 * n;
  L.height = 300 + legend;
  const double left = 60, right = L.width - 20.0, top = 40, bottom = 260;
  L.baseline = bottom;
  std::vector<std::vector<double>> values(static_cast<size_t>(n));
  for (const auto& r : results)
    for (int s = 0; s < n; ++s)
      if (r.ok && r.setting == e.settings[static_cast<size_t>(s)].label) {
        const auto it = r.metrics.find(metric);
        if (it != r.metrics.end() && std::isfinite(it->second)) values[static_cast<size_t>(s)].push_back(it->second);
      }
  double vmax = 0;
  std::vector<double> worst(static_cast<size_t>(n));
  for (int s = 0; s < n; ++s) {
    BarLayout::Bar b;
    b.setting = s;
    b.value = aggregate(values[static_cast<size_t>(s)], summary, mi->lower_is_better);
    worst[static_cast<size_t>(s)] = aggregate(values[static_cast<size_t>(s)], Aggregate::Worst, mi->lower_is_better);
    if (std::isfinite(b.value)) vmax = std::max(vmax, std::max(b.value, worst[static_cast<size_t>(s)]));
    L.bars.push_back(b);
  }
  if (!(vmax > 0)) vmax = 1;
  const double step = (right - left) / std::max(1, n);
  std::unique_ptr<cairo_surface_t, void (*)(cairo_surface_t*)> surf(
      cairo_image_surface_create(CAIRO_FORMAT_ARGB32, L.width, L.height), cairo_surface_destroy);
  std::unique_ptr<cairo_t, void (*)(cairo_t*)> cr(cairo_create(surf.get()), cairo_destroy);
  cairo_t* c = cr.get();
  cairo_set_source_rgb(c, 1, 1, 1);
  cairo_paint(c);
  cairo_select_font_face(c, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(c, 12);
  cairo_set_source_rgb(c, 0, 0, 0);
  const std::string title = metric + " (" + to_string(summary) + " over motions; tick: worst; " +
                            (mi->lower_is_better ? "lower" : "higher") + " is better)";
  cairo_move_to(c, 10, 20);
  cairo_show_text(c, title.c_str());
  // Axis and a scale label.
  cairo_set_line_width(c, 1);
  cairo_move_to(c, left, top);
  cairo_line_to(c, left, bottom);
  cairo_line_to(c, right, bottom);
  cairo_stroke(c);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g", vmax);
  cairo_move_to(c, 4, top + 4);
  cairo_show_text(c, buf);
  cairo_move_to(c, 4, bottom + 4);
  cairo_show_text(c, "0");
  for (auto& b : L.bars) {
    b.x = left + step * (b.setting + 0.5);
    b.top = bottom;
    std::snprintf(buf, sizeof buf, "%d", b.setting);
    cairo_set_source_rgb(c, 0, 0, 0);
    cairo_move_to(c, b.x - 4, bottom + 16);
    cairo_show_text(c, buf);
    if (!std::isfinite(b.value)) continue;
    b.top = bottom - (bottom - top) * b.value / vmax;
    cairo_set_source_rgb(c, 0.2, 0.4, 0.8);
    const double w = std::min(28.0, step * 0.7);
    cairo_rectangle(c, b.x - w / 2, b.top, w, bottom - b.top);
    cairo_fill(c);
    const double wy = bottom - (bottom - top) * worst[static_cast<size_t>(b.setting)] / vmax;
    cairo_set_source_rgb(c, 0.8, 0.1, 0.1);
    cairo_set_line_width(c, 2);
    cairo_move_to(c, b.x - w / 2, wy);
    cairo_line_to(c, b.x + w / 2, wy);
    cairo_stroke(c);
  }
  cairo_set_source_rgb(c, 0, 0, 0);
  cairo_set_font_size(c, 11);
  for (int s = 0; s < n; ++s) {
    const std::string t = std::to_string(s) + ": " + e.settings[static_cast<size_t>(s)].label;
    cairo_move_to(c, 10, 290 + 14 * s);
    cairo_show_text(c, t.c_str());
  }
  cairo_surface_flush(surf.get());
  if (cairo_surface_write_to_png(surf.get(), path.c_str()) != CAIRO_STATUS_SUCCESS)
    throw seds::Error(path + ": cannot write the plot");
  return L;
}

}  // namespace pbd::experiment
