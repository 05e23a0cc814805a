// pbd::seds — reading and writing demonstrations: CSV, LASA-style MATLAB .mat (libmatio), folders.
//
// CSV format (comma-separated, one sample per row; blank lines and lines starting with '#' are ignored):
//   * a header row is required; names are case-insensitive and trimmed;
//   * `demo` (optional): demonstration id (any number/label); a new demo starts when the value changes, and an
//     id may not reappear later. Without it the file holds one demo;
//   * `t` or `time` (optional): time stamps [s], strictly increasing within a demo. Without it, the times are
//     j / CsvOptions::rate_hz;
//   * positions (required): `x1..xd` (any d from 1 to 7, consecutive from 1), or `x`, `y`[, `z`];
//   * velocities (optional): `v1..vd` or `vx`, `vy`[, `vz`], one per position column → Demo::vel.
//   Example (the datasets in /work/shared/data/*/csv): `demo,t,x,y,vx,vy`.
// LASA .mat (MATLAB v5): a 1×N cell `demos`, each element a struct with `pos` (d×N double), `t` (1×N),
// optional `vel` (d×N), `acc` (d×N) and `dt` (scalar, used when `t` is absent).
//
// Every malformed input throws pbd::seds::Error whose message names the file, the 1-based line (CSV) and the
// 0-based demo index: NaN/Inf, empty file, non-numeric cell, wrong column count, a demo with fewer than
// 3 samples, demos of different dimensions, non-increasing time.
#pragma once

#include "pbd/seds/types.hpp"

#include <string>

namespace pbd::seds {

/// Options of the CSV reader.
struct CsvOptions {
  double rate_hz = 0.0;      ///< sampling rate used when there is no `t` column [Hz]; 0 = such files are an error
  int min_points = 3;        ///< fewest samples a demo may have, ≥ 2
};

/// Reads one CSV file (one or many demos). The DemoSet is named after the file stem; units "m" unless set later.
DemoSet read_csv(const std::string& path, const CsvOptions& options = {});
/// Parses CSV text; `source` names it in errors (e.g. the file path).
DemoSet parse_csv(const std::string& text, const std::string& source, const CsvOptions& options = {});

/// Writes `demo,t,x1..xd[,v1..vd]` (or `demo,t,x,y[,z],vx,..` when d ≤ 3 and xyz_names) with
/// max_digits10 precision, so reading it back gives the same doubles. Velocities are written when every demo
/// has them and with_velocity is set. Throws Error if the file cannot be written.
void write_csv(const std::string& path, const DemoSet& demos, bool with_velocity = true, bool xyz_names = true);
/// Same, to a string.
std::string format_csv(const DemoSet& demos, bool with_velocity = true, bool xyz_names = true);

/// Reads a LASA-layout .mat file (see above). Named after the file stem; units "mm" (the LASA convention).
DemoSet read_mat(const std::string& path);
/// Writes the LASA layout (pos, t, vel, acc, dt); vel by forward difference (last column 0) when a demo has none,
/// acc the forward difference of vel, dt the mean step. MATLAB v5 format, uncompressed.
void write_mat(const std::string& path, const DemoSet& demos);

/// Reads every .csv and .mat file of a folder (sorted by name) into ONE DemoSet; named after the folder.
/// Throws Error if it holds no such file or their dimensions differ (naming the file).
DemoSet read_folder(const std::string& dir, const CsvOptions& options = {});

/// Reads a file (.csv or .mat by extension, case-insensitive) or a folder.
DemoSet read_demos(const std::string& path, const CsvOptions& options = {});

/// Appends the demos of `more` to `into` (dimension checked; Error names `more`'s first demo source).
void append_demos(DemoSet& into, const DemoSet& more);

}  // namespace pbd::seds
