// baseline.retrieval: for each description, the training sequence whose descriptions share the
// most words with it (Jaccard similarity of lower-case token sets, over every description of a
// sequence; ties broken by the seed), cropped to the requested length at a random start. Real
// motion, so its physical plausibility is the ground truth's; how well it matches the text is
// only as good as word overlap. Continuing a motion appends the next retrieved clip, moved so
// that person 1 starts where the previous clip left them (ground-plane position; heading kept):
// the seam is a cut, which is what Peak Jerk / Area Under Jerk should punish.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "interact2ar/baseline.h"
#include "interact2ar/options.h"

namespace interact2ar::plugins {

class RetrievalBaseline : public Baseline {
 public:
  struct Options {
    bool align = true;  // continuing: move each clip so person 1 starts where the previous clip ended
    static Options read(OptionReader& reader);
  };
  explicit RetrievalBaseline(const Options& options) : options_(options) {}

  void prepare(const BaselineData& data) override;
  at::Tensor generate(const std::vector<std::string>& texts, int64_t frames, uint64_t seed) override;
  bool can_continue() const override { return true; }
  at::Tensor continue_motion(const at::Tensor& previous, const std::vector<std::string>& texts, int64_t frames, uint64_t seed) override;

  // Index of the training sequence retrieved for `text` (exposed for tests).
  size_t retrieve(const std::string& text, uint64_t seed) const;

 private:
  at::Tensor crop(size_t index, int64_t frames, uint64_t seed) const;
  Options options_;
  const std::vector<data::MotionSequence>* train_ = nullptr;
  std::vector<std::vector<std::set<std::string>>> words_;  // per sequence, the word set of each description (tokenised once, in prepare)
};

}  // namespace interact2ar::plugins
