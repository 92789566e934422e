// One source, many broken plugins: exactly one BAD_* macro is defined per library (see
// CMakeLists.txt). Each variant breaks the plugin contract in one way.
#include <stdexcept>

#include "interact2ar/memory_strategy.h"
#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"

namespace {

// A valid memory strategy, for the variants whose problem lies elsewhere.
class FixedMemory : public interact2ar::MemoryStrategy {
 public:
  struct Options {
    static Options read(interact2ar::OptionReader& reader) {
#if defined(BAD_FACTORY_THROWS)
      (void)reader;
      throw std::runtime_error("deliberate failure in the factory");
#else
      (void)reader;
      return {};
#endif
    }
  };
  explicit FixedMemory(const Options&) {}
  std::vector<int64_t> offsets() const override { return {-1}; }
};

[[maybe_unused]] interact2ar_plugin_abi broken_descriptor() {
  interact2ar_plugin_abi d = INTERACT2AR_THIS_BUILD_ABI;
#if defined(BAD_WRONG_MAGIC)
  d.magic = 0xdeadbeefu;
#elif defined(BAD_ABI_VERSION)
  d.abi_version += 1;
#elif defined(BAD_CXX11_ABI)
  d.cxx11_abi = d.cxx11_abi ? 0 : 1;
#elif defined(BAD_TORCH_VERSION)
  d.torch_minor += 1;
#elif defined(BAD_JSON_VERSION)
  d.json_major += 1;
#endif
  return d;
}

[[maybe_unused]] void register_variant(interact2ar::PluginRegistrar& registrar) {
  using interact2ar::make_plugin;
#if defined(BAD_REGISTRATION_THROWS)
  throw std::runtime_error("deliberate failure during registration");
#elif defined(BAD_REGISTERS_NOTHING)
  (void)registrar;
#elif defined(BAD_DUPLICATE_REAL)
  registrar.add(make_plugin<FixedMemory>("memory.regular", "clashes with the real memory.regular"));
#elif defined(BAD_DUPLICATE_WITHIN)
  registrar.add(make_plugin<FixedMemory>("memory.twice", "first"));
  registrar.add(make_plugin<FixedMemory>("memory.twice", "second"));
#elif defined(BAD_WRONG_KIND_PREFIX)
  registrar.add(make_plugin<FixedMemory>("denoiser.fixed", "a memory registered under a denoiser id"));
#elif defined(BAD_FACTORY_THROWS)
  registrar.add(make_plugin<FixedMemory>("memory.explodes", "its factory throws"));
#else
  registrar.add(make_plugin<FixedMemory>("memory.fixed_bad", "should never be registered"));
#endif
}

}  // namespace

#if defined(BAD_NOT_A_PLUGIN)
// A perfectly good shared library that is no interact2ar plugin.
extern "C" INTERACT2AR_API int some_unrelated_function() { return 42; }
#else
extern "C" INTERACT2AR_API const interact2ar_plugin_abi* interact2ar_plugin_abi_descriptor() {
  static const interact2ar_plugin_abi d = broken_descriptor();
  return &d;
}
#if !defined(BAD_NO_REGISTER)
extern "C" INTERACT2AR_API void interact2ar_register_plugins(interact2ar::PluginRegistrar* r) {
  register_variant(*r);
}
#endif
#endif
