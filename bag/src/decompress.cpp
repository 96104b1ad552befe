#include "decompress.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <cstdint>
#include <memory>

namespace ta::bag {
namespace {

// The first output buffer: what the header says, but no more than 64 times
// the input (and 64 KiB at least), so that a damaged size field costs no
// gigabyte before the data runs out; it doubles from there as output comes.
std::size_t initialCapacity(std::size_t in_bytes, std::size_t bound) {
  const std::size_t guess = std::max<std::size_t>(
      std::size_t{64} << 10, in_bytes > (SIZE_MAX >> 7) ? SIZE_MAX : in_bytes * 64);
  return std::min(bound, guess);
}

}  // namespace

bool isZstd(std::string_view bytes) {
  return bytes.size() >= 4 && bytes.substr(0, 4) == std::string_view("\x28\xb5\x2f\xfd", 4);
}

Result<std::string> zstdDecompress(std::string_view in, std::size_t max_bytes,
                                   const std::string& where, bool exact) {
  if (!isZstd(in)) return Error::corrupt(where, "zstd: no zstd frame magic");
  // One context per thread, reset for each use: a fresh one per chunk or
  // message would allocate its window anew every time.
  thread_local std::unique_ptr<ZSTD_DCtx, decltype(&ZSTD_freeDCtx)> ds(ZSTD_createDCtx(),
                                                                       &ZSTD_freeDCtx);
  if (!ds) return Error::internal(where, "zstd: no memory for a decompression context");
  ZSTD_DCtx_reset(ds.get(), ZSTD_reset_session_only);
  std::string out;
  out.resize(std::max<std::size_t>(initialCapacity(in.size(), max_bytes), 1));
  ZSTD_inBuffer src{in.data(), in.size(), 0};
  ZSTD_outBuffer dst{out.data(), out.size(), 0};
  for (;;) {
    if (dst.pos == dst.size && out.size() < max_bytes) {
      out.resize(std::min(max_bytes, out.size() * 2));
      dst.dst = out.data();
      dst.size = out.size();
    }
    // At the bound the output is a one-byte probe: a byte there is one too many.
    char probe;
    ZSTD_outBuffer one{&probe, 1, 0};
    const bool at_bound = dst.pos == dst.size;
    const std::size_t left = ZSTD_decompressStream(ds.get(), at_bound ? &one : &dst, &src);
    if (ZSTD_isError(left))
      return Error::corrupt(where, std::string("zstd: ") + ZSTD_getErrorName(left));
    if (one.pos > 0)
      return Error::corrupt(where,
                            "zstd: decompresses past " + std::to_string(max_bytes) + " bytes");
    if (left == 0 && src.pos == src.size) break;  // every frame whole
    const bool room = at_bound ? one.pos < one.size : dst.pos < dst.size;
    if (src.pos == src.size && room) return Error::corrupt(where, "zstd: truncated frame");
  }
  out.resize(dst.pos);
  if (exact && out.size() != max_bytes) {
    return Error::corrupt(
        where, "zstd: " + std::to_string(out.size()) + " bytes, said " + std::to_string(max_bytes));
  }
  return out;
}

Result<std::string> lz4Decompress(std::string_view in, std::size_t expected,
                                  const std::string& where) {
  // One context per thread, reset for each use: it keeps its block buffer
  // (up to 4 MiB) rather than allocating it for every chunk.
  thread_local std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> ctx(
      [] {
        LZ4F_dctx* raw = nullptr;
        return LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)) ? nullptr : raw;
      }(),
      &LZ4F_freeDecompressionContext);
  if (!ctx) return Error::internal(where, "lz4: no memory for a decompression context");
  LZ4F_resetDecompressionContext(ctx.get());
  std::string out(initialCapacity(in.size(), expected), '\0');
  std::size_t in_pos = 0, out_pos = 0, hint = 1;
  while (hint != 0) {
    if (in_pos == in.size()) return Error::corrupt(where, "lz4: truncated frame");
    if (out_pos == out.size() && out.size() < expected)
      out.resize(std::min(expected, std::max<std::size_t>(out.size() * 2, 1)));
    std::size_t src_size = in.size() - in_pos;
    char spill;
    // Output full but the frame goes on: one byte more is one too many.
    const bool full = out_pos == out.size();
    std::size_t dst_size = full ? 1 : out.size() - out_pos;
    hint = LZ4F_decompress(ctx.get(), full ? &spill : out.data() + out_pos, &dst_size,
                           in.data() + in_pos, &src_size, nullptr);
    if (LZ4F_isError(hint))
      return Error::corrupt(where, std::string("lz4: ") + LZ4F_getErrorName(hint));
    if (full && dst_size > 0)
      return Error::corrupt(where, "lz4: decompresses past " + std::to_string(expected) + " bytes");
    in_pos += src_size;
    out_pos += dst_size;
    if (src_size == 0 && dst_size == 0 && hint != 0)
      return Error::corrupt(where, "lz4: truncated frame");
  }
  if (out_pos != expected) {
    return Error::corrupt(
        where, "lz4: " + std::to_string(out_pos) + " bytes, said " + std::to_string(expected));
  }
  out.resize(out_pos);
  return out;
}

}  // namespace ta::bag
