#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"
#include "mixed_memory.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<interact2ar::plugins::MixedMemory>(
      "memory.mixed", "short-term frames plus every stride-th frame of a longer past (Interact2Ar)"));
}
