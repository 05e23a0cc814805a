// pbd::seds — pictures of a learned dynamical system (Cairo): streamlines of f, demonstrations,
// reproductions, target, 1σ ellipses of the Gaussians, axes with ticks and unit labels, title and legend.
//
// The format follows the file extension: ".png" (raster, options.width × options.height pixels per panel)
// or ".svg" (vector, the same size in points). d = 2: one panel (x–y). d = 3: two panels side by side, the
// x–y and x–z projections. d > 3: one panel of the pair options.dims. The streamlines of a projection are
// those of f restricted to the plane through options.slice (default: the target) spanned by the two plotted
// axes; the legend says so.
#pragma once

#include "pbd/seds/types.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace pbd::seds {

/// What to draw and how big.
struct PlotOptions {
  int width = 800;                    ///< width of one panel [px for PNG, pt for SVG], ≥ 200
  int height = 700;                   ///< height of one panel [px / pt], ≥ 200
  std::string title;                  ///< title above the panel(s); empty → model name, K, objective, solver
  std::array<int, 2> dims{{0, 1}};    ///< the pair of dimensions to plot when d > 3 (0-based, distinct, < d)
  Eigen::VectorXd slice;              ///< values of the dimensions not plotted (d); empty → the model's target
  int streamline_seeds = 24;          ///< seeds per axis of the streamline grid, ≥ 2
  double padding = 0.12;              ///< margin around the data, as a fraction of its extent, ≥ 0
  bool equal_aspect = true;           ///< same scale on both axes of a panel (shapes are not distorted)
  bool streamlines = true;            ///< draw the streamlines of f
  bool gaussians = true;              ///< draw the 1σ ellipses of the Gaussians (position marginal)
  bool legend = true;                 ///< draw the legend box
  std::string reproductions_label = "reproductions from demo starts";   ///< legend entry of the trajectories
};

/// Where a panel ended up on the canvas: the affine map from data coordinates to canvas pixels.
struct PlotPanel {
  std::array<int, 2> dims{{0, 1}};    ///< which state dimensions are on the horizontal / vertical axis
  double x0 = 0, y0 = 0;              ///< canvas position [px] of the data point (xmin, ymin) (bottom-left corner)
  double xmin = 0, xmax = 1;          ///< horizontal data range shown [model units]
  double ymin = 0, ymax = 1;          ///< vertical data range shown [model units]
  double sx = 1, sy = 1;              ///< pixels per data unit, horizontally and vertically
  /// Canvas pixel (column, row; row 0 at the top) of the data point (u, v).
  std::array<double, 2> to_pixel(double u, double v) const { return {{x0 + (u - xmin) * sx, y0 - (v - ymin) * sy}}; }
};

/// What plot_model drew: canvas size and panels (for tests and for callers that annotate).
struct PlotLayout {
  int width = 0;                      ///< canvas width [px / pt]
  int height = 0;                     ///< canvas height [px / pt]
  std::vector<PlotPanel> panels;      ///< one per drawn projection, left to right
  int streamlines = 0;                ///< number of streamlines drawn (over all panels)
};

/// Draws the model, the demonstrations (DemoSet positions, original units) and the reproductions
/// (d×N trajectories, original units; typically one per demo, from its start) to `path` (.png or .svg).
/// `demos` and `reproductions` may be empty; the view then covers the Gaussians and the target.
/// Throws Error naming the path if the extension is unknown, the file cannot be written or the
/// dimensions disagree (naming the demo / reproduction index).
PlotLayout plot_model(const DsModel& model, const DemoSet& demos, const std::vector<Eigen::MatrixXd>& reproductions,
                      const PlotOptions& options, const std::string& path);

/// A decoded raster image (for tests and tools): 8-bit RGBA, row-major, row 0 at the top.
struct RgbaImage {
  int width = 0;                      ///< pixels per row
  int height = 0;                     ///< rows
  std::vector<std::uint8_t> rgba;     ///< width·height·4 bytes: R, G, B, A (not premultiplied)
  /// The pixel at (column x, row y) as {R, G, B, A}; x, y must be inside the image.
  std::array<std::uint8_t, 4> at(int x, int y) const {
    const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 4;
    return {{rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]}};
  }
};

/// Reads a PNG file (Cairo's decoder). Throws Error naming the path if it is not a readable PNG.
RgbaImage read_png(const std::string& path);

}  // namespace pbd::seds
