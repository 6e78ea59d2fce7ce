// pixent-sample: deep ray samples in, the paper's metric maps and a sample-count map out.

#include "sampler/allocation.h"
#include "sampler/core/cli.h"
#include "sampler/core/memory_limit.h"
#include "sampler/core/output_file.h"
#include "sampler/format/exr_output.h"
#include "sampler/format/spp_map.h"
#include "sampler/images/images_loader.h"
#include "sampler/maps.h"
#include "sampler/maps_spool.h"

#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/argparse.h>
#include <OpenImageIO/strutil.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <future>
#include <memory>
#include <optional>
#include <unistd.h>

namespace {

constexpr const char* kProgram = "pixent-sample";

constexpr const char* kExample = R"(
Example: the paper's workflow, 8 uniform rays then 24 more on average:
  pixent-trace scene.gltf --spp 8 -o pass1.exr --deep pass1.deep.exr
  pixent-sample pass1.deep.exr --maps maps.exr -o spp.exr --png png/
  pixent-trace scene.gltf --spp-map spp.exr --resume pass1.deep.exr -o final.exr

Criteria (--criterion): any channel of the maps file, e.g. blend (default), C, CB,
Cg, CgB, CgL, Q, p, pd, mitchell, var, C.R, CB.G. Exit status: 0 on success, 1 when
a file cannot be read or written, 2 for bad command-line usage.)";

int usage_error(const std::string& message) {
    return pixent::cli::usage_error(kProgram, message);
}

} // namespace

int main(int argc, const char** argv) {
    std::string deep_path, maps_path, spp_path, png_dir, criterion_name = "blend";
    std::string delta_text, blend_text, weights_text,
        budget_text = "24", max_spp_text = "1024", max_memory_text;
    pixent::cli::CommonOptions common;
    std::vector<std::string> positional;

    OIIO::ArgParse ap;
    ap.usage("pixent-sample DEEP.exr [--maps MAPS.exr] [-o SPP.exr] [--criterion MAP] "
             "[--delta D]\n              [--blend CB+CgB] [--weights 0.4,0.3,0.6] "
             "[--budget 24] [--max-spp 1024]\n              [--png DIR] [--threads N] "
             "[--quiet]")
        .description(
            "Computes every measure of Rigau, Feixas and Sbert, \"New contrast "
            "measures for pixel supersampling\", from the rays of a deep OpenEXR "
            "file, and shares out the next pass's rays by one of them.")
        .epilog(kExample)
        .add_help(false)
        .exit_on_error(false);
    ap.arg("DEEP.exr").hidden().action([&](OIIO::cspan<const char*> a) {
        positional.emplace_back(a[0]);
    });
    ap.arg("--maps %s:MAPS.exr", &maps_path)
        .help("Write the metric maps (docs/file-formats.md section 4)");
    ap.arg("-o %s:SPP.exr", &spp_path).help("Write the sample-count map");
    ap.arg("--criterion %s:MAP", &criterion_name)
        .help("Map that shares the rays out (blend)");
    ap.arg("--delta %s:D", &delta_text).help("δ of eq. 20's blend, in [0, 1] (0.5)");
    ap.arg("--blend %s:PAIR", &blend_text)
        .help("Blend terms: C or CB, + Cg, CgB or CgL (CB+CgB)");
    ap.arg("--weights %s:R,G,B", &weights_text).help("Colour weights α (0.4,0.3,0.6)");
    ap.arg("--budget %s:B", &budget_text).help("Average extra rays per pixel (24)");
    ap.arg("--max-spp %s:N", &max_spp_text).help("No pixel's target above N (1024)");
    ap.arg("--max-memory %s:BYTES", &max_memory_text)
        .help(
            "Refuse inputs needing more (K/M/G suffix; default half of physical memory)");
    ap.arg("--png %s:DIR", &png_dir).help("Write the paper's pictures as PNG into DIR");
    pixent::cli::add_common_options(ap, common);
    if (auto done = pixent::cli::parse_command_line(ap, argc, argv, kProgram,
                                                    PIXENT_VERSION, common))
        return *done;
    if (positional.size() != 1)
        return usage_error(positional.empty() ? "no deep file given"
                                              : "one deep file at a time");
    deep_path = positional[0];

    // Check every option before reading anything.
    pixent::MapsOptions options;
    if (auto s =
            pixent::parse_maps_options(delta_text, blend_text, weights_text, options);
        !s)
        return usage_error(s.error());
    const int criterion = pixent::map_channel_index(criterion_name);
    if (criterion < 0)
        return usage_error("--criterion: unknown map '" + criterion_name + "' (one of: " +
                           OIIO::Strutil::join(pixent::map_channel_names(), ", ") + ")");
    pixent::AllocationOptions allocation;
    if (!OIIO::Strutil::string_is_float(budget_text) &&
        !OIIO::Strutil::string_is_int(budget_text))
        return usage_error("--budget: '" + budget_text +
                           "' is not a non-negative number");
    allocation.budget = OIIO::Strutil::stod(budget_text);
    if (!(allocation.budget >= 0) || !std::isfinite(allocation.budget))
        return usage_error("--budget: '" + budget_text +
                           "' is not a non-negative number");
    int max_spp = 0;
    if (!OIIO::Strutil::string_is_int(max_spp_text) ||
        (max_spp = OIIO::Strutil::stoi(max_spp_text)) < 1)
        return usage_error("--max-spp: '" + max_spp_text + "' is not a positive integer");
    allocation.max_spp = uint32_t(max_spp);
    if (auto s = allocation.validate(); !s)
        return usage_error(s.error());
    options.max_memory = pixent::default_max_memory();
    if (!max_memory_text.empty()) {
        auto bytes = pixent::parse_memory_size(max_memory_text);
        if (!bytes)
            return usage_error("--max-memory: '" + max_memory_text + "' is not a size");
        options.max_memory = *bytes;
    }

    std::vector<std::string> outputs;
    for (const std::string* out : {&maps_path, &spp_path})
        if (!out->empty())
            outputs.push_back(*out);
    for (const std::string& out : outputs)
        if (auto s = pixent::check_not_input(out, {deep_path}); !s)
            return pixent::cli::fail(kProgram, s.error());
    if (!maps_path.empty() && !spp_path.empty())
        if (auto s = pixent::check_not_input(spp_path, {maps_path}); !s)
            return usage_error("-o and --maps name the same file");

    pixent::cli::keep_freed_memory();
    pixent::cli::Threads thread_control(common.threads);
    // compute_maps reads chunks side by side, one reader per thread, each inflating in
    // the thread that reads it: OpenEXR's own pool would only add hand-offs.
    Imf::setGlobalThreadCount(0);
    pixent::cli::install_interrupt_handler();

    pixent::DeepReaderOptions reader_options;
    reader_options.max_memory = options.max_memory;
    for (pixent::DeepChannel c :
         {pixent::DeepChannel::NX, pixent::DeepChannel::NY, pixent::DeepChannel::NZ})
        reader_options.wanted[int(c)] = false;
    auto reader = pixent::DeepReader::open(deep_path, reader_options);
    if (!reader)
        return pixent::cli::fail(kProgram, reader.error());

    // The maps file is written as its rows come, and its header's image-plane
    // entropies, known only at the end, are set when it is finished. The PNG maps need
    // the rows again: they wait in a spool.
    std::unique_ptr<pixent::FloatExrStream> maps_file;
    if (!maps_path.empty()) {
        pixent::MapsSummary placeholder;
        placeholder.data_window = (*reader)->data_window();
        placeholder.display_window = (*reader)->header().displayWindow();
        placeholder.options = options;
        auto created =
            pixent::FloatExrStream::create(maps_path, pixent::maps_spec(placeholder));
        if (!created)
            return pixent::cli::fail(kProgram, created.error());
        maps_file = std::move(*created);
    }
    const size_t row_floats = size_t((*reader)->width()) * pixent::kMapChannelCount;
    std::optional<pixent::MapsSpool> spool;
    if (!png_dir.empty())
        spool.emplace(row_floats);
    pixent::cli::ProgressBar bar("pixent-sample", !common.quiet);
    auto summary = pixent::compute_maps(
        **reader, options, criterion,
        [&](int y0, int y1, std::span<const float> rows) -> pixent::Status {
            // The pipeline's stop: a failing sink ends it after the current chunks.
            if (pixent::cli::interrupted())
                return pixent::Error{"interrupted"};
            if (maps_file)
                if (auto s = maps_file->write_rows(y0, y1, rows); !s)
                    return s;
            return spool ? spool->append(rows) : pixent::Status{};
        },
        [&](double f) { bar.update(f); });
    bar.done();
    if (pixent::cli::interrupted())
        return pixent::cli::interrupted_exit(kProgram);
    if (!summary)
        return pixent::cli::fail(kProgram, summary.error());
    for (const std::string& w : summary->warnings)
        std::fprintf(stderr, "%s: %s: warning: %s\n", kProgram, deep_path.c_str(),
                     w.c_str());
    // The heat maps and the summary's statistics need OIIO's image library: it loads
    // while the files are finished.
    pixent::cli::ImagesLoader images;
    if (!png_dir.empty() || !common.quiet)
        images.start();

    const int y_min = summary->data_window.min.y;
    auto spooled_rows = [&](int y0, int, std::span<float> out) -> pixent::Status {
        if (auto s = spool->read(size_t(y0 - y_min), out); !s)
            return pixent::Error{deep_path + ": " + s.error()};
        return {};
    };

    // Write every output; after a failure, remove the ones already written.
    std::vector<std::string> written;
    auto fail_cleanly = [&](const std::string& message) {
        std::error_code ec;
        for (const std::string& f : written)
            std::filesystem::remove(f, ec);
        if (pixent::cli::interrupted())
            return pixent::cli::interrupted_exit(kProgram);
        return pixent::cli::fail(kProgram, message);
    };
    // The maps file's commit (fsync, rename, fsync of the folder) waits on the disk, for
    // about 0.2 s at 1080p: the allocation and the sample-count file's encoding run
    // meanwhile, and that file is committed after it, so the two fsyncs never contend.
    std::future<pixent::Status> maps_committed;
    if (maps_file) {
        if (auto s = maps_file->close(pixent::maps_spec(*summary)); !s)
            return fail_cleanly(s.error());
        maps_committed =
            std::async(std::launch::async, [&maps_file] { return maps_file->commit(); });
    }
    const pixent::Allocation shares =
        pixent::allocate(summary->criterion_map, summary->spp, allocation);
    pixent::Expected<std::unique_ptr<pixent::FloatExrStream>> spp_file{nullptr};
    if (!spp_path.empty() && !pixent::cli::interrupted()) {
        pixent::SppMapInfo info{criterion_name, deep_path, allocation.budget,
                                allocation.max_spp, shares.given};
        spp_file = pixent::write_spp_map_uncommitted(spp_path, summary->data_window,
                                                     shares.target, info);
    }
    if (maps_committed.valid()) {
        if (auto s = maps_committed.get(); !s)
            return fail_cleanly(s.error());
        written.push_back(maps_path);
    }
    if (!spp_file)
        return fail_cleanly(spp_file.error());
    if (pixent::cli::interrupted())
        return fail_cleanly("interrupted");
    if (*spp_file) {
        if (auto s = (*spp_file)->commit(); !s)
            return fail_cleanly(s.error());
        written.push_back(spp_path);
    }
    if (pixent::cli::interrupted())
        return fail_cleanly("interrupted");
    if (!png_dir.empty()) {
        auto module = images.get();
        if (!module)
            return fail_cleanly(module.error());
        if (auto s = (*module)->write_png_maps(png_dir, "image", *summary, spooled_rows,
                                               shares.target, &written);
            !s)
            return fail_cleanly(s.error());
    }

    if (!common.quiet) {
        const Imath::Box2i& w = summary->data_window;
        const int width = w.max.x - w.min.x + 1, height = w.max.y - w.min.y + 1;
        // The files are written: a module that will not load costs only the statistics.
        auto module = images.get();
        if (!module)
            std::fprintf(stderr, "%s: warning: %s: no criterion statistics\n", kProgram,
                         module.error().c_str());
        std::printf("%s: %s\n", kProgram, deep_path.c_str());
        std::printf("  pixels      %zu (%dx%d), rays %llu (%.2f per pixel)\n",
                    summary->spp.size(), width, height, (unsigned long long)summary->rays,
                    double(summary->rays) /
                        double(std::max<size_t>(summary->spp.size(), 1)));
        if (module) {
            const pixent::MapStats stats =
                (*module)->map_stats(summary->criterion_map, width, height);
            std::printf("  criterion   %s: min %.6g, mean %.6g, max %.6g\n",
                        criterion_name.c_str(), stats.min, stats.mean, stats.max);
        }
        std::printf(
            "  extra rays  %llu given of %llu (budget %g per pixel, max-spp %u)\n",
            (unsigned long long)shares.given, (unsigned long long)shares.requested,
            allocation.budget, allocation.max_spp);
        std::printf("  HT (eq. 5)  R %.4f  G %.4f  B %.4f  geometry %.4f bits\n",
                    summary->HT[0], summary->HT[1], summary->HT[2], summary->HTg);
        std::printf("  HI (eq. 7)  R %.4f  G %.4f  B %.4f  geometry %.4f bits\n",
                    summary->HI[0], summary->HI[1], summary->HI[2], summary->HIg);
    }
    return 0;
}
