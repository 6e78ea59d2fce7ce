#include "sampler/images/heat_maps.h"

#include "sampler/core/output_file.h"
#include "sampler/images/images_module.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebufalgo.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace pixent {

namespace {

// Every picture is drawn on one thread: write_png_maps draws them side by side, and
// beside pixent-render's passes OIIO's own fan-out only adds hand-offs
// (docs/performance.md).
constexpr int kPictureThreads = 1;

OIIO::ImageBuf scaled(const OIIO::ImageBuf& src, float range) {
    if (range == 1)
        return src;
    return OIIO::ImageBufAlgo::mul(src, 1.f / range, {}, kPictureThreads);
}

OIIO::ImageSpec plane_spec(const MapsSummary& summary, int channels) {
    const Imath::Box2i& w = summary.data_window;
    OIIO::ImageSpec spec(w.max.x - w.min.x + 1, w.max.y - w.min.y + 1, channels,
                         OIIO::TypeDesc::FLOAT);
    spec.x = w.min.x;
    spec.y = w.min.y;
    return spec;
}

// The q-quantile of a plane's non-zero values, through OIIO's histogram: contrast maps
// are mostly 0 with thin critical areas, and their largest values are outliers.
float quantile_of_nonzero(const OIIO::ImageBuf& plane, double q) {
    const auto stats = OIIO::ImageBufAlgo::computePixelStats(plane, {}, kPictureThreads);
    const float hi = stats.max.empty() ? 0.f : stats.max[0];
    if (!(hi > 0))
        return 1;
    const int bins = 1024;
    const auto counts =
        OIIO::ImageBufAlgo::histogram(plane, 0, bins, 0.f, hi, true, {}, kPictureThreads);
    uint64_t total = 0;
    for (auto c : counts)
        total += c;
    uint64_t seen = 0;
    for (int b = 0; b < int(counts.size()); ++b) {
        seen += counts[b];
        if (double(seen) >= q * double(total))
            return hi * float(b + 1) / bins;
    }
    return hi;
}

} // namespace

MapStats map_stats(std::span<const float> map, int width, int height) {
    if (width <= 0 || height <= 0 || map.size() != size_t(width) * size_t(height))
        return {NAN, NAN, NAN};
    const OIIO::ImageSpec spec(width, height, 1, OIIO::TypeDesc::FLOAT);
    const OIIO::ImageBuf image(spec, const_cast<float*>(map.data()));
    const auto stats = OIIO::ImageBufAlgo::computePixelStats(image);
    if (stats.min.empty())
        return {};
    return {stats.min[0], stats.avg[0], stats.max[0]};
}

OIIO::ImageBuf temperature_map(const OIIO::ImageBuf& src, float range) {
    return OIIO::ImageBufAlgo::color_map(OIIO::ImageBufAlgo::clamp(scaled(src, range),
                                                                   0.f, 1.f, false, {},
                                                                   kPictureThreads),
                                         0, "blue-red", {}, kPictureThreads);
}

OIIO::ImageBuf grey_map(const OIIO::ImageBuf& src, float range, bool inverted) {
    const float black_to_white[] = {0, 0, 0, 1, 1, 1};
    const float white_to_black[] = {1, 1, 1, 0, 0, 0};
    return OIIO::ImageBufAlgo::color_map(
        OIIO::ImageBufAlgo::clamp(scaled(src, range), 0.f, 1.f, false, {},
                                  kPictureThreads),
        0, 2, 3, inverted ? white_to_black : black_to_white, {}, kPictureThreads);
}

Status write_png(const std::string& path, const OIIO::ImageBuf& image,
                 bool linear_to_srgb) {
    OIIO::ImageBuf out =
        linear_to_srgb
            ? OIIO::ImageBufAlgo::colorconvert(image, "linear", "sRGB", true, "", "",
                                               nullptr, {}, kPictureThreads)
            : image;
    if (out.has_error())
        return Error{path + ": " + out.geterror()};
    // zlib's fastest level: the pictures are a few times larger than at its default, 6,
    // and are written in a third of the time (docs/performance.md)
    out.specmod().attribute("png:compressionLevel", 1);
    out.threads(kPictureThreads);
    return write_atomically(path, [&](const std::string& tmp) -> Status {
        if (!out.write(tmp, OIIO::TypeDesc::UINT8, "png"))
            return Error{out.geterror()};
        return {};
    });
}

namespace {

// The legend's layout, in pixels (docs/file-formats.md, "PNG pictures").
constexpr int kFontSize = 12;
constexpr int kMargin = 4;
constexpr int kBarTop = 20, kBarHeight = 10, kNumbersBaseline = 44;
constexpr float kBackground[] = {0.15f, 0.15f, 0.15f};

std::string legend_font() {
    const char* font = std::getenv("PIXENT_LEGEND_FONT");
    return font && *font ? font : "DejaVuSans";
}

// The legend's font as a file, looked for once in OIIO's font folders; its name when
// none holds it (OIIO then looks itself). OIIO 2.4 searches the folders, every file of
// them, on each call that draws or measures text given by name (docs/performance.md).
const std::string& legend_font_file() {
    static const std::string file = [] {
        const std::string name = legend_font();
        if (OIIO::Filesystem::exists(name))
            return name;
        std::vector<std::string> dirs;
        if (const char* env = std::getenv("OPENIMAGEIO_FONTS"))
            OIIO::Filesystem::searchpath_split(env, dirs, true);
        if (const char* home = std::getenv("HOME"))
            dirs.push_back(std::string(home) + "/fonts");
        for (const char* d : {"/usr/share/fonts", "/usr/local/share/fonts",
                              "/Library/Fonts", "/System/Library/Fonts"})
            dirs.emplace_back(d);
        for (const char* ext : {".ttf", ".ttc", ".otf", ".pfa", ".pfb"}) {
            const std::string found =
                OIIO::Filesystem::searchpath_find(name + ext, dirs, true, true);
            if (!found.empty())
                return found;
        }
        return name;
    }();
    return file;
}

std::string number(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", v);
    return text;
}

} // namespace

OIIO::ImageBuf with_legend(const OIIO::ImageBuf& map, const Legend& legend) {
    namespace iba = OIIO::ImageBufAlgo;
    const std::string& font = legend_font_file();
    const std::string lo = number(legend.lo), mid = number(legend.mid),
                      hi = number(legend.hi);
    // Measure the text (no font: the map alone)
    const OIIO::ROI name_size = iba::text_size(legend.name, kFontSize, font);
    if (!name_size.defined())
        return map;
    int numbers_width = 2 * kMargin * 2;
    for (const std::string* t : {&lo, &mid, &hi})
        numbers_width += iba::text_size(*t, kFontSize, font).width();
    const int map_width = map.spec().width, map_height = map.spec().height;
    const int width =
        std::max(map_width, std::max(name_size.width(), numbers_width) + 2 * kMargin);

    // Lay out the canvas: the map above, the legend below
    OIIO::ImageSpec spec(width, map_height + kLegendHeight, 3, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf canvas(spec);
    iba::fill(canvas, kBackground, {}, kPictureThreads);
    iba::paste(canvas, 0, 0, 0, 0, map, {}, kPictureThreads);

    // Draw the colour bar and the text
    OIIO::ImageBuf ramp(
        OIIO::ImageSpec(width - 2 * kMargin, kBarHeight, 1, OIIO::TypeDesc::FLOAT));
    const float zero[] = {0}, one[] = {1};
    iba::fill(ramp, zero, one, zero, one, {}, kPictureThreads);
    iba::paste(canvas, kMargin, map_height + kBarTop, 0, 0, legend.colour(ramp), {},
               kPictureThreads);
    const float white[] = {1, 1, 1};
    bool ok = iba::render_text(canvas, kMargin, map_height + kFontSize + 2, legend.name,
                               kFontSize, font, white, iba::TextAlignX::Left,
                               iba::TextAlignY::Baseline, 0, {}, kPictureThreads);
    const int y = map_height + kNumbersBaseline;
    ok = ok && iba::render_text(canvas, kMargin, y, lo, kFontSize, font, white,
                                iba::TextAlignX::Left, iba::TextAlignY::Baseline, 0, {},
                                kPictureThreads);
    ok = ok && iba::render_text(canvas, width / 2, y, mid, kFontSize, font, white,
                                iba::TextAlignX::Center, iba::TextAlignY::Baseline, 0, {},
                                kPictureThreads);
    ok = ok && iba::render_text(canvas, width - kMargin, y, hi, kFontSize, font, white,
                                iba::TextAlignX::Right, iba::TextAlignY::Baseline, 0, {},
                                kPictureThreads);
    return ok ? canvas : map;
}

namespace {

enum class Style { Temperature, Grey, GreyInverted };
struct Picture {
    MapChannel channel;
    Style style;
    float range; // the value drawn red or white; 0: the 99th percentile of the non-zero
                 // values
};

// The maps drawn, and how: the paper's figures, the geometric ones only where the maps
// were made, and each map of the criterion unless it is drawn already or is the image's
// colour or its ray count.
std::vector<Picture> pictures_of(const MapsSummary& summary) {
    std::vector<Picture> pictures = {
        {MapChannel::Q, Style::Temperature, 1},
        {MapChannel::C, Style::Temperature, 0},
        {MapChannel::CB, Style::Temperature, 0},
        {MapChannel::p, Style::Temperature, 0},
        {MapChannel::blend, Style::Temperature, 0},
        {MapChannel::var, Style::Temperature, 0},
        {MapChannel::Qg, Style::GreyInverted, 1},
        {MapChannel::Cg, Style::Temperature, 1},
        {MapChannel::CgB, Style::Grey, 1},
        {MapChannel::CgL, Style::Grey, float(kLogContrastCap)},
        {MapChannel::pd, Style::Grey, 1}};
    if (!summary.geometric)
        std::erase_if(pictures, [](const Picture& p) {
            return p.channel == MapChannel::Qg || p.channel == MapChannel::Cg ||
                   p.channel == MapChannel::CgB || p.channel == MapChannel::CgL;
        });
    for (const Criterion::Term& term : summary.criterion.terms) {
        if (term.channel <= int(MapChannel::spp))
            continue;
        const MapChannel criterion = MapChannel(term.channel);
        const bool listed =
            std::any_of(pictures.begin(), pictures.end(),
                        [&](const Picture& p) { return p.channel == criterion; });
        if (!listed)
            pictures.push_back({criterion, Style::Temperature, 0});
    }
    return pictures;
}

// The image's colour and each picture's plane, in one pass over the maps' rows.
Status gather_planes(const MapsSummary& summary,
                     const std::function<Status(int, int, std::span<float>)>& rows,
                     const std::vector<Picture>& pictures, OIIO::ImageBuf& image,
                     std::vector<OIIO::ImageBuf>& planes) {
    const OIIO::ImageSpec rgb_spec = plane_spec(summary, 3);
    image.reset(rgb_spec);
    for (size_t i = 0; i < pictures.size(); ++i)
        planes.emplace_back(plane_spec(summary, 1));
    const int width = rgb_spec.width;
    std::vector<float> buffer;
    for (int y = rgb_spec.y; y < rgb_spec.y + rgb_spec.height; y += 64) {
        const int y1 = std::min(y + 64, rgb_spec.y + rgb_spec.height);
        buffer.resize(size_t(y1 - y) * width * kMapChannelCount);
        if (Status s = rows(y, y1, buffer); !s)
            return s;
        // Each plane takes its channel of the rows, kMapChannelCount floats apart
        const OIIO::ROI roi(rgb_spec.x, rgb_spec.x + width, y, y1, 0, 1, 0, 3);
        const OIIO::stride_t x_stride = kMapChannelCount * sizeof(float);
        bool ok = image.set_pixels(roi, OIIO::TypeDesc::FLOAT, buffer.data(), x_stride);
        for (size_t i = 0; i < planes.size(); ++i)
            ok = ok &&
                 planes[i].set_pixels(OIIO::ROI(roi.xbegin, roi.xend, y, y1, 0, 1, 0, 1),
                                      OIIO::TypeDesc::FLOAT,
                                      &buffer[size_t(pictures[i].channel)], x_stride);
        if (!ok)
            return Error{summary.path + ": cannot gather the maps' pictures"};
    }
    return {};
}

// The rays each pixel gets, from the fewest (blue) to the most (red) on a log scale:
// most pixels get few extra rays, a few get many.
OIIO::ImageBuf sample_count_picture(const MapsSummary& summary,
                                    std::span<const uint32_t> target) {
    const auto [min, max] = std::minmax_element(target.begin(), target.end());
    const double lo = std::max(1u, *min), hi = std::max(double(*max), lo);
    const double scale = hi > lo ? 1 / std::log(hi / lo) : 0;
    OIIO::ImageBuf spp(plane_spec(summary, 1));
    const OIIO::ImageSpec& spec = spp.spec();
    for (int y = 0; y < spec.height; ++y)
        for (int x = 0; x < spec.width; ++x) {
            const double n = std::max(double(target[size_t(y) * spec.width + x]), lo);
            const float v = float(std::log(n / lo) * scale);
            spp.setpixel(spec.x + x, spec.y + y, &v, 1);
        }
    const Legend legend{"spp (log scale)", lo, std::sqrt(lo * hi), hi,
                        [](const OIIO::ImageBuf& ramp) { return temperature_map(ramp); }};
    return with_legend(temperature_map(spp), legend);
}

} // namespace

Status write_png_maps(const std::string& dir, const std::string& image_name,
                      const MapsSummary& summary,
                      const std::function<Status(int, int, std::span<float>)>& rows,
                      std::span<const uint32_t> target,
                      std::vector<std::string>* written) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec)
        return Error{dir + ": cannot create the folder: " + ec.message()};

    // Gather the planes
    const std::vector<Picture> pictures = pictures_of(summary);
    OIIO::ImageBuf image;
    std::vector<OIIO::ImageBuf> planes;
    if (Status s = gather_planes(summary, rows, pictures, image, planes); !s)
        return s;

    // Draw and write the pictures side by side, each on one thread
    struct Job {
        std::string name;
        std::function<OIIO::ImageBuf()> draw;
        bool srgb = false;
    };
    std::vector<Job> jobs;
    if (!image_name.empty())
        jobs.push_back({image_name, [&image] { return image; }, true});
    for (size_t i = 0; i < pictures.size(); ++i) {
        const Picture& p = pictures[i];
        const std::string name(map_channel_name(p.channel));
        jobs.push_back({name, [&p, &plane = planes[i], name] {
                            const float range =
                                p.range > 0 ? p.range : quantile_of_nonzero(plane, 0.99);
                            auto colour = [&p](const OIIO::ImageBuf& in, float r) {
                                return p.style == Style::Temperature
                                           ? temperature_map(in, r)
                                           : grey_map(in, r,
                                                      p.style == Style::GreyInverted);
                            };
                            const Legend legend{name, 0, range / 2., range,
                                                [&](const OIIO::ImageBuf& ramp) {
                                                    return colour(ramp, 1);
                                                }};
                            return with_legend(colour(plane, range), legend);
                        }});
    }
    if (!target.empty())
        jobs.push_back({"spp", [&] { return sample_count_picture(summary, target); }});
    std::vector<Status> done(jobs.size());
    std::vector<std::string> paths(jobs.size());
    tbb::parallel_for(size_t(0), jobs.size(), [&](size_t j) {
        paths[j] = (std::filesystem::path(dir) / (jobs[j].name + ".png")).string();
        done[j] = write_png(paths[j], jobs[j].draw(), jobs[j].srgb);
    });
    for (size_t j = 0; j < jobs.size(); ++j) {
        if (!done[j])
            return done[j];
        if (written)
            written->push_back(paths[j]);
    }
    return {};
}

} // namespace pixent
