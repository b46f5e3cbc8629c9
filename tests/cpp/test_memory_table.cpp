// The memory table of docs/integration.md is true to the code: every row's
// byte count equals the sizeof (or the constant) it names, every object the
// table must list is there, and its MiB column is the bytes / 2^20 rounded to
// one decimal. Also: a default SceneInput is all zero bytes, so a static one
// is zero-initialised (.bss), not a copy in the program image (.data).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/model/weights.h"
#include "sharp/scene/preprocess.h"
#include "sharp/scene/scene_input.h"

namespace sharp {
namespace {

using Default = engine::WorldEngine<Av2Default>;
using Slots8 = engine::WorldEngine<Av2EngineConfig<64, 256, true, 8>>;
using Small4 = engine::WorldEngine<Av2EngineConfig<32, 128, true, 4>>;
using Ma = engine::MultiAgentWorldEngine<Av2MaDefault>;

// Row name in the table (the text between the first backticks) -> bytes.
std::map<std::string, size_t> Expected() {
  return {
      {"WorldEngine<Av2Default>", sizeof(Default)},
      {"WorldEngine<Av2Default>::Model", sizeof(Default::Model)},
      {"WorldEngine<Av2Default>::State", sizeof(Default::State)},
      {"ModelInput<Av2Default>", sizeof(ModelInput<Av2Default>)},
      {"ModelOutput<Av2Default>", sizeof(ModelOutput<Av2Default>)},
      {"SharpModel<Av2Default>::kArenaFloats x 4", SharpModel<Av2Default>::kArenaFloats * sizeof(float)},
      {"ops::GemmScratch", sizeof(ops::GemmScratch)},
      {"PanelBuffer<WorldEngine<Av2Default>>", sizeof(model::PanelBuffer<Default>)},
      {"WorldStepResult<Av2Default>", sizeof(engine::WorldStepResult<Av2Default>)},
      {"WorldStepResult<Av2Default, 8>", sizeof(engine::WorldStepResult<Av2Default, 8>)},
      {"WorldStepResult<Av2Default, 1>", sizeof(engine::WorldStepResult<Av2Default, 1>)},
      {"WorldTargetResult<Av2Default>", sizeof(engine::WorldTargetResult<Av2Default>)},
      {"scene::SceneInput", sizeof(scene::SceneInput)},
      {"scene::PreparedScene", sizeof(scene::PreparedScene)},
      {"scene::PreprocessScratch", sizeof(scene::PreprocessScratch)},
      {"WorldEngine<Av2WorldDefault>", sizeof(engine::WorldEngine<Av2WorldDefault>)},
      {"WorldStepResult<Av2WorldDefault, 16>", sizeof(engine::WorldStepResult<Av2WorldDefault, 16>)},
      {"WorldEngine<Av2EngineConfig<64, 256, true, 8>>", sizeof(Slots8)},
      {"WorldEngine<Av2EngineConfig<32, 128, true, 4>>", sizeof(Small4)},
      {"WorldStepResult<Av2EngineConfig<32, 128, true, 4>, 4>",
       sizeof(engine::WorldStepResult<Av2EngineConfig<32, 128, true, 4>, 4>)},
      {"PanelBuffer<WorldEngine<Av2EngineConfig<32, 128, true, 4>>>", sizeof(model::PanelBuffer<Small4>)},
      {"MultiAgentWorldEngine<Av2MaDefault>", sizeof(Ma)},
      {"MultiAgentWorldEngine<Av2MaDefault>::Model", sizeof(Ma::Model)},
      {"MultiAgentStepResult<Av2MaDefault>", sizeof(engine::MultiAgentStepResult<Av2MaDefault>)},
      {"PanelBuffer<MultiAgentWorldEngine<Av2MaDefault>>", sizeof(model::PanelBuffer<Ma>)},
  };
}

std::string Mib(size_t bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return b;
}

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, e - a + 1);
}

TEST(MemoryTable, DocumentedSizesAreTheSizeofs) {
  const std::string path = std::string(SHARP_SOURCE_DIR) + "/docs/integration.md";
  std::ifstream f(path);
  ASSERT_TRUE(f.good()) << path;
  const std::map<std::string, size_t> want = Expected();
  std::map<std::string, size_t> rows;
  std::string line;
  bool in_table = false;
  std::ostringstream fix;  // the rows as they should read, printed on failure
  while (std::getline(f, line)) {
    if (line.find("<!-- memory-table") != std::string::npos) {
      in_table = true;
      continue;
    }
    if (!in_table) continue;
    if (line.empty()) {
      if (!rows.empty()) break;
      continue;
    }
    if (line.rfind("| `", 0) != 0) continue;  // header and rule rows
    // | `name` (capacity words) | bytes | MiB | what |
    std::istringstream cells(line.substr(1));
    std::string c0, c1, c2;
    std::getline(cells, c0, '|');
    std::getline(cells, c1, '|');
    std::getline(cells, c2, '|');
    const size_t a = c0.find('`'), b = c0.find('`', a + 1);
    ASSERT_NE(b, std::string::npos) << line;
    const std::string name = c0.substr(a + 1, b - a - 1);
    std::string digits;
    for (char ch : Trim(c1)) {
      if (ch != ',') digits += ch;
    }
    ASSERT_FALSE(digits.empty()) << line;
    const size_t bytes = std::stoull(digits);
    EXPECT_EQ(rows.count(name), 0u) << "twice: " << name;
    rows[name] = bytes;
    auto it = want.find(name);
    if (it == want.end()) {
      ADD_FAILURE() << "the table lists an object the test does not know: " << name;
      continue;
    }
    EXPECT_EQ(bytes, it->second) << name;
    EXPECT_EQ(Trim(c2), Mib(it->second)) << name;
  }
  for (const auto& [name, bytes] : want) {
    EXPECT_EQ(rows.count(name), 1u) << "missing from the table: " << name;
    fix << "| `" << name << "` | " << bytes << " | " << Mib(bytes) << " |\n";
  }
  if (HasFailure()) std::printf("sizes:\n%s", fix.str().c_str());
}

TEST(MemoryTable, DefaultSceneInputIsAllZeroBytes) {
  auto s = std::make_unique<scene::SceneInput>();
  const auto* p = reinterpret_cast<const unsigned char*>(s.get());
  size_t nonzero = 0;
  for (size_t i = 0; i < sizeof(scene::SceneInput); ++i) nonzero += p[i] != 0;
  EXPECT_EQ(nonzero, 0u);
}

// Packing moved out of the engine object: it holds no copy of the weights.
TEST(MemoryTable, EngineHoldsNoPackedWeights) {
  EXPECT_LT(sizeof(Default), sizeof(model::PanelBuffer<Default>));
  EXPECT_LT(sizeof(Default::Model), 12u << 20);
}

}  // namespace
}  // namespace sharp
