#include "engines.h"
#include "run_engine.h"
#include "sharp/engine_config.h"

namespace sharp::wcet {

int RunWorldAv2(Environment& env, Measurement* m) {
  using Cfg = Av2WorldDefault;
  return RunEngine<Cfg, engine::WorldEngine<Cfg>, engine::WorldStepResult<Cfg, Cfg::kMaxStreams>>(
      env, scene::kLanePoints, m);
}

}  // namespace sharp::wcet
