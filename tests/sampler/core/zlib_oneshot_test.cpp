// zlib's one-shot calls answered by igzip and libdeflate (sampler/zlib_oneshot.cpp):
// the streams are zlib's format both ways, level 1 is igzip's, the error codes
// are libz's own, and OpenEXR's ZIP codecs really do call the replacements.
#include "tests/support/scratch.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <isa-l/igzip_lib.h>
#include <libdeflate.h>
#include <zlib.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <random>
#include <vector>

namespace {

using Bytes = std::vector<unsigned char>;

// Half noise, half runs: something deflate has to work at.
Bytes sample_data(size_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    Bytes b(n);
    for (size_t i = 0; i < n; ++i)
        b[i] = (i / 64) % 2 ? (unsigned char)(rng() & 0x0f) : (unsigned char)(i / 4096);
    return b;
}

// libz's own functions, behind the ones this executable defines.
template <typename Fn>
Fn libz(const char* name) {
    return reinterpret_cast<Fn>(dlsym(RTLD_NEXT, name));
}
using CompressFn = int (*)(Bytef*, uLongf*, const Bytef*, uLong, int);
using UncompressFn = int (*)(Bytef*, uLongf*, const Bytef*, uLong);

// Inflate with zlib's streaming API, which nothing replaces.
Bytes stream_inflate(const Bytes& in, size_t expected) {
    Bytes out(expected + 16);
    z_stream z{};
    EXPECT_EQ(inflateInit(&z), Z_OK);
    z.next_in = const_cast<Bytef*>(in.data());
    z.avail_in = uInt(in.size());
    z.next_out = out.data();
    z.avail_out = uInt(out.size());
    EXPECT_EQ(inflate(&z, Z_FINISH), Z_STREAM_END);
    out.resize(z.total_out);
    inflateEnd(&z);
    return out;
}

Bytes stream_deflate(const Bytes& in, int level) {
    Bytes out(compressBound(uLong(in.size())));
    z_stream z{};
    EXPECT_EQ(deflateInit(&z, level), Z_OK);
    z.next_in = const_cast<Bytef*>(in.data());
    z.avail_in = uInt(in.size());
    z.next_out = out.data();
    z.avail_out = uInt(out.size());
    EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
    out.resize(z.total_out);
    deflateEnd(&z);
    return out;
}

} // namespace

TEST(ZlibOneShot, TheExecutablesDefinitionsAreTheOnesBound) {
    // What the dynamic linker hands libOpenEXR is what the global scope finds.
    EXPECT_EQ(dlsym(RTLD_DEFAULT, "compress2"), reinterpret_cast<void*>(&compress2));
    EXPECT_EQ(dlsym(RTLD_DEFAULT, "uncompress"), reinterpret_cast<void*>(&uncompress));
    const auto z_compress2 = libz<CompressFn>("compress2");
    ASSERT_NE(z_compress2, nullptr);
    EXPECT_NE(reinterpret_cast<void*>(z_compress2), reinterpret_cast<void*>(&compress2));
}

TEST(ZlibOneShot, ItsStreamsInflateWithZlibAtEveryLevel) {
    const Bytes in = sample_data(300000, 1);
    for (int level : {Z_DEFAULT_COMPRESSION, 0, 1, 4, 6, 9}) {
        uLongf n = compressBound(uLong(in.size()));
        Bytes out(n);
        ASSERT_EQ(compress2(out.data(), &n, in.data(), uLong(in.size()), level), Z_OK)
            << level;
        out.resize(n);
        if (level != 0) {
            EXPECT_LT(out.size(), in.size() * 3 / 4) << level;
        }
        EXPECT_EQ(stream_inflate(out, in.size()), in) << level;
    }
    uLongf n = compressBound(uLong(in.size()));
    Bytes out(n);
    ASSERT_EQ(compress(out.data(), &n, in.data(), uLong(in.size())), Z_OK);
    out.resize(n);
    EXPECT_EQ(stream_inflate(out, in.size()), in);
}

TEST(ZlibOneShot, LevelOneIsIgzipsAndTheOtherLevelsLibdeflates) {
    const Bytes in = sample_data(250000, 6);
    auto ours = [&](int level) {
        uLongf n = compressBound(uLong(in.size()));
        Bytes out(n);
        EXPECT_EQ(compress2(out.data(), &n, in.data(), uLong(in.size()), level), Z_OK);
        out.resize(n);
        return out;
    };
    // igzip's own level 1, called here directly
    Bytes igzip(compressBound(uLong(in.size())));
    {
        auto s = std::make_unique<isal_zstream>();
        std::vector<uint8_t> level_buf(ISAL_DEF_LVL1_DEFAULT);
        isal_deflate_stateless_init(s.get());
        s->level = 1;
        s->level_buf = level_buf.data();
        s->level_buf_size = uint32_t(level_buf.size());
        s->gzip_flag = IGZIP_ZLIB;
        s->end_of_stream = 1;
        s->next_in = const_cast<uint8_t*>(in.data());
        s->avail_in = uint32_t(in.size());
        s->next_out = igzip.data();
        s->avail_out = uint32_t(igzip.size());
        ASSERT_EQ(isal_deflate_stateless(s.get()), COMP_OK);
        igzip.resize(s->total_out);
    }
    auto libdeflate = [&](int level) {
        libdeflate_compressor* c = libdeflate_alloc_compressor(level);
        Bytes out(libdeflate_zlib_compress_bound(c, in.size()));
        out.resize(
            libdeflate_zlib_compress(c, in.data(), in.size(), out.data(), out.size()));
        libdeflate_free_compressor(c);
        return out;
    };
    EXPECT_EQ(ours(1), igzip);
    EXPECT_NE(ours(1), libdeflate(1));
    for (int level : {2, 4, 9})
        EXPECT_EQ(ours(level), libdeflate(level)) << level;
    EXPECT_EQ(stream_inflate(igzip, in.size()), in);
}

TEST(ZlibOneShot, AnEmptyInputIsAnEmptyStream) {
    for (int level : {1, 6}) {
        const Bytes none;
        uLongf n = compressBound(0);
        Bytes out(n);
        ASSERT_EQ(compress2(out.data(), &n, none.data(), 0, level), Z_OK) << level;
        out.resize(n);
        EXPECT_TRUE(stream_inflate(out, 0).empty()) << level;
    }
}

TEST(ZlibOneShot, ItInflatesZlibsStreams) {
    const Bytes in = sample_data(200000, 2);
    for (int level : {1, 6, 9}) {
        const Bytes packed = stream_deflate(in, level);
        Bytes out(in.size());
        uLongf n = uLongf(out.size());
        ASSERT_EQ(uncompress(out.data(), &n, packed.data(), uLong(packed.size())), Z_OK);
        EXPECT_EQ(n, in.size());
        EXPECT_EQ(out, in);
    }
}

TEST(ZlibOneShot, IncompressibleDataStillFitsZlibsBound) {
    // libdeflate's worst case is a little above compressBound; the call then
    // falls back to libz, which always fits.
    std::mt19937 rng(3);
    Bytes in(1 << 20);
    for (auto& b : in)
        b = (unsigned char)rng();
    for (int level : {1, 6}) {
        uLongf n = compressBound(uLong(in.size()));
        Bytes out(n);
        ASSERT_EQ(compress2(out.data(), &n, in.data(), uLong(in.size()), level), Z_OK);
        EXPECT_LE(n, compressBound(uLong(in.size())));
        out.resize(n);
        EXPECT_EQ(stream_inflate(out, in.size()), in);
    }
}

TEST(ZlibOneShot, ErrorsAreLibzsOwn) {
    const auto z_compress2 = libz<CompressFn>("compress2");
    const auto z_uncompress = libz<UncompressFn>("uncompress");
    ASSERT_NE(z_compress2, nullptr);
    ASSERT_NE(z_uncompress, nullptr);
    const Bytes in = sample_data(50000, 4);
    uLongf n = compressBound(uLong(in.size()));
    Bytes packed(n);
    ASSERT_EQ(compress2(packed.data(), &n, in.data(), uLong(in.size()), 6), Z_OK);
    packed.resize(n);

    auto both = [&](const Bytes& src, size_t room) {
        Bytes a(room + 1), b(room + 1);
        uLongf na = uLongf(room), nb = uLongf(room);
        const int ra = uncompress(a.data(), &na, src.data(), uLong(src.size()));
        const int rb = z_uncompress(b.data(), &nb, src.data(), uLong(src.size()));
        EXPECT_EQ(ra, rb);
        return ra;
    };
    EXPECT_EQ(both(packed, in.size() - 1), Z_BUF_ERROR); // no room for the last byte
    Bytes corrupt = packed;
    corrupt[corrupt.size() / 2] ^= 0x5a;
    corrupt[corrupt.size() - 1] ^= 0x01; // and the Adler-32
    EXPECT_EQ(both(corrupt, in.size()), Z_DATA_ERROR);
    Bytes truncated(packed.begin(), packed.begin() + ptrdiff_t(packed.size() / 2));
    const int r = both(truncated, in.size());
    EXPECT_TRUE(r == Z_DATA_ERROR || r == Z_BUF_ERROR) << r;

    // No room for any stream, at igzip's level and at libdeflate's
    for (int level : {1, 6}) {
        Bytes a(16), b(16);
        uLongf na = 16, nb = 16;
        EXPECT_EQ(compress2(a.data(), &na, in.data(), uLong(in.size()), level),
                  z_compress2(b.data(), &nb, in.data(), uLong(in.size()), level))
            << level;
    }

    // Levels outside zlib's range are refused as zlib refuses them.
    Bytes out(compressBound(uLong(in.size())));
    uLongf na = uLongf(out.size()), nb = na;
    EXPECT_EQ(compress2(out.data(), &na, in.data(), uLong(in.size()), 10),
              z_compress2(out.data(), &nb, in.data(), uLong(in.size()), 10));
    EXPECT_EQ(na, nb);
}

TEST(ZlibOneShot, OpenExrZipFilesRoundTrip) {
    // OpenEXR's ZIP and ZIPS codecs, writing and reading through the
    // replacements, give back every bit.
    const auto dir = pixent::test::scratch_dir();
    const int w = 97, h = 41;
    std::mt19937 rng(5);
    // Noise in the low bits of a smooth ramp, as rendered pixels have
    std::uniform_int_distribution<int> u(0, 15);
    std::vector<float> pixels(size_t(w) * h);
    for (size_t i = 0; i < pixels.size(); ++i)
        pixels[i] = float(i % size_t(w)) + float(u(rng)) / 16.0f;
    for (Imf::Compression c : {Imf::ZIP_COMPRESSION, Imf::ZIPS_COMPRESSION}) {
        const std::string path = (dir / (std::to_string(int(c)) + ".exr")).string();
        {
            Imf::Header header(w, h);
            header.compression() = c;
            header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
            Imf::OutputFile out(path.c_str(), header);
            Imf::FrameBuffer fb;
            fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(pixels.data()),
                                      sizeof(float), sizeof(float) * w));
            out.setFrameBuffer(fb);
            out.writePixels(h);
        }
        std::vector<float> back(pixels.size(), -1.0f);
        Imf::InputFile in(path.c_str());
        Imf::FrameBuffer fb;
        fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(back.data()),
                                  sizeof(float), sizeof(float) * w));
        in.setFrameBuffer(fb);
        in.readPixels(0, h - 1);
        EXPECT_EQ(back, pixels);
        // And the file is smaller than its pixels: the codec really ran.
        EXPECT_LT(std::filesystem::file_size(path), pixels.size() * sizeof(float));
    }
}
