#include "engines.h"
#include "run_engine.h"
#include "sharp/engine_config.h"

namespace sharp::wcet {

int RunWorldAv1(Environment& env, Measurement* m) {
  using Cfg = Av1EngineConfig<64, 256, true, 16>;
  return RunEngine<Cfg, engine::WorldEngine<Cfg>, engine::WorldStepResult<Cfg, Cfg::kMaxStreams>>(
      env, scene::av1::kLanePoints, m);
}

}  // namespace sharp::wcet
