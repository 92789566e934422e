// What the TSan build can see in a parallel loop (interact2ar/parallel.h), run by
// scripts/sanitize.sh --thread before the suites:
//   tsan_parallel_check clean  loops that read what the caller wrote and write what it reads
//                              after, on reused TBB workers: must give no report;
//   tsan_parallel_check race   loop bodies that add to one counter unguarded: must be reported,
//                              suppressions (tests/sanitizers/tsan.supp) and all.
#include <cstdio>
#include <cstring>
#include <vector>

#include "interact2ar/parallel.h"

int main(int argc, char** argv) {
  const bool race = argc > 1 && std::strcmp(argv[1], "race") == 0;
  long total = 0;
  for (int round = 0; round < 20; ++round) {
    std::vector<long> input(4000, round), output(input.size());
    long racy = 0;
    interact2ar::parallel_for(size_t{0}, input.size(), [&](size_t i) {
      output[i] = 2 * input[i];
      if (race) racy += input[i];
    });
    for (long v : output) total += v;
    total += racy;
  }
  std::printf("tsan_parallel_check %s: %ld\n", race ? "race" : "clean", total);
  return 0;
}
