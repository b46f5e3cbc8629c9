// The size table of docs/presets.md ("Sizes of each engine") is true to the
// code: for every configuration row, the model, input, output and stream-state
// bytes and the packed-weight floats equal the sizeof (or constant) they name,
// and every configuration the table must list is there.
#include <gtest/gtest.h>

#include <cstddef>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/stream_state.h"

namespace sharp {
namespace {

using CustomSmallModel = CustomModel<Av2Model, 64, 4, 4, 2, 2, 1, 1>;
using CustomSmallDefault = EngineConfig<CustomSmallModel, Capacity<64, 256>>;

template <class Cfg>
std::vector<size_t> Sizes() {
  return {sizeof(SharpModel<Cfg>), sizeof(ModelInput<Cfg>), sizeof(ModelOutput<Cfg>), sizeof(StreamState<Cfg>),
          SharpModel<Cfg>::kPackedWeightFloats};
}

// Row key (the first cell, backticks removed up to the first space) -> sizes.
std::map<std::string, std::vector<size_t>> Expected() {
  return {{"Av2Default", Sizes<Av2Default>()},
          {"Av1Default", Sizes<Av1Default>()},
          {"NuscenesDefault", Sizes<NuscenesDefault>()},
          {"custom", Sizes<CustomSmallDefault>()}};
}

// "9,529,152 B" / "4,644,096 floats" -> 9529152.
size_t Number(const std::string& cell) {
  size_t v = 0;
  for (char ch : cell) {
    if (ch >= '0' && ch <= '9') v = v * 10 + static_cast<size_t>(ch - '0');
    if (ch == ' ') break;
  }
  return v;
}

TEST(PresetSizes, DocumentedSizesAreTheSizeofs) {
  std::ifstream f(std::string(SHARP_SOURCE_DIR) + "/docs/presets.md");
  ASSERT_TRUE(f.good());
  std::map<std::string, std::vector<size_t>> expected = Expected();
  std::string line;
  bool in = false;
  int rows = 0;
  while (std::getline(f, line)) {
    if (line.rfind("| configuration | `sizeof(SharpModel<Cfg>)`", 0) == 0) {
      in = true;
      continue;
    }
    if (!in || line.rfind("|---", 0) == 0) continue;
    if (line.rfind("|", 0) != 0) break;
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    std::string cell;
    while (std::getline(ss, cell, '|')) cells.push_back(cell.substr(cell.find_first_not_of(' ')));
    ASSERT_EQ(cells.size(), 5u + 1u) << line;
    std::string key = cells[0];
    if (key[0] == '`') key = key.substr(1, key.find('`', 1) - 1);
    key = key.substr(0, key.find(' '));
    const auto it = expected.find(key);
    ASSERT_NE(it, expected.end()) << "row for an unknown configuration: " << line;
    for (size_t i = 0; i < 5; ++i) EXPECT_EQ(Number(cells[i + 1]), it->second[i]) << "column " << i + 1 << ": " << line;
    expected.erase(it);
    ++rows;
  }
  EXPECT_EQ(rows, 4) << "the table lost rows";
  for (const auto& e : expected) ADD_FAILURE() << "no row for " << e.first;
}

}  // namespace
}  // namespace sharp
