// zlib's one-shot calls, compress, compress2 and uncompress, answered for pixent's
// programs by ISA-L's igzip (level 1) and libdeflate (the other levels, inflating). An
// executable that links this file defines the three symbols, and the dynamic linker binds
// libOpenEXR's calls to them instead of libz's; the streaming API stays libz's. The
// output is an ordinary zlib stream. A call that igzip or libdeflate cannot complete goes
// on to the next, and in the end to libz's own function (dlsym(RTLD_NEXT)), so every
// result and error code stays zlib's. PIXENT_ZLIB: "system" sends every call to libz,
// "libdeflate" deflates level 1 with libdeflate too. Why: docs/performance.md, "zlib
// calls".
#include <dlfcn.h>
#include <isa-l/igzip_lib.h>
#include <libdeflate.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace {

using CompressFn = int (*)(Bytef*, uLongf*, const Bytef*, uLong, int);
using UncompressFn = int (*)(Bytef*, uLongf*, const Bytef*, uLong);

template <typename Fn>
Fn next_definition(const char* name) {
    return reinterpret_cast<Fn>(dlsym(RTLD_NEXT, name));
}

enum class Route { Fast, Libdeflate, System };

Route route() {
    static const Route r = [] {
        const char* v = std::getenv("PIXENT_ZLIB");
        if (v && std::strcmp(v, "system") == 0)
            return Route::System;
        if (v && std::strcmp(v, "libdeflate") == 0)
            return Route::Libdeflate;
        return Route::Fast;
    }();
    return r;
}

// igzip's level 1, in one call: the stream state (80 KiB) and the level's
// working buffer are the thread's own. Returns the stream's length, or 0 where
// it does not fit.
size_t igzip_level1(const Bytef* source, uLong source_len, Bytef* dest, uLongf room) {
    constexpr uLong kMax = std::numeric_limits<uint32_t>::max();
    if (source_len > kMax)
        return 0;
    struct State {
        isal_zstream stream;
        std::vector<uint8_t> level_buf = std::vector<uint8_t>(ISAL_DEF_LVL1_DEFAULT);
    };
    thread_local const std::unique_ptr<State> state = std::make_unique<State>();
    isal_zstream& s = state->stream;
    isal_deflate_stateless_init(&s);
    s.level = 1;
    s.level_buf = state->level_buf.data();
    s.level_buf_size = uint32_t(state->level_buf.size());
    s.gzip_flag = IGZIP_ZLIB;
    s.flush = NO_FLUSH;
    s.end_of_stream = 1;
    s.next_in = const_cast<Bytef*>(source);
    s.avail_in = uint32_t(source_len);
    s.next_out = dest;
    s.avail_out = uint32_t(std::min<uLongf>(room, kMax));
    return isal_deflate_stateless(&s) == COMP_OK ? size_t(s.total_out) : 0;
}

struct FreeCompressor {
    void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};
struct FreeDecompressor {
    void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

// One compressor per zlib level (1..9) and one decompressor per thread:
// OpenEXR compresses a file's chunks on its own worker threads.
libdeflate_compressor* compressor(int level) {
    thread_local std::array<std::unique_ptr<libdeflate_compressor, FreeCompressor>, 10> c;
    auto& slot = c[size_t(level)];
    if (!slot)
        slot.reset(libdeflate_alloc_compressor(level));
    return slot.get();
}

libdeflate_decompressor* decompressor() {
    thread_local std::unique_ptr<libdeflate_decompressor, FreeDecompressor> d(
        libdeflate_alloc_decompressor());
    return d.get();
}

int zlib_compress2(Bytef* dest, uLongf* dest_len, const Bytef* source, uLong source_len,
                   int level) {
    static const CompressFn fn = next_definition<CompressFn>("compress2");
    return fn ? fn(dest, dest_len, source, source_len, level) : Z_STREAM_ERROR;
}

} // namespace

extern "C" {

int compress2(Bytef* dest, uLongf* dest_len, const Bytef* source, uLong source_len,
              int level) {
    // zlib's default level is 6; levels outside 0..9 are zlib's to refuse.
    // Level 0 (stored blocks) is left to zlib as well.
    const int lv = level == Z_DEFAULT_COMPRESSION ? 6 : level;
    if (lv == 1 && route() == Route::Fast) {
        if (const size_t n = igzip_level1(source, source_len, dest, *dest_len)) {
            *dest_len = uLongf(n);
            return Z_OK;
        }
    }
    if (lv >= 1 && lv <= 9 && route() != Route::System) {
        if (libdeflate_compressor* c = compressor(lv)) {
            const size_t n =
                libdeflate_zlib_compress(c, source, source_len, dest, *dest_len);
            if (n > 0) {
                *dest_len = uLongf(n);
                return Z_OK;
            }
        }
    }
    return zlib_compress2(dest, dest_len, source, source_len, level);
}

int compress(Bytef* dest, uLongf* dest_len, const Bytef* source, uLong source_len) {
    return compress2(dest, dest_len, source, source_len, Z_DEFAULT_COMPRESSION);
}

int uncompress(Bytef* dest, uLongf* dest_len, const Bytef* source, uLong source_len) {
    if (libdeflate_decompressor* d =
            route() != Route::System ? decompressor() : nullptr) {
        size_t n = 0;
        if (libdeflate_zlib_decompress(d, source, source_len, dest, *dest_len, &n) ==
            LIBDEFLATE_SUCCESS) {
            *dest_len = uLongf(n);
            return Z_OK;
        }
    }
    static const UncompressFn fn = next_definition<UncompressFn>("uncompress");
    return fn ? fn(dest, dest_len, source, source_len) : Z_DATA_ERROR;
}

} // extern "C"
