#include "interact2ar/training/distributed.h"

#include <ATen/ATen.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>

#include "interact2ar/errors.h"

namespace interact2ar::training {

namespace {

// An environment variable as an integer in [lo, hi]; `fallback` when unset.
int64_t integer_variable(const char* name, int64_t fallback, int64_t lo, int64_t hi) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0' || v < lo || v > hi) {
    throw UsageError(std::string("distributed: ") + name + "='" + text + "' is not an integer in " + std::to_string(lo) + ".." +
                     std::to_string(hi));
  }
  return v;
}

std::string where(const WorldSpec& w) { return "tcp://" + w.master_addr + ":" + std::to_string(w.master_port); }

// c10d reports a peer that is gone or late as c10::Error (Gloo's own exceptions arrive as
// std::exception): one line that says which rank saw it and during what.
[[noreturn]] void fail(const WorldSpec& w, const std::string& during, const std::exception& e) {
  std::string text = e.what();
  if (const size_t newline = text.find('\n'); newline != std::string::npos) text.resize(newline);
  throw IoError("distributed: rank " + std::to_string(w.rank) + " of " + std::to_string(w.size) + ", " + during + " (timeout " +
                    std::to_string(static_cast<int64_t>(w.timeout_seconds)) + " s): " + text,
                where(w));
}

std::chrono::milliseconds timeout_of(const WorldSpec& w) { return std::chrono::milliseconds(static_cast<int64_t>(w.timeout_seconds * 1000)); }

}  // namespace

WorldSpec world_from_environment() {
  WorldSpec w;
  w.size = integer_variable("WORLD_SIZE", 1, 1, 1 << 20);
  w.rank = integer_variable("RANK", 0, 0, w.size - 1);
  w.local_rank = integer_variable("LOCAL_RANK", w.rank, 0, w.size - 1);
  w.master_port = integer_variable("MASTER_PORT", kDefaultMasterPort, 1, 65535);
  if (const char* addr = std::getenv("MASTER_ADDR"); addr != nullptr && *addr != '\0') w.master_addr = addr;
  w.overlap_gradients = integer_variable("INTERACT2AR_DIST_OVERLAP", 1, 0, 1) == 1;
  if (const char* t = std::getenv("INTERACT2AR_DIST_TIMEOUT_S"); t != nullptr && *t != '\0') {
    char* end = nullptr;
    const double v = std::strtod(t, &end);
    if (end == t || *end != '\0' || !std::isfinite(v) || v <= 0 || v > 86400) {
      throw UsageError(std::string("distributed: INTERACT2AR_DIST_TIMEOUT_S='") + t + "' is not a number of seconds in (0, 86400]");
    }
    w.timeout_seconds = v;
  }
  return w;
}

struct ProcessGroup::State {
  WorldSpec world;
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

ProcessGroup::ProcessGroup(const WorldSpec& world) : state_(std::make_unique<State>()) {
  state_->world = world;
  try {
    c10d::TCPStoreOptions o;
    o.port = static_cast<uint16_t>(world.master_port);
    o.isServer = world.rank == 0;
    o.numWorkers = static_cast<size_t>(world.size);
    o.waitWorkers = true;
    o.timeout = timeout_of(world);
    state_->store = c10::make_intrusive<c10d::TCPStore>(world.master_addr, o);
  } catch (const std::exception& e) {
    fail(world, "rendezvous at the store: not every one of the " + std::to_string(world.size) + " ranks came", e);
  }
  try {
    auto options = c10d::ProcessGroupGloo::Options::create(timeout_of(world));
    options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    state_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(state_->store, static_cast<int>(world.rank), static_cast<int>(world.size), options);
  } catch (const std::exception& e) {
    fail(world, "connecting the Gloo group", e);
  }
}

ProcessGroup::~ProcessGroup() = default;

const WorldSpec& ProcessGroup::world() const { return state_->world; }

void ProcessGroup::all_reduce_sum(const std::vector<at::Tensor>& tensors, int64_t bucket_bytes) {
  // Buckets of one dtype: consecutive tensors until the next would pass bucket_bytes.
  size_t first = 0;
  while (first < tensors.size()) {
    size_t last = first;
    int64_t bytes = 0;
    while (last < tensors.size() && tensors[last].scalar_type() == tensors[first].scalar_type() &&
           (last == first || bytes + tensors[last].nbytes() <= static_cast<size_t>(bucket_bytes))) {
      bytes += static_cast<int64_t>(tensors[last].nbytes());
      ++last;
    }
    // One contiguous tensor is reduced where it is; several are packed and unpacked.
    const bool in_place = last == first + 1 && tensors[first].is_contiguous();
    std::vector<at::Tensor> bucket;
    if (in_place) {
      bucket = {tensors[first]};
    } else {
      std::vector<at::Tensor> flat_parts;
      for (size_t i = first; i < last; ++i) flat_parts.push_back(tensors[i].reshape({-1}));
      bucket = {at::cat(flat_parts)};
    }
    try {
      state_->group->allreduce(bucket)->wait();
    } catch (const std::exception& e) {
      fail(state_->world, "all-reduce", e);
    }
    int64_t offset = 0;
    for (size_t i = first; i < last && !in_place; ++i) {
      const int64_t n = tensors[i].numel();
      tensors[i].copy_(bucket[0].narrow(0, offset, n).view_as(tensors[i]));
      offset += n;
    }
    first = last;
  }
}

void ProcessGroup::broadcast_from_rank0(const std::vector<at::Tensor>& tensors) {
  for (const at::Tensor& t : tensors) {
    std::vector<at::Tensor> one = {t.is_contiguous() ? t : t.contiguous()};
    try {
      state_->group->broadcast(one)->wait();
    } catch (const std::exception& e) {
      fail(state_->world, "broadcast", e);
    }
    if (!one[0].is_same(t)) t.copy_(one[0]);
  }
}

std::string ProcessGroup::broadcast_bytes_from_rank0(const std::string& bytes) {
  const bool root = state_->world.rank == 0;
  const at::Tensor size = at::full({1}, root ? static_cast<int64_t>(bytes.size()) : 0, at::kLong);
  broadcast_from_rank0({size});
  const at::Tensor data = root ? at::empty({static_cast<int64_t>(bytes.size())}, at::kByte) : at::empty({size.item<int64_t>()}, at::kByte);
  if (root) std::copy(bytes.begin(), bytes.end(), reinterpret_cast<char*>(data.data_ptr<uint8_t>()));
  if (data.numel() > 0) broadcast_from_rank0({data});
  return std::string(reinterpret_cast<const char*>(data.data_ptr<uint8_t>()), static_cast<size_t>(data.numel()));
}

double ProcessGroup::sum(double value) {
  const at::Tensor t = at::full({1}, value, at::kDouble);
  all_reduce_sum({t});
  return t.item<double>();
}

void ProcessGroup::check_identical(const std::vector<at::Tensor>& tensors, const std::string& what) {
  // A position-weighted sum of every value, in one fixed order (so that equal values give equal
  // sums on every rank whatever its threads): values that differ anywhere give another sum.
  double checksum = 0, position = 0;
  for (const at::Tensor& t : tensors) {
    const at::Tensor flat = t.detach().to(at::kDouble).contiguous();
    const double* v = flat.data_ptr<double>();
    for (int64_t k = 0; k < flat.numel(); ++k) checksum += v[k] * (1.0 + std::fmod(position += 1.0, 977.0));
  }
  const int64_t W = state_->world.size;
  const at::Tensor all = at::zeros({W}, at::kDouble);
  all[state_->world.rank] = checksum;
  all_reduce_sum({all});
  std::string differ;
  for (int64_t r = 1; r < W; ++r) {
    if (all[r].item<double>() != all[0].item<double>()) differ += (differ.empty() ? "" : ", ") + std::to_string(r);
  }
  if (!differ.empty()) throw DataError("distributed: " + what + " differ between rank 0 and rank(s) " + differ);
}

struct PendingSum::State {
  WorldSpec world;
  c10::intrusive_ptr<c10d::Work> work;
};

PendingSum::PendingSum(std::unique_ptr<State> state) : state_(std::move(state)) {}
PendingSum::PendingSum(PendingSum&&) noexcept = default;
PendingSum::~PendingSum() = default;

void PendingSum::wait() {
  try {
    state_->work->wait();
  } catch (const std::exception& e) {
    fail(state_->world, "all-reduce", e);
  }
}

PendingSum ProcessGroup::start_all_reduce_sum(const at::Tensor& flat) {
  auto state = std::make_unique<PendingSum::State>();
  state->world = state_->world;
  std::vector<at::Tensor> one = {flat};
  try {
    state->work = state_->group->allreduce(one);
  } catch (const std::exception& e) {
    fail(state_->world, "all-reduce", e);
  }
  return PendingSum(std::move(state));
}

}  // namespace interact2ar::training
