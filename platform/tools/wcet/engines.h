// The engines sharp_wcet measures, one translation unit each (each engine
// type is a large template instantiation: separate files build in parallel):
//   world av2  WorldEngine<Av2WorldDefault>                     (engine_world_av2.cpp)
//   world av1  WorldEngine<Av1EngineConfig<64, 256, true, 16>>  (engine_world_av1.cpp)
//   world nus  WorldEngine<NuscenesEngineConfig<64, 128, true, 16>> (engine_world_nus.cpp)
//   ma av2     MultiAgentWorldEngine<Av2MaDefault>              (engine_ma.cpp)
// AV1 and nuScenes: the presets' default capacities with Av2WorldDefault's 16 streams.
#pragma once

#include "environment.h"

namespace sharp::wcet {

// Targets (world) or rows (ma) a step of the engine the options name may have.
int MaxTargets(const Options& o);

// The measurement of the engine the options name; 0, or 1 when it could not
// run (m->error says why).
int RunWorldAv2(Environment& env, Measurement* m);
int RunWorldAv1(Environment& env, Measurement* m);
int RunWorldNuscenes(Environment& env, Measurement* m);
int RunMultiAgent(Environment& env, Measurement* m);

}  // namespace sharp::wcet
