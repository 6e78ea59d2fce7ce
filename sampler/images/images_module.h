// pixent: the part of pixent-sample that needs OIIO's image library (the PNG heat maps
// and the statistics of a map), as a module that the program loads only when it needs
// it, on a thread of its own (docs/architecture.md, "Choices made for speed").
#pragma once

#include "sampler/core/expected.h"
#include "sampler/maps.h"

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace pixent {

struct MapStats {
    double min = 0, mean = 0, max = 0;
};

// The minimum, mean and maximum of a width x height map, through OIIO's
// computePixelStats; NaN when `map` does not hold width x height values.
MapStats map_stats(std::span<const float> map, int width, int height);

// What the module hands out: the functions above and write_png_maps (heat_maps.h).
struct ImagesModule {
    MapStats (*map_stats)(std::span<const float> map, int width, int height);
    Status (*write_png_maps)(
        const std::string& dir, const std::string& image, const MapsSummary& summary,
        const std::function<Status(int, int, std::span<float>)>& rows,
        std::span<const uint32_t> target, std::vector<std::string>* written);
};

// The module's one exported symbol, and its file name. Both sides are built from this
// header in the same build, so the table's layout is the same on both.
inline constexpr const char* kImagesModuleEntry = "pixent_images_module";
inline constexpr const char* kImagesModuleFile = "pixent_images.so";

} // namespace pixent

extern "C" const pixent::ImagesModule* pixent_images_module();
