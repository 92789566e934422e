#include "interact2ar/motion/representation.h"

#include <ATen/ATen.h>

#include <string>

#include "interact2ar/errors.h"

namespace interact2ar::motion {

at::Tensor translation(const at::Tensor& x) { return x.narrow(-1, kTranslationOffset, kTranslationSize); }
at::Tensor root_6d(const at::Tensor& x) { return x.narrow(-1, kRootOffset, kRootSize); }
at::Tensor trajectory(const at::Tensor& x) { return x.narrow(-1, kTrajectoryOffset, kTrajectorySize); }

at::Tensor body_6d(const at::Tensor& x) {
  std::vector<int64_t> shape(x.sizes().begin(), x.sizes().end() - 1);
  shape.push_back(kBodyJoints);
  shape.push_back(kRotationDim);
  return x.narrow(-1, kBodyOffset, kBodySize).reshape(shape);
}

at::Tensor hands_6d(const at::Tensor& x) {
  std::vector<int64_t> shape(x.sizes().begin(), x.sizes().end() - 1);
  shape.push_back(kHandJoints);
  shape.push_back(kRotationDim);
  return x.narrow(-1, kHandsOffset, kHandsSize).reshape(shape);
}

at::Tensor assemble(const at::Tensor& r, const at::Tensor& root, const at::Tensor& body, const at::Tensor& hands) {
  return at::cat({r, root, body.flatten(-2), hands.flatten(-2)}, -1);
}

void check_representation(const at::Tensor& x, const char* what) {
  if (x.dim() != 4 || x.size(-1) != kFeatures || x.size(2) < 1) {
    std::string shape = "[";
    for (int64_t i = 0; i < x.dim(); ++i) shape += (i ? ", " : "") + std::to_string(x.size(i));
    throw DataError(std::string(what) + ": expected a motion [B, T, P, " + std::to_string(kFeatures) + "], got " + shape + "]");
  }
}

}  // namespace interact2ar::motion
