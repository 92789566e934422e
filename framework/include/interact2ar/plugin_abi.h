// The binary contract between the interact2ar host and a plugin library.
//
// A plugin library exports exactly two C symbols:
//   const interact2ar_plugin_abi* interact2ar_plugin_abi_descriptor(void);
//   void interact2ar_register_plugins(interact2ar::PluginRegistrar* registrar);
// The host looks up the first, checks every field of the descriptor against its own build, and
// only then calls the second. A library built against another framework ABI, another libtorch,
// the other libstdc++ string ABI or another nlohmann-json is refused with a message saying which
// field differs, before any of its C++ code runs.
//
// Plugin authors never write these by hand; they write
//   INTERACT2AR_PLUGIN_LIBRARY(registrar) {
//     registrar.add(interact2ar::make_plugin<MyMemory>("memory.mine", "one-line description"));
//   }
// in the library's register.cc.
#pragma once

#include <cstdint>

#include <nlohmann/json.hpp>
#include <torch/version.h>

#include "interact2ar/export.h"

// Bumped whenever a framework type used across the boundary changes layout or meaning, or the
// library plugins link changes; it is also libinteract2ar_core's SOVERSION (framework/CMakeLists.txt).
#define INTERACT2AR_PLUGIN_ABI_VERSION 4u
#define INTERACT2AR_PLUGIN_ABI_MAGIC 0x50413249u  // "I2AP" little-endian

extern "C" {

// Plain C layout: it is read before anything about the library is trusted.
struct interact2ar_plugin_abi {
  uint32_t magic;            // INTERACT2AR_PLUGIN_ABI_MAGIC
  uint32_t descriptor_size;  // sizeof(interact2ar_plugin_abi) as the plugin saw it
  uint32_t abi_version;      // INTERACT2AR_PLUGIN_ABI_VERSION
  uint32_t cxx11_abi;        // _GLIBCXX_USE_CXX11_ABI
  uint32_t torch_major, torch_minor, torch_patch;
  uint32_t json_major, json_minor, json_patch;
};

}  // extern "C"

#define INTERACT2AR_PLUGIN_ABI_SYMBOL "interact2ar_plugin_abi_descriptor"
#define INTERACT2AR_PLUGIN_REGISTER_SYMBOL "interact2ar_register_plugins"

// The descriptor of the translation unit that expands it: host and plugins each build one.
#define INTERACT2AR_THIS_BUILD_ABI                                                         \
  interact2ar_plugin_abi {                                                                 \
    INTERACT2AR_PLUGIN_ABI_MAGIC, static_cast<uint32_t>(sizeof(interact2ar_plugin_abi)),   \
        INTERACT2AR_PLUGIN_ABI_VERSION, static_cast<uint32_t>(_GLIBCXX_USE_CXX11_ABI),      \
        TORCH_VERSION_MAJOR, TORCH_VERSION_MINOR, TORCH_VERSION_PATCH,                     \
        NLOHMANN_JSON_VERSION_MAJOR, NLOHMANN_JSON_VERSION_MINOR, NLOHMANN_JSON_VERSION_PATCH \
  }

namespace interact2ar {
class PluginRegistrar;
}

#define INTERACT2AR_PLUGIN_LIBRARY(registrar)                                              \
  extern "C" INTERACT2AR_API const interact2ar_plugin_abi* interact2ar_plugin_abi_descriptor() { \
    static const interact2ar_plugin_abi descriptor = INTERACT2AR_THIS_BUILD_ABI;           \
    return &descriptor;                                                                    \
  }                                                                                        \
  extern "C" INTERACT2AR_API void interact2ar_register_plugins(                            \
      ::interact2ar::PluginRegistrar* interact2ar_registrar_ptr_);                         \
  static void interact2ar_register_plugins_impl_(::interact2ar::PluginRegistrar& registrar); \
  extern "C" void interact2ar_register_plugins(                                            \
      ::interact2ar::PluginRegistrar* interact2ar_registrar_ptr_) {                        \
    interact2ar_register_plugins_impl_(*interact2ar_registrar_ptr_);                       \
  }                                                                                        \
  static void interact2ar_register_plugins_impl_(::interact2ar::PluginRegistrar& registrar)
