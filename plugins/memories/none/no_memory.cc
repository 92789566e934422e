#include "no_memory.h"

// NoMemory is header-only; this file keeps the one-source-per-plugin layout and anchors the
// class's type information in this library.
namespace interact2ar::plugins {
static_assert(NoMemory::kind == PluginKind::kMemory);
}  // namespace interact2ar::plugins
