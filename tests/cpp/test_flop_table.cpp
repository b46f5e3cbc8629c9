// The FLOP totals table of docs/performance.md is the FLOP model's output
// (tests/bench/flop_model.h, itself checked against the engine's GEMM calls
// by ctest bench_flop_model): every row with one GFLOP figure is recomputed
// here and must print the same to three decimals, so the page cannot go
// stale. Rows whose figure is a range (scene-dependent target sets) are
// skipped; at least three rows must be checked.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../bench/flop_model.h"

namespace {

std::vector<std::string> Cells(const std::string& row) {
  std::vector<std::string> out;
  std::stringstream ss(row);
  std::string cell;
  std::getline(ss, cell, '|');  // before the first bar
  while (std::getline(ss, cell, '|')) {
    const size_t b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return out;
}

// The table's rows: step | agents / lanes | target sets | GFLOP.
std::vector<std::string> TableRows() {
  std::ifstream f(std::string(SHARP_SOURCE_DIR) + "/docs/performance.md");
  std::vector<std::string> rows;
  std::string line;
  bool in = false;
  while (std::getline(f, line)) {
    if (line.find("<!-- flop-totals") != std::string::npos) {
      in = true;
    } else if (in && line.rfind("|", 0) == 0) {
      if (line.find("---") == std::string::npos && line.find("GFLOP") == std::string::npos) rows.push_back(line);
    } else if (in && !rows.empty()) {
      break;
    }
  }
  return rows;
}

TEST(FlopTable, DocumentedTotalsAreTheFlopModels) {
  const std::vector<std::string> rows = TableRows();
  ASSERT_FALSE(rows.empty()) << "no <!-- flop-totals --> table in docs/performance.md";
  int checked = 0;
  for (const std::string& row : rows) {
    const std::vector<std::string> c = Cells(row);
    ASSERT_GE(c.size(), 4u) << row;
    int agents = 0, lanes = 0, sets = 0;
    ASSERT_EQ(std::sscanf(c[1].c_str(), "%d / %d", &agents, &lanes), 2) << row;
    if (c[3].find('-') != std::string::npos) continue;  // a range: depends on the scene
    sharp::bench::StepCounts s;
    s.agents = agents;
    s.lanes = lanes;
    if (c[0].rfind("first", 0) != 0) {
      // A streaming row with one figure: the same scene in memory, every set of `sets` tokens.
      ASSERT_EQ(std::sscanf(c[2].c_str(), "%d", &sets), 1) << row;
      s.has_previous = true;
      s.memory_agents = agents;
      s.memory_lanes = lanes;
      for (int& k : s.target_count) k = sets;
    }
    char expect[32];
    std::snprintf(expect, sizeof expect, "%.3f", sharp::bench::CountStepFlops(s).total() / 1e9);
    EXPECT_EQ(c[3], expect) << row;
    ++checked;
  }
  EXPECT_GE(checked, 3) << "the table lost its deterministic rows";
}

}  // namespace
