#include "engines.h"
#include "run_engine.h"
#include "sharp/engine_config.h"

namespace sharp::wcet {

int MaxTargets(const Options& o) { return o.engine == "ma" ? Av2MaDefault::kMaxRows : Av2WorldDefault::kMaxStreams; }

int RunMultiAgent(Environment& env, Measurement* m) {
  using Cfg = Av2MaDefault;
  return RunEngine<Cfg, engine::MultiAgentWorldEngine<Cfg>, engine::MultiAgentStepResult<Cfg>>(
      env, scene::kLanePoints, m);
}

}  // namespace sharp::wcet
