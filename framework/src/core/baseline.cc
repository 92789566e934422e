#include "interact2ar/baseline.h"

#include "interact2ar/errors.h"

namespace interact2ar {

Baseline::~Baseline() = default;

at::Tensor Baseline::continue_motion(const at::Tensor&, const std::vector<std::string>&, int64_t, uint64_t) {
  throw DataError("this baseline cannot continue a motion (can_continue() is false)");
}

}  // namespace interact2ar
