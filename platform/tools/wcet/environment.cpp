#include "environment.h"

#include "machine.h"

namespace sharp::wcet {

void Environment::BeginMeasurement() {
  if (options.corunner) corunner.Start(corunner_cpus, buffer_bytes);
  // After every allocation (the co-runner's buffers included).
  const std::string why = LockMemory();
  mlock = why.empty() ? "yes" : "no (" + why + ")";
}

void Environment::EndMeasurement() { corunner.Stop(); }

}  // namespace sharp::wcet
