#include "sampler/run/sample.h"

#include "sampler/core/output_file.h"
#include "sampler/format/exr_output.h"
#include "sampler/format/spp_map.h"
#include "sampler/images/images_loader.h"
#include "sampler/maps_spool.h"

#include <filesystem>
#include <memory>
#include <optional>

namespace pixent {

namespace {

bool stopped(const SampleOptions& o) {
    return o.stop && o.stop->load();
}

// The outputs written so far; after a failure they are removed.
class Outputs {
public:
    void add(const std::string& path) { m_written.push_back(path); }
    std::vector<std::string>* list() { return &m_written; }
    Error fail(const std::string& message) {
        std::error_code ec;
        for (const std::string& f : m_written)
            std::filesystem::remove(f, ec);
        m_written.clear();
        return Error{message};
    }

private:
    std::vector<std::string> m_written;
};

Expected<std::unique_ptr<DeepReader>> open_deep(const SampleOptions& o) {
    DeepReaderOptions reader_options;
    reader_options.max_memory = o.maps.max_memory;
    reader_options.part = o.part;
    for (DeepChannel c : kDeepAovChannels)
        reader_options.wanted[int(c)] = false;
    return DeepReader::open(o.deep_path, reader_options);
}

// The maps file, created before its rows are computed: its header's image-plane
// entropies, known only at the end, are set when it is finished.
Expected<std::unique_ptr<FloatExrStream>> create_maps_file(const SampleOptions& o,
                                                           const DeepReader& reader) {
    MapsSummary so_far;
    so_far.data_window = reader.data_window();
    so_far.display_window = reader.header().displayWindow();
    so_far.options = o.maps;
    FloatExrSpec spec = maps_spec(so_far);
    copy_source_attributes(reader.header(), spec.header);
    return FloatExrStream::create(o.maps_path, spec);
}

// Computes the maps, writing their rows to the maps file as they come and keeping
// them in `spool` (when given) for the pictures.
Expected<MapsSummary> compute(const SampleOptions& o, DeepReader& reader,
                              FloatExrStream* maps_file, MapsSpool* spool,
                              const Progress& progress) {
    return compute_maps(
        reader, o.maps, o.criterion,
        [&](int y0, int y1, std::span<const float> rows) -> Status {
            // The pipeline's stop: a failing sink ends it after the current chunks.
            if (stopped(o))
                return Error{"interrupted"};
            if (maps_file)
                if (Status s = maps_file->write_rows(y0, y1, rows); !s)
                    return s;
            return spool ? spool->append(rows) : Status{};
        },
        progress);
}

// Commits the maps file on a thread of its own while the rays are shared out and the
// sample-count map is encoded, then commits that map after it: both or neither.
Status write_files(const SampleOptions& o, const MapsSummary& summary,
                   const Imf::Header& source, std::unique_ptr<FloatExrStream>& maps_file,
                   Allocation& shares, Outputs& outputs) {
    PendingOutput maps_output;
    if (maps_file) {
        FloatExrSpec spec = maps_spec(summary);
        copy_source_attributes(source, spec.header);
        if (Status s = maps_file->close(spec); !s)
            return s;
        maps_output = {o.maps_path, [&] { return maps_file->commit(); },
                       [&] { maps_file.reset(); }};
    }
    std::unique_ptr<FloatExrStream> spp_file;
    auto encode_spp_map = [&]() -> Expected<PendingOutput> {
        shares = allocate(summary.criterion_map, summary.spp, o.allocation);
        if (!o.spp_path.empty() && !stopped(o)) {
            const SppMapInfo info{o.criterion.name(), o.deep_path, o.allocation.budget,
                                  o.allocation.max_spp, shares.given};
            auto file = write_spp_map_uncommitted(o.spp_path, summary.data_window,
                                                  shares.target, info);
            if (!file)
                return Error{file.error()};
            spp_file = std::move(*file);
        }
        if (stopped(o)) {
            spp_file.reset();
            return Error{"interrupted"};
        }
        if (!spp_file)
            return PendingOutput{};
        return PendingOutput{o.spp_path, [&] { return spp_file->commit(); },
                             [&] { spp_file.reset(); }};
    };
    if (Status s = commit_in_order(maps_output, encode_spp_map); !s)
        return s;
    for (const std::string* path : {&o.maps_path, &o.spp_path})
        if (!path->empty())
            outputs.add(*path);
    if (stopped(o))
        return Error{"interrupted"};
    return {};
}

// Writes the PNG pictures of the maps kept in `spool` and of the sample-count map.
Status draw_pictures(const SampleOptions& o, const SampleResult& result, MapsSpool& spool,
                     cli::ImagesLoader& images, Outputs& outputs) {
    auto module = images.get();
    if (!module)
        return Error{module.error()};
    const int y_min = result.summary.data_window.min.y;
    auto spooled_rows = [&](int y0, int, std::span<float> out) -> Status {
        if (Status s = spool.read(size_t(y0 - y_min), out); !s)
            return Error{o.deep_path + ": " + s.error()};
        return {};
    };
    return (*module)->write_png_maps(o.png_dir, "image", result.summary, spooled_rows,
                                     result.shares.target, outputs.list());
}

// The criterion's minimum, mean and maximum, or why they are missing.
void measure_criterion(SampleResult& result, cli::ImagesLoader& images) {
    const Imath::Box2i& w = result.summary.data_window;
    auto module = images.get();
    if (!module) {
        result.statistics_error = module.error();
        return;
    }
    result.statistics = (*module)->map_stats(
        result.summary.criterion_map, w.max.x - w.min.x + 1, w.max.y - w.min.y + 1);
}

} // namespace

Expected<SampleResult> run_sample(const SampleOptions& o,
                                  const SampleCallbacks& callbacks) {
    // Open the deep file and create the maps file
    auto reader = open_deep(o);
    if (!reader)
        return Error{reader.error()};
    std::unique_ptr<FloatExrStream> maps_file;
    if (!o.maps_path.empty()) {
        auto created = create_maps_file(o, **reader);
        if (!created)
            return Error{created.error()};
        maps_file = std::move(*created);
    }

    // Compute the maps; the pictures need their rows again, kept in a spool
    std::optional<MapsSpool> spool;
    if (!o.png_dir.empty())
        spool.emplace(size_t((*reader)->width()) * kMapChannelCount);
    auto summary = compute(o, **reader, maps_file.get(), spool ? &*spool : nullptr,
                           callbacks.progress);
    if (stopped(o))
        return Error{"interrupted"};
    if (!summary)
        return Error{summary.error()};
    SampleResult result;
    result.summary = std::move(*summary);
    if (callbacks.computed)
        callbacks.computed(result.summary);

    // The pictures and the statistics need OIIO's image library: it loads while the
    // files are finished
    cli::ImagesLoader images;
    if (!o.png_dir.empty() || o.statistics)
        images.start();

    // Share the rays out, write the files, then draw the pictures
    Outputs outputs;
    if (Status s = write_files(o, result.summary, (*reader)->header(), maps_file,
                               result.shares, outputs);
        !s)
        return outputs.fail(s.error());
    if (spool)
        if (Status s = draw_pictures(o, result, *spool, images, outputs); !s)
            return outputs.fail(s.error());
    if (o.statistics)
        measure_criterion(result, images);
    result.written = *outputs.list();
    return result;
}

} // namespace pixent
