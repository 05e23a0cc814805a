// pbd::seds — Cairo plots of a learned DS (see plot.hpp).
#include "pbd/seds/plot.hpp"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>

namespace pbd::seds {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------------------------
// f(x) in original units, evaluated here so that the plot depends on types.hpp only.
class Field {
public:
  explicit Field(const DsModel& m) : m_(m) {
    const int K = m.k();
    for (int k = 0; k < K; ++k) {
      Eigen::LLT<Eigen::MatrixXd> llt(m.sigma[static_cast<std::size_t>(k)]);
      if (llt.info() != Eigen::Success) {
        throw Error("plot_model: covariance of Gaussian " + std::to_string(k) + " of model '" + m.name +
                    "' is not positive definite");
      }
      Eigen::MatrixXd L = llt.matrixL();
      chol_.push_back(L);
      logw_.push_back(std::log(std::max(m.priors(k), 1e-300)) - L.diagonal().array().log().sum());
    }
  }
  Eigen::VectorXd operator()(const Eigen::VectorXd& x) const {
    const int K = m_.k();
    const Eigen::VectorXd xt = (x - m_.target) / m_.scale;
    Eigen::VectorXd logh(K);
    for (int k = 0; k < K; ++k) {
      const Eigen::VectorXd z = chol_[static_cast<std::size_t>(k)].triangularView<Eigen::Lower>().solve(xt - m_.mu.col(k));
      logh(k) = logw_[static_cast<std::size_t>(k)] - 0.5 * z.squaredNorm();
    }
    const double mx = logh.maxCoeff();
    Eigen::VectorXd h = (logh.array() - mx).exp();
    h /= h.sum();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(m_.d);
    for (int k = 0; k < K; ++k) f += h(k) * (m_.A[static_cast<std::size_t>(k)] * xt);
    return m_.scale * f;
  }

private:
  const DsModel& m_;
  std::vector<Eigen::MatrixXd> chol_;
  std::vector<double> logw_;
};

std::string axis_name(int i, int d) {
  if (d <= 3) {
    static const char* n[] = {"x", "y", "z"};
    return n[i];
  }
  return "x" + std::to_string(i + 1);
}

std::string fmt(double v, int prec = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec, std::abs(v) < 1e-12 ? 0.0 : v);
  return b;
}

const char* objective_name(Objective o) { return o == Objective::Mse ? "MSE" : "likelihood"; }
const char* stability_name(StabilityMode s) {
  switch (s) {
    case StabilityMode::Parametrised: return "parametrised";
    case StabilityMode::Lyapunov: return "lyapunov";
    default: return "constraint";
  }
}

// Tick step 1, 2 or 5 × 10^n giving about `want` intervals over `range`.
double nice_step(double range, int want) {
  const double raw = range / std::max(want, 1);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / p;
  return (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
}

struct Rgb {
  double r, g, b;
};
constexpr Rgb kStream{0.62, 0.70, 0.84};
constexpr Rgb kDemo{0.08, 0.08, 0.08};
constexpr Rgb kRepro{0.85, 0.10, 0.10};
constexpr Rgb kGauss{0.95, 0.55, 0.05};
constexpr Rgb kTarget{0.05, 0.55, 0.15};

void set(cairo_t* cr, Rgb c, double a = 1.0) { cairo_set_source_rgba(cr, c.r, c.g, c.b, a); }

struct CairoDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};

void draw_arrow_head(cairo_t* cr, double x, double y, double dx, double dy, double size) {
  const double n = std::hypot(dx, dy);
  if (n <= 0) return;
  dx /= n;
  dy /= n;
  cairo_move_to(cr, x + dx * size, y + dy * size);
  cairo_line_to(cr, x - dx * size * 0.6 - dy * size * 0.5, y - dy * size * 0.6 + dx * size * 0.5);
  cairo_line_to(cr, x - dx * size * 0.6 + dy * size * 0.5, y - dy * size * 0.6 - dx * size * 0.5);
  cairo_close_path(cr);
  cairo_fill(cr);
}

// Plot area of a panel on the canvas, in pixels.
struct Area {
  double left, top, w, h;
};

// Streamlines with an occupancy grid: a line stops where it reaches a cell already taken by another line,
// which keeps the density even (a simplified Jobard–Lefer placement).
int draw_streamlines(cairo_t* cr, const Field& f, const PlotPanel& P, const Area& a, const Eigen::VectorXd& base,
                     int seeds) {
  const double dsep = std::min(a.w, a.h) / seeds;
  const double cell = dsep * 0.5;
  const int gw = static_cast<int>(std::ceil(a.w / cell)) + 1, gh = static_cast<int>(std::ceil(a.h / cell)) + 1;
  std::vector<int> owner(static_cast<std::size_t>(gw * gh), -1);
  const auto cell_of = [&](double px, double py) -> int {
    const int cx = static_cast<int>((px - a.left) / cell), cy = static_cast<int>((py - a.top) / cell);
    if (cx < 0 || cy < 0 || cx >= gw || cy >= gh) return -1;
    return cy * gw + cx;
  };
  Eigen::VectorXd x = base;
  // direction of the flow in pixel space at pixel (px, py); false where f vanishes
  const auto dir = [&](double px, double py, double& dx, double& dy) {
    x(P.dims[0]) = P.xmin + (px - P.x0) / P.sx;
    x(P.dims[1]) = P.ymin + (P.y0 - py) / P.sy;
    const Eigen::VectorXd v = f(x);
    dx = v(P.dims[0]) * P.sx;
    dy = -v(P.dims[1]) * P.sy;
    const double n = std::hypot(dx, dy);
    if (!(n > 1e-12) || !std::isfinite(n)) return false;
    dx /= n;
    dy /= n;
    return true;
  };
  const double step = 1.5;
  const int max_steps = static_cast<int>(3.0 * (a.w + a.h) / step);
  const auto tpx = P.to_pixel(base(P.dims[0]), base(P.dims[1]));
  int id = 0;
  set(cr, kStream);
  cairo_set_line_width(cr, 1.0);
  for (int iy = 0; iy < seeds; ++iy) {
    for (int ix = 0; ix < seeds; ++ix) {
      const double sx0 = a.left + (ix + 0.5) * a.w / seeds, sy0 = a.top + (iy + 0.5) * a.h / seeds;
      const int c0 = cell_of(sx0, sy0);
      if (c0 < 0 || owner[static_cast<std::size_t>(c0)] >= 0) continue;
      // trace both ways from the seed
      std::vector<std::array<double, 2>> back, fwd;
      for (int sgn : {-1, 1}) {
        auto& line = sgn > 0 ? fwd : back;
        double px = sx0, py = sy0;
        for (int s = 0; s < max_steps; ++s) {
          double dx, dy, dx2, dy2;
          if (!dir(px, py, dx, dy)) break;
          if (!dir(px + 0.5 * step * sgn * dx, py + 0.5 * step * sgn * dy, dx2, dy2)) break;
          px += step * sgn * dx2;
          py += step * sgn * dy2;
          const int c = cell_of(px, py);
          if (c < 0 || px < a.left || px > a.left + a.w || py < a.top || py > a.top + a.h) break;
          if (owner[static_cast<std::size_t>(c)] >= 0 && owner[static_cast<std::size_t>(c)] != id) break;
          if (std::hypot(px - tpx[0], py - tpx[1]) < step) break;
          owner[static_cast<std::size_t>(c)] = id;
          line.push_back({{px, py}});
        }
      }
      std::vector<std::array<double, 2>> pts(back.rbegin(), back.rend());
      pts.push_back({{sx0, sy0}});
      pts.insert(pts.end(), fwd.begin(), fwd.end());
      owner[static_cast<std::size_t>(c0)] = id;
      if (pts.size() < 6) {
        ++id;
        continue;
      }
      cairo_move_to(cr, pts[0][0], pts[0][1]);
      for (std::size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i][0], pts[i][1]);
      cairo_stroke(cr);
      const std::size_t m = pts.size() / 2;
      draw_arrow_head(cr, pts[m][0], pts[m][1], pts[m + 1][0] - pts[m - 1][0], pts[m + 1][1] - pts[m - 1][1], 5.0);
      ++id;
    }
  }
  return id;
}

void draw_polyline(cairo_t* cr, const PlotPanel& P, const Eigen::MatrixXd& X) {
  for (int j = 0; j < X.cols(); ++j) {
    const auto p = P.to_pixel(X(P.dims[0], j), X(P.dims[1], j));
    if (j == 0) cairo_move_to(cr, p[0], p[1]);
    else cairo_line_to(cr, p[0], p[1]);
  }
  cairo_stroke(cr);
}

void draw_axes(cairo_t* cr, const PlotPanel& P, const Area& a, const std::string& xl, const std::string& yl) {
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, a.left, a.top, a.w, a.h);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11);
  cairo_text_extents_t te;
  const double xs = nice_step(P.xmax - P.xmin, 6), ys = nice_step(P.ymax - P.ymin, 6);
  for (double v = std::ceil(P.xmin / xs) * xs; v <= P.xmax + 1e-9 * xs; v += xs) {
    const double px = P.to_pixel(v, P.ymin)[0];
    cairo_move_to(cr, px, a.top + a.h);
    cairo_line_to(cr, px, a.top + a.h + 5);
    cairo_stroke(cr);
    const std::string s = fmt(v);
    cairo_text_extents(cr, s.c_str(), &te);
    cairo_move_to(cr, px - te.width / 2 - te.x_bearing, a.top + a.h + 18);
    cairo_show_text(cr, s.c_str());
  }
  for (double v = std::ceil(P.ymin / ys) * ys; v <= P.ymax + 1e-9 * ys; v += ys) {
    const double py = P.to_pixel(P.xmin, v)[1];
    cairo_move_to(cr, a.left - 5, py);
    cairo_line_to(cr, a.left, py);
    cairo_stroke(cr);
    const std::string s = fmt(v);
    cairo_text_extents(cr, s.c_str(), &te);
    cairo_move_to(cr, a.left - 8 - te.width - te.x_bearing, py + te.height / 2);
    cairo_show_text(cr, s.c_str());
  }
  cairo_set_font_size(cr, 13);
  cairo_text_extents(cr, xl.c_str(), &te);
  cairo_move_to(cr, a.left + a.w / 2 - te.width / 2, a.top + a.h + 38);
  cairo_show_text(cr, xl.c_str());
  cairo_text_extents(cr, yl.c_str(), &te);
  cairo_save(cr);
  cairo_move_to(cr, a.left - 52, a.top + a.h / 2 + te.width / 2);
  cairo_rotate(cr, -kPi / 2);
  cairo_show_text(cr, yl.c_str());
  cairo_restore(cr);
}

struct LegendEntry {
  std::string text;
  int kind;  // 0 streamline, 1 demo, 2 reproduction, 3 gaussian, 4 target, 5 text only
};

void draw_legend(cairo_t* cr, const Area& a, const std::vector<LegendEntry>& entries) {
  cairo_set_font_size(cr, 11);
  double tw = 0;
  cairo_text_extents_t te;
  for (const auto& e : entries) {
    cairo_text_extents(cr, e.text.c_str(), &te);
    tw = std::max(tw, te.x_advance);
  }
  const double row = 16, pad = 6, sym = 26;
  const double w = tw + sym + 3 * pad, h = row * static_cast<double>(entries.size()) + 2 * pad;
  const double x = a.left + a.w - w - 8, y = a.top + 8;
  cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
  cairo_rectangle(cr, x, y, w, h);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
  cairo_set_line_width(cr, 0.8);
  cairo_stroke(cr);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const double cy = y + pad + row * (static_cast<double>(i) + 0.5);
    const double sx0 = x + pad, sx1 = x + pad + sym;
    cairo_new_path(cr);
    switch (entries[i].kind) {
      case 0:
        set(cr, kStream);
        cairo_set_line_width(cr, 1.0);
        cairo_move_to(cr, sx0, cy);
        cairo_line_to(cr, sx1, cy);
        cairo_stroke(cr);
        draw_arrow_head(cr, (sx0 + sx1) / 2, cy, 1, 0, 5);
        break;
      case 1:
        set(cr, kDemo);
        cairo_set_line_width(cr, 2.0);
        cairo_move_to(cr, sx0, cy);
        cairo_line_to(cr, sx1, cy);
        cairo_stroke(cr);
        break;
      case 2: {
        set(cr, kRepro);
        cairo_set_line_width(cr, 2.0);
        const double dash[] = {6.0, 3.0};
        cairo_set_dash(cr, dash, 2, 0);
        cairo_move_to(cr, sx0, cy);
        cairo_line_to(cr, sx1, cy);
        cairo_stroke(cr);
        cairo_set_dash(cr, nullptr, 0, 0);
        break;
      }
      case 3:
        cairo_save(cr);
        cairo_translate(cr, (sx0 + sx1) / 2, cy);
        cairo_scale(cr, sym / 2 - 2, 5);
        cairo_arc(cr, 0, 0, 1, 0, 2 * kPi);
        cairo_restore(cr);
        set(cr, kGauss, 0.15);
        cairo_fill_preserve(cr);
        set(cr, kGauss);
        cairo_set_line_width(cr, 1.5);
        cairo_stroke(cr);
        break;
      case 4:
        set(cr, kTarget);
        cairo_arc(cr, (sx0 + sx1) / 2, cy, 5, 0, 2 * kPi);
        cairo_fill(cr);
        break;
      default:
        break;
    }
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    cairo_move_to(cr, entries[i].kind == 5 ? sx0 : sx1 + pad, cy + 4);
    cairo_show_text(cr, entries[i].text.c_str());
  }
}

std::string lower_ext(const std::string& path) {
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos) return {};
  std::string e = path.substr(dot + 1);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace

PlotLayout plot_model(const DsModel& model, const DemoSet& demos, const std::vector<Eigen::MatrixXd>& reproductions,
                      const PlotOptions& opt, const std::string& path) {
  const int d = model.d;
  const std::string ext = lower_ext(path);
  if (ext != "png" && ext != "svg") {
    throw Error("plot_model: " + path + ": unknown picture format '" + ext + "' (use .png or .svg)");
  }
  if (d < 2) throw Error("plot_model: " + path + ": model '" + model.name + "' has d = " + std::to_string(d) + " (need d >= 2)");
  if (model.mu.rows() != d || static_cast<int>(model.sigma.size()) != model.k() ||
      static_cast<int>(model.A.size()) != model.k() || model.priors.size() != model.k() || model.target.size() != d) {
    throw Error("plot_model: " + path + ": model '" + model.name + "' is inconsistent (d = " + std::to_string(d) +
                ", K = " + std::to_string(model.k()) + ")");
  }
  if (opt.width < 200 || opt.height < 200) {
    throw Error("plot_model: " + path + ": width/height " + std::to_string(opt.width) + "x" + std::to_string(opt.height) +
                " below the minimum 200x200");
  }
  if (opt.streamline_seeds < 2) throw Error("plot_model: streamline_seeds = " + std::to_string(opt.streamline_seeds) + " (need >= 2)");
  for (std::size_t i = 0; i < demos.demos.size(); ++i) {
    if (demos.demos[i].pos.rows() != d) {
      throw Error("plot_model: demo " + std::to_string(i) + " (" + demos.demos[i].source + ") has dimension " +
                  std::to_string(demos.demos[i].pos.rows()) + ", the model " + std::to_string(d));
    }
  }
  for (std::size_t i = 0; i < reproductions.size(); ++i) {
    if (reproductions[i].rows() != d) {
      throw Error("plot_model: reproduction " + std::to_string(i) + " has dimension " + std::to_string(reproductions[i].rows()) +
                  ", the model " + std::to_string(d));
    }
  }
  std::vector<std::array<int, 2>> pairs;
  if (d == 2) pairs = {{{0, 1}}};
  else if (d == 3) pairs = {{{0, 1}}, {{0, 2}}};
  else {
    if (opt.dims[0] < 0 || opt.dims[1] < 0 || opt.dims[0] >= d || opt.dims[1] >= d || opt.dims[0] == opt.dims[1]) {
      throw Error("plot_model: dims = " + std::to_string(opt.dims[0]) + "," + std::to_string(opt.dims[1]) +
                  " must be two distinct dimensions below d = " + std::to_string(d));
    }
    pairs = {opt.dims};
  }
  Eigen::VectorXd base = opt.slice.size() == d ? opt.slice : model.target;
  if (opt.slice.size() != 0 && opt.slice.size() != d) {
    throw Error("plot_model: slice has " + std::to_string(opt.slice.size()) + " values, the model d = " + std::to_string(d));
  }
  const Field field(model);

  PlotLayout L;
  L.width = opt.width * static_cast<int>(pairs.size());
  L.height = opt.height;
  std::unique_ptr<cairo_surface_t, CairoDeleter> surf(
      ext == "png" ? cairo_image_surface_create(CAIRO_FORMAT_ARGB32, L.width, L.height)
                   : cairo_svg_surface_create(path.c_str(), L.width, L.height));
  if (cairo_surface_status(surf.get()) != CAIRO_STATUS_SUCCESS) {
    throw Error("plot_model: " + path + ": cannot create the picture (" + cairo_status_to_string(cairo_surface_status(surf.get())) + ")");
  }
  std::unique_ptr<cairo_t, CairoDeleter> crp(cairo_create(surf.get()));
  cairo_t* cr = crp.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);

  const std::string units = model.units.empty() ? demos.units : model.units;
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const int i = pairs[p][0], j = pairs[p][1];
    // data extent
    double umin = std::numeric_limits<double>::infinity(), umax = -umin, vmin = umin, vmax = -umin;
    const auto grow = [&](double u, double v) {
      if (!std::isfinite(u) || !std::isfinite(v)) return;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    };
    for (const auto& dm : demos.demos)
      for (int c = 0; c < dm.pos.cols(); ++c) grow(dm.pos(i, c), dm.pos(j, c));
    for (const auto& r : reproductions)
      for (int c = 0; c < r.cols(); ++c) grow(r(i, c), r(j, c));
    grow(model.target(i), model.target(j));
    for (int k = 0; k < model.k(); ++k) grow(model.target(i) + model.scale * model.mu(i, k), model.target(j) + model.scale * model.mu(j, k));
    double du = umax - umin, dv = vmax - vmin;
    const double fallback = std::max({du, dv, std::abs(model.scale), 1e-9});
    if (du <= 0) { umin -= fallback / 2; umax += fallback / 2; du = fallback; }
    if (dv <= 0) { vmin -= fallback / 2; vmax += fallback / 2; dv = fallback; }
    umin -= opt.padding * du; umax += opt.padding * du; vmin -= opt.padding * dv; vmax += opt.padding * dv;
    const Area a{static_cast<double>(opt.width) * static_cast<double>(p) + 75.0, 48.0, opt.width - 95.0, opt.height - 48.0 - 60.0};
    PlotPanel P;
    P.dims = pairs[p];
    double sx = a.w / (umax - umin), sy = a.h / (vmax - vmin);
    if (opt.equal_aspect) {
      const double s = std::min(sx, sy);
      const double cu = (umin + umax) / 2, cv = (vmin + vmax) / 2;
      umin = cu - a.w / s / 2; umax = cu + a.w / s / 2;
      vmin = cv - a.h / s / 2; vmax = cv + a.h / s / 2;
      sx = sy = s;
    }
    P.xmin = umin; P.xmax = umax; P.ymin = vmin; P.ymax = vmax; P.sx = sx; P.sy = sy;
    P.x0 = a.left; P.y0 = a.top + a.h;

    cairo_save(cr);
    cairo_rectangle(cr, a.left, a.top, a.w, a.h);
    cairo_clip(cr);
    if (opt.streamlines) L.streamlines += draw_streamlines(cr, field, P, a, base, opt.streamline_seeds);
    if (opt.gaussians) {
      for (int k = 0; k < model.k(); ++k) {
        Eigen::Matrix2d S;
        const auto& Sk = model.sigma[static_cast<std::size_t>(k)];
        S << Sk(i, i), Sk(i, j), Sk(j, i), Sk(j, j);
        S *= model.scale * model.scale;
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(S);
        const Eigen::Vector2d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
        const Eigen::Matrix2d V = es.eigenvectors();
        const double cu = model.target(i) + model.scale * model.mu(i, k), cv = model.target(j) + model.scale * model.mu(j, k);
        for (int s = 0; s <= 72; ++s) {
          const double th = 2 * kPi * s / 72;
          const Eigen::Vector2d q = V * Eigen::Vector2d(ev(0) * std::cos(th), ev(1) * std::sin(th));
          const auto px = P.to_pixel(cu + q(0), cv + q(1));
          if (s == 0) cairo_move_to(cr, px[0], px[1]);
          else cairo_line_to(cr, px[0], px[1]);
        }
        cairo_close_path(cr);
        set(cr, kGauss, 0.12);
        cairo_fill_preserve(cr);
        set(cr, kGauss, 0.9);
        cairo_set_line_width(cr, 1.5);
        cairo_stroke(cr);
        const auto c = P.to_pixel(cu, cv);
        cairo_arc(cr, c[0], c[1], 2.5, 0, 2 * kPi);
        cairo_fill(cr);
      }
    }
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    for (const auto& dm : demos.demos) {
      set(cr, kDemo);
      cairo_set_line_width(cr, 2.0);
      draw_polyline(cr, P, dm.pos);
      if (dm.pos.cols() > 0) {
        const auto s = P.to_pixel(dm.pos(i, 0), dm.pos(j, 0));
        cairo_arc(cr, s[0], s[1], 3.5, 0, 2 * kPi);
        cairo_fill(cr);
      }
    }
    const double dash[] = {7.0, 4.0};
    for (const auto& r : reproductions) {
      set(cr, kRepro);
      cairo_set_line_width(cr, 2.0);
      cairo_set_dash(cr, dash, 2, 0);
      draw_polyline(cr, P, r);
      cairo_set_dash(cr, nullptr, 0, 0);
    }
    {
      const auto t = P.to_pixel(model.target(i), model.target(j));
      set(cr, kTarget);
      cairo_arc(cr, t[0], t[1], 6, 0, 2 * kPi);
      cairo_fill(cr);
      cairo_set_source_rgb(cr, 1, 1, 1);
      cairo_set_line_width(cr, 1.5);
      cairo_move_to(cr, t[0] - 3.5, t[1]);
      cairo_line_to(cr, t[0] + 3.5, t[1]);
      cairo_move_to(cr, t[0], t[1] - 3.5);
      cairo_line_to(cr, t[0], t[1] + 3.5);
      cairo_stroke(cr);
    }
    cairo_restore(cr);
    const std::string un = units.empty() ? "" : " [" + units + "]";
    draw_axes(cr, P, a, axis_name(i, d) + un, axis_name(j, d) + un);
    // panel caption
    std::string cap = axis_name(i, d) + "\u2013" + axis_name(j, d);
    if (d > 2) {
      cap += " projection; streamlines in the plane";
      for (int o = 0; o < d; ++o)
        if (o != i && o != j) cap += " " + axis_name(o, d) + " = " + fmt(base(o), 3);
    }
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    cairo_set_font_size(cr, 11);
    cairo_move_to(cr, a.left, a.top - 6);
    cairo_show_text(cr, cap.c_str());
    if (opt.legend) {
      std::vector<LegendEntry> e;
      if (opt.streamlines) e.push_back({"streamlines of f", 0});
      if (!demos.demos.empty()) e.push_back({"demonstrations (" + std::to_string(demos.demos.size()) + ")", 1});
      if (!reproductions.empty()) e.push_back({opt.reproductions_label, 2});
      if (opt.gaussians) e.push_back({"Gaussians, 1\u03c3 (K = " + std::to_string(model.k()) + ")", 3});
      e.push_back({"target", 4});
      if (d == 3) e.push_back({p == 0 ? "left: x\u2013y, right: x\u2013z projection" : "projections of a 3-D model", 5});
      if (d > 3) e.push_back({"projection on dims " + std::to_string(i) + "," + std::to_string(j) + " of d = " + std::to_string(d), 5});
      draw_legend(cr, a, e);
    }
    L.panels.push_back(P);
  }
  // title
  std::string title = opt.title;
  if (title.empty()) {
    title = (model.name.empty() ? std::string("model") : model.name) + " \u2014 K = " + std::to_string(model.k()) + ", " +
            objective_name(model.objective) + ", " + stability_name(model.stability) +
            (model.solver.empty() ? "" : ", " + model.solver);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 15);
  cairo_text_extents_t te;
  cairo_text_extents(cr, title.c_str(), &te);
  cairo_move_to(cr, L.width / 2.0 - te.width / 2, 22);
  cairo_show_text(cr, title.c_str());

  crp.reset();
  cairo_surface_flush(surf.get());
  if (ext == "png") {
    const cairo_status_t st = cairo_surface_write_to_png(surf.get(), path.c_str());
    if (st != CAIRO_STATUS_SUCCESS) throw Error("plot_model: " + path + ": cannot write the PNG (" + cairo_status_to_string(st) + ")");
  } else {
    cairo_surface_finish(surf.get());
    const cairo_status_t st = cairo_surface_status(surf.get());
    if (st != CAIRO_STATUS_SUCCESS) throw Error("plot_model: " + path + ": cannot write the SVG (" + cairo_status_to_string(st) + ")");
  }
  return L;
}

RgbaImage read_png(const std::string& path) {
  std::unique_ptr<cairo_surface_t, CairoDeleter> s(cairo_image_surface_create_from_png(path.c_str()));
  const cairo_status_t st = cairo_surface_status(s.get());
  if (st != CAIRO_STATUS_SUCCESS) throw Error("read_png: " + path + ": " + cairo_status_to_string(st));
  cairo_surface_flush(s.get());
  RgbaImage img;
  img.width = cairo_image_surface_get_width(s.get());
  img.height = cairo_image_surface_get_height(s.get());
  const int stride = cairo_image_surface_get_stride(s.get());
  const cairo_format_t fmt_ = cairo_image_surface_get_format(s.get());
  const unsigned char* data = cairo_image_surface_get_data(s.get());
  img.rgba.resize(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height) * 4);
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      std::uint32_t px;
      std::memcpy(&px, data + static_cast<std::ptrdiff_t>(y) * stride + x * 4, 4);
      std::uint32_t a = fmt_ == CAIRO_FORMAT_ARGB32 ? (px >> 24) & 0xff : 0xff;
      std::uint32_t r = (px >> 16) & 0xff, g = (px >> 8) & 0xff, b = px & 0xff;
      if (a > 0 && a < 255) {  // un-premultiply
        r = std::min<std::uint32_t>(255, (r * 255 + a / 2) / a);
        g = std::min<std::uint32_t>(255, (g * 255 + a / 2) / a);
        b = std::min<std::uint32_t>(255, (b * 255 + a / 2) / a);
      }
      const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(x)) * 4;
      img.rgba[i] = static_cast<std::uint8_t>(r);
      img.rgba[i + 1] = static_cast<std::uint8_t>(g);
      img.rgba[i + 2] = static_cast<std::uint8_t>(b);
      img.rgba[i + 3] = static_cast<std::uint8_t>(a);
    }
  }
  return img;
}

}  // namespace pbd::seds
