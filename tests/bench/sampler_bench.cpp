// bench-sampler: how much pixent-sample costs over merely reading its input. Writes a
// deep file of 8 rays a pixel in the contract's layout (docs/file-formats.md section 2),
// times `pixent-sample --maps M.exr -o S.exr --threads 2` on it against a bare OpenEXR
// read of the same file with the same two threads, and reports pixent-sample's peak
// memory at 1080p and at 2160p. Prints figures; asserts nothing.
#include "tests/support/deep_fixture.h"
#include "tests/support/run.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineInputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/argparse.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kRays = 8;

double seconds_since(Clock::time_point start) {
    return std::chrono::duration<double>(Clock::now() - start).count();
}

// A cheap deterministic hash to [0, 1): the noise of the synthetic render.
float noise(uint32_t x, uint32_t y, uint32_t i, uint32_t salt) {
    uint32_t h = x * 0x8da6b343u ^ y * 0xd8163841u ^ i * 0xcb1ab31fu ^ salt * 0x165667b1u;
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return float(h >> 8) * (1.f / 16777216.f);
}

// The rays of a synthetic scene: a ball in front of a wall whose colour runs in smooth
// gradients, a sky band at the top where rays miss, and per-ray noise on all of it.
pixent::test::PixelRays scene(int width, int height) {
    return [width, height](int x, int y, std::vector<pixent::test::FixtureRay>& rays) {
        rays.resize(kRays);
        for (int i = 0; i < kRays; ++i) {
            pixent::test::FixtureRay& r = rays[i];
            const float u = (float(x) + noise(x, y, i, 1)) / float(width);
            const float v = (float(y) + noise(x, y, i, 2)) / float(height);
            const float grain = 0.75f + 0.5f * noise(x, y, i, 3);
            const float du = (u - 0.55f) * float(width) / float(height), dv = v - 0.55f;
            const float ball = du * du + dv * dv;
            if (v < 0.15f) {
                r = {};
                r.r = 0.3f * grain;
                r.g = 0.45f * grain;
                r.b = 0.8f * grain;
            } else if (ball < 0.09f) {
                const float nz = std::sqrt(1.f - ball / 0.09f);
                r.nx = du / 0.3f;
                r.ny = -dv / 0.3f;
                r.nz = nz;
                r.cos = nz;
                r.distance = 3.f - 0.3f * nz;
                r.z = r.distance * (1.f - 0.05f * (du * du + dv * dv));
                const float light =
                    0.1f + 0.9f * std::max(0.f, r.nx * 0.5f + r.ny * 0.5f + nz * 0.7f);
                r.r = light * 0.9f * grain;
                r.g = light * 0.5f * grain;
                r.b = light * 0.2f * grain;
            } else {
                r.nz = 1;
                r.distance = 6.f + 2.f * v;
                r.z = r.distance * 0.97f;
                r.cos = 0.95f - 0.2f * std::abs(u - 0.5f);
                r.r = (0.2f + 0.6f * u) * grain;
                r.g = (0.3f + 0.5f * v) * grain;
                r.b = (0.5f - 0.3f * u) * grain;
                // A light seen directly now and then: the fireflies of a real render.
                if (noise(x, y, i, 4) < 0.002f)
                    r.r = r.g = r.b = 20.f;
            }
        }
        std::stable_sort(rays.begin(), rays.end(),
                         [](const auto& a, const auto& b) { return a.z < b.z; });
    };
}

double write_file(const std::string& path, int width, int height) {
    pixent::test::FixtureOptions o;
    o.data_window = {{0, 0}, {width - 1, height - 1}};
    o.value_type = Imf::FLOAT; // R, G, B, A, Z, distance
    o.normal_type = Imf::HALF; // N.X, N.Y, N.Z, cos
    o.compression = Imf::ZIPS_COMPRESSION;
    o.spp_attribute = kRays;
    const auto start = Clock::now();
    pixent::test::write_deep_fixture(path, o, scene(width, height));
    return seconds_since(start);
}

using pixent::test::own_cpu_seconds;
using pixent::test::RunResult;

RunResult run_sampler(const std::string& exe, const fs::path& dir,
                      const std::string& deep, bool maps = true, bool spp = true,
                      const std::vector<std::string>& extra_env = {}) {
    std::vector<std::string> args = {exe, deep};
    if (maps)
        args.insert(args.end(), {"--maps", (dir / "M.exr").string()});
    if (spp)
        args.insert(args.end(), {"-o", (dir / "S.exr").string()});
    args.insert(args.end(), {"--threads", "2", "--quiet"});
    pixent::test::RunOptions options;
    options.env = extra_env;
    options.capture = false;
    return pixent::test::run(args, options);
}

struct Timing {
    double seconds = INFINITY, cpu = INFINITY;
};

// Every channel of every sample as FLOAT, through OpenEXR alone, in strips of about
// the sampler's chunk size, with OpenEXR's pool at two threads.
Timing bare_read(const std::string& path, double& checksum) {
    const auto start = Clock::now();
    const double cpu_start = own_cpu_seconds();
    Imf::setGlobalThreadCount(2);
    Imf::DeepScanLineInputFile file(path.c_str(), 2);
    const Imath::Box2i w = file.header().dataWindow();
    const int width = w.max.x - w.min.x + 1;
    std::vector<std::string> names;
    for (auto c = file.header().channels().begin(); c != file.header().channels().end();
         ++c)
        names.push_back(c.name());
    const int rows = std::max(1, 65536 / width);
    std::vector<unsigned int> counts;
    std::vector<std::vector<float>> data(names.size());
    std::vector<std::vector<float*>> pointers(names.size());
    checksum = 0;
    for (int y0 = w.min.y; y0 <= w.max.y; y0 += rows) {
        const int y1 = std::min(y0 + rows, w.max.y + 1);
        const size_t pixels = size_t(y1 - y0) * width;
        const ptrdiff_t origin = ptrdiff_t(w.min.x) + ptrdiff_t(y0) * width;
        counts.assign(pixels, 0);
        Imf::DeepFrameBuffer fb;
        fb.insertSampleCountSlice(
            Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data() - origin),
                       sizeof(unsigned), sizeof(unsigned) * width));
        for (size_t c = 0; c < names.size(); ++c) {
            pointers[c].assign(pixels, nullptr);
            fb.insert(names[c],
                      Imf::DeepSlice(Imf::FLOAT,
                                     reinterpret_cast<char*>(pointers[c].data() - origin),
                                     sizeof(float*), sizeof(float*) * width,
                                     sizeof(float)));
        }
        file.setFrameBuffer(fb);
        file.readPixelSampleCounts(y0, y1 - 1);
        size_t total = 0;
        for (unsigned n : counts)
            total += n;
        for (size_t c = 0; c < names.size(); ++c) {
            data[c].resize(total);
            size_t offset = 0;
            for (size_t p = 0; p < pixels; ++p) {
                pointers[c][p] = data[c].data() + offset;
                offset += counts[p];
            }
        }
        file.readPixels(y0, y1 - 1);
        for (size_t c = 0; c < names.size(); ++c)
            if (total && std::isfinite(data[c][total / 2]))
                checksum += data[c][total / 2];
    }
    return {seconds_since(start), own_cpu_seconds() - cpu_start};
}

double mib(long kib) {
    return double(kib) / 1024.0;
}

} // namespace

int main(int argc, const char** argv) {
    std::string dir_text = (fs::temp_directory_path() / "pixent-bench-sampler").string();
    std::string exe = PIXENT_BENCH_PIXENT_SAMPLE;
    bool skip_4k = false, keep = false, stages = false;
    int repeats = 2, width = 1920, height = 1080;
    OIIO::ArgParse ap;
    ap.usage("bench-sampler [--dir DIR] [--repeats N] [--skip-4k] [--keep]")
        .description("Times pixent-sample against a bare OpenEXR read of the same deep "
                     "file (1920x1080, 8 rays a pixel) and reports its peak memory at "
                     "1080p and 2160p.")
        .add_help(true)
        .exit_on_error(false);
    ap.arg("--dir %s:DIR", &dir_text).help("Scratch folder for the files (about 2 GB)");
    ap.arg("--pixent-sample %s:EXE", &exe).help("The pixent-sample to time");
    ap.arg("--size %d:W %d:H", &width, &height)
        .help("Size of the timed file (1920 1080); a small one suits a profiler");
    ap.arg("--repeats %d:N", &repeats).help("Timed runs of each, the fastest kept (2)");
    ap.arg("--skip-4k", &skip_4k).help("Leave out the 3840x2160 memory run");
    ap.arg("--stages", &stages)
        .help("Also time pixent-sample with only -o and with only --maps");
    ap.arg("--keep", &keep).help("Keep the files");
    if (ap.parse_args(argc, argv) < 0) {
        std::fprintf(stderr, "bench-sampler: %s\n", ap.geterror().c_str());
        return 2;
    }
    const fs::path dir(dir_text);
    fs::create_directories(dir);
    Imf::setGlobalThreadCount(2);

    try {
        const std::string hd = (dir / "bench-timed.deep.exr").string();
        std::printf(
            "bench-sampler: %dx%d, %d rays a pixel, ZIPS, FLOAT colour/Z/distance, "
            "HALF normals and cos\n",
            width, height, kRays);
        const double written = write_file(hd, width, height);
        std::printf("  wrote %s: %.0f MiB in %.1f s\n", hd.c_str(),
                    double(fs::file_size(hd)) / (1 << 20), written);
        std::fflush(stdout);

        double checksum = 0;
        bare_read(hd, checksum); // warms the page cache for both
        // Wall time on a shared machine counts other people's work too; the CPU time
        // (user + system over all threads) does not, so both are given.
        Timing best_read, best_sample, best_system_zlib;
        long rss_hd = 0;
        for (int r = 0; r < std::max(repeats, 1); ++r) {
            const Timing read = bare_read(hd, checksum);
            best_read.seconds = std::min(best_read.seconds, read.seconds);
            best_read.cpu = std::min(best_read.cpu, read.cpu);
            const RunResult run = run_sampler(exe, dir, hd);
            if (run.status != 0) {
                std::fprintf(stderr, "bench-sampler: %s failed with status %d\n",
                             exe.c_str(), run.status);
                return 1;
            }
            best_sample.seconds = std::min(best_sample.seconds, run.seconds);
            best_sample.cpu = std::min(best_sample.cpu, run.cpu);
            rss_hd = std::max(rss_hd, run.max_rss_kib);
            // The same program with OpenEXR's ZIP codec on the system zlib, as
            // the bare read has it (sampler/zlib_libdeflate.cpp)
            const RunResult z =
                run_sampler(exe, dir, hd, true, true, {"PIXENT_ZLIB=system"});
            best_system_zlib.seconds = std::min(best_system_zlib.seconds, z.seconds);
            best_system_zlib.cpu = std::min(best_system_zlib.cpu, z.cpu);
        }
        std::printf(
            "                                                         wall       CPU\n");
        std::printf(
            "  bare OpenEXR read, all channels as FLOAT, 2 threads: %7.2f s %7.2f s "
            "(checksum %.6g)\n",
            best_read.seconds, best_read.cpu, checksum);
        std::printf(
            "  pixent-sample --maps M.exr -o S.exr --threads 2:     %7.2f s %7.2f s\n",
            best_sample.seconds, best_sample.cpu);
        std::printf(
            "  ratio pixent-sample / bare read:                     %7.2f   %7.2f   "
            "(target <= 1.25)\n",
            best_sample.seconds / best_read.seconds, best_sample.cpu / best_read.cpu);
        std::printf(
            "  the same, inflating with the system zlib:            %7.2f s %7.2f s "
            "(ratio %.2f)\n",
            best_system_zlib.seconds, best_system_zlib.cpu,
            best_system_zlib.seconds / best_read.seconds);
        std::printf("  peak RSS of pixent-sample at %dx%d:              %7.0f MiB "
                    "(target < 1024)\n",
                    width, height, mib(rss_hd));
        std::fflush(stdout);
        if (stages) {
            const RunResult spp_only = run_sampler(exe, dir, hd, false, true);
            const RunResult maps_only = run_sampler(exe, dir, hd, true, false);
            std::printf("  pixent-sample -o S.exr only (no maps file):          %7.2f s "
                        "%7.2f s\n",
                        spp_only.seconds, spp_only.cpu);
            std::printf("  pixent-sample --maps M.exr only:                     %7.2f s "
                        "%7.2f s\n",
                        maps_only.seconds, maps_only.cpu);
            std::fflush(stdout);
        }
        if (!keep) {
            fs::remove(hd);
            fs::remove(dir / "M.exr");
            fs::remove(dir / "S.exr");
        }

        if (!skip_4k) {
            const std::string uhd = (dir / "bench-2160p.deep.exr").string();
            const double written4 = write_file(uhd, 3840, 2160);
            std::printf("  wrote %s: %.0f MiB in %.1f s\n", uhd.c_str(),
                        double(fs::file_size(uhd)) / (1 << 20), written4);
            const RunResult run = run_sampler(exe, dir, uhd);
            if (run.status != 0) {
                std::fprintf(stderr, "bench-sampler: %s failed with status %d\n",
                             exe.c_str(), run.status);
                return 1;
            }
            std::printf("  pixent-sample at 3840x2160:                          %7.2f s "
                        "%7.2f s\n",
                        run.seconds, run.cpu);
            std::printf(
                "  peak RSS of pixent-sample at 3840x2160:              %7.0f MiB "
                "(target < 1024)\n",
                mib(run.max_rss_kib));
            if (!keep) {
                fs::remove(uhd);
                fs::remove(dir / "M.exr");
                fs::remove(dir / "S.exr");
            }
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench-sampler: %s\n", e.what());
        return 1;
    }
    return 0;
}
