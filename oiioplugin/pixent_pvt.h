// pixent.imageio: the private parts of the plugin, the options of an open and the
// cache of computed maps that several opens of one file share.
#pragma once

#include "sampler/maps.h"

#include <OpenImageIO/imageio.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace pixent::plugin {

// `NAME.pixent` stands for the deep file `NAME`; any other name is the deep file itself.
std::string deep_path_of(std::string_view name);

// The configuration name that picks one part of a multipart deep file, by number or
// name (docs/plugin.md).
inline constexpr const char* kPartOption = "pixent:part";

// Reads the `pixent:*` names of an open configuration into `options` (delta, weights,
// blend, max_memory) and `part` (pixent:part, as text; left alone when not given or
// when `part` is null); other names belong to OIIO and are left alone. An unknown
// `pixent:*` name or a bad value fails with a message naming it.
Status read_config(const OIIO::ImageSpec& config, MapsOptions& options,
                   std::string* part = nullptr);

// The maps of one deep file under one set of options, shared by every open of it.
struct CachedMaps {
    Maps maps;
    OIIO::ImageSpec spec; // of maps_spec(maps.summary)
};

// Computes the maps of `deep_path` once per (canonical path, size, mtime, options) and
// hands the same result to every caller while those are unchanged. Thread-safe: two
// threads asking for the same uncached key wait for one computation. At most
// kCacheEntries results (and kCacheBytes of pixels, the newest always kept) stay cached;
// an evicted result lives on while an open ImageInput holds it.
inline constexpr size_t kCacheEntries = 4;
inline constexpr uint64_t kCacheBytes = uint64_t(2) << 30;
// `part` is the part of the file to measure (its number in the file). The spec carries
// the part's name (oiio:subimagename) and the deep file's source attributes as OIIO's
// OpenEXR reader names them: view, Copyright (owner), ImageDescription (comments).
Expected<std::shared_ptr<const CachedMaps>>
cached_maps(const std::string& deep_path, const MapsOptions& options, int part = 0);

// How many times the maps were computed since the plugin was loaded (tests).
int computations();

} // namespace pixent::plugin
