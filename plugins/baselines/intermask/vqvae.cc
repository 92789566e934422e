#include "vqvae.h"

#include "interact2ar/motion/representation.h"

namespace interact2ar::plugins::intermask {

namespace nn = torch::nn;

namespace {
// The rows after each of the two downsampling convolutions (kernel 6, stride 3, padding 1).
constexpr int64_t kRowsAfter[] = {17, kPartRows};
static_assert((kMapRows + 2 - 6) / 3 + 1 == 17 && (17 + 2 - 6) / 3 + 1 == kPartRows, "the map's rows must come down to the body parts");
constexpr int64_t kDownsamplings = 2;

nn::Conv2d conv3(int64_t in, int64_t out) { return nn::Conv2d(nn::Conv2dOptions(in, out, 3).padding(1)); }
}  // namespace

torch::Tensor to_map(const torch::Tensor& motion) {
  const int64_t N = motion.size(0), T = motion.size(1);
  const torch::Tensor translation = torch::cat({motion.narrow(-1, motion::kTranslationOffset, motion::kTranslationSize),
                                                torch::zeros({N, T, kMapChannels - motion::kTranslationSize}, motion.options())},
                                               -1).unsqueeze(2);
  const torch::Tensor rotations = motion.narrow(-1, motion::kRootOffset, motion::kFeatures - motion::kRootOffset).reshape({N, T, kMapRows - 1, kMapChannels});
  return torch::cat({translation, rotations}, 2).permute({0, 3, 2, 1});
}

torch::Tensor from_map(const torch::Tensor& map) {
  const torch::Tensor rows = map.permute({0, 3, 2, 1});  // [N, T, 53, 6]
  const int64_t N = rows.size(0), T = rows.size(1);
  return torch::cat({rows.select(2, 0).narrow(-1, 0, motion::kTranslationSize), rows.narrow(2, 1, kMapRows - 1).reshape({N, T, -1})}, -1);
}

ResidualStackImpl::ResidualStackImpl(int64_t width, int64_t depth, int64_t dilation_growth, double dropout, bool reverse) {
  int64_t dilation = 1;
  for (int64_t i = 0; i < depth; ++i, dilation *= dilation_growth) {
    auto a = register_module("conv" + std::to_string(i) + "_a", nn::Conv2d(nn::Conv2dOptions(width, width, 3).padding(dilation).dilation(dilation)));
    auto b = register_module("conv" + std::to_string(i) + "_b", nn::Conv2d(nn::Conv2dOptions(width, width, 1)));
    blocks.emplace_back(a, b);
  }
  if (reverse) std::reverse(blocks.begin(), blocks.end());  // the decoder widens its view last
  drop = register_module("drop", nn::Dropout(dropout));
}

torch::Tensor ResidualStackImpl::forward(torch::Tensor x) {
  for (auto& [a, b] : blocks) x = x + drop(b(torch::relu(a(torch::relu(x)))));
  return x;
}

VqVaeImpl::VqVaeImpl(const VqOptions& o) : options(o) {
  const int64_t w = o.width;
  encoder_in = register_module("encoder_in", nn::Sequential(conv3(kMapChannels, w), nn::ReLU()));
  for (int64_t i = 0; i < kDownsamplings; ++i) {
    auto conv = register_module("down" + std::to_string(i), nn::Conv2d(nn::Conv2dOptions(w, w, {6, 4}).stride({3, 2}).padding({1, 1})));
    auto res = register_module("down" + std::to_string(i) + "_res", ResidualStack(w, o.depth, o.dilation_growth, o.dropout, false));
    down.emplace_back(conv, res);
  }
  encoder_out = register_module("encoder_out", nn::Sequential(conv3(w, o.code_dim)));
  decoder_in = register_module("decoder_in", nn::Sequential(conv3(o.code_dim, w), nn::ReLU()));
  for (int64_t i = 0; i < kDownsamplings; ++i) {
    auto res = register_module("up" + std::to_string(i) + "_res", ResidualStack(w, o.depth, o.dilation_growth, o.dropout, true));
    auto conv = register_module("up" + std::to_string(i), conv3(w, w));
    up.emplace_back(res, conv);
  }
  decoder_out = register_module("decoder_out", nn::Sequential(conv3(w, w), nn::ReLU(), conv3(w, kMapChannels)));
  codebook = register_buffer("codebook", torch::zeros({o.codebook, o.code_dim}));
  code_sum = register_buffer("code_sum", torch::zeros({o.codebook, o.code_dim}));
  code_count = register_buffer("code_count", torch::zeros({o.codebook}));
  initialised = register_buffer("initialised", torch::zeros({1}));
}

torch::Tensor VqVaeImpl::encode(const torch::Tensor& motion) {
  torch::Tensor x = encoder_in->forward(to_map(motion));
  for (auto& [conv, res] : down) x = res(conv(x));
  return encoder_out->forward(x);
}

Quantised VqVaeImpl::quantise(const torch::Tensor& encoded, at::Generator* generator) {
  const int64_t N = encoded.size(0), d = encoded.size(1), rows = encoded.size(2), T = encoded.size(3);
  const torch::Tensor flat = encoded.permute({0, 2, 3, 1}).reshape({-1, d});
  if (is_training() && initialised.item<double>() == 0) {
    // The codebook starts as random encodings, so that every code starts near the data.
    torch::NoGradGuard no_grad;
    const torch::Tensor pick = torch::randint(0, flat.size(0), {options.codebook}, *generator, torch::kLong);
    codebook.copy_(flat.index_select(0, pick));
    code_sum.copy_(codebook);
    code_count.fill_(1.0);
    initialised.fill_(1.0);
  }
  const torch::Tensor distances = flat.pow(2).sum(1, true) - 2 * flat.matmul(codebook.t()) + codebook.pow(2).sum(1).unsqueeze(0);
  const torch::Tensor ids = distances.argmin(1);
  const torch::Tensor q = codebook.index_select(0, ids);
  Quantised out;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor p = torch::bincount(ids, {}, options.codebook).to(torch::kDouble) / static_cast<double>(ids.size(0));
    out.perplexity = torch::exp(-(p * torch::log(p + 1e-10)).sum()).item<double>();
  }
  if (is_training()) update_codebook(flat.detach(), ids, generator);
  out.commitment = torch::mse_loss(flat, q.detach());
  const torch::Tensor straight_through = flat + (q - flat).detach();
  out.codes = straight_through.view({N, rows, T, d}).permute({0, 3, 1, 2});
  out.ids = ids.view({N, rows, T});
  return out;
}

void VqVaeImpl::update_codebook(const torch::Tensor& flat, const torch::Tensor& ids, at::Generator* generator) {
  torch::NoGradGuard no_grad;
  const double decay = options.codebook_decay;
  const torch::Tensor one_hot = torch::zeros({options.codebook, flat.size(0)}).scatter_(0, ids.unsqueeze(0), 1.0);
  code_sum.mul_(decay).add_(one_hot.matmul(flat), 1 - decay);
  code_count.mul_(decay).add_(one_hot.sum(1), 1 - decay);
  const torch::Tensor used = (code_count >= 1.0).to(torch::kFloat).unsqueeze(1);
  const torch::Tensor averaged = code_sum / code_count.clamp_min(1e-6).unsqueeze(1);
  const torch::Tensor fresh = flat.index_select(0, torch::randint(0, flat.size(0), {options.codebook}, *generator, torch::kLong));
  codebook.copy_(used * averaged + (1 - used) * fresh);
}

torch::Tensor VqVaeImpl::decode(const torch::Tensor& codes, int64_t frames) {
  const int64_t tokens = codes.size(3);
  torch::Tensor x = decoder_in->forward(codes);
  for (int64_t i = 0; i < kDownsamplings; ++i) {
    auto& [res, conv] = up[static_cast<size_t>(i)];
    const int64_t rows = i + 1 < kDownsamplings ? kRowsAfter[kDownsamplings - 2 - i] : kMapRows;
    x = res(x);
    x = torch::nn::functional::interpolate(x, torch::nn::functional::InterpolateFuncOptions()
                                                  .size(std::vector<int64_t>{rows, tokens << (i + 1)})
                                                  .mode(torch::kNearest));
    x = conv(x);
  }
  return from_map(decoder_out->forward(x)).narrow(1, 0, frames);
}

torch::Tensor VqVaeImpl::ids_of(const torch::Tensor& motion) {
  const torch::Tensor flat = encode(motion).permute({0, 2, 3, 1});  // [N, 5, T', code_dim]
  const torch::Tensor distances = flat.pow(2).sum(-1, true) - 2 * flat.matmul(codebook.t()) + codebook.pow(2).sum(1);
  return distances.argmin(-1);
}

torch::Tensor VqVaeImpl::codes_of(const torch::Tensor& ids) { return codebook.index_select(0, ids.reshape({-1})).view({ids.size(0), ids.size(1), ids.size(2), -1}).permute({0, 3, 1, 2}); }

}  // namespace interact2ar::plugins::intermask
