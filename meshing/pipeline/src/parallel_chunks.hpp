// Internal to the pipeline (meshing/pipeline/src): fixed chunks of a range, run on a few threads.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace ta::meshing {

// The chunks of [0, count): chunk c is [c * chunk_size, min(count, (c + 1) *
// chunk_size)). The layout depends on count and chunk_size alone, never on
// the thread count, so work that combines per-chunk results in chunk order
// (sums, counts, lists) gets the same bits on any number of threads.
inline std::size_t chunkCount(std::size_t count, std::size_t chunk_size) {
  return (count + chunk_size - 1) / chunk_size;
}

// Calls work(0) ... work(count - 1) on up to `threads` threads (the calling
// one included), items handed out in order as threads come free, so which
// thread runs an item changes nothing in its result. The first exception a
// call throws is rethrown here after every thread has stopped.
template <typename Work>
void forEachIndex(std::size_t count, unsigned threads, const Work& work) {
  std::atomic<std::size_t> next{0};
  std::mutex failure_mutex;
  std::exception_ptr failure;
  const auto loop = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < count;) {
      try {
        work(k);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  const std::size_t workers = std::min<std::size_t>(std::max(threads, 1u), count);
  for (std::size_t i = 1; i < workers; ++i) pool.emplace_back(loop);
  loop();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

// Calls work(chunk, begin, end) once for every chunk, as forEachIndex.
template <typename Work>
void forEachChunk(std::size_t count, std::size_t chunk_size, unsigned threads, const Work& work) {
  forEachIndex(chunkCount(count, chunk_size), threads, [&](std::size_t c) {
    work(c, c * chunk_size, std::min(count, (c + 1) * chunk_size));
  });
}

}  // namespace ta::meshing
