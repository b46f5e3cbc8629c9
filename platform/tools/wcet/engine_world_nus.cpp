#include "engines.h"
#include "run_engine.h"
#include "sharp/engine_config.h"

namespace sharp::wcet {

int RunWorldNuscenes(Environment& env, Measurement* m) {
  using Cfg = NuscenesEngineConfig<64, 128, true, 16>;
  return RunEngine<Cfg, engine::WorldEngine<Cfg>, engine::WorldStepResult<Cfg, Cfg::kMaxStreams>>(
      env, scene::nuscenes::kLanePoints, m);
}

}  // namespace sharp::wcet
