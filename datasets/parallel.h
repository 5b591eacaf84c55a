// ParallelFor: splits [0, n) into `threads` contiguous chunks and runs
// f(begin, end) on each, the calling thread taking the first chunk. The
// split only decides who computes what: callers write results to disjoint
// slots, so results never depend on the thread count.
#ifndef AUVSLAM_DATASETS_PARALLEL_H_
#define AUVSLAM_DATASETS_PARALLEL_H_

#include <algorithm>
#include <thread>
#include <vector>

namespace auvslam {

template <class F>
void ParallelFor(int n, int threads, const F& f) {
  threads = std::max(1, std::min(threads, n));
  if (threads == 1) {
    if (n > 0) f(0, n);
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  const int chunk = (n + threads - 1) / threads;
  for (int k = 1; k < threads; ++k) {
    const int b = k * chunk, e = std::min(n, b + chunk);
    if (b < e) pool.emplace_back([&f, b, e] { f(b, e); });
  }
  f(0, std::min(n, chunk));
  for (std::thread& t : pool) t.join();
}

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_PARALLEL_H_
