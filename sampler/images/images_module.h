// pixent: what needs OIIO's image library, as a module that the programs load only when
// they need it (docs/architecture.md, "The images module"): the PNG heat maps and the
// statistics of a map, the flat image in a picture format, and the textures stb_image
// cannot decode.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/maps.h"

#include <Imath/ImathBox.h>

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

// A linear float image for a picture format: `channels` floats a pixel, row after row,
// over `window` (inclusive bounds) of a full frame of `full_width` x `full_height`.
// Channels 0 to 2 are R, G and B.
struct FloatPicture {
    std::span<const float> pixels;
    std::vector<std::string> channels;
    int alpha = -1, z = -1; // the alpha and depth channels' indices (-1: none)
    Imath::Box2i window;
    int full_width = 0, full_height = 0;
};

// Writes `picture` to `path` (a new file) in the format its name says, as OIIO names
// formats: HDR formats as float RGB, the others as sRGB bytes, RGBA where the format
// holds alpha, else RGB. Fails with the cause alone, for write_error.
Status write_picture(const std::string& path, const FloatPicture& picture);

// Whether OIIO writes a file of this name as an image.
bool writes_image(const std::string& path);

// Writes the R, G, B channels of the flat image file `flat` (linear float) as the sRGB
// PNG `png`, atomically.
Status write_flat_png(const std::string& png, const std::string& flat);

// A texture decoded to 8- or 16-bit RGBA, stb_image's layout.
struct DecodedImage {
    int width = 0, height = 0;
    int channels = 0; // as stored in the file
    int bits = 8;     // 8 or 16 a channel
    std::vector<unsigned char> rgba;
};

// Decodes an image file's `bytes`, its format named by `extension` ("tif", "webp"),
// through OIIO. `header(width, height, channels)` is called once the header is read,
// before anything is decoded, and a failure it returns is returned. Other failures give
// OIIO's message.
Status decode_image(std::span<const unsigned char> bytes, const std::string& extension,
                    const std::function<Status(int, int, int)>& header,
                    DecodedImage& out);

// What the module hands out: the functions above and those of heat_maps.h.
struct ImagesModule {
    MapStats (*map_stats)(std::span<const float> map, int width, int height);
    Status (*write_png_maps)(
        const std::string& dir, const std::string& image, const MapsSummary& summary,
        const std::function<Status(int, int, std::span<float>)>& rows,
        std::span<const uint32_t> target, std::vector<std::string>* written);
    Status (*write_criterion_png_maps)(
        const std::string& dir, const MapsSummary& summary,
        const std::function<Status(int, int, std::span<float>)>& rows,
        std::span<const uint32_t> target, std::vector<std::string>* written);
    uint32_t (*png_map_groups)(const Criterion& criterion);
    Status (*write_picture)(const std::string& path, const FloatPicture& picture);
    bool (*writes_image)(const std::string& path);
    Status (*write_flat_png)(const std::string& png, const std::string& flat);
    Status (*decode_image)(std::span<const unsigned char> bytes,
                           const std::string& extension,
                           const std::function<Status(int, int, int)>& header,
                           DecodedImage& out);
};

// The module's one exported symbol, and its file name. Both sides are built from this
// header in the same build, so the table's layout is the same on both.
inline constexpr const char* kImagesModuleEntry = "pixent_images_module";
inline constexpr const char* kImagesModuleFile = "pixent_images.so";

} // namespace pixent

extern "C" const pixent::ImagesModule* pixent_images_module();
