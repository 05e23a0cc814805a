// Tests of demonstration I/O (CSV, .mat, folders) and their error messages.
#include "pbd/seds/io.hpp"
#include "pbd/seds/synthetic.hpp"

#include <gtest/gtest.h>
#include <matio.h>

#include <filesystem>
#include <fstream>

using namespace pbd::seds;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("pbd_seds_io_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string error_of(const std::string& text, const CsvOptions& o = {}) {
  try {
    parse_csv(text, "f.csv", o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Csv, ReadsDatasetLayout) {
  const std::string text =
      "demo,t,x,y,vx,vy\n"
      "1,0,1.0,2.0,0.5,0.5\n"
      "1,0.1,1.05,2.05,0.5,0.5\n"
      "1,0.2,1.1,2.1,0,0\n"
      "2,0,3,4,1,1\r\n"
      "2,0.2,3.2,4.2,1,1\n"
      "\n# comment\n"
      "2,0.4,3.4,4.4,0,0\n";
  const DemoSet s = parse_csv(text, "dir/Angle.csv");
  EXPECT_EQ(s.name, "Angle");
  ASSERT_EQ(s.demos.size(), 2u);
  EXPECT_EQ(s.dim(), 2);
  EXPECT_EQ(s.demos[1].pos(1, 2), 4.4);
  EXPECT_EQ(s.demos[1].t[1], 0.2);
  EXPECT_EQ(s.demos[0].vel(0, 1), 0.5);
  EXPECT_NE(s.demos[1].source.find("demo 1"), std::string::npos);
}

TEST(Csv, NoDemoNoTimeAnyDimension) {
  std::string text = "x1,x2,x3,x4,x5\n";
  for (int j = 0; j < 5; ++j) text += std::to_string(j) + ",1,2,3,4\n";
  CsvOptions o;
  o.rate_hz = 50.0;
  const DemoSet s = parse_csv(text, "a.csv", o);
  ASSERT_EQ(s.demos.size(), 1u);
  EXPECT_EQ(s.dim(), 5);
  EXPECT_DOUBLE_EQ(s.demos[0].t[4], 4.0 / 50.0);
  EXPECT_EQ(s.demos[0].vel.size(), 0);
  EXPECT_NE(error_of(text).find("rate"), std::string::npos);  // no t and no rate
}

TEST(Csv, WriteReadRoundTripExact) {
  for (int d : {1, 2, 3, 6}) {
    SyntheticOptions o;
    o.dim = d;
    o.noise_std = 0.01;
    o.length_jitter = 0.2;
    const DemoSet s = make_synthetic_demos(o);
    for (bool xyz : {true, false}) {
      const DemoSet r = parse_csv(format_csv(s, true, xyz), "r.csv");
      ASSERT_EQ(r.demos.size(), s.demos.size());
      for (size_t n = 0; n < s.demos.size(); ++n) {
        EXPECT_EQ(r.demos[n].pos, s.demos[n].pos);
        EXPECT_EQ(r.demos[n].vel, s.demos[n].vel);
        EXPECT_EQ(r.demos[n].t, s.demos[n].t);
      }
    }
  }
}

TEST(Csv, BadInputNamesFileRowAndDemo) {
  const std::string h = "demo,t,x,y\n";
  std::string e = error_of(h + "0,0,1,2\n0,0.1,nan,2\n0,0.2,1,2\n");
  EXPECT_NE(e.find("f.csv:3"), std::string::npos) << e;
  EXPECT_NE(e.find("non-finite"), std::string::npos) << e;
  EXPECT_NE(e.find("demo 0"), std::string::npos) << e;
  e = error_of(h + "0,0,1,2\n0,0.1,1,2\n0,0.2,1,2\n1,0,1,inf\n");
  EXPECT_NE(e.find("f.csv:5"), std::string::npos) << e;
  EXPECT_NE(e.find("demo 1"), std::string::npos) << e;
  e = error_of("");
  EXPECT_NE(e.find("empty"), std::string::npos) << e;
  e = error_of(h);
  EXPECT_NE(e.find("no data"), std::string::npos) << e;
  e = error_of(h + "0,0,1,2\n0,0.1,abc,2\n0,0.2,1,2\n");
  EXPECT_NE(e.find("f.csv:3"), std::string::npos) << e;
  EXPECT_NE(e.find("'abc'"), std::string::npos) << e;
  EXPECT_NE(e.find("column 'x'"), std::string::npos) << e;
  e = error_of(h + "0,0,1,2\n0,0.1,1,2\n0,0.2,1,2\n1,0,1,2\n1,0.1,1,2\n");
  EXPECT_NE(e.find("demo 1"), std::string::npos) << e;
  EXPECT_NE(e.find("f.csv:5"), std::string::npos) << e;
  EXPECT_NE(e.find("at least 3"), std::string::npos) << e;
  e = error_of(h + "0,0,1,2\n0,0.1,1,2\n0,0.1,1,2\n");
  EXPECT_NE(e.find("f.csv:4"), std::string::npos) << e;
  EXPECT_NE(e.find("strictly increasing"), std::string::npos) << e;
  e = error_of(h + "0,0,1,2\n0,0.1,1\n");
  EXPECT_NE(e.find("f.csv:3"), std::string::npos) << e;
  e = error_of("demo,t,x,q\n0,0,1,2\n");
  EXPECT_NE(e.find("unknown column 'q'"), std::string::npos) << e;
  e = error_of("demo,t,x,z\n0,0,1,2\n");
  EXPECT_NE(e.find("missing y"), std::string::npos) << e;
  e = error_of("demo,t,x,y,vx\n0,0,1,2,3\n");
  EXPECT_NE(e.find("velocity"), std::string::npos) << e;
  e = error_of(h + "0,0,1,2\n0,0.1,1,2\n0,0.2,1,2\n1,0,1,2\n1,0.1,1,2\n1,0.2,1,2\n0,0.3,1,2\n");
  EXPECT_NE(e.find("reappears"), std::string::npos) << e;
}

TEST(Mat, WriteReadLasaLayout) {
  const fs::path dir = temp_dir("mat");
  SyntheticOptions o;
  o.n_demos = 3;
  o.units_scale = 1000;
  o.length_jitter = 0.2;
  const DemoSet s = make_synthetic_demos(o);
  const std::string path = (dir / "Sshape.mat").string();
  write_mat(path, s);
  const DemoSet r = read_mat(path);
  EXPECT_EQ(r.name, "Sshape");
  EXPECT_EQ(r.units, "mm");
  ASSERT_EQ(r.demos.size(), 3u);
  for (size_t n = 0; n < 3; ++n) {
    EXPECT_EQ(r.demos[n].pos, s.demos[n].pos);
    EXPECT_EQ(r.demos[n].t, s.demos[n].t);
    EXPECT_EQ(r.demos[n].vel, s.demos[n].vel);
  }
  fs::remove_all(dir);
}

TEST(Mat, HandWrittenFileWithDtOnlyAndErrors) {
  const fs::path dir = temp_dir("mat2");
  const std::string path = (dir / "x.mat").string();
  // a cell of 2 structs {pos, dt}; the second has a NaN
  {
    mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
    ASSERT_NE(mat, nullptr);
    size_t cd[2] = {1, 2};
    matvar_t* cell = Mat_VarCreate("demos", MAT_C_CELL, MAT_T_CELL, 2, cd, nullptr, 0);
    const char* names[3] = {"pos", "dt", nullptr};
    for (int i = 0; i < 2; ++i) {
      size_t sd[2] = {1, 1};
      matvar_t* st = Mat_VarCreateStruct2(nullptr, 2, sd, names);
      double pos[8] = {0, 0, 1, 1, 2, 2, 3, 3};
      if (i == 1) pos[5] = std::nan("");
      double dt = 0.5;
      size_t pd[2] = {2, 4}, dd[2] = {1, 1};
      Mat_VarSetStructFieldByName(st, "pos", 0, Mat_VarCreate("pos", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, pd, pos, 0));
      Mat_VarSetStructFieldByName(st, "dt", 0, Mat_VarCreate("dt", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dd, &dt, 0));
      Mat_VarSetCell(cell, i, st);
    }
    Mat_VarWrite(mat, cell, MAT_COMPRESSION_NONE);
    Mat_VarFree(cell);
    Mat_Close(mat);
  }
  try {
    read_mat(path);
    FAIL();
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("x.mat"), std::string::npos) << m;
    EXPECT_NE(m.find("demo 1"), std::string::npos) << m;
    EXPECT_NE(m.find("sample 3"), std::string::npos) << m;
  }
  // not a mat file
  const std::string bad = (dir / "bad.mat").string();
  std::ofstream(bad) << "hello";
  EXPECT_THROW(read_mat(bad), Error);
  EXPECT_THROW(read_mat((dir / "missing.mat").string()), Error);
  fs::remove_all(dir);
}

TEST(Folder, MergesSortedAndChecksDimensions) {
  const fs::path dir = temp_dir("folder");
  SyntheticOptions o;
  o.n_demos = 2;
  write_csv((dir / "b.csv").string(), make_synthetic_demos(o));
  o.seed = 5;
  write_mat((dir / "a.mat").string(), make_synthetic_demos(o));
  std::ofstream(dir / "notes.txt") << "ignored";
  const DemoSet s = read_folder(dir.string());
  ASSERT_EQ(s.demos.size(), 4u);
  EXPECT_NE(s.demos[0].source.find("a.mat"), std::string::npos);
  EXPECT_NE(s.demos[3].source.find("b.csv"), std::string::npos);
  EXPECT_EQ(read_demos(dir.string()).demos.size(), 4u);
  o.dim = 3;
  write_csv((dir / "c.csv").string(), make_synthetic_demos(o));
  try {
    read_folder(dir.string());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("c.csv"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_folder((dir / "nope").string()), Error);
  EXPECT_THROW(read_demos((dir / "notes.txt").string()), Error);
  fs::remove_all(dir);
}
