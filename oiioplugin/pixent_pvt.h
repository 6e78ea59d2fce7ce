// pixent.imageio: the private parts of the plugin, the options of an open and the
// cache of computed maps that several opens of one file share.
#pragma once

#include "sampler/core/huge_pages.h"
#include "sampler/maps.h"
#include "sampler/maps_spool.h"

#include <OpenImageIO/imageio.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pixent::plugin {

// `NAME.pixent` stands for the deep file `NAME`; any other name is the deep file itself.
std::string deep_path_of(std::string_view name);

// The configuration name that picks one part of a multipart deep file, by number or
// name (docs/plugin.md).
inline constexpr const char* kPartOption = "pixent:part";

// The configuration name that picks the channels shown, by name: "CB" or "CB,CgB" (the
// whole contract when absent; docs/plugin.md).
inline constexpr const char* kChannelsOption = "pixent:channels";

// The configuration name that adds a channel `criterion` after the others: the map of
// the criterion given, as pixent-sample --criterion makes it (docs/plugin.md).
inline constexpr const char* kCriterionOption = "pixent:criterion";
// The added channel's name.
inline constexpr const char* kCriterionChannel = "criterion";

// The configuration name that scales each map to [0, 1] as its PNG picture is scaled
// (picture_range, sampler/images/heat_maps.h): 1 on, 0 off (docs/plugin.md).
inline constexpr const char* kNormalizeOption = "pixent:normalize";

// Reads the `pixent:*` names of an open configuration into `options` (delta, weights,
// blend, max_memory), `part` (pixent:part, as text), `channels` (pixent:channels, as
// the contract's channel numbers in its order), `normalize` (pixent:normalize) and
// `criterion` (pixent:criterion); each is left alone when not given or when null. Other
// names belong to OIIO and are left alone. An unknown `pixent:*` name or a bad value
// fails with a message naming it.
Status read_config(const OIIO::ImageSpec& config, MapsOptions& options,
                   std::string* part = nullptr, std::vector<int>* channels = nullptr,
                   bool* normalize = nullptr, Criterion* criterion = nullptr);

// One channel of the maps: one float a pixel, scanline order of the data window.
using MapPlane = HugePageVector<float>;

// Channel `channel` of a map plane scaled as its PNG picture is (picture_range) and
// clamped to [0, 1], NaN to 0; the image's colour (R, G, B) and its ray count (spp) are
// not maps and stay as they are.
std::shared_ptr<const MapPlane> normalized(int channel, const MapPlane& plane, int width,
                                           int height);
// The criterion's plane scaled as criterion.png is (criterion_range), clamped likewise.
std::shared_ptr<const MapPlane> normalized_criterion(const MapPlane& plane, int width,
                                                     int height);

// The maps of one deep part under one set of options, shared by every open of it. It
// grows: each call of ensure computes, in one pass over the deep file, the channels
// asked for that it does not hold yet (the first also the spec, whose image-plane
// entropies need the colour and geometry maps), and keeps those channels alone. The
// first pass of an open that names no channels also keeps, aside in a spool, the other
// channels its groups make (the spares); a later ensure takes its channels from there
// before it reads the deep file again (docs/plugin.md, "Reading one channel").
class CachedMaps {
public:
    CachedMaps(std::string deep_path, const MapsOptions& options, int part,
               Criterion criterion = {});

    // Holds the spec, the planes of `channels` (contract numbers) and, when the entry has
    // a criterion, its plane on success; with `spares`, a first pass keeps its spares.
    Status ensure(std::span<const int> channels, bool spares = false);
    bool has_spec() const;
    // The spec of every channel, the contract's (maps_spec of the first pass's
    // summary); valid once ensure has succeeded.
    const OIIO::ImageSpec& spec() const { return m_spec; }
    // Channel `channel`'s plane, or null when not held.
    std::shared_ptr<const MapPlane> plane(int channel) const;
    // The criterion's plane, or null when the entry has no criterion or not yet.
    std::shared_ptr<const MapPlane> criterion_plane() const;
    // The bytes of the planes held, and of the spares while they are in memory.
    uint64_t bytes() const { return m_bytes.load(); }

private:
    Status compute(uint32_t groups, const std::vector<int>& missing, bool criterion,
                   bool spares);
    Status take_spares(std::vector<int>& missing);
    Status set_spec(const MapsSummary& summary, const Imf::Header& source, size_t pixels);

    const std::string m_deep_path;
    const MapsOptions m_options;
    const int m_part;
    const Criterion m_criterion;
    mutable std::mutex m_mutex;
    bool m_has_spec = false;
    OIIO::ImageSpec m_spec;
    std::array<std::shared_ptr<const MapPlane>, kMapChannelCount> m_planes;
    std::shared_ptr<const MapPlane> m_criterion_plane;
    // The spares: rows of the data window, the channels of m_spare_channels a pixel.
    std::unique_ptr<MapsSpool> m_spares;
    std::vector<int> m_spare_channels;
    std::atomic<uint64_t> m_bytes{0};
};

// The spares stay in memory up to this, and go to an unlinked temporary file past it
// (a 1920x1080 frame's 30 spares, 237 MiB, go to the file).
inline constexpr size_t kSparesBudget = size_t(64) << 20;

// The maps of `deep_path` under `options`, one entry per (canonical path, size, mtime,
// options, part, criterion), handed to every caller while those are unchanged, with the
// spec and the planes of `channels` computed; when `channels` is empty, the spec alone,
// its pass keeping its spares. Thread-safe: two threads asking for the same channels of
// one uncached file wait for one computation. At most kCacheEntries entries (and
// kCacheBytes of planes, the newest always kept) stay cached; an evicted entry lives on
// while an open ImageInput holds it.
inline constexpr size_t kCacheEntries = 4;
inline constexpr uint64_t kCacheBytes = uint64_t(2) << 30;
// `part` is the part of the file to measure (its number in the file). The spec carries
// the part's name (oiio:subimagename) and the deep file's source attributes as OIIO's
// OpenEXR reader names them: view, Copyright (owner), ImageDescription (comments).
Expected<std::shared_ptr<CachedMaps>>
cached_maps(const std::string& deep_path, const MapsOptions& options, int part = 0,
            std::span<const int> channels = {}, const Criterion& criterion = {});

// Passes over a deep file since the plugin was loaded, and the groups (MapGroup) the
// last one computed (tests).
int computations();
uint32_t last_groups();
// The bytes the cached entries hold (CachedMaps::bytes), for tests.
uint64_t cached_bytes();

} // namespace pixent::plugin
