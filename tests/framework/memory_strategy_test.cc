// MemoryStrategy::select(), the gather every strategy shares, tested with in-test strategies.
#include <gtest/gtest.h>

#include <ATen/ATen.h>

#include "interact2ar/errors.h"
#include "interact2ar/memory_strategy.h"

namespace interact2ar {
namespace {

class FixedOffsets : public MemoryStrategy {
 public:
  explicit FixedOffsets(std::vector<int64_t> o) : o_(std::move(o)) {}
  std::vector<int64_t> offsets() const override { return o_; }

 private:
  std::vector<int64_t> o_;
};

// history[b, t, p, d] = 1000 b + 10 t + p + 0.1 d: every gathered value says where it came from.
at::Tensor labelled_history(int64_t B, int64_t H, int64_t P, int64_t D) {
  return at::arange(B).view({B, 1, 1, 1}).to(at::kDouble) * 1000 +
         at::arange(H).view({1, H, 1, 1}).to(at::kDouble) * 10 +
         at::arange(P).view({1, 1, P, 1}).to(at::kDouble) + at::arange(D).view({1, 1, 1, D}).to(at::kDouble) * 0.1;
}

TEST(MemorySelect, GathersPerSampleWindowStartsAndMasksFramesBeforeTheMotion) {
  const FixedOffsets s({-7, -3, -1});
  const at::Tensor h = labelled_history(2, 12, 2, 3);
  const MemorySelection sel = s.select(h, at::tensor({12, 5}, at::kLong));
  ASSERT_EQ(sel.frames.sizes(), (at::IntArrayRef{2, 3, 2, 3}));
  EXPECT_EQ(sel.frames.scalar_type(), at::kDouble);
  EXPECT_TRUE(at::equal(sel.indices, at::tensor({5, 9, 11, -2, 2, 4}, at::kLong).view({2, 3})));
  EXPECT_TRUE(at::equal(sel.offsets, at::tensor({-7, -3, -1, -7, -3, -1}, at::kLong).view({2, 3})));
  EXPECT_TRUE(at::equal(sel.valid, at::tensor({1, 1, 1, 0, 1, 1}, at::kLong).view({2, 3}).to(at::kBool)));
  for (int64_t b = 0; b < 2; ++b) {
    for (int64_t m = 0; m < 3; ++m) {
      const int64_t t = sel.indices[b][m].item<int64_t>();
      for (int64_t p = 0; p < 2; ++p) {
        for (int64_t d = 0; d < 3; ++d) {
          const double expected = t >= 0 ? 1000.0 * b + 10.0 * t + p + 0.1 * d : 0.0;
          EXPECT_DOUBLE_EQ(sel.frames[b][m][p][d].item<double>(), expected) << b << m << p << d;
        }
      }
    }
  }
}

TEST(MemorySelect, EmptyHistoryAndEmptyStrategyKeepTheShapeContract) {
  const FixedOffsets s({-2, -1});
  const MemorySelection first = s.select(at::zeros({3, 0, 2, 4}), at::zeros({3}, at::kLong));
  EXPECT_EQ(first.frames.sizes(), (at::IntArrayRef{3, 2, 2, 4}));
  EXPECT_FALSE(first.valid.any().item<bool>());
  const FixedOffsets none({});
  const MemorySelection empty = none.select(at::ones({1, 5, 2, 4}), at::tensor({5}, at::kLong));
  EXPECT_EQ(empty.frames.sizes(), (at::IntArrayRef{1, 0, 2, 4}));
  EXPECT_EQ(empty.valid.sizes(), (at::IntArrayRef{1, 0}));
  EXPECT_EQ(none.span(), 0);
  EXPECT_EQ(s.span(), 2);
  EXPECT_EQ(s.frame_indices(10), (std::vector<int64_t>{8, 9}));
}

TEST(MemorySelect, BadShapesStartsAndOffsetsAreErrors) {
  const FixedOffsets s({-1});
  EXPECT_THROW(s.select(at::zeros({4, 2, 3}), at::zeros({4}, at::kLong)), DataError);
  EXPECT_THROW(s.select(at::zeros({2, 4, 2, 3}), at::zeros({3}, at::kLong)), DataError);
  EXPECT_THROW(s.select(at::zeros({1, 4, 2, 3}), at::tensor({5}, at::kLong)), DataError);
  EXPECT_THROW(s.select(at::zeros({1, 4, 2, 3}), at::tensor({-1}, at::kLong)), DataError);
  EXPECT_THROW(FixedOffsets({-1, -3}).select(at::zeros({1, 4, 1, 1}), at::tensor({4}, at::kLong)), PluginError);
  EXPECT_THROW(FixedOffsets({-1, 0}).select(at::zeros({1, 4, 1, 1}), at::tensor({4}, at::kLong)), PluginError);
}

}  // namespace
}  // namespace interact2ar
