// Configurations that cannot work must not compile, with a message that says
// why (sharp/engine_config.h). Compiled by ctest (tests/CMakeLists.txt,
// preset_compile_fail_*) with one SHARP_BAD_* defined; each test passes only
// when the compiler prints the expected static_assert message.
#include "sharp/engine_config.h"

namespace {
#if defined(SHARP_BAD_HEADS)
using Bad = sharp::CustomModel<sharp::Av2Model, 64, 5, 4>;  // 5 heads do not divide D = 64
#elif defined(SHARP_BAD_DEPTH)
using Bad = sharp::CustomModel<sharp::Av2Model, 64, 4, 4, 5>;  // deeper than the generated layout
#elif defined(SHARP_BAD_OFFSET)
struct Bad : sharp::Av1Model {  // T_f 20 leaves no endpoint 29
  static constexpr sharp::Preset kPreset = sharp::Preset::kCustom;
  static constexpr int kFutureSteps = 20;
};
#else
using Bad = sharp::Av2Model;  // compiles: the check of the check
#endif
using Cfg = sharp::EngineConfig<Bad, sharp::Capacity<8, 16>>;
}  // namespace

int main() { return Cfg::kModel.embed_dim > 0 ? 0 : 1; }
