// The triangles' canonical order (triangulate_steps.hpp): the same list for
// the same set of triangles, however CGAL stored them or in how many parts.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "parallel_chunks.hpp"
#include "triangulate_steps.hpp"

namespace ta::meshing::detail {
namespace {

// Rotates each triangle of every piece to start at its lowest vertex
// (winding kept) and counts, per piece, the triangles starting at each
// vertex into fill[piece].
void rotateAndCount(std::vector<std::vector<Triangle>>& pieces, std::size_t vertex_count,
                    unsigned threads, std::vector<std::vector<std::uint32_t>>& fill) {
  forEachIndex(pieces.size(), threads, [&](std::size_t c) {
    fill[c].assign(vertex_count, 0);
    for (auto& t : pieces[c]) {
      if (t[1] < t[0] && t[1] < t[2])
        t = {t[1], t[2], t[0]};
      else if (t[2] < t[0] && t[2] < t[1])
        t = {t[2], t[0], t[1]};
      ++fill[c][t[0]];
    }
  });
}

// Sorts the triangles of each vertex's slot range [start[v], start[v + 1])
// by their second vertex (insertion sort: a slot holds a handful), in
// ranges of vertices on up to `threads` threads.
void sortBySecond(const std::vector<std::uint32_t>& start, std::size_t vertex_count,
                  unsigned threads, std::vector<Triangle>& out) {
  const std::size_t ranges = std::min<std::size_t>(threads, vertex_count / 4096 + 1);
  forEachIndex(ranges, threads, [&](std::size_t r) {
    for (std::size_t v = vertex_count * r / ranges, end = vertex_count * (r + 1) / ranges; v < end;
         ++v) {
      const auto first = out.begin() + start[v], last = out.begin() + start[v + 1];
      for (auto it = first + (first != last); it < last; ++it) {
        const Triangle t = *it;
        auto hole = it;
        for (; hole > first && (hole - 1)->at(1) > t[1]; --hole) *hole = *(hole - 1);
        *hole = t;
      }
    }
  });
}

}  // namespace

void sortCanonicallyParallel(std::vector<std::vector<Triangle>>& pieces, std::size_t vertex_count,
                             unsigned threads, std::vector<Triangle>& out) {
  const std::size_t k = pieces.size();
  std::vector<std::vector<std::uint32_t>> fill(k);
  rotateAndCount(pieces, vertex_count, threads, fill);
  std::vector<std::uint32_t> start(vertex_count + 1);
  std::uint32_t running = 0;
  for (std::size_t v = 0; v < vertex_count; ++v) {
    start[v] = running;
    for (std::size_t c = 0; c < k; ++c) running += std::exchange(fill[c][v], running);
  }
  start[vertex_count] = running;
  out.resize(running);
  forEachIndex(k, threads, [&](std::size_t c) {
    for (const auto& t : pieces[c]) out[fill[c][t[0]]++] = t;
    std::vector<Triangle>().swap(pieces[c]);
    std::vector<std::uint32_t>().swap(fill[c]);
  });
  sortBySecond(start, vertex_count, threads, out);
}

void sortCanonically(std::vector<Triangle>& triangles, std::size_t vertex_count) {
  std::vector<std::vector<Triangle>> pieces(1);
  pieces[0].swap(triangles);
  sortCanonicallyParallel(pieces, vertex_count, 1, triangles);
}

}  // namespace ta::meshing::detail
