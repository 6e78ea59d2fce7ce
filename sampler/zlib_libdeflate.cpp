// zlib's one-shot calls, compress, compress2 and uncompress, answered by
// libdeflate, for pixent's programs.
//
// OpenEXR 3.1's ZIP and ZIPS codecs call these three functions, once per chunk.
// libdeflate does the same work in about half the time (README, Performance), and
// OpenEXR 3.2 moved to it for that reason. An executable that links this file
// defines the three symbols itself, and the dynamic linker then binds libOpenEXR's
// calls to them instead of to libz's, the way zlib-ng's compatibility build replaces
// zlib. The streaming API (deflate, inflate) stays libz's, for every library.
//
// The output is an ordinary zlib stream, which any zlib reads. A call that
// libdeflate cannot complete (the output does not fit, the input is not a
// valid stream) is handed to libz's own function, found with
// dlsym(RTLD_NEXT), so every result and error code stays zlib's.
//
// PIXENT_ZLIB=system in the environment sends every call to libz, for
// comparisons (bench-sampler times both).
#include <dlfcn.h>
#include <libdeflate.h>
#include <zlib.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <memory>

namespace {

using CompressFn = int (*)(Bytef*, uLongf*, const Bytef*, uLong, int);
using UncompressFn = int (*)(Bytef*, uLongf*, const Bytef*, uLong);

template <typename Fn>
Fn next_definition(const char* name) {
    return reinterpret_cast<Fn>(dlsym(RTLD_NEXT, name));
}

bool use_libdeflate() {
    static const bool yes = [] {
        const char* v = std::getenv("PIXENT_ZLIB");
        return !(v && std::strcmp(v, "system") == 0);
    }();
    return yes;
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
    if (lv >= 1 && lv <= 9 && use_libdeflate()) {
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
    if (libdeflate_decompressor* d = use_libdeflate() ? decompressor() : nullptr) {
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
