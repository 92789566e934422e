#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"
#include "no_memory.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<interact2ar::plugins::NoMemory>(
      "memory.none", "no memory: every window is generated from the text alone"));
}
