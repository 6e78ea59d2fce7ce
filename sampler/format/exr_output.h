// pixent: flat float OpenEXR files written by OpenEXR itself. OIIO's writers leave out
// attributes whose prefix names a loaded format, and with the pixent plugin loaded
// that would be every pixent:* attribute of the maps and sample-count files.
#pragma once

#include "sampler/core/expected.h"

#include <Imath/ImathBox.h>
#include <OpenEXR/ImfCompression.h>
#include <OpenEXR/ImfHeader.h>

#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace pixent {

// A flat float OpenEXR image as pixent writes it: OpenEXR's header (the windows, the
// compression and the attributes) and the channels in the order of a row's floats,
// which OpenEXR's channel list, sorted by name, does not keep.
struct FloatExrSpec {
    FloatExrSpec(const Imath::Box2i& data_window, const Imath::Box2i& display_window,
                 std::vector<std::string> channels, Imf::Compression compression);

    Imf::Header header;
    std::vector<std::string> channels;

    const Imath::Box2i& data_window() const { return header.dataWindow(); }
    int width() const { return data_window().max.x - data_window().min.x + 1; }
    int height() const { return data_window().max.y - data_window().min.y + 1; }
};

class FloatExrStream;

// Writes the float image `spec` describes to `path` through a temporary file in the
// same folder. `rows(y0, y1, out)` fills rows [y0, y1) of the data window, pixel
// after pixel, spec.channels.size() floats a pixel.
Status write_float_exr(const std::string& path, const FloatExrSpec& spec,
                       const std::function<Status(int, int, std::span<float>)>& rows);
// The same, but the whole file is left at its temporary name, closed, for the caller
// to commit() when it chooses (after another file's commit, say).
Expected<std::unique_ptr<FloatExrStream>> write_float_exr_uncommitted(
    const std::string& path, const FloatExrSpec& spec,
    const std::function<Status(int, int, std::span<float>)>& rows);

// The same file written while its rows are computed, for headers whose values are known
// only after the last row (the maps' image-plane entropies). OpenEXR writes the header
// before the first row, so the float, int and V3f attributes go in as they are at
// create() and are overwritten in place, in the temporary file, by finish(): their
// sizes do not change. Nothing appears at `path` before finish() succeeds, and a
// stream destroyed unfinished removes its temporary file.
class FloatExrStream {
public:
    static Expected<std::unique_ptr<FloatExrStream>> create(const std::string& path,
                                                            const FloatExrSpec& spec);
    ~FloatExrStream();
    FloatExrStream(const FloatExrStream&) = delete;
    FloatExrStream& operator=(const FloatExrStream&) = delete;

    // Rows [y0, y1) of the data window, in order, spec.channels.size() floats a pixel.
    Status write_rows(int y0, int y1, std::span<const float> rows);
    // Closes the file, sets the float, int and V3f attributes of `final_spec` (the
    // create() spec's attributes with their final values), and makes it the output:
    // close() then commit().
    Status finish(const FloatExrSpec& final_spec);
    // The two halves of finish(). close() leaves the whole file at its temporary name;
    // commit() (fsync, rename, fsync of the folder) is the half that waits on the disk,
    // and may run on another thread while the caller works on.
    Status close(const FloatExrSpec& final_spec);
    Status commit();

private:
    struct Impl;
    explicit FloatExrStream(const FloatExrSpec& spec);
    std::unique_ptr<Impl> m_impl;
};

} // namespace pixent
