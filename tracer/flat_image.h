// The flat image: the mean of each pixel's rays, and its file.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/core/output_file.h"
#include "sampler/format/deep_schema.h"

#include <Imath/ImathBox.h>
#include <Imath/ImathVec.h>

#include <cstdint>
#include <string>
#include <vector>

namespace pixent {

// The mean of each pixel's rays, RGB, row 0 at the top.
class FlatImage {
public:
    FlatImage(int width, int height);
    // The pixels of `window` (inclusive bounds) of a full frame of `full_width` x
    // `full_height`: (x, y) counts from the window's top left corner.
    FlatImage(const Imath::Box2i& window, int full_width, int full_height);
    // Adds a block's rays to the pixel sums (in ray-index order per pixel).
    void add(const RowBlock& block);
    // Mean of pixel (x, y), 0 where it has no rays.
    Imath::V3f mean(int x, int y) const;
    int width() const { return m_width; }
    int height() const { return m_height; }
    // RGB float pixels of the means, row after row.
    std::vector<float> pixels() const;
    // Where the pixels lie in the full frame.
    const Imath::Box2i& window() const { return m_window; }
    int full_width() const { return m_full_width; }
    int full_height() const { return m_full_height; }

private:
    int m_width, m_height;
    Imath::Box2i m_window;
    int m_full_width, m_full_height;
    std::vector<double> m_sum; // 3 per pixel
    std::vector<uint32_t> m_count;
};

// Writes the flat image through OpenImageIO, the format chosen by the extension:
// OpenEXR as float RGB (linear), 8-bit formats such as PNG and JPEG converted from
// linear to sRGB. The image is left whole at a temporary name beside `path`, for the
// caller to commit or discard. Every message names `path`.
Expected<PendingOutput> write_flat_image_uncommitted(const std::string& path,
                                                     const FlatImage& image);

// The same file from the pixels of `window` (RGB floats, row after row) of a full
// frame of `full_width` x `full_height`: a window smaller than the frame is the file's
// data window inside its display window.
Expected<PendingOutput> write_rgb_image_uncommitted(const std::string& path,
                                                    const Imath::Box2i& window,
                                                    int full_width, int full_height,
                                                    const std::vector<float>& pixels);

} // namespace pixent
