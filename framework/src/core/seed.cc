#include "interact2ar/seed.h"

namespace interact2ar {

uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

uint64_t derive_seed(uint64_t experiment_seed, const std::string& component) {
  uint64_t h = 0xCBF29CE484222325ull;  // FNV-1a 64
  for (unsigned char c : component) {
    h ^= c;
    h *= 0x100000001B3ull;
  }
  return splitmix64(splitmix64(experiment_seed) ^ h);
}

}  // namespace interact2ar
