#include "sampler/images/heat_maps.h"

#include "sampler/core/output_file.h"
#include "sampler/images/image_file.h"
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
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace pixent {

namespace {

// Every picture is drawn on one thread: write_png_maps draws them side by side, and
// beside pixent-render's passes OIIO's own fan-out only adds hand-offs
// (docs/performance.md).
constexpr int kPictureThreads = 1;

// `draw` of `src` scaled by 1 / `range`, a scaled copy only when range != 1.
template <typename Draw>
bool draw_scaled(const OIIO::ImageBuf& src, float range, const Draw& draw) {
    if (range == 1)
        return draw(src);
    return draw(OIIO::ImageBufAlgo::mul(src, 1.f / range, {}, kPictureThreads));
}

OIIO::ImageSpec plane_spec(const MapsSummary& summary, int channels) {
    const Imath::Box2i& w = summary.data_window;
    OIIO::ImageSpec spec(w.max.x - w.min.x + 1, w.max.y - w.min.y + 1, channels,
                         OIIO::TypeDesc::FLOAT);
    spec.x = w.min.x;
    spec.y = w.min.y;
    return spec;
}

// A picture's plane: the data window's size, at the origin of the picture drawn from it.
OIIO::ImageSpec picture_spec(const MapsSummary& summary) {
    OIIO::ImageSpec spec = plane_spec(summary, 1);
    spec.x = spec.y = 0;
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

// OIIO's color_map clamps its input to [0, 1] (interpolate_linear), as
// ImageBufAlgo::clamp would, NaN to 0, so the scaled plane is mapped as it is.
bool temperature_map(OIIO::ImageBuf& dst, const OIIO::ImageBuf& src, float range,
                     OIIO::ROI roi) {
    return draw_scaled(src, range, [&](const OIIO::ImageBuf& in) {
        return OIIO::ImageBufAlgo::color_map(dst, in, 0, "blue-red", roi,
                                             kPictureThreads);
    });
}

bool grey_map(OIIO::ImageBuf& dst, const OIIO::ImageBuf& src, float range, bool inverted,
              OIIO::ROI roi) {
    const float black_to_white[] = {0, 0, 0, 1, 1, 1};
    const float white_to_black[] = {1, 1, 1, 0, 0, 0};
    return draw_scaled(src, range, [&](const OIIO::ImageBuf& in) {
        return OIIO::ImageBufAlgo::color_map(dst, in, 0, 2, 3,
                                             inverted ? white_to_black : black_to_white,
                                             roi, kPictureThreads);
    });
}

OIIO::ImageBuf temperature_map(const OIIO::ImageBuf& src, float range) {
    OIIO::ImageBuf dst;
    if (!temperature_map(dst, src, range, {}) && !dst.has_error())
        dst.errorfmt("temperature_map() error");
    return dst;
}

OIIO::ImageBuf grey_map(const OIIO::ImageBuf& src, float range, bool inverted) {
    OIIO::ImageBuf dst;
    if (!grey_map(dst, src, range, inverted, {}) && !dst.has_error())
        dst.errorfmt("grey_map() error");
    return dst;
}

Status write_png(const std::string& path, const OIIO::ImageBuf& image,
                 bool linear_to_srgb) {
    OIIO::ImageBuf out =
        linear_to_srgb
            ? OIIO::ImageBufAlgo::colorconvert(image, "linear", "sRGB", true, "", "",
                                               nullptr, {}, kPictureThreads)
            : image;
    // The bytes made here: ImageBuf::write would make them a scanline at a time on OIIO's
    // pool, whatever the buffer's threads(), 14 000 hand-offs for one set of 128x128 maps
    OIIO::ImageBuf bytes;
    if (!out.has_error())
        OIIO::ImageBufAlgo::copy(bytes, out, OIIO::TypeDesc::UINT8, {}, kPictureThreads);
    if (out.has_error() || bytes.has_error())
        return Error{path + ": " + (out.has_error() ? out : bytes).geterror()};
    // zlib's fastest level: the pictures are a few times larger than at its default, 6,
    // and are written in a third of the time (docs/performance.md)
    bytes.specmod().attribute("png:compressionLevel", 1);
    return write_atomically(path, [&](const std::string& tmp) -> Status {
        return write_image_file(bytes, tmp, OIIO::TypeDesc::UINT8, "png");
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

// The legend's font as a file, looked for once per name in OIIO's font folders; its
// name when none holds it (OIIO then looks itself). OIIO 2.4 searches the folders, every
// file of them, on each call that draws or measures text given by name
// (docs/performance.md). Per name, since $PIXENT_LEGEND_FONT may change in a process.
std::string legend_font_file() {
    static std::mutex mutex;
    static std::map<std::string, std::string> files;
    const std::string name = legend_font();
    std::lock_guard<std::mutex> lock(mutex);
    if (auto it = files.find(name); it != files.end())
        return it->second;
    std::string file = name;
    if (!OIIO::Filesystem::exists(name)) {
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
            if (!found.empty()) {
                file = found;
                break;
            }
        }
    }
    return files.emplace(name, file).first->second;
}

std::string number(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", v);
    return text;
}

} // namespace

OIIO::ImageBuf with_legend(int map_width, int map_height, const DrawMap& draw,
                           const Legend& legend) {
    namespace iba = OIIO::ImageBufAlgo;
    const std::string font = legend_font_file();
    const std::string lo = number(legend.lo), mid = number(legend.mid),
                      hi = number(legend.hi);
    const OIIO::ROI map_roi(0, map_width, 0, map_height, 0, 1, 0, 3);
    auto map_alone = [&] {
        OIIO::ImageBuf map(
            OIIO::ImageSpec(map_width, map_height, 3, OIIO::TypeDesc::FLOAT),
            OIIO::InitializePixels::No);
        draw(map, map_roi);
        return map;
    };
    // Measure the text (no font: the map alone)
    const OIIO::ROI name_size = iba::text_size(legend.name, kFontSize, font);
    if (!name_size.defined())
        return map_alone();
    int numbers_width = 2 * kMargin * 2;
    for (const std::string* t : {&lo, &mid, &hi})
        numbers_width += iba::text_size(*t, kFontSize, font).width();
    const int width =
        std::max(map_width, std::max(name_size.width(), numbers_width) + 2 * kMargin);

    // Lay out the canvas: the map drawn into its top, the legend below
    OIIO::ImageSpec spec(width, map_height + kLegendHeight, 3, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf canvas(spec, OIIO::InitializePixels::No);
    if (!draw(canvas, map_roi))
        return canvas;
    iba::fill(canvas, kBackground,
              OIIO::ROI(0, width, map_height, map_height + kLegendHeight, 0, 1, 0, 3),
              kPictureThreads);
    if (width > map_width) // beside a map narrower than its legend
        iba::fill(canvas, kBackground,
                  OIIO::ROI(map_width, width, 0, map_height, 0, 1, 0, 3),
                  kPictureThreads);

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
    return ok ? canvas : map_alone(); // as when the font cannot be found
}

namespace {

enum class Style { Temperature, Grey, GreyInverted };
struct Picture {
    MapChannel channel;
    Style style;
    float range; // the value drawn red or white; 0: the 99th percentile of the non-zero
                 // values
};

// The paper's figures, and how each is drawn.
constexpr Picture kPaperPictures[] = {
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

} // namespace

float picture_range(MapChannel channel, const OIIO::ImageBuf& plane) {
    for (const Picture& p : kPaperPictures)
        if (p.channel == channel && p.range > 0)
            return p.range;
    return quantile_of_nonzero(plane, 0.99);
}

float picture_range(MapChannel channel, std::span<const float> plane, int width,
                    int height) {
    if (width <= 0 || height <= 0 || plane.size() != size_t(width) * size_t(height))
        return 1;
    const OIIO::ImageSpec spec(width, height, 1, OIIO::TypeDesc::FLOAT);
    return picture_range(channel, OIIO::ImageBuf(spec, const_cast<float*>(plane.data())));
}

float criterion_range(const OIIO::ImageBuf& plane) {
    return quantile_of_nonzero(plane, 0.99);
}

float criterion_range(std::span<const float> plane, int width, int height) {
    if (width <= 0 || height <= 0 || plane.size() != size_t(width) * size_t(height))
        return 1;
    const OIIO::ImageSpec spec(width, height, 1, OIIO::TypeDesc::FLOAT);
    return criterion_range(OIIO::ImageBuf(spec, const_cast<float*>(plane.data())));
}

namespace {

// The maps drawn: the paper's figures, the geometric ones only where the maps were made,
// and each map of the criterion unless it is drawn already or is the image's colour or
// its ray count.
std::vector<Picture> pictures_of(const MapsSummary& summary) {
    std::vector<Picture> pictures(std::begin(kPaperPictures), std::end(kPaperPictures));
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

// The criterion's maps alone, each drawn as pictures_of draws it.
std::vector<Picture> criterion_pictures(const MapsSummary& summary) {
    const std::vector<Picture> all = pictures_of(summary);
    std::vector<Picture> pictures;
    for (const Criterion::Term& term : summary.criterion.terms)
        for (const Picture& p : all)
            if (int(p.channel) == term.channel &&
                std::none_of(pictures.begin(), pictures.end(),
                             [&](const Picture& q) { return q.channel == p.channel; }))
                pictures.push_back(p);
    return pictures;
}

} // namespace

uint32_t png_map_groups(const Criterion& criterion) {
    uint32_t groups = map_groups(criterion);
    for (const Picture& p : kPaperPictures)
        groups |= map_groups(int(p.channel));
    return groups;
}

namespace {

// The image's colour and each picture's plane, in one pass over the maps' rows.
Status gather_planes(const MapsSummary& summary,
                     const std::function<Status(int, int, std::span<float>)>& rows,
                     const std::vector<Picture>& pictures, OIIO::ImageBuf& image,
                     std::vector<OIIO::ImageBuf>& planes) {
    const OIIO::ImageSpec rgb_spec = plane_spec(summary, 3);
    image.reset(rgb_spec, OIIO::InitializePixels::No);
    for (size_t i = 0; i < pictures.size(); ++i)
        planes.emplace_back(picture_spec(summary), OIIO::InitializePixels::No);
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
                 planes[i].set_pixels(
                     OIIO::ROI(0, width, y - rgb_spec.y, y1 - rgb_spec.y, 0, 1, 0, 1),
                     OIIO::TypeDesc::FLOAT, &buffer[size_t(pictures[i].channel)],
                     x_stride);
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
    OIIO::ImageBuf spp(picture_spec(summary), OIIO::InitializePixels::No);
    const OIIO::ImageSpec& spec = spp.spec();
    for (int y = 0; y < spec.height; ++y)
        for (int x = 0; x < spec.width; ++x) {
            const double n = std::max(double(target[size_t(y) * spec.width + x]), lo);
            const float v = float(std::log(n / lo) * scale);
            spp.setpixel(x, y, &v, 1);
        }
    const Legend legend{"spp (log scale)", lo, std::sqrt(lo * hi), hi,
                        [](const OIIO::ImageBuf& ramp) { return temperature_map(ramp); }};
    return with_legend(
        spec.width, spec.height,
        [&spp](OIIO::ImageBuf& dst, OIIO::ROI roi) {
            return temperature_map(dst, spp, 1, roi);
        },
        legend);
}

} // namespace

namespace {

// A map's picture in `style`, `range` drawn red or white, with its legend named `name`.
OIIO::ImageBuf draw_picture(const std::string& name, Style style,
                            const OIIO::ImageBuf& plane, float range) {
    auto colour = [style](OIIO::ImageBuf& dst, const OIIO::ImageBuf& in, float r,
                          OIIO::ROI roi) {
        return style == Style::Temperature
                   ? temperature_map(dst, in, r, roi)
                   : grey_map(dst, in, r, style == Style::GreyInverted, roi);
    };
    const Legend legend{name, 0, range / 2., range, [&](const OIIO::ImageBuf& ramp) {
                            OIIO::ImageBuf bar;
                            colour(bar, ramp, 1, {});
                            return bar;
                        }};
    const OIIO::ImageSpec& spec = plane.spec();
    return with_legend(
        spec.width, spec.height,
        [&](OIIO::ImageBuf& dst, OIIO::ROI roi) {
            return colour(dst, plane, range, roi);
        },
        legend);
}

// write_png_maps of `pictures`, and criterion.png when the criterion mixes maps.
Status write_pictures(const std::string& dir, const std::string& image_name,
                      const MapsSummary& summary,
                      const std::function<Status(int, int, std::span<float>)>& rows,
                      const std::vector<Picture>& pictures,
                      std::span<const uint32_t> target,
                      std::vector<std::string>* written) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec)
        return Error{dir + ": cannot create the folder: " + ec.message()};

    // Gather the planes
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
        jobs.push_back(
            {std::string(map_channel_name(p.channel)), [&p, &plane = planes[i]] {
                 return draw_picture(std::string(map_channel_name(p.channel)), p.style,
                                     plane, picture_range(p.channel, plane));
             }});
    }
    // The weighted sum that shared the rays out, when the criterion mixes maps
    OIIO::ImageBuf criterion;
    if (summary.criterion.terms.size() > 1 &&
        summary.criterion_map.size() == size_t(picture_spec(summary).image_pixels())) {
        criterion.reset(picture_spec(summary), OIIO::InitializePixels::No);
        criterion.set_pixels(criterion.roi(), OIIO::TypeDesc::FLOAT,
                             summary.criterion_map.data());
        jobs.push_back({"criterion", [&criterion, &summary] {
                            return draw_picture(summary.criterion.name(),
                                                Style::Temperature, criterion,
                                                criterion_range(criterion));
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

} // namespace

Status write_png_maps(const std::string& dir, const std::string& image,
                      const MapsSummary& summary,
                      const std::function<Status(int, int, std::span<float>)>& rows,
                      std::span<const uint32_t> target,
                      std::vector<std::string>* written) {
    return write_pictures(dir, image, summary, rows, pictures_of(summary), target,
                          written);
}

Status
write_criterion_png_maps(const std::string& dir, const MapsSummary& summary,
                         const std::function<Status(int, int, std::span<float>)>& rows,
                         std::span<const uint32_t> target,
                         std::vector<std::string>* written) {
    return write_pictures(dir, "", summary, rows, criterion_pictures(summary), target,
                          written);
}

} // namespace pixent
