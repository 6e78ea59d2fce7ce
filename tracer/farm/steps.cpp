#include "tracer/farm/steps.h"

#include "sampler/allocation.h"
#include "sampler/core/output_file.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/maps_file.h"
#include "sampler/format/spp_map.h"
#include "sampler/images/images_loader.h"
#include "sampler/maps.h"
#include "sampler/maps_spool.h"
#include "sampler/record.h"
#include "tracer/flat_image.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>

#include <tbb/task_group.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

namespace fs = std::filesystem;

namespace pixent::farm {

namespace {

constexpr char kEntropyMagic[8] = {'p', 'x', 'e', 'n', 't', 'r', 'o', '1'};

Imath::Box2i frame_window(const FarmRun& run) {
    return Imath::Box2i(Imath::V2i(0, 0),
                        Imath::V2i(run.settings.width - 1, run.settings.height - 1));
}

// Each pixel's entropies, as doubles: the magic, the pixel count, then S[4] and H[4]
// a pixel.
Status write_entropies(const std::string& path, const std::vector<PixelEntropies>& e) {
    return write_atomically(path, [&](const std::string& tmp) -> Status {
        std::ofstream out(tmp, std::ios::binary);
        const uint64_t n = e.size();
        out.write(kEntropyMagic, sizeof kEntropyMagic);
        out.write(reinterpret_cast<const char*>(&n), sizeof n);
        for (const PixelEntropies& p : e) {
            out.write(reinterpret_cast<const char*>(p.S.data()), sizeof p.S);
            out.write(reinterpret_cast<const char*>(p.H.data()), sizeof p.H);
        }
        out.close();
        return out ? Status() : Error{"cannot write"};
    });
}

// A region's entropies file, read a row at a time.
class EntropyRows {
public:
    static Expected<EntropyRows> open(const std::string& path, const Region& r) {
        EntropyRows rows;
        rows.m_path = path;
        rows.m_width = size_t(r.width());
        rows.m_in = std::make_unique<std::ifstream>(path, std::ios::binary);
        char magic[sizeof kEntropyMagic] = {};
        uint64_t n = 0;
        rows.m_in->read(magic, sizeof magic);
        rows.m_in->read(reinterpret_cast<char*>(&n), sizeof n);
        const uint64_t pixels = uint64_t(r.width()) * uint64_t(r.height());
        if (!*rows.m_in || std::memcmp(magic, kEntropyMagic, sizeof magic) != 0 ||
            n != pixels)
            return Error{path + ": not the entropies of " + std::to_string(pixels) +
                         " pixels"};
        return rows;
    }
    // Row `y` of the region (0 at its top) into `out`.
    Status read(int y, PixelEntropies* out) {
        m_in->seekg(std::streamoff(sizeof kEntropyMagic + sizeof(uint64_t) +
                                   size_t(y) * m_width * kPixelBytes));
        for (size_t x = 0; x < m_width; ++x) {
            m_in->read(reinterpret_cast<char*>(out[x].S.data()), sizeof out[x].S);
            m_in->read(reinterpret_cast<char*>(out[x].H.data()), sizeof out[x].H);
        }
        return *m_in ? Status() : Error{m_path + ": truncated"};
    }

private:
    static constexpr size_t kPixelBytes = 8 * sizeof(double);
    std::string m_path;
    size_t m_width = 0;
    std::unique_ptr<std::ifstream> m_in;
};

// The named channels of a region's file through OpenEXR, pixel-interleaved in the
// order of `names`, after checking that the file holds that region.
Expected<std::vector<float>> read_region(const std::string& path, const Region& r,
                                         const std::vector<std::string>& names,
                                         Imf::Header* header_out = nullptr) {
    try {
        Imf::InputFile in(path.c_str(), Imf::globalThreadCount());
        const Imath::Box2i& dw = in.header().dataWindow();
        if (dw.min != r.window.min || dw.max.x - dw.min.x + 1 != r.width() ||
            dw.max.y - dw.min.y + 1 != r.height())
            return Error{path + ": does not hold the region " + region_text(r.window)};
        const size_t nc = names.size();
        const size_t xs = nc * sizeof(float), ys = xs * size_t(r.width());
        std::vector<float> out(size_t(r.width()) * size_t(r.height()) * nc);
        // Pixel (x, y) at base + x * xs + y * ys
        char* base = reinterpret_cast<char*>(out.data()) -
                     ptrdiff_t(dw.min.x) * ptrdiff_t(xs) -
                     ptrdiff_t(dw.min.y) * ptrdiff_t(ys);
        Imf::FrameBuffer fb;
        for (size_t c = 0; c < nc; ++c) {
            if (!in.header().channels().findChannel(names[c]))
                return Error{path + ": no " + names[c] + " channel"};
            fb.insert(names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys));
        }
        in.setFrameBuffer(fb);
        in.readPixels(dw.min.y, dw.max.y);
        if (header_out)
            *header_out = in.header();
        return out;
    } catch (const std::exception& e) {
        return Error{path + ": " + e.what()};
    }
}

// A header attribute's value, `fallback` where the header has none of that type.
template <typename Attribute, typename T>
T attribute(const Imf::Header& header, const char* name, T fallback) {
    const Attribute* a = header.findTypedAttribute<Attribute>(name);
    return a ? T(a->value()) : fallback;
}

// Copies a region's pixels of `channels` floats into the full frame's.
// Copies a region's pixels of `channels` floats into the full frame's, or, with
// `first_row`, into a band of the frame's rows starting there.
void paste(const FarmRun& run, const Region& r, const std::vector<float>& region,
           size_t channels, std::vector<float>& frame, int first_row = 0) {
    for (int y = 0; y < r.height(); ++y)
        std::copy_n(region.begin() + ptrdiff_t(size_t(y) * size_t(r.width()) * channels),
                    size_t(r.width()) * channels,
                    frame.begin() + ptrdiff_t((size_t(r.window.min.y - first_row + y) *
                                                   size_t(run.settings.width) +
                                               size_t(r.window.min.x)) *
                                              channels));
}

// The farm keeps the regions' deep files, never a pass's whole frame: its spp maps name
// the frame's file as one machine's run of the same options does.
std::string deep_source(const FarmRun& run, int pass) {
    return unkept_deep_source(
        (fs::path(run.out_dir_text) / ("pass" + std::to_string(pass) + ".deep.exr"))
            .string(),
        run.options.keep_deep);
}

} // namespace

Status finish_region_pass(const FarmRun& run, int task, int pass) {
    const Region& r = run.regions[size_t(task)];
    const Layout layout = run.layout();
    // The pass read the refinement's spp map and the region's rays so far
    if (pass > 1)
        for (const std::string& marker :
             {layout.allocation_done(pass - 1), layout.pass_done(r, pass - 1)})
            if (Status s = check_marker(marker); !s)
                return s;
    std::vector<std::string> files{layout.image(r, pass), layout.deep(r, pass)};
    if (pass < run.options.passes) {
        // Measure the region's rays
        DeepReaderOptions reader_options;
        for (DeepChannel c : kDeepAovChannels)
            reader_options.wanted[int(c)] = false;
        reader_options.max_memory = run.options.maps.max_memory;
        auto reader = DeepReader::open(layout.deep(r, pass), reader_options);
        if (!reader)
            return Error{reader.error()};
        const size_t row = size_t(r.width()) * kMapChannelCount;
        std::vector<float> maps(row * size_t(r.height()));
        std::vector<PixelEntropies> entropies;
        auto summary = compute_maps(
            **reader, run.options.maps, run.options.criterion,
            [&](int y0, int, std::span<const float> rows) -> Status {
                std::copy(rows.begin(), rows.end(),
                          maps.begin() + ptrdiff_t(size_t(y0 - r.window.min.y) * row));
                return {};
            },
            entropies);
        if (!summary)
            return Error{summary.error()};

        // Write its maps and its pixels' entropies
        if (Status s = write_maps(
                layout.maps(r, pass), *summary,
                [&](int y0, int y1, std::span<float> out) {
                    std::copy_n(maps.begin() +
                                    ptrdiff_t(size_t(y0 - r.window.min.y) * row),
                                size_t(y1 - y0) * row, out.begin());
                    return Status();
                });
            !s)
            return s;
        if (Status s = write_entropies(layout.entropies(r, pass), entropies); !s)
            return s;
        files.push_back(layout.maps(r, pass));
        files.push_back(layout.entropies(r, pass));
    }
    return write_marker(layout.pass_done(r, pass), files);
}

namespace {

// The criterion of refinement `pass` over the whole frame, and its ray counts: the
// terms' maps assembled from the regions, sigma3 (relsigma3, dispsigma3) pooled again
// over the assembled sigma (relsigma, dispsigma): a region alone does not see its
// neighbours, each term of a sum over the frame's
// mean (docs/file-formats.md section 5).
struct FrameCriterion {
    std::vector<float> map;
    std::vector<uint32_t> counts;
};
Expected<FrameCriterion> frame_criterion(const FarmRun& run, int pass) {
    const Criterion& criterion = run.options.criterion;
    std::vector<std::string> names;
    for (const Criterion::Term& t : criterion.terms) {
        const int own = pooled_from(t.channel);
        names.push_back(map_channel_names()[size_t(own >= 0 ? own : t.channel)]);
    }
    names.push_back("spp");
    const size_t n = names.size(), P = size_t(run.settings.width) * run.settings.height;
    std::vector<float> frame(P * n);
    for (const Region& r : run.regions) {
        auto read = read_region(run.layout().maps(r, pass), r, names);
        if (!read)
            return Error{read.error()};
        paste(run, r, *read, n, frame);
    }
    std::vector<std::vector<float>> terms(n - 1, std::vector<float>(P));
    FrameCriterion f;
    f.counts.resize(P);
    for (size_t p = 0; p < P; ++p) {
        for (size_t t = 0; t + 1 < n; ++t)
            terms[t][p] = frame[p * n + t];
        f.counts[p] = uint32_t(frame[p * n + n - 1]);
    }
    for (size_t t = 0; t + 1 < n; ++t)
        if (pooled_from(criterion.terms[t].channel) >= 0)
            terms[t] = pool_sigma_map(terms[t], run.settings.width, run.settings.height);
    f.map = criterion_map(criterion, std::move(terms));
    return f;
}

} // namespace

Status allocate_refinement(const FarmRun& run, int pass) {
    const Layout layout = run.layout();
    for (const Region& r : run.regions)
        if (Status s = check_marker(layout.pass_done(r, pass)); !s)
            return s;
    const std::string criterion = run.options.criterion.name();
    auto frame = frame_criterion(run, pass);
    if (!frame)
        return Error{frame.error()};
    // Each region's share of the frame's criterion and counts
    std::vector<std::vector<float>> maps(run.regions.size());
    std::vector<std::vector<uint32_t>> counts(run.regions.size());
    std::vector<RegionInput> inputs;
    for (size_t k = 0; k < run.regions.size(); ++k) {
        const Region& r = run.regions[k];
        for (int y = r.window.min.y; y <= r.window.max.y; ++y)
            for (int x = r.window.min.x; x <= r.window.max.x; ++x) {
                const size_t p = size_t(y) * size_t(run.settings.width) + size_t(x);
                maps[k].push_back(frame->map[p]);
                counts[k].push_back(frame->counts[p]);
            }
        inputs.push_back(
            {r.window.min.x, r.window.min.y, r.width(), r.height(), maps[k], counts[k]});
    }

    // Give the refinement's share of the budget out over the whole frame
    const size_t pixels = size_t(run.settings.width) * size_t(run.settings.height);
    AllocationOptions allocation;
    allocation.budget = run.options.budget;
    allocation.max_spp = run.options.max_spp;
    allocation.extra = refinement_shares(run.options.budget, pixels,
                                         run.options.passes - 1)[size_t(pass - 1)];
    auto shares =
        allocate_regions(inputs, run.settings.width, run.settings.height, allocation);
    if (!shares)
        return Error{layout.regions_dir() + ": " + shares.error()};

    // Write one spp map per region
    const SppMapInfo info{criterion, deep_source(run, pass), run.options.budget,
                          run.options.max_spp, shares->given};
    std::vector<std::string> files;
    for (size_t k = 0; k < run.regions.size(); ++k) {
        const std::string path = layout.spp(run.regions[k], pass);
        if (Status s =
                write_spp_map(path, run.regions[k].window, shares->target[k], info);
            !s)
            return s;
        files.push_back(path);
    }
    return write_marker(layout.allocation_done(pass), files);
}

namespace {

// A refinement's maps at full frame: the regions' channels pasted in place, the
// summary's image-plane entropies summed over every pixel in the full frame's order.
struct FrameMaps {
    MapsSummary summary;
    // The maps' rows, kMapChannelCount floats a pixel, in a spool as one machine keeps
    // them: in memory up to its budget, on disk past it
    std::unique_ptr<MapsSpool> spool;
    std::vector<uint32_t> target;
    uint64_t given = 0;

    Status rows(int y0, int, std::span<float> out) const {
        return spool->read(size_t(y0), out);
    }
};

// One region of refinement `pass` into the frame: its maps into the band of rows
// from `band_y0`, its targets into `target`, its entropies file opened.
Status add_region(const FarmRun& run, const Region& r, int pass, int band_y0,
                  std::vector<float>& band, std::vector<float>& target, FrameMaps& f,
                  std::vector<EntropyRows>& entropies) {
    const Layout layout = run.layout();
    Imf::Header header;
    auto maps = read_region(layout.maps(r, pass), r, map_channel_names(), &header);
    if (!maps)
        return Error{maps.error()};
    paste(run, r, *maps, kMapChannelCount, band, band_y0);
    f.summary.geometric =
        attribute<Imf::IntAttribute>(header, maps_attribute::kGeometric, 0) != 0;
    auto e = EntropyRows::open(layout.entropies(r, pass), r);
    if (!e)
        return Error{e.error()};
    entropies.push_back(std::move(*e));
    Imf::Header spp_header;
    auto spp = read_region(layout.spp(r, pass), r, {kSppMapChannel}, &spp_header);
    if (!spp)
        return Error{spp.error()};
    paste(run, r, *spp, 1, target);
    f.given = std::stoull(attribute<Imf::StringAttribute>(
        spp_header, spp_map_attribute::kExtra, std::string("0")));
    return {};
}

// The image-plane entropies of the frame, a row at a time from its regions' rows.
Status sum_entropies(const FarmRun& run, std::vector<EntropyRows>& entropies,
                     MapsSummary& summary) {
    std::vector<PixelEntropies> row(size_t(run.settings.width));
    Status read;
    set_image_plane_entropies(
        summary, run.settings.width, run.settings.height,
        [&](int y) {
            for (size_t k = 0; k < run.regions.size() && read; ++k) {
                const Region& r = run.regions[k];
                if (y >= r.window.min.y && y <= r.window.max.y)
                    read = entropies[k].read(y - r.window.min.y,
                                             &row[size_t(r.window.min.x)]);
            }
            return std::span<const PixelEntropies>(row);
        },
        summary.spp);
    return read;
}

Expected<FrameMaps> assemble_maps(const FarmRun& run, int pass) {
    const size_t width = size_t(run.settings.width);
    const size_t pixels = width * size_t(run.settings.height);
    FrameMaps f;
    f.spool = std::make_unique<MapsSpool>(width * kMapChannelCount);
    std::vector<float> target(pixels);
    std::vector<EntropyRows> entropies;
    MapsSummary& s = f.summary;
    s.criterion = run.options.criterion;
    s.spp.resize(pixels);
    auto criterion = frame_criterion(run, pass);
    if (!criterion)
        return Error{criterion.error()};
    s.criterion_map = std::move(criterion->map);
    // sigma3, relsigma3 and dispsigma3 pool each pixel's neighbours, so they are pooled
    // again over the frame
    constexpr std::array<MapChannel, 3> kPooled{MapChannel::sigma3, MapChannel::relsigma3,
                                                MapChannel::dispsigma3};
    std::vector<std::vector<float>> pooled;
    for (MapChannel c : kPooled) {
        const std::string own = map_channel_names()[size_t(pooled_from(int(c)))];
        std::vector<float> values(pixels);
        for (const Region& r : run.regions) {
            auto read = read_region(run.layout().maps(r, pass), r, {own});
            if (!read)
                return Error{read.error()};
            paste(run, r, *read, 1, values);
        }
        pooled.push_back(pool_sigma_map(values, run.settings.width, run.settings.height));
    }

    // A band of the frame's rows at a time: the regions that start at its first row
    // (the regions come row after row)
    std::vector<float> band;
    for (size_t k = 0; k < run.regions.size();) {
        const Imath::Box2i& first = run.regions[k].window;
        const int y0 = first.min.y, rows = first.max.y - first.min.y + 1;
        band.assign(size_t(rows) * width * kMapChannelCount, 0.0f);
        for (; k < run.regions.size() && run.regions[k].window.min.y == y0; ++k)
            if (Status st =
                    add_region(run, run.regions[k], pass, y0, band, target, f, entropies);
                !st)
                return Error{st.error()};
        // The band's counts and criterion, then its rows into the spool
        const size_t p0 = size_t(y0) * width;
        for (size_t p = 0; p < size_t(rows) * width; ++p) {
            s.spp[p0 + p] =
                uint32_t(band[p * kMapChannelCount + size_t(MapChannel::spp)]);
            for (size_t c = 0; c < kPooled.size(); ++c)
                band[p * kMapChannelCount + size_t(kPooled[c])] = pooled[c][p0 + p];
        }
        if (Status st = f.spool->append(band); !st)
            return Error{run.layout().regions_dir() + ": " + st.error()};
    }

    // The summary of the whole frame
    s.data_window = s.display_window = frame_window(run);
    s.options = run.options.maps;
    f.target.assign(target.begin(), target.end());
    if (Status st = sum_entropies(run, entropies, s); !st)
        return Error{st.error()};
    return f;
}

// What the regions' headers say of a pass's rays, for the frame's: the scene and the
// camera, the rays, the fewest and most of a pixel, the regions' times added up.
void add_region_info(const Imf::Header& header, bool first, FlatImageInfo& info) {
    using namespace flat_attribute;
    using Imf::IntAttribute, Imf::StringAttribute, Imf::M44fAttribute;
    const uint64_t rays =
        std::stoull(attribute<StringAttribute>(header, kRays, std::string("0")));
    const uint32_t lo = uint32_t(attribute<IntAttribute>(header, kSppMin, 0));
    const uint32_t hi = uint32_t(attribute<IntAttribute>(header, kSppMax, 0));
    if (first) {
        info.scene =
            attribute<StringAttribute>(header, deep_attribute::kScene, std::string());
        info.camera =
            attribute<StringAttribute>(header, deep_attribute::kCamera, std::string());
        info.world_to_camera =
            attribute<M44fAttribute>(header, "worldToCamera", info.world_to_camera);
        info.world_to_ndc =
            attribute<M44fAttribute>(header, "worldToNDC", info.world_to_ndc);
        info.spp_min = lo;
    }
    info.rays += rays;
    info.spp_min = std::min(info.spp_min, lo);
    info.spp_max = std::max(info.spp_max, hi);
    info.seconds += attribute<Imf::FloatAttribute>(header, kSeconds, 0.0f);
}

// A pass's flat image at full frame, from the regions' images.
Status merge_image(const FarmRun& run, int pass, const std::string& path) {
    std::vector<float> frame(size_t(run.settings.width) * size_t(run.settings.height) *
                             kFlatChannelCount);
    const std::vector<std::string> names(kFlatChannelNames.begin(),
                                         kFlatChannelNames.end());
    FlatImageInfo info;
    for (const Region& r : run.regions) {
        Imf::Header header;
        auto pixels = read_region(run.layout().image(r, pass), r, names, &header);
        if (!pixels)
            return Error{pixels.error()};
        paste(run, r, *pixels, kFlatChannelCount, frame);
        add_region_info(header, &r == &run.regions.front(), info);
    }
    if (pass > 1) {
        info.passes = pass;
        info.criterion = run.options.criterion.name();
    }
    auto out = write_flat_pixels_uncommitted(path, frame_window(run), run.settings.width,
                                             run.settings.height, frame, info);
    if (!out)
        return Error{out.error()};
    return out->commit();
}

// maps.exr and spp.exr of refinement `pass`, as one machine writes them.
Status write_maps_and_spp(const FarmRun& run, const FrameMaps& f, int pass) {
    const Layout layout = run.layout();
    const SppMapInfo info{run.options.criterion.name(), deep_source(run, pass),
                          run.options.budget, run.options.max_spp, f.given};
    return write_maps_and_spp_map(
        layout.path("maps.exr"), f.summary,
        [&](int y0, int y1, std::span<float> out) { return f.rows(y0, y1, out); },
        layout.path("spp.exr"), f.target, info);
}

// The PNG pictures of the maps of refinement 1 (the criterion's, or every one) with its
// sample-count map.
Status write_map_pictures(const FarmRun& run, const FrameMaps& first) {
    const Layout layout = run.layout();
    const auto rows = [&](int y0, int y1, std::span<float> out) {
        return first.rows(y0, y1, out);
    };
    auto images = images_module();
    if (!images)
        return Error{images.error()};
    return run.options.png_all
               ? (*images)->write_png_maps(layout.path("png"), "", first.summary, rows,
                                           first.target, nullptr)
               : (*images)->write_criterion_png_maps(layout.path("png"), first.summary,
                                                     rows, first.target, nullptr);
}

// final.png, and with --png all pass1.png, from the merged flat images.
Status write_flat_pictures(const FarmRun& run) {
    const Layout layout = run.layout();
    auto images = images_module();
    if (!images)
        return Error{images.error()};
    const auto flat = [&](const std::string& name) {
        return (*images)->write_flat_png(layout.path("png/" + name + ".png"),
                                         layout.path(name + ".exr"));
    };
    if (Status s = flat("final"); !s || !run.options.png_all)
        return s;
    return flat("pass1");
}

// The flat images of every pass at full frame, then their pictures.
Status merge_images(const FarmRun& run) {
    const Layout layout = run.layout();
    const int K = run.options.passes;
    for (int p = 1; p <= K; ++p)
        if (Status s = merge_image(run, p, layout.merged_image(p, K)); !s)
            return s;
    return write_flat_pictures(run);
}

// maps.exr and spp.exr of the last refinement, then the pictures of refinement 1's.
// A channel pooled over neighbouring pixels is computed here, on the assembled frame.
Status merge_maps(const FarmRun& run) {
    const int K = run.options.passes;
    auto last = assemble_maps(run, K - 1);
    if (!last)
        return Error{last.error()};
    if (Status s = write_maps_and_spp(run, *last, K - 1); !s)
        return s;
    if (K == 2)
        return write_map_pictures(run, *last);
    auto first = assemble_maps(run, 1);
    if (!first)
        return Error{first.error()};
    return write_map_pictures(run, *first);
}

} // namespace

Status merge_regions(const FarmRun& run) {
    const Layout layout = run.layout();
    const int K = run.options.passes;
    std::vector<std::string> files;

    // What every step before vouched for
    for (int p = 1; p <= K; ++p) {
        for (const Region& r : run.regions)
            if (Status s = check_marker(layout.pass_done(r, p)); !s)
                return s;
        if (p < K)
            if (Status s = check_marker(layout.allocation_done(p)); !s)
                return s;
    }

    // The flat images and the maps, side by side: neither reads what the other writes
    start_images_module();
    Status images, maps;
    tbb::task_group both;
    both.run([&] { images = merge_images(run); });
    both.run([&] { maps = merge_maps(run); });
    both.wait();
    if (!images)
        return images;
    if (!maps)
        return maps;
    for (int p = 1; p <= K; ++p)
        files.push_back(layout.merged_image(p, K));
    files.push_back(layout.path("maps.exr"));
    files.push_back(layout.path("spp.exr"));
    for (const std::string& f : adaptive_outputs(run.options.out_dir))
        if (f.ends_with(".png"))
            files.push_back(f);
    return write_marker(layout.merge_done(), files);
}

} // namespace pixent::farm
