#pragma once
// Threads inside one solve or step (OpenMP; internal, not installed). Every parallel
// loop of nscd takes its thread count from its options (SolverOptions::threads,
// StepOptions::threads), never from a global switch, and gives the same bits for
// every thread count: work is split into fixed blocks whose partial results are
// combined in block order (block_sum), never by an OpenMP reduction, whose order of
// combination depends on the threads.

#include <cstdlib>
#include <algorithm>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace nscd {

// The threads a parallel loop runs on: `requested` when > 0; for 0, OMP_NUM_THREADS when it
// is set (omp_get_max_threads()), else 1. More threads are opt-in because on the 2-core
// machine of docs/results/threads.md two threads were slower than one (0.62x to 0.69x),
// and several times slower with libgomp's spinning barriers when the machine is shared.
// 1 without OpenMP.
inline int thread_count(int requested) {
#ifdef _OPENMP
  if (requested > 0) return requested;
  static const bool from_environment = std::getenv("OMP_NUM_THREADS") != nullptr;
  return from_environment ? omp_get_max_threads() : 1;
#else
  (void)requested;
  return 1;
#endif
}

// Entries per block of the blocked sums: below it a sum is the plain left-to-right sum.
constexpr int kSumBlock = 2048;

// sum_{i < n} term(i), as per-block left-to-right sums (blocks of kSumBlock) added in
// block order: the same bits for any thread count. `partial` is scratch (resized here;
// reuse it to avoid an allocation per call). Runs on `threads` threads when there is
// more than one block.
template <class Term>
double block_sum(int n, int threads, std::vector<double>& partial, Term term) {
  const int blocks = (n + kSumBlock - 1) / kSumBlock;
  if (blocks <= 1) {
    double sum = 0.0;
    for (int i = 0; i < n; ++i) sum += term(i);
    return sum;
  }
  partial.resize(static_cast<std::size_t>(blocks));
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
  for (int b = 0; b < blocks; ++b) {
    double sum = 0.0;
    const int end = std::min(n, (b + 1) * kSumBlock);
    for (int i = b * kSumBlock; i < end; ++i) sum += term(i);
    partial[b] = sum;
  }
  double sum = 0.0;
  for (int b = 0; b < blocks; ++b) sum += partial[b];
  return sum;
}

}  // namespace nscd
