#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"
#include "regular_memory.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<interact2ar::plugins::RegularMemory>(
      "memory.regular", "short-term memory: the short_frames frames right before the window"));
}
