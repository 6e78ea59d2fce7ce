// pixent.imageio: an OpenImageIO reader that shows a deep ray-sample file as the flat
// float image of its metric maps (docs/file-formats.md section 4). `NAME.pixent` stands
// for the deep file `NAME`. The maps come from the sampler library; this file only caches
// and serves them.
#include "oiioplugin/pixent_pvt.h"

#include "sampler/core/huge_pages.h"
#include "sampler/core/memory_limit.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/maps_file.h"
#include "sampler/images/heat_maps.h"

#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfTestFile.h>
#include <OpenEXR/ImfVecAttribute.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <list>
#include <mutex>

namespace pixent::plugin {

namespace {

std::atomic<int> g_computations{0};
std::atomic<uint32_t> g_last_groups{0};

// PIXENT_DEBUG set (and not "0"): one line on stderr per computation, for tests that
// count them across a tool's several opens.
bool debug_enabled() {
    const char* value = std::getenv("PIXENT_DEBUG");
    return value && *value && std::strcmp(value, "0") != 0;
}

// The OIIO spec of the maps image: the windows, the channels in their order, and the
// header's attributes as OIIO's OpenEXR reader would show them.
OIIO::ImageSpec image_spec(const FloatExrSpec& exr) {
    const Imath::Box2i& w = exr.data_window();
    const Imath::Box2i& d = exr.header.displayWindow();
    OIIO::ImageSpec spec(exr.width(), exr.height(), int(exr.channels.size()),
                         OIIO::TypeDesc::FLOAT);
    spec.x = w.min.x;
    spec.y = w.min.y;
    spec.full_x = d.min.x;
    spec.full_y = d.min.y;
    spec.full_width = d.max.x - d.min.x + 1;
    spec.full_height = d.max.y - d.min.y + 1;
    spec.channelnames = exr.channels;
    spec.alpha_channel = -1;
    spec.z_channel = -1;
    static const char* const kCompressions[] = {"none",  "rle", "zips", "zip",  "piz",
                                                "pxr24", "b44", "b44a", "dwaa", "dwab"};
    const int c = int(exr.header.compression());
    if (c >= 0 && c < int(std::size(kCompressions)))
        spec.attribute("compression", kCompressions[c]);
    // The deep file's source attributes, named as OIIO's OpenEXR reader names them
    static const std::pair<const char*, const char*> kSourceNames[] = {
        {"view", "view"},
        {"owner", "Copyright"},
        {"Copyright", "Copyright"},
        {"comments", "ImageDescription"}};
    for (const auto& [exr_name, oiio_name] : kSourceNames)
        if (const auto* t = exr.header.findTypedAttribute<Imf::StringAttribute>(exr_name))
            spec.attribute(oiio_name, t->value());
    for (auto a = exr.header.begin(); a != exr.header.end(); ++a) {
        const std::string_view name = a.name();
        if (!OIIO::Strutil::starts_with(name, kAttributePrefix))
            continue;
        const Imf::Attribute& value = a.attribute();
        if (auto* f = dynamic_cast<const Imf::FloatAttribute*>(&value))
            spec.attribute(name, f->value());
        else if (auto* i = dynamic_cast<const Imf::IntAttribute*>(&value))
            spec.attribute(name, i->value());
        else if (auto* t = dynamic_cast<const Imf::StringAttribute*>(&value))
            spec.attribute(name, t->value());
        else if (auto* v = dynamic_cast<const Imf::V3fAttribute*>(&value))
            spec.attribute(name, OIIO::TypeVector, &v->value().x);
    }
    return spec;
}

// A message from the sampler names the deep file; make sure of it.
std::string naming(const std::string& message, const std::string& path) {
    if (message.find(path) != std::string::npos)
        return message;
    return path + ": " + message;
}

// What makes two computations give the same maps.
struct CacheKey {
    std::string path; // canonical
    uintmax_t size = 0;
    int64_t mtime = 0; // file clock ticks
    Rgb weights{};
    double delta = 0;
    ColourTerm colour{};
    GeometryTerm geometry{};
    uint64_t max_memory = 0;
    int part = 0;
    std::string criterion; // Criterion::name(), "" for none
    bool operator==(const CacheKey&) const = default;
};

struct CacheEntry {
    CacheKey key;
    std::shared_ptr<CachedMaps> maps;
};

class MapsCache {
public:
    Expected<std::shared_ptr<CachedMaps>> get(const std::string& deep_path,
                                              const MapsOptions& options, int part,
                                              std::span<const int> channels,
                                              const Criterion& criterion);
    uint64_t bytes();

private:
    void evict_locked();

    std::mutex m_mutex;
    std::list<CacheEntry> m_entries; // most recently used first
};

MapsCache& maps_cache() {
    static MapsCache cache;
    return cache;
}

Expected<CacheKey> make_key(const std::string& deep_path, const MapsOptions& options,
                            int part, const Criterion& criterion) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::path canonical = fs::canonical(deep_path, ec);
    if (ec)
        return Error{deep_path + ": " + ec.message()};
    if (!fs::is_regular_file(canonical, ec))
        return Error{deep_path + ": not a regular file"};
    CacheKey key;
    key.path = canonical.string();
    key.size = fs::file_size(canonical, ec);
    if (ec)
        return Error{deep_path + ": " + ec.message()};
    auto mtime = fs::last_write_time(canonical, ec);
    if (ec)
        return Error{deep_path + ": " + ec.message()};
    key.mtime = mtime.time_since_epoch().count();
    key.weights = options.weights;
    key.delta = options.delta;
    key.colour = options.colour;
    key.geometry = options.geometry;
    key.max_memory = options.max_memory;
    key.part = part;
    key.criterion = criterion.empty() ? "" : criterion.name();
    return key;
}

} // namespace

CachedMaps::CachedMaps(std::string deep_path, const MapsOptions& options, int part,
                       Criterion criterion)
    : m_deep_path(std::move(deep_path)), m_options(options), m_part(part),
      m_criterion(std::move(criterion)) {}

bool CachedMaps::has_spec() const {
    std::lock_guard<std::mutex> lock(m_mutex);
    return m_has_spec;
}

std::shared_ptr<const MapPlane> CachedMaps::plane(int channel) const {
    std::lock_guard<std::mutex> lock(m_mutex);
    return m_planes[size_t(channel)];
}

std::shared_ptr<const MapPlane> CachedMaps::criterion_plane() const {
    std::lock_guard<std::mutex> lock(m_mutex);
    return m_criterion_plane;
}

Status CachedMaps::ensure(std::span<const int> channels, bool spares) {
    std::lock_guard<std::mutex> lock(m_mutex);
    std::vector<int> missing;
    for (int c : channels)
        if (!m_planes[size_t(c)] &&
            std::find(missing.begin(), missing.end(), c) == missing.end())
            missing.push_back(c);
    const bool criterion = !m_criterion.empty() && !m_criterion_plane;
    try {
        if (Status s = take_spares(missing); !s)
            return s;
        if (m_has_spec && missing.empty() && !criterion)
            return {};
        // The spec's image-plane entropies need the colour and geometry maps
        uint32_t groups = m_has_spec ? 0u : uint32_t(kColourMaps | kGeometryMaps);
        for (int c : missing)
            groups |= map_groups(c);
        if (criterion)
            groups |= map_groups(m_criterion);
        return compute(groups, missing, criterion, spares && !m_has_spec);
    } catch (const std::exception& e) {
        return Error{naming(e.what(), m_deep_path)};
    } catch (...) {
        return Error{m_deep_path + ": unknown error while computing the maps"};
    }
}

// The planes of the channels of `missing` that the spares hold, out of them; those
// channels leave `missing`. Called with m_mutex held.
Status CachedMaps::take_spares(std::vector<int>& missing) {
    if (!m_spares)
        return {};
    std::vector<std::pair<size_t, int>> taken; // (place in a spare pixel, channel)
    for (int c : missing) {
        auto it = std::find(m_spare_channels.begin(), m_spare_channels.end(), c);
        if (it != m_spare_channels.end())
            taken.emplace_back(size_t(it - m_spare_channels.begin()), c);
    }
    if (taken.empty())
        return {};
    const size_t width = size_t(m_spec.width), height = size_t(m_spec.height);
    const size_t stride = m_spare_channels.size();
    std::vector<std::shared_ptr<MapPlane>> planes(taken.size());
    for (auto& p : planes)
        p = std::make_shared<MapPlane>(width * height);
    // A band of rows at a time
    const size_t band = std::max<size_t>(1, (size_t(1) << 20) / (width * stride));
    std::vector<float> rows(band * width * stride);
    for (size_t y0 = 0; y0 < height; y0 += band) {
        const size_t n = std::min(band, height - y0);
        std::span<float> in(rows.data(), n * width * stride);
        if (Status s = m_spares->read(y0, in); !s)
            return Error{m_deep_path + ": the maps kept aside: " + s.error()};
        for (size_t i = 0; i < taken.size(); ++i) {
            float* out = planes[i]->data() + y0 * width;
            for (size_t p = 0; p < n * width; ++p)
                out[p] = in[p * stride + taken[i].first];
        }
    }
    for (size_t i = 0; i < taken.size(); ++i) {
        m_planes[size_t(taken[i].second)] = std::move(planes[i]);
        std::erase(missing, taken[i].second);
    }
    m_bytes += taken.size() * width * height * sizeof(float);
    return {};
}

// One pass over the deep file: the maps of `groups`, of which the planes of `missing`
// are kept (and the spec, the first time, the criterion's map when `criterion`, and the
// other channels of `groups` as the spares when `spares`). Called with m_mutex held.
Status CachedMaps::compute(uint32_t groups, const std::vector<int>& missing,
                           bool criterion, bool spares) {
    ++g_computations;
    g_last_groups = groups;
    if (debug_enabled())
        std::fprintf(stderr, "pixent: computing maps of %s\n", m_deep_path.c_str());

    // Open the part, and check the planes fit the memory limit
    DeepReaderOptions reader_options;
    reader_options.max_memory = m_options.max_memory;
    reader_options.limit_name = maps_option::kMaxMemory;
    reader_options.part = m_part;
    // The maps take distances from Z only where there is no distance channel
    for (DeepChannel c : kDeepAovChannels)
        reader_options.wanted[int(c)] = false;
    reader_options.wanted[int(DeepChannel::Z)] = false;
    auto reader = DeepReader::open(m_deep_path, reader_options);
    if (reader && !(*reader)->has(DeepChannel::Distance) &&
        (*reader)->has(DeepChannel::Z)) {
        reader_options.wanted[int(DeepChannel::Z)] = true;
        reader = DeepReader::open(m_deep_path, reader_options);
    }
    if (!reader)
        return Error{naming(reader.error(), m_deep_path)};
    const int width = (*reader)->width();
    const size_t pixels = size_t(width) * size_t((*reader)->height());
    std::vector<int> spared;
    for (int c = 0; spares && c < kMapChannelCount; ++c)
        if (!m_planes[size_t(c)] && (map_groups(c) & ~groups) == 0 &&
            std::find(missing.begin(), missing.end(), c) == missing.end())
            spared.push_back(c);
    size_t held =
        missing.size() + spared.size() + (criterion || m_criterion_plane ? 1 : 0);
    for (const auto& p : m_planes)
        held += p ? 1 : 0;
    if (m_options.max_memory && held &&
        pixels > m_options.max_memory / (held * sizeof(float)))
        return Error{m_deep_path + ": its maps need more memory than the limit allows"};

    // Measure, keeping the planes asked for
    std::vector<std::shared_ptr<MapPlane>> planes(missing.size());
    for (auto& p : planes)
        p = std::make_shared<MapPlane>(pixels);
    std::unique_ptr<MapsSpool> spool;
    std::vector<float> spare_rows;
    if (!spared.empty())
        spool = std::make_unique<MapsSpool>(size_t(width) * spared.size(), kSparesBudget);
    MapsOptions options = m_options;
    options.groups = groups;
    const int y_min = (*reader)->data_window().min.y;
    const Imf::Header source = (*reader)->header();
    auto summary =
        compute_maps(**reader, options, criterion ? m_criterion : Criterion(),
                     [&](int y0, int y1, std::span<const float> rows) {
                         // A row at a time, so that the row stays in cache across the
                         // planes
                         const size_t w = size_t(width);
                         for (int y = y0; y < y1; ++y) {
                             const size_t first = size_t(y - y_min) * w;
                             const float* row =
                                 rows.data() + size_t(y - y0) * w * kMapChannelCount;
                             for (size_t i = 0; i < missing.size(); ++i) {
                                 float* out = planes[i]->data() + first;
                                 const float* in = row + missing[i];
                                 for (size_t x = 0; x < w; ++x)
                                     out[x] = in[x * kMapChannelCount];
                             }
                         }
                         if (!spool)
                             return Status();
                         // The spares' rows, their channels a pixel
                         const size_t n = spared.size();
                         spare_rows.resize(size_t(y1 - y0) * w * n);
                         for (size_t p = 0; p < size_t(y1 - y0) * w; ++p)
                             for (size_t i = 0; i < n; ++i)
                                 spare_rows[p * n + i] =
                                     rows[p * kMapChannelCount + size_t(spared[i])];
                         // A temporary file that cannot be written leaves the spares
                         // out: the reads compute their channels instead
                         if (!spool->append(spare_rows))
                             spool.reset();
                         return Status();
                     });
    if (!summary)
        return Error{naming(summary.error(), m_deep_path)};
    if (!m_has_spec)
        if (Status s = set_spec(*summary, source, pixels); !s)
            return s;
    if (criterion) {
        if (summary->criterion_map.size() != pixels)
            return Error{m_deep_path + ": the criterion's map does not match the image"};
        auto plane = std::make_shared<MapPlane>(pixels);
        std::copy(summary->criterion_map.begin(), summary->criterion_map.end(),
                  plane->begin());
        m_criterion_plane = std::move(plane);
        m_bytes += pixels * sizeof(float);
    }
    for (size_t i = 0; i < missing.size(); ++i)
        m_planes[size_t(missing[i])] = std::move(planes[i]);
    m_bytes += missing.size() * pixels * sizeof(float);
    if (spool) {
        if (!spool->spilled())
            m_bytes += spared.size() * pixels * sizeof(float);
        m_spares = std::move(spool);
        m_spare_channels = std::move(spared);
    }
    return {};
}

// The spec of the maps image from the first pass's summary (maps_spec) and the deep
// part's header.
Status CachedMaps::set_spec(const MapsSummary& summary, const Imf::Header& source,
                            size_t pixels) {
    FloatExrSpec exr = maps_spec(summary);
    copy_source_attributes(source, exr.header);
    OIIO::ImageSpec spec = image_spec(exr);
    if (source.hasName())
        spec.attribute("oiio:subimagename", source.name());
    // The plugin serves scanlines; a tile size meant for writing the maps file
    // would not describe how it lays them out.
    spec.tile_width = spec.tile_height = 0;
    spec.tile_depth = 1;
    if (spec.nchannels != kMapChannelCount || spec.format != OIIO::TypeFloat ||
        spec.depth != 1 || spec.deep || spec.image_pixels() != pixels)
        return Error{m_deep_path + ": the maps do not match their spec (" +
                     std::to_string(spec.nchannels) + " channels, " +
                     std::to_string(pixels) + " pixels)"};
    m_spec = std::move(spec);
    m_has_spec = true;
    return {};
}

namespace {

void MapsCache::evict_locked() {
    uint64_t bytes = 0;
    for (const auto& entry : m_entries)
        bytes += entry.maps->bytes();
    while (m_entries.size() > kCacheEntries ||
           (m_entries.size() > 1 && bytes > kCacheBytes)) {
        bytes -= m_entries.back().maps->bytes();
        m_entries.pop_back();
    }
}

uint64_t MapsCache::bytes() {
    std::lock_guard<std::mutex> lock(m_mutex);
    uint64_t bytes = 0;
    for (const auto& entry : m_entries)
        bytes += entry.maps->bytes();
    return bytes;
}

Expected<std::shared_ptr<CachedMaps>> MapsCache::get(const std::string& deep_path,
                                                     const MapsOptions& options, int part,
                                                     std::span<const int> channels,
                                                     const Criterion& criterion) {
    auto key = make_key(deep_path, options, part, criterion);
    if (!key)
        return Error{key.error()};

    // Find the entry, or make an empty one
    std::shared_ptr<CachedMaps> maps;
    {
        std::lock_guard<std::mutex> lock(m_mutex);
        auto it = std::find_if(m_entries.begin(), m_entries.end(),
                               [&](const CacheEntry& e) { return e.key == *key; });
        if (it != m_entries.end()) {
            m_entries.splice(m_entries.begin(), m_entries, it);
            maps = it->maps;
        } else {
            maps = std::make_shared<CachedMaps>(deep_path, options, part, criterion);
            m_entries.push_front({*key, maps});
            evict_locked();
        }
    }

    // Compute what it lacks, outside the cache's lock: another thread may be at it
    const Status status = maps->ensure(channels, channels.empty());
    std::lock_guard<std::mutex> lock(m_mutex);
    if (!status) {
        // A failure is not kept: the file may be repaired before the next open.
        if (!maps->has_spec())
            m_entries.remove_if([&](const CacheEntry& e) { return e.maps == maps; });
        return Error{status.error()};
    }
    evict_locked();
    return maps;
}

} // namespace

std::string deep_path_of(std::string_view name) {
    constexpr std::string_view suffix = ".pixent";
    if (name.size() > suffix.size() && OIIO::Strutil::iends_with(name, suffix))
        name.remove_suffix(suffix.size());
    return std::string(name);
}

namespace {

// One number of a config value as text that the sampler's parsers read: the shortest
// decimal that gives the value back, so float 0.2 reads as 0.2, as `--delta 0.2` does.
std::string number_text(const OIIO::ParamValue& p, int index) {
    char buffer[64];
    std::to_chars_result r{};
    switch (p.type().basetype) {
    case OIIO::TypeDesc::FLOAT:
        r = std::to_chars(buffer, buffer + sizeof buffer,
                          static_cast<const float*>(p.data())[index]);
        break;
    case OIIO::TypeDesc::DOUBLE:
        r = std::to_chars(buffer, buffer + sizeof buffer,
                          static_cast<const double*>(p.data())[index]);
        break;
    case OIIO::TypeDesc::INT:
        r = std::to_chars(buffer, buffer + sizeof buffer,
                          static_cast<const int*>(p.data())[index]);
        break;
    case OIIO::TypeDesc::UINT:
        r = std::to_chars(buffer, buffer + sizeof buffer,
                          static_cast<const unsigned*>(p.data())[index]);
        break;
    default:
        return {};
    }
    return std::string(buffer, r.ptr);
}

// The config value as the text form of the option, or "" if its type cannot be one:
// a string as it is, numbers joined by commas.
std::string config_text(const OIIO::ParamValue& p) {
    if (p.type() == OIIO::TypeString)
        return p.get_string();
    const int count = int(p.type().basevalues()) * p.nvalues();
    std::string text;
    for (int i = 0; i < count; ++i) {
        const std::string number = number_text(p, i);
        if (number.empty())
            return {};
        text += (i ? "," : "") + number;
    }
    return text;
}

// pixent:channels: names separated by commas, each a channel of the contract, kept in
// the contract's order.
Status parse_channels(std::string_view text, std::vector<int>* channels) {
    std::vector<std::string> names;
    OIIO::Strutil::split(text, names, ",");
    std::array<bool, kMapChannelCount> shown{};
    for (const std::string& name : names) {
        const std::string trimmed(OIIO::Strutil::strip(name));
        const int c = map_channel_index(trimmed);
        if (c < 0)
            return Error{unknown_map_message(kChannelsOption, trimmed)};
        shown[size_t(c)] = true;
    }
    if (names.empty())
        return Error{"expected channel names such as \"CB,CgB\""};
    if (channels) {
        channels->clear();
        for (int c = 0; c < kMapChannelCount; ++c)
            if (shown[size_t(c)])
                channels->push_back(c);
    }
    return {};
}

} // namespace

Status read_config(const OIIO::ImageSpec& config, MapsOptions& options, std::string* part,
                   std::vector<int>* channels, bool* normalize, Criterion* criterion) {
    for (const OIIO::ParamValue& p : config.extra_attribs) {
        const std::string name = p.name().string();
        if (!OIIO::Strutil::istarts_with(name, kAttributePrefix))
            continue;
        const std::string text = config_text(p);
        const bool is_string = p.type() == OIIO::TypeString;
        Status status;
        if (OIIO::Strutil::iequals(name, maps_option::kDelta)) {
            status = text.empty() ? Status(Error{"expected a float"})
                                  : parse_delta(text, options.delta);
        } else if (OIIO::Strutil::iequals(name, maps_option::kWeights)) {
            status = text.empty() ? Status(Error{"expected float[3] or \"r,g,b\""})
                                  : parse_weights(text, options.weights);
        } else if (OIIO::Strutil::iequals(name, maps_option::kBlend)) {
            status = is_string ? parse_blend(text, options)
                               : Status(Error{"expected a string such as \"CB+CgB\""});
        } else if (OIIO::Strutil::iequals(name, maps_option::kMaxMemory)) {
            // Bytes, as an integer or a string with a K, M or G suffix; 0 is refused, as
            // --max-memory 0 is: it is no limit, not a small one.
            const auto bytes = parse_memory_size(text);
            if (bytes && *bytes > 0)
                options.max_memory = *bytes;
            else
                status = Error{"expected a size in bytes above 0 such as 1073741824 or "
                               "\"1G\""};
        } else if (OIIO::Strutil::iequals(name, kPartOption)) {
            // A number or a part's name
            if (text.empty())
                status = Error{"expected a part's number or name"};
            else if (part)
                *part = text;
        } else if (OIIO::Strutil::iequals(name, kChannelsOption)) {
            status = is_string ? parse_channels(text, channels)
                               : Status(Error{"expected a string such as \"CB,CgB\""});
        } else if (OIIO::Strutil::iequals(name, kNormalizeOption)) {
            if (text != "0" && text != "1")
                status = Error{"expected 1 (on) or 0 (off)"};
            else if (normalize)
                *normalize = text == "1";
        } else if (OIIO::Strutil::iequals(name, kCriterionOption)) {
            if (!is_string) {
                status = Error{"expected a string such as \"0.5*sigma3+0.5*CB\""};
            } else {
                auto parsed = parse_criterion(kCriterionOption, text);
                if (!parsed)
                    return Error{parsed.error()};
                if (criterion)
                    *criterion = std::move(*parsed);
            }
        } else {
            return Error{"unknown option " + name + " (known: " + maps_option::kDelta +
                         ", " + maps_option::kWeights + ", " + maps_option::kBlend +
                         ", " + maps_option::kMaxMemory + ", " + kPartOption + ", " +
                         kChannelsOption + ", " + kNormalizeOption + ", " +
                         kCriterionOption + ")"};
        }
        if (!status)
            return Error{name + ": " + status.error()};
    }
    if (Status status = options.validate(); !status)
        return Error{"bad options: " + status.error()};
    return {};
}

namespace {

// `plane` times 1 / range, as the pictures are drawn (heat_maps.cpp), to the same float,
// clamped to [0, 1], NaN to 0.
std::shared_ptr<const MapPlane> scaled(const MapPlane& plane, float range) {
    auto out = std::make_shared<MapPlane>(plane.size());
    const float scale = 1.f / range;
    for (size_t i = 0; i < plane.size(); ++i) {
        const float v = plane[i];
        (*out)[i] = v > 0 ? std::min(v * scale, 1.f) : 0.f;
    }
    return out;
}

} // namespace

std::shared_ptr<const MapPlane> normalized(int channel, const MapPlane& plane, int width,
                                           int height) {
    const MapChannel c = MapChannel(channel);
    if (c == MapChannel::R || c == MapChannel::G || c == MapChannel::B ||
        c == MapChannel::spp)
        return std::make_shared<MapPlane>(plane);
    return scaled(plane,
                  picture_range(c, std::span<const float>(plane.data(), plane.size()),
                                width, height));
}

std::shared_ptr<const MapPlane> normalized_criterion(const MapPlane& plane, int width,
                                                     int height) {
    return scaled(plane,
                  criterion_range(std::span<const float>(plane.data(), plane.size()),
                                  width, height));
}

Expected<std::shared_ptr<CachedMaps>> cached_maps(const std::string& deep_path,
                                                  const MapsOptions& options, int part,
                                                  std::span<const int> channels,
                                                  const Criterion& criterion) {
    return maps_cache().get(deep_path, options, part, channels, criterion);
}

int computations() {
    return g_computations.load();
}

uint32_t last_groups() {
    return g_last_groups.load();
}

uint64_t cached_bytes() {
    return maps_cache().bytes();
}

} // namespace pixent::plugin

OIIO_PLUGIN_NAMESPACE_BEGIN

// The maps of a deep file as one subimage of float channels, served from the cache.
class PixentInput final : public ImageInput {
public:
    PixentInput() = default;
    ~PixentInput() override { close(); }
    const char* format_name() const override { return "pixent"; }
    int supports(string_view feature) const override {
        return feature == "arbitrary_metadata";
    }
    bool valid_file(const std::string& filename) const override;
    bool open(const std::string& name, ImageSpec& newspec) override;
    bool open(const std::string& name, ImageSpec& newspec,
              const ImageSpec& config) override;
    bool close() override;
    int current_subimage() const override { return m_subimage; }
    bool seek_subimage(int subimage, int miplevel) override;
    bool read_native_scanline(int subimage, int miplevel, int y, int z,
                              void* data) override;
    bool read_native_scanlines(int subimage, int miplevel, int ybegin, int yend, int z,
                               void* data) override;
    bool read_native_scanlines(int subimage, int miplevel, int ybegin, int yend, int z,
                               int chbegin, int chend, void* data) override;
    // Float reads go straight from the planes to the caller's buffer, with its strides:
    // OIIO's generic path reads into a buffer of its own and converts from it, which
    // for ImageCache's whole-image reads is one more 285 MiB copy at 1080p.
    bool read_scanlines(int subimage, int miplevel, int ybegin, int yend, int z,
                        int chbegin, int chend, TypeDesc format, void* data,
                        stride_t xstride = AutoStride,
                        stride_t ystride = AutoStride) override;

private:
    bool choose_parts(const std::string& part);
    bool load(int subimage);
    bool check_rows(int subimage, int miplevel, int ybegin, int yend, int z);
    bool check_channels(int chbegin, int chend);
    // Fetches the planes of channels [chbegin, chend), computing those the maps lack.
    bool ensure_planes(int chbegin, int chend);
    // Channels [chbegin, chend) of rows [ybegin, yend) into `data`, `xstride` bytes a
    // pixel and `ystride` a row.
    void copy_rows(int ybegin, int yend, int chbegin, int chend, char* data,
                   stride_t xstride, stride_t ystride) const;

    std::string m_name, m_deep;
    pixent::MapsOptions m_options;
    // The file's parts shown as subimages, by their numbers in the file, and the line
    // that lists every part of a multipart file ("" for a single part).
    std::vector<int> m_parts;
    std::string m_parts_line;
    // The contract's channels named by pixent:channels (empty: none), those shown (all
    // when none are named), and their planes, fetched by the reads (null until then).
    std::vector<int> m_channels, m_shown;
    // pixent:normalize: the planes served are scaled copies of the cached ones.
    bool m_normalize = false;
    // pixent:criterion: the criterion whose map is shown as one more channel.
    pixent::Criterion m_criterion;
    std::vector<std::shared_ptr<const pixent::plugin::MapPlane>> m_planes;
    int m_subimage = -1;
    std::shared_ptr<pixent::plugin::CachedMaps> m_maps;
};

OIIO_PLUGIN_EXPORTS_BEGIN

OIIO_EXPORT int pixent_imageio_version = OIIO_PLUGIN_VERSION;

OIIO_EXPORT const char* pixent_imageio_library_version() {
    return "pixent " PIXENT_VERSION;
}

OIIO_EXPORT ImageInput* pixent_input_imageio_create() {
    return new PixentInput;
}

OIIO_EXPORT const char* pixent_input_extensions[] = {"pixent", nullptr};

// Computations of maps since the plugin was loaded; tests read it through dlsym.
OIIO_EXPORT int pixent_debug_computations() {
    return pixent::plugin::computations();
}

// The groups of maps (pixent::MapGroup) the last computation made.
OIIO_EXPORT unsigned pixent_debug_last_groups() {
    return pixent::plugin::last_groups();
}

// The bytes the plugin's cache holds: the planes, and the spares kept in memory.
OIIO_EXPORT unsigned long long pixent_debug_cached_bytes() {
    return pixent::plugin::cached_bytes();
}

OIIO_PLUGIN_EXPORTS_END

// Only `NAME.pixent` is of this format (OIIO tries every reader on a file that its own
// reader refused; a deep EXR must not turn into its maps then). open() takes any name.
bool PixentInput::valid_file(const std::string& filename) const {
    try {
        const std::string deep = pixent::plugin::deep_path_of(filename);
        if (deep.size() == filename.size())
            return false;
        bool tiled = false, deep_file = false, multipart = false;
        return Imf::isOpenExrFile(deep.c_str(), tiled, deep_file, multipart) && deep_file;
    } catch (...) {
        return false;
    }
}

bool PixentInput::open(const std::string& name, ImageSpec& newspec) {
    return open(name, newspec, ImageSpec());
}

// The subimages: pixent:part's part alone, or every deep part of the file (part 0 when
// its parts cannot be listed: measuring it says what is wrong).
bool PixentInput::choose_parts(const std::string& part) {
    m_parts.clear();
    m_parts_line.clear();
    const auto parts = pixent::list_exr_parts(m_deep);
    if (!parts) {
        m_parts = {0};
        return true;
    }
    if (parts->size() > 1)
        m_parts_line = pixent::describe_exr_parts(*parts);
    if (!part.empty()) {
        const auto chosen = pixent::find_exr_part(*parts, part, m_deep);
        if (!chosen) {
            errorfmt("{}: {}: {}", m_name, pixent::plugin::kPartOption, chosen.error());
            return false;
        }
        m_parts = {*chosen};
        return true;
    }
    for (const pixent::ExrPart& p : *parts)
        if (p.deep)
            m_parts.push_back(p.index);
    if (m_parts.empty())
        m_parts = {0};
    return true;
}

// Measures (or finds in the cache) the part shown as `subimage` and makes it current.
bool PixentInput::load(int subimage) {
    auto maps = pixent::plugin::cached_maps(m_deep, m_options, m_parts[size_t(subimage)],
                                            m_channels, m_criterion);
    if (!maps) {
        errorfmt("{}", maps.error());
        return false;
    }
    m_maps = std::move(*maps);
    m_spec = m_maps->spec();
    m_shown = m_channels;
    if (m_shown.empty())
        for (int c = 0; c < pixent::kMapChannelCount; ++c)
            m_shown.push_back(c);
    // The planes are fetched by the reads, which say which channels they need
    m_planes.assign(m_shown.size(), nullptr);
    if (!m_criterion.empty()) {
        auto plane = m_maps->criterion_plane();
        if (m_normalize)
            plane =
                pixent::plugin::normalized_criterion(*plane, m_spec.width, m_spec.height);
        m_planes.push_back(std::move(plane));
        m_spec.attribute(pixent::plugin::kCriterionOption, m_criterion.name());
    }
    if (!m_channels.empty() || !m_criterion.empty()) {
        // Only the channels asked for, named as in the maps file's pixent:channels, then
        // the criterion's
        std::vector<std::string> names;
        for (int c : m_shown)
            names.emplace_back(pixent::map_channel_name(pixent::MapChannel(c)));
        if (!m_criterion.empty())
            names.emplace_back(pixent::plugin::kCriterionChannel);
        m_spec.nchannels = int(names.size());
        m_spec.channelnames = names;
        m_spec.attribute(pixent::maps_attribute::kChannels, Strutil::join(names, ","));
    }
    if (!m_parts_line.empty())
        m_spec.attribute("pixent:parts", m_parts_line);
    m_subimage = subimage;
    return true;
}

bool PixentInput::seek_subimage(int subimage, int miplevel) {
    if (subimage < 0 || subimage >= int(m_parts.size()) || miplevel != 0)
        return false;
    if (subimage == m_subimage && m_maps)
        return true;
    try {
        return load(subimage);
    } catch (const std::exception& e) {
        errorfmt("{}: {}", m_name, e.what());
    }
    return false;
}

bool PixentInput::open(const std::string& name, ImageSpec& newspec,
                       const ImageSpec& config) {
    try {
        close();
        m_options.max_memory = pixent::default_max_memory();
        std::string part;
        if (pixent::Status status = pixent::plugin::read_config(
                config, m_options, &part, &m_channels, &m_normalize, &m_criterion);
            !status) {
            errorfmt("{}: {}", name, status.error());
            return false;
        }
        m_name = name;
        m_deep = pixent::plugin::deep_path_of(name);
        if (!choose_parts(part) || !load(0)) {
            close();
            return false;
        }
        newspec = m_spec;
        return true;
    } catch (const std::exception& e) {
        errorfmt("{}: {}", name, e.what());
    } catch (...) {
        errorfmt("{}: unknown error", name);
    }
    m_maps.reset();
    return false;
}

bool PixentInput::close() {
    m_maps.reset();
    m_name.clear();
    m_deep.clear();
    m_options = pixent::MapsOptions();
    m_parts.clear();
    m_parts_line.clear();
    m_channels.clear();
    m_shown.clear();
    m_normalize = false;
    m_criterion = pixent::Criterion();
    m_planes.clear();
    m_subimage = -1;
    return true;
}

bool PixentInput::check_rows(int subimage, int miplevel, int ybegin, int yend, int z) {
    if (!m_maps) {
        errorfmt("pixent: no file is open");
        return false;
    }
    if (subimage != m_subimage && !seek_subimage(subimage, miplevel))
        return false;
    if (miplevel != 0 || z != 0 || ybegin < m_spec.y || yend > m_spec.y + m_spec.height ||
        ybegin > yend) {
        errorfmt("{}: no scanlines [{}, {}) in subimage {} miplevel {}", m_name, ybegin,
                 yend, subimage, miplevel);
        return false;
    }
    return true;
}

bool PixentInput::check_channels(int chbegin, int chend) {
    if (chbegin < 0 || chend > m_spec.nchannels || chbegin >= chend) {
        errorfmt("{}: no channels [{}, {})", m_name, chbegin, chend);
        return false;
    }
    return true;
}

bool PixentInput::ensure_planes(int chbegin, int chend) {
    std::vector<int> missing;
    for (int i = chbegin; i < chend && i < int(m_shown.size()); ++i)
        if (!m_planes[size_t(i)])
            missing.push_back(m_shown[size_t(i)]);
    if (missing.empty())
        return true;
    if (pixent::Status status = m_maps->ensure(missing); !status) {
        errorfmt("{}", status.error());
        return false;
    }
    for (int i = chbegin; i < chend && i < int(m_shown.size()); ++i) {
        if (m_planes[size_t(i)])
            continue;
        const int c = m_shown[size_t(i)];
        auto plane = m_maps->plane(c);
        if (m_normalize)
            plane = pixent::plugin::normalized(c, *plane, m_spec.width, m_spec.height);
        m_planes[size_t(i)] = std::move(plane);
    }
    return true;
}

void PixentInput::copy_rows(int ybegin, int yend, int chbegin, int chend, char* data,
                            stride_t xstride, stride_t ystride) const {
    // A row at a time, so that the destination row stays in cache across its channels
    const size_t width = size_t(m_spec.width);
    for (int y = ybegin; y < yend; ++y) {
        const size_t first = size_t(y - m_spec.y) * width;
        for (int c = chbegin; c < chend; ++c) {
            const float* in = m_planes[size_t(c)]->data() + first;
            char* out = data + ptrdiff_t(y - ybegin) * ystride +
                        ptrdiff_t(c - chbegin) * ptrdiff_t(sizeof(float));
            for (size_t x = 0; x < width; ++x, out += xstride)
                std::memcpy(out, in + x, sizeof(float));
        }
    }
}

bool PixentInput::read_native_scanline(int subimage, int miplevel, int y, int z,
                                       void* data) {
    return read_native_scanlines(subimage, miplevel, y, y + 1, z, data);
}

bool PixentInput::read_native_scanlines(int subimage, int miplevel, int ybegin, int yend,
                                        int z, void* data) {
    return read_native_scanlines(subimage, miplevel, ybegin, yend, z, 0, m_spec.nchannels,
                                 data);
}

bool PixentInput::read_native_scanlines(int subimage, int miplevel, int ybegin, int yend,
                                        int z, int chbegin, int chend, void* data) {
    if (!check_rows(subimage, miplevel, ybegin, yend, z) ||
        !check_channels(chbegin, chend) || !ensure_planes(chbegin, chend))
        return false;
    const stride_t pixel = stride_t(chend - chbegin) * stride_t(sizeof(float));
    copy_rows(ybegin, yend, chbegin, chend, static_cast<char*>(data), pixel,
              pixel * m_spec.width);
    return true;
}

bool PixentInput::read_scanlines(int subimage, int miplevel, int ybegin, int yend, int z,
                                 int chbegin, int chend, TypeDesc format, void* data,
                                 stride_t xstride, stride_t ystride) {
    if (format != TypeDesc::FLOAT && format != TypeDesc::UNKNOWN)
        return ImageInput::read_scanlines(subimage, miplevel, ybegin, yend, z, chbegin,
                                          chend, format, data, xstride, ystride);
    lock_guard lock(*this);
    if (!check_rows(subimage, miplevel, ybegin, yend, z))
        return false;
    chend = std::min(chend, m_spec.nchannels);
    if (!check_channels(chbegin, chend) || !ensure_planes(chbegin, chend))
        return false;
    stride_t zstride = AutoStride;
    ImageSpec::auto_stride(xstride, ystride, zstride, sizeof(float), chend - chbegin,
                           m_spec.width, yend - ybegin);
    // A whole image read goes into a buffer just allocated, whose every page would
    // fault on first touch (oiiotool's 285 MiB at 1080p: 65 000 faults).
    if (xstride > 0 && ystride > 0 && yend > ybegin)
        pixent::advise_huge_pages(data, size_t(yend - ybegin) * size_t(ystride));
    copy_rows(ybegin, yend, chbegin, chend, static_cast<char*>(data), xstride, ystride);
    return true;
}

OIIO_PLUGIN_NAMESPACE_END
