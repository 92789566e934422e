#include "retrieval_baseline.h"

#include <ATen/ATen.h>

#include <functional>

#include "interact2ar/data/interx.h"
#include "interact2ar/errors.h"
#include "interact2ar/seed.h"
#include "interact2ar/text/tokenizer.h"

namespace interact2ar::plugins {

RetrievalBaseline::Options RetrievalBaseline::Options::read(OptionReader& r) {
  Options o;
  o.align = r.get<bool>("align", o.align, "when continuing, move each clip so person 1 starts where the previous clip ended (ground plane)");
  return o;
}

void RetrievalBaseline::prepare(const BaselineData& data) {
  if (data.train == nullptr || data.train->empty()) throw DataError("baseline.retrieval: the train split is empty: nothing to retrieve");
  train_ = data.train;
  words_.clear();
  for (const auto& s : *train_) {
    if (s.motion.size(1) < 2) throw DataError("baseline.retrieval: sequence " + s.id + " has fewer than 2 people");
    std::vector<std::set<std::string>> descriptions;
    for (const std::string& d : s.texts) descriptions.push_back(text::word_set(d));
    words_.push_back(std::move(descriptions));
  }
}

size_t RetrievalBaseline::retrieve(const std::string& text, uint64_t seed) const {
  if (train_ == nullptr) throw std::logic_error("baseline.retrieval: prepare() was not called");
  const std::set<std::string> query = text::word_set(text);
  double best = -1;
  std::vector<size_t> ties;
  for (size_t i = 0; i < train_->size(); ++i) {
    double score = 0;
    for (const auto& d : words_[i]) score = std::max(score, text::word_overlap(query, d));
    if (score > best + 1e-12) {
      best = score;
      ties = {i};
    } else if (score > best - 1e-12) {
      ties.push_back(i);
    }
  }
  return ties[splitmix64(seed ^ std::hash<std::string>{}(text)) % ties.size()];
}

at::Tensor RetrievalBaseline::crop(size_t index, int64_t frames, uint64_t seed) const {
  const at::Tensor m = (*train_)[index].motion.narrow(1, 0, 2).to(at::kFloat);  // [L, 2, 315]
  const int64_t L = m.size(0);
  if (L >= frames) {
    const int64_t start = static_cast<int64_t>(splitmix64(seed) % static_cast<uint64_t>(L - frames + 1));
    return m.narrow(0, start, frames).clone();
  }
  // Shorter than asked: the last pose is held (a generated motion has every frame).
  return at::cat({m, m.narrow(0, L - 1, 1).expand({frames - L, 2, m.size(2)})}, 0).contiguous();
}

at::Tensor RetrievalBaseline::generate(const std::vector<std::string>& texts, int64_t frames, uint64_t seed) {
  if (frames < 1) throw DataError("baseline.retrieval: frames must be >= 1");
  std::vector<at::Tensor> out;
  for (size_t b = 0; b < texts.size(); ++b) {
    const uint64_t row = derive_seed(seed, "row-" + std::to_string(b));
    out.push_back(crop(retrieve(texts[b], row), frames, row));
  }
  return at::stack(out);
}

at::Tensor RetrievalBaseline::continue_motion(const at::Tensor& previous, const std::vector<std::string>& texts, int64_t frames, uint64_t seed) {
  if (!previous.defined() || previous.dim() != 4 || previous.size(0) != static_cast<int64_t>(texts.size()) || previous.size(1) < 1) {
    throw DataError("baseline.retrieval: continue_motion needs previous motions [B, H >= 1, 2, 315], one per text");
  }
  at::Tensor next = generate(texts, frames, seed);
  if (options_.align) {
    // Ground-plane offset (x, z) of person 1 between the previous clip's end and this clip's start.
    const at::Tensor last = previous.select(1, previous.size(1) - 1).select(1, 0);  // [B, 315]
    const at::Tensor first = next.select(1, 0).select(1, 0);
    for (int64_t axis : {0, 2}) {
      const at::Tensor shift = (last.select(-1, axis) - first.select(-1, axis)).view({-1, 1, 1});  // [B, 1, 1]
      next.select(-1, axis).add_(shift);
    }
  }
  return next;
}

}  // namespace interact2ar::plugins
