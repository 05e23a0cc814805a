// Demonstration I/O: CSV, LASA .mat, folders. See io.hpp.
#include "pbd/seds/io.hpp"

#include <matio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

namespace fs = std::filesystem;

namespace pbd::seds {
namespace {

std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(trim(cur));
  return out;
}

std::string stem(const std::string& path) { return fs::path(path).stem().string(); }

[[noreturn]] void csv_error(const std::string& src, int line, const std::string& msg) {
  std::ostringstream os;
  os << src;
  if (line > 0) os << ":" << line;
  os << ": " << msg;
  throw Error(os.str());
}

// Parses an index suffix: "x12" with prefix "x" → 12; -1 if not of that form.
int indexed(const std::string& name, const std::string& prefix) {
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return -1;
  int v = 0;
  for (size_t i = prefix.size(); i < name.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(name[i]))) return -1;
    v = v * 10 + (name[i] - '0');
    if (v > 1000) return -1;
  }
  return v;
}

struct Pending {
  std::string id;
  int first_line = 0;
  std::vector<double> t;
  std::vector<int> lines;
  std::vector<double> pos, vel;  // row-major samples
};

}  // namespace

DemoSet parse_csv(const std::string& text, const std::string& src, const CsvOptions& o) {
  if (o.min_points < 2) throw Error(src + ": CsvOptions::min_points must be >= 2");
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  std::vector<std::string> header;
  int header_line = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string tl = trim(line);
    if (tl.empty() || tl[0] == '#') continue;
    header = split(tl);
    header_line = lineno;
    break;
  }
  if (header.empty()) csv_error(src, 0, "empty file (a header row such as 'demo,t,x,y' is required)");
  // Map columns.
  int c_demo = -1, c_t = -1;
  std::map<int, int> posc, velc;  // index (1-based) → column
  const std::map<std::string, int> xyz = {{"x", 1}, {"y", 2}, {"z", 3}};
  const std::map<std::string, int> vxyz = {{"vx", 1}, {"vy", 2}, {"vz", 3}};
  bool named = false, numbered = false;
  for (size_t c = 0; c < header.size(); ++c) {
    const std::string h = lower(header[c]);
    int idx;
    auto dup = [&](std::map<int, int>& m, int i) {
      if (m.count(i)) csv_error(src, header_line, "column '" + header[c] + "' appears twice");
      m[i] = static_cast<int>(c);
    };
    if (h == "demo") {
      if (c_demo >= 0) csv_error(src, header_line, "column 'demo' appears twice");
      c_demo = static_cast<int>(c);
    } else if (h == "t" || h == "time") {
      if (c_t >= 0) csv_error(src, header_line, "column 't' appears twice");
      c_t = static_cast<int>(c);
    } else if (xyz.count(h)) {
      named = true;
      dup(posc, xyz.at(h));
    } else if (vxyz.count(h)) {
      named = true;
      dup(velc, vxyz.at(h));
    } else if ((idx = indexed(h, "x")) >= 1) {
      numbered = true;
      dup(posc, idx);
    } else if ((idx = indexed(h, "v")) >= 1) {
      numbered = true;
      dup(velc, idx);
    } else {
      csv_error(src, header_line,
                "unknown column '" + header[c] + "' (expected demo, t, x1..xd or x,y,z, v1..vd or vx,vy,vz)");
    }
  }
  if (named && numbered) csv_error(src, header_line, "mixes x,y,z and x1..xd column names");
  const int d = static_cast<int>(posc.size());
  if (d == 0) csv_error(src, header_line, "no position columns (x1..xd or x,y[,z]) in the header");
  if (d > 7) csv_error(src, header_line, "dimension " + std::to_string(d) + " exceeds the limit 7");
  for (int i = 1; i <= d; ++i)
    if (!posc.count(i))
      csv_error(src, header_line, "position columns must be consecutive from 1; missing " +
                                      (named ? std::string(1, "xyz"[i - 1]) : "x" + std::to_string(i)));
  if (!velc.empty()) {
    if (static_cast<int>(velc.size()) != d)
      csv_error(src, header_line, "has " + std::to_string(velc.size()) + " velocity columns for " +
                                      std::to_string(d) + " position columns");
    for (int i = 1; i <= d; ++i)
      if (!velc.count(i)) csv_error(src, header_line, "velocity columns do not match the position columns");
  }
  if (c_t < 0 && !(o.rate_hz > 0))
    csv_error(src, header_line, "no 't' column and no sampling rate given (CsvOptions::rate_hz)");

  std::vector<Pending> demos;
  std::vector<std::string> seen;
  const size_t ncol = header.size();
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string tl = trim(line);
    if (tl.empty() || tl[0] == '#') continue;
    const std::vector<std::string> cells = split(tl);
    if (cells.size() != ncol)
      csv_error(src, lineno, "has " + std::to_string(cells.size()) + " cells, the header has " + std::to_string(ncol));
    const std::string id = c_demo >= 0 ? cells[c_demo] : std::string("0");
    if (demos.empty() || demos.back().id != id) {
      if (std::find(seen.begin(), seen.end(), id) != seen.end())
        csv_error(src, lineno, "demo '" + id + "' reappears after other demos (rows of a demo must be contiguous)");
      seen.push_back(id);
      Pending p;
      p.id = id;
      p.first_line = lineno;
      demos.push_back(std::move(p));
    }
    Pending& p = demos.back();
    const int di = static_cast<int>(demos.size()) - 1;
    auto num = [&](int c) {
      const std::string& s = cells[c];
      if (s.empty()) csv_error(src, lineno, "demo " + std::to_string(di) + ": empty cell in column '" + header[c] + "'");
      char* end = nullptr;
      const double v = std::strtod(s.c_str(), &end);
      if (end == s.c_str() || *end != '\0')
        csv_error(src, lineno, "demo " + std::to_string(di) + ": '" + s + "' in column '" + header[c] + "' is not a number");
      if (!std::isfinite(v))
        csv_error(src, lineno, "demo " + std::to_string(di) + ": non-finite value '" + s + "' in column '" + header[c] + "'");
      return v;
    };
    const double t = c_t >= 0 ? num(c_t) : static_cast<double>(p.t.size()) / o.rate_hz;
    if (!p.t.empty() && !(t > p.t.back())) {
      std::ostringstream os;
      os << "demo " << di << ": time " << t << " is not after the previous sample's " << p.t.back()
         << " (time must be strictly increasing)";
      csv_error(src, lineno, os.str());
    }
    p.t.push_back(t);
    p.lines.push_back(lineno);
    for (int i = 1; i <= d; ++i) p.pos.push_back(num(posc[i]));
    for (int i = 1; i <= d && !velc.empty(); ++i) p.vel.push_back(num(velc[i]));
  }
  if (demos.empty()) csv_error(src, header_line, "no data rows after the header");
  DemoSet set;
  set.name = stem(src);
  for (size_t n = 0; n < demos.size(); ++n) {
    Pending& p = demos[n];
    const int N = static_cast<int>(p.t.size());
    if (N < o.min_points)
      csv_error(src, p.first_line, "demo " + std::to_string(n) + " ('" + p.id + "') has " + std::to_string(N) +
                                       " samples, at least " + std::to_string(o.min_points) + " are needed");
    Demo dm;
    dm.t = p.t;
    dm.pos = Eigen::Map<Eigen::MatrixXd>(p.pos.data(), d, N);
    if (!p.vel.empty()) dm.vel = Eigen::Map<Eigen::MatrixXd>(p.vel.data(), d, N);
    dm.source = src + " demo " + std::to_string(n) + (c_demo >= 0 ? " (id " + p.id + ")" : "");
    set.demos.push_back(std::move(dm));
  }
  return set;
}

DemoSet read_csv(const std::string& path, const CsvOptions& o) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open the file");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_csv(ss.str(), path, o);
}

std::string format_csv(const DemoSet& s, bool with_velocity, bool xyz_names) {
  const int d = s.dim();
  bool vel = with_velocity && !s.demos.empty();
  for (const Demo& dm : s.demos) vel = vel && dm.vel.rows() == d && dm.vel.cols() == dm.pos.cols();
  const bool xyz = xyz_names && d <= 3;
  std::ostringstream os;
  os.precision(std::numeric_limits<double>::max_digits10);
  os << "demo,t";
  for (int i = 0; i < d; ++i) os << ',' << (xyz ? std::string(1, "xyz"[i]) : "x" + std::to_string(i + 1));
  if (vel)
    for (int i = 0; i < d; ++i) os << ',' << (xyz ? "v" + std::string(1, "xyz"[i]) : "v" + std::to_string(i + 1));
  os << '\n';
  for (size_t n = 0; n < s.demos.size(); ++n) {
    const Demo& dm = s.demos[n];
    if (dm.pos.rows() != d) throw Error("write_csv: " + dm.source + " has a different dimension");
    if (static_cast<Eigen::Index>(dm.t.size()) != dm.pos.cols()) throw Error("write_csv: " + dm.source + ": t and pos sizes differ");
    for (Eigen::Index j = 0; j < dm.pos.cols(); ++j) {
      os << n << ',' << dm.t[j];
      for (int i = 0; i < d; ++i) os << ',' << dm.pos(i, j);
      if (vel)
        for (int i = 0; i < d; ++i) os << ',' << dm.vel(i, j);
      os << '\n';
    }
  }
  return os.str();
}

void write_csv(const std::string& path, const DemoSet& s, bool with_velocity, bool xyz_names) {
  const std::string text = format_csv(s, with_velocity, xyz_names);
  std::ofstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot write the file");
  f << text;
  if (!f) throw Error(path + ": write failed");
}

// ---------------------------------------------------------------------------------------------------- .mat

namespace {

struct MatCloser {
  void operator()(mat_t* m) const { if (m) Mat_Close(m); }
};
struct VarFree {
  void operator()(matvar_t* v) const { if (v) Mat_VarFree(v); }
};

// A double matrix field of a struct; null if absent. Throws on a non-double or non-real field.
matvar_t* field(matvar_t* st, const char* name, const std::string& where) {
  matvar_t* f = Mat_VarGetStructFieldByName(st, name, 0);
  if (!f) return nullptr;
  if (f->class_type != MAT_C_DOUBLE || f->isComplex || f->rank != 2 || !f->data)
    throw Error(where + ": field '" + name + "' must be a real double matrix");
  return f;
}

}  // namespace

DemoSet read_mat(const std::string& path) {
  std::unique_ptr<mat_t, MatCloser> mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat) throw Error(path + ": cannot open as a MATLAB .mat file");
  std::unique_ptr<matvar_t, VarFree> cell(Mat_VarRead(mat.get(), "demos"));
  if (!cell) throw Error(path + ": no variable 'demos' (expected a 1×N cell of structs with pos, t, vel)");
  if (cell->class_type != MAT_C_CELL) throw Error(path + ": variable 'demos' is not a cell array");
  size_t n = 1;
  for (int r = 0; r < cell->rank; ++r) n *= cell->dims[r];
  if (n == 0) throw Error(path + ": 'demos' is empty");
  DemoSet set;
  set.name = stem(path);
  set.units = "mm";
  for (size_t i = 0; i < n; ++i) {
    const std::string where = path + ": demo " + std::to_string(i);
    matvar_t* st = Mat_VarGetCell(cell.get(), static_cast<int>(i));
    if (!st || st->class_type != MAT_C_STRUCT) throw Error(where + ": element of 'demos' is not a struct");
    matvar_t* pos = field(st, "pos", where);
    if (!pos) throw Error(where + ": no field 'pos'");
    const int d = static_cast<int>(pos->dims[0]);
    const int N = static_cast<int>(pos->dims[1]);
    if (d < 1 || d > 7) throw Error(where + ": 'pos' has " + std::to_string(d) + " rows (dimension 1..7)");
    if (N < 3) throw Error(where + ": 'pos' has " + std::to_string(N) + " samples, at least 3 are needed");
    Demo dm;
    dm.pos = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(pos->data), d, N);
    if (!dm.pos.allFinite()) {
      for (int j = 0; j < N; ++j)
        if (!dm.pos.col(j).allFinite())
          throw Error(where + ": non-finite value in 'pos' at sample " + std::to_string(j + 1));
    }
    matvar_t* t = field(st, "t", where);
    if (t) {
      if (t->dims[0] * t->dims[1] != static_cast<size_t>(N))
        throw Error(where + ": 't' has " + std::to_string(t->dims[0] * t->dims[1]) + " entries, 'pos' has " + std::to_string(N) + " samples");
      const double* td = static_cast<const double*>(t->data);
      dm.t.assign(td, td + N);
    } else {
      matvar_t* dt = field(st, "dt", where);
      if (!dt) throw Error(where + ": neither 't' nor 'dt'");
      const double step = *static_cast<const double*>(dt->data);
      if (!(step > 0) || !std::isfinite(step)) throw Error(where + ": 'dt' must be positive");
      for (int j = 0; j < N; ++j) dm.t.push_back(j * step);
    }
    for (int j = 0; j < N; ++j) {
      if (!std::isfinite(dm.t[j])) throw Error(where + ": non-finite time at sample " + std::to_string(j + 1));
      if (j > 0 && !(dm.t[j] > dm.t[j - 1]))
        throw Error(where + ": time is not strictly increasing at sample " + std::to_string(j + 1));
    }
    matvar_t* vel = field(st, "vel", where);
    if (vel) {
      if (static_cast<int>(vel->dims[0]) != d || static_cast<int>(vel->dims[1]) != N)
        throw Error(where + ": 'vel' is not " + std::to_string(d) + "×" + std::to_string(N));
      dm.vel = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(vel->data), d, N);
      if (!dm.vel.allFinite()) throw Error(where + ": non-finite value in 'vel'");
    }
    if (!set.demos.empty() && set.dim() != d)
      throw Error(where + ": dimension " + std::to_string(d) + " differs from demo 0's " + std::to_string(set.dim()));
    dm.source = path + " demo " + std::to_string(i);
    set.demos.push_back(std::move(dm));
  }
  return set;
}

void write_mat(const std::string& path, const DemoSet& s) {
  std::unique_ptr<mat_t, MatCloser> mat(Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5));
  if (!mat) throw Error(path + ": cannot create the .mat file");
  size_t cdims[2] = {1, s.demos.size()};
  std::unique_ptr<matvar_t, VarFree> cell(Mat_VarCreate("demos", MAT_C_CELL, MAT_T_CELL, 2, cdims, nullptr, 0));
  const char* names[6] = {"pos", "t", "vel", "acc", "dt", nullptr};  // NULL-terminated
  auto dbl = [](const char* name, const Eigen::MatrixXd& m) {
    size_t dims[2] = {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())};
    Eigen::MatrixXd copy = m;  // matio copies the data (flag 0)
    return Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, copy.data(), 0);
  };
  for (size_t i = 0; i < s.demos.size(); ++i) {
    const Demo& dm = s.demos[i];
    const Eigen::Index N = dm.pos.cols(), d = dm.pos.rows();
    if (static_cast<Eigen::Index>(dm.t.size()) != N || N < 2) throw Error("write_mat: " + dm.source + ": bad sizes");
    Eigen::MatrixXd t = Eigen::Map<const Eigen::MatrixXd>(dm.t.data(), 1, N);
    Eigen::MatrixXd vel = dm.vel;
    if (vel.rows() != d || vel.cols() != N) {
      vel = Eigen::MatrixXd::Zero(d, N);
      for (Eigen::Index j = 0; j + 1 < N; ++j) vel.col(j) = (dm.pos.col(j + 1) - dm.pos.col(j)) / (dm.t[j + 1] - dm.t[j]);
    }
    Eigen::MatrixXd acc = Eigen::MatrixXd::Zero(d, N);
    for (Eigen::Index j = 0; j + 1 < N; ++j) acc.col(j) = (vel.col(j + 1) - vel.col(j)) / (dm.t[j + 1] - dm.t[j]);
    Eigen::MatrixXd dt(1, 1);
    dt(0, 0) = (dm.t.back() - dm.t.front()) / static_cast<double>(N - 1);
    size_t sdims[2] = {1, 1};
    matvar_t* st = Mat_VarCreateStruct2(nullptr, 2, sdims, names);
    if (!st) throw Error(path + ": cannot create a struct");
    Mat_VarSetStructFieldByName(st, "pos", 0, dbl("pos", dm.pos));
    Mat_VarSetStructFieldByName(st, "t", 0, dbl("t", t));
    Mat_VarSetStructFieldByName(st, "vel", 0, dbl("vel", vel));
    Mat_VarSetStructFieldByName(st, "acc", 0, dbl("acc", acc));
    Mat_VarSetStructFieldByName(st, "dt", 0, dbl("dt", dt));
    Mat_VarSetCell(cell.get(), static_cast<int>(i), st);
  }
  if (Mat_VarWrite(mat.get(), cell.get(), MAT_COMPRESSION_NONE) != 0) throw Error(path + ": writing 'demos' failed");
}

// ---------------------------------------------------------------------------------------------------- folders

void append_demos(DemoSet& into, const DemoSet& more) {
  if (more.demos.empty()) return;
  if (!into.demos.empty() && more.dim() != into.dim())
    throw Error(more.demos.front().source + ": dimension " + std::to_string(more.dim()) +
                " differs from the other demos' " + std::to_string(into.dim()));
  if (into.demos.empty()) {
    into.units = more.units;
    into.frame = more.frame;
  }
  into.demos.insert(into.demos.end(), more.demos.begin(), more.demos.end());
}

DemoSet read_demos(const std::string& path, const CsvOptions& o) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return read_folder(path, o);
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext == ".csv") return read_csv(path, o);
  if (ext == ".mat") return read_mat(path);
  throw Error(path + ": unknown demonstration file type '" + ext + "' (expected .csv, .mat or a folder)");
}

DemoSet read_folder(const std::string& dir, const CsvOptions& o) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir + ": not a folder");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    const std::string ext = lower(e.path().extension().string());
    if (ext == ".csv" || ext == ".mat") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw Error(dir + ": no .csv or .mat files");
  DemoSet set;
  set.name = fs::path(dir).filename().string();
  if (set.name.empty()) set.name = fs::path(dir).parent_path().filename().string();
  for (const std::string& f : files) append_demos(set, read_demos(f, o));
  return set;
}

}  // namespace pbd::seds
