// memory.doubling: frames kn-1, kn-2, kn-4, ..., kn-2^(count-1) — a logarithmic memory, as a
// user would write one. Everything a plugin needs is in this one file.
#include <string>

#include "interact2ar/memory_strategy.h"
#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"

namespace {

class DoublingMemory : public interact2ar::MemoryStrategy {
 public:
  struct Options {
    int64_t count = 6;
    static Options read(interact2ar::OptionReader& reader) {
      Options o;
      o.count = reader.get<int64_t>("count", o.count, "frames kept: kn-1, kn-2, ..., kn-2^(count-1)",
                                    interact2ar::Bounds::in_range(1, 30));
      return o;
    }
  };
  explicit DoublingMemory(const Options& options) : options_(options) {}

  std::vector<int64_t> offsets() const override {
    std::vector<int64_t> out;
    for (int64_t i = options_.count - 1; i >= 0; --i) out.push_back(-(int64_t{1} << i));
    return out;
  }

 private:
  Options options_;
};

}  // namespace

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<DoublingMemory>(
      "memory.doubling", "frames 1, 2, 4, 8, ... before the window (user plugin example)"));
}
