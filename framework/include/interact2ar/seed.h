// Reproducible seeds.
//
// An experiment has one seed. Each component that needs randomness derives its own from it and
// a stable name ("data/synth", "training/noise"), so adding a component never shifts the
// random stream of another, and the same experiment seed reproduces the same run.
#pragma once

#include <cstdint>
#include <string>

#include "interact2ar/export.h"

namespace interact2ar {

// Deterministic across platforms and runs: FNV-1a of the name, mixed with the seed by
// splitmix64. Never returns the same value for two different names in practice.
INTERACT2AR_API uint64_t derive_seed(uint64_t experiment_seed, const std::string& component);

// splitmix64 step; public because several generators (synthetic data, sweeps) build on it.
INTERACT2AR_API uint64_t splitmix64(uint64_t x);

}  // namespace interact2ar
